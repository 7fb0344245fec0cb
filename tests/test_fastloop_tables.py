"""Input tables (``--input``) of Real inputs in the compiled loop (cosim.run.fastloop): the engine sets the driven
inputs at every exchange with the same lookup as InputSignal.at (rows at or before t, linear between rows for
continuous inputs, held for discrete ones, the first value before the first row and the last after the last);
results, rows, doStep counts and unit times bit-identical to the Python reference (COSIM_FASTLOOP=0)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from shared import reference_fmu
from test_fastloop import assert_same, run

import cosim
from cosim.describe.scenario import load
from cosim.describe.system import Component, Connection, Experiment, System
from cosim.errors import SimulationError
from cosim.io.observers import Observer
from cosim.run import fastloop
from cosim.run.execution import Execution

pytestmark = pytest.mark.skipif(fastloop.load() is None, reason="compiled loop unavailable (no gcc)")

# times off the grid of 1 and 2 ms, an event at 0.2 s (the later row holds from then on), ends at 0.31 s of 0.5 s
TABLE = pd.DataFrame({"time": [0.0, 0.0123, 0.2, 0.2, 0.31], "g0.u": [1.0, 2.5, -1.0, 3.0, 0.7]})


def chain(fmu: str, step: float, stop: float = 0.5) -> System:
    comps = {f"g{i}": Component(f"g{i}", fmu, {} if i == 0 else {"k": 0.5 + 0.1 * i}) for i in range(3)}
    conns = [Connection(f"g{i - 1}.y", f"g{i}.u", gain=1.3, offset=0.0 if i % 2 else -0.25) for i in range(1, 3)]
    return System("chain", comps, conns, experiment=Experiment(stop_time=stop, step=step))


def expected_u(t: np.ndarray) -> np.ndarray:
    """TABLE's g0.u at t, independently: linear between rows, the row after the event from t = 0.2 s, held after."""
    return np.where(t < 0.2, np.interp(t, [0.0, 0.0123, 0.2], [1.0, 2.5, -1.0]),
                    np.interp(t, [0.2, 0.31], [3.0, 0.7]))


@pytest.mark.parametrize("method", ["jacobi", "jacobi-pc", "gauss-seidel"])
@pytest.mark.parametrize("step", [1e-3, 2e-3])
def test_input_table_bit_identical(monkeypatch, built_fmus, method, step):
    """pythonfmu gains (never discard: every fixed-step method in C), a table driving g0.u: same bytes, rows,
    doStep counts, unit times; g0.y = u(t) at every row (k = 1), within 1e-12."""
    system = chain(str(built_fmus["BenchGain"]), step, stop=0.50037)  # last step shortened
    kw = dict(method=method, input=TABLE, runtime="python", discard="fail")
    fast, slow = (run(monkeypatch, system, f, **kw) for f in (True, False))
    assert_same(fast, slow)
    df = fast[0]
    t = df.index.values
    assert len(t) == round(0.50037 / step) + 2
    assert np.allclose(df["g0.y"].values, expected_u(t), rtol=0, atol=1e-12)


def test_input_table_native_jacobi_over_batches(monkeypatch, tmp_path):
    """The native C gain (cgain), Jacobi, over more than one batch of steps: bit-identical (run() checks that
    the engine is used)."""
    from cosim.build.cfmu import build_c_fmu

    system = chain(str(build_c_fmu("cgain", tmp_path)), 1e-3, stop=9.0037)  # > one batch
    assert_same(*(run(monkeypatch, system, f, input=TABLE, runtime="native") for f in (True, False)))


FEEDTHROUGH = reference_fmu(2, "Feedthrough")


@pytest.mark.skipif(not FEEDTHROUGH.exists(), reason="Reference FMU Feedthrough not found")
def test_continuous_and_discrete_real_and_integer_columns(monkeypatch):
    """Reference Feedthrough: a continuous Real (linear) and a discrete Real (held) column run in the engine,
    bit-identical; an Integer column keeps the run in Python, and why_not says so."""
    table = pd.DataFrame({"time": [0.0, 0.33, 1.0, 1.0, 1.7],
                          "a.Float64_continuous_input": [0.0, 2.0, 4.0, -1.0, 3.0],
                          "a.Float64_discrete_input": [0.5, 1.5, 2.5, 3.5, 4.5]})
    system = System("ft", {"a": Component("a", str(FEEDTHROUGH))}, [],
                    experiment=Experiment(stop_time=2.0, step=0.01))
    real = ["a.Float64_continuous_output", "a.Float64_discrete_output"]
    fast, slow = (run(monkeypatch, system, f, input=table, discard="fail", outputs=real) for f in (True, False))
    assert_same(fast, slow)
    df, t = fast[0], fast[0].index.values
    away = np.min(np.abs(t[:, None] - np.array([0.33, 1.0, 1.7])[None, :]), axis=1) > 1e-9  # not at a row's time
    held = np.select([t < 0.33, t < 1.0, t < 1.7], [0.5, 1.5, 3.5], 4.5)  # the later row of the event at 1 s
    cont = np.where(t < 1.0, np.interp(t, [0.0, 0.33, 1.0], [0.0, 2.0, 4.0]), np.interp(t, [1.0, 1.7], [-1.0, 3.0]))
    assert np.array_equal(df["a.Float64_discrete_output"].values[away], held[away])
    assert np.allclose(df["a.Float64_continuous_output"].values[away], cont[away], rtol=0, atol=1e-12)
    monkeypatch.setenv("COSIM_FASTLOOP", "1")
    typed = table.assign(**{"a.Int32_input": [0, 1, 2, 3, 4]})
    with Execution(system, input=typed, discard="fail") as ex:
        ex.initialize()
        assert fastloop.why_not(ex) == ("inputs of type Integer, Enumeration, Boolean or String driven by an input "
                                        "table (--input)")


@pytest.mark.parametrize("method", ["jacobi", "gauss-seidel"])
def test_input_table_checkpoint_resume_bit_identical(monkeypatch, built_fmus, tmp_path, method):
    """A scenario with ``input = "drive.csv"`` in the engine crashes at 60 %; resumed from its last checkpoint
    it gives the uninterrupted run's bytes, which are the Python reference's."""
    lines = ['name = "tabled"', 'input = "drive.csv"', "[experiment]", "stop_time = 0.5", "step = 1e-3"]
    for i in range(3):
        lines += [f"[components.g{i}]", f'fmu = "{built_fmus["BenchGain"]}"']
        if i:
            lines += [f"[components.g{i}.parameters]", f"k = {0.5 + 0.1 * i}",
                      "[[connections]]", f'from = "g{i - 1}.y"', f'to = "g{i}.u"', "gain = 1.3"]
    path = tmp_path / "tabled.toml"
    path.write_text("\n".join(lines) + "\n")
    TABLE.to_csv(tmp_path / "drive.csv", index=False)
    options = dict(progress=False, runtime="python", discard="fail", method=method)

    class Crash(Observer):
        def record(self, t: float, values: np.ndarray) -> None:
            if t >= 0.3:
                raise RuntimeError("crash")

    monkeypatch.setenv("COSIM_FASTLOOP", "0")
    slow = cosim.simulate(str(path), **options)
    monkeypatch.setenv("COSIM_FASTLOOP", "1")
    with Execution(load(path), runtime="python", discard="fail", method=method) as ex:
        ex.initialize()
        assert fastloop.why_not(ex) is None
    ref = cosim.simulate(str(path), **options)
    ck = tmp_path / "c.ck"
    with pytest.raises(SimulationError, match="crash"):
        cosim.simulate(str(path), checkpoint=ck, checkpoint_every=1e-9, observers=[Crash()], **options)
    res = cosim.simulate(str(path), progress=False, resume=ck)
    for other in (ref, res):
        assert other.index.equals(slow.index) and list(other.columns) == list(slow.columns)
        assert other.to_numpy().tobytes() == slow.to_numpy().tobytes()
    assert np.allclose(slow["g0.y"].values, expected_u(slow.index.values), rtol=0, atol=1e-12)


@pytest.mark.parametrize("runtime", ["native", "native3"])
def test_input_table_in_a_hinge_run_with_rate_inputs(monkeypatch, native_fmus, runtime):
    """Tractor-semitrailer (native FMI 2.0 and FMI 3.0 units): constraint hinges, rate-input extrapolation,
    the start-up window in Python and then the engine, a table driving the unconnected tractor.front.fx (N):
    bit-identical to the Python reference, and the table changes the result (against the run without it)."""
    table = pd.DataFrame({"time": [0.0, 0.0507, 0.1203], "tractor.front.fx": [0.0, 2000.0, -500.0]})
    kw = dict(runtime=runtime, stop_time=0.25)
    fast, slow = (run(monkeypatch, load("tractor-semitrailer"), f, input=table, **kw) for f in (True, False))
    assert_same(fast, slow)
    plain = run(monkeypatch, load("tractor-semitrailer"), True, **kw)[0]
    assert list(plain.columns) == list(fast[0].columns)
    assert (plain.values != fast[0].values).any()
