"""FMI 3.0 Co-Simulation units in the compiled loop (cosim.run.fastloop): every method runs them with results, rows,
call counts, unit times and error messages bit-identical to the Python loop (COSIM_FASTLOOP=0), alone and mixed
with FMI 2.0 units in one run, and checkpoints resume through the compiled loop bit for bit. Real FMUs: the
Reference FMUs 3.0 (and 2.0) of the shared folder, cosim's own units built as FMI 3.0 (native3, ``make fmus``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shared import reference_fmu, write_mixed_reference_scenario
from test_fastloop import assert_same, run

import cosim
from cosim.describe.scenario import load
from cosim.describe.system import Component, Connection, Experiment, System
from cosim.errors import SimulationError
from cosim.run import fastloop
from cosim.run.execution import Execution

pytestmark = pytest.mark.skipif(fastloop.load() is None, reason="compiled loop unavailable (no gcc)")
NATIVE = {2: "native", 3: "native3"}


def reference_system(step: float = 1e-3, stop: float = 3.0, delay: float = 0.0) -> System:
    """Dahlquist 2.0 driving Feedthrough 3.0, whose output sets VanDerPol 3.0's mu; BouncingBall 3.0 beside them
    (it bounces, so its events fall inside steps); Real columns only (typed ones are moved in Python)."""
    comps = {"dq": Component("dq", str(reference_fmu(2, "Dahlquist")), {"k": 0.7}),
             "ft": Component("ft", str(reference_fmu(3, "Feedthrough"))),
             "ball": Component("ball", str(reference_fmu(3, "BouncingBall"))),
             "vdp": Component("vdp", str(reference_fmu(3, "VanDerPol")))}
    conns = [Connection("dq.x", "ft.Float64_continuous_input", delay=delay),
             Connection("ft.Float64_continuous_output", "vdp.mu", gain=0.5, offset=1.0)]
    outputs = ["dq.x", "ft.Float64_continuous_output", "ball.h", "ball.v", "vdp.x0", "vdp.x1"]
    return System("mixed", comps, conns, experiment=Experiment(stop_time=stop, step=step), outputs=outputs)


@pytest.mark.parametrize("step, delay, every", [(1e-3, 0.0, 1), (2e-3, 0.0, 7), (1e-3, 12.3e-3, 1)])
def test_reference_fmus_fmi2_and_fmi3_bit_identical(monkeypatch, step, delay, every):
    """The mixed Reference FMU system (one FMI 2.0 and three FMI 3.0 units): the compiled loop takes it (asserted
    in run) and gives the Python loop's rows, call counts and unit times bit for bit; at the default step, twice
    the step (every 7th row kept) and with a transport delay. The ball really bounces; the Dahlquist output is
    its forward-Euler closed form."""
    system = reference_system(step, delay=delay)
    fast = run(monkeypatch, system, True, every, discard="fail")
    assert_same(fast, run(monkeypatch, system, False, every, discard="fail"))
    df, _, state, _, error = fast
    assert error is None and len(df) == len(range(0, round(3.0 / step) + 1, every))
    assert state["vdp"] == (round(3.0 / step), pytest.approx(3.0, abs=1e-12))
    assert (df["ball.v"].diff() > 1.0).sum() >= 2  # bounced
    # the Reference Dahlquist integrates x' = -k x by forward Euler at its fixed internal step of 0.1 s
    n = int(df.index[-1] / 0.1 + 1e-9)  # its internal steps completed by the last row's time
    assert df["dq.x"].iloc[-1] == pytest.approx((1 - 0.7 * 0.1) ** n, rel=1e-9)


QUARTER_CAR = [  # (options): every fixed-step method of the compiled loop on FMI 3.0 units
    {"extrapolation": 3},
    {"extrapolation": 2, "power": True},
    {"method": "jacobi-pc", "extrapolation": 2},
    {"method": "gauss-seidel", "extrapolation": 2},
    {"method": "gauss-seidel", "extrapolation": 3, "power": True},
    {"substeps": {"sprung": 3}, "extrapolation": 2},
    {"method": "jacobi-pc", "substeps": {"sprung": 3}, "extrapolation": 2},
]


@pytest.mark.parametrize("kw", QUARTER_CAR, ids=lambda kw: "-".join(f"{k}={v}" for k, v in kw.items()))
def test_native3_quarter_car_every_method_bit_identical(monkeypatch, kw):
    """The quarter car on cosim's units built as FMI 3.0: Jacobi with rate extrapolation and the power monitor,
    Jacobi-PC (fmi3GetFMUState / fmi3SetFMUState in C), Gauss-Seidel, multirate sub-steps: compiled = Python
    loop bit for bit (rows, counts of doStep / getState / setState, unit times); and = the FMI 2.0 build's
    compiled run (same generated C)."""
    kw = {"stop_time": 0.3, "step": 1e-3, **kw}
    fast = run(monkeypatch, load("quarter-car"), True, runtime="native3", **kw)
    assert_same(fast, run(monkeypatch, load("quarter-car"), False, runtime="native3", **kw))
    two = run(monkeypatch, load("quarter-car"), True, runtime="native", **kw)
    assert fast[0].values.tobytes() == two[0].values.tobytes() and fast[2] == two[2]
    assert len(fast[0]) == 301 and fast[4] is None


@pytest.mark.parametrize("method", ["jacobi", "gauss-seidel", "jacobi-pc"])
def test_fmi2_and_fmi3_units_in_one_compiled_run(monkeypatch, method):
    """Road, unsprung mass and suspension as FMI 3.0 units, tire and sprung mass as FMI 2.0 units, in one
    compiled run: the Python loop's results and counts, and the all-FMI 2.0 run's results, bit for bit."""
    def mixed() -> System:
        system = load("quarter-car")
        for name, comp in system.components.items():
            version = 3 if name in ("road", "unsprung", "suspension") else 2
            comp.fmu = str(cosim.build.fmus_dir() / NATIVE[version] / f"{comp.fmu.rsplit('/', 1)[-1]}")
        return system

    kw = {"stop_time": 0.3, "method": method, "extrapolation": 2}
    fast = run(monkeypatch, mixed(), True, **kw)
    assert_same(fast, run(monkeypatch, mixed(), False, **kw))
    two = run(monkeypatch, load("quarter-car"), True, runtime="native", **kw)
    assert fast[0].values.tobytes() == two[0].values.tobytes()


@pytest.mark.parametrize("name, stop", [("hinge-two-mass", 0.5), ("hinge-chain", 0.2)])
def test_native3_constraint_hinge_bit_identical(monkeypatch, name, stop):
    """The constraint hinge (trials with fmi3GetFMUState / fmi3SetFMUState, Broyden, bonds) on FMI 3.0 units:
    compiled = Python loop bit for bit (rows with the hinge columns, state-call counts), = the FMI 2.0 build."""
    fast = run(monkeypatch, load(name), True, runtime="native3", stop_time=stop)
    assert_same(fast, run(monkeypatch, load(name), False, runtime="native3", stop_time=stop))
    two = run(monkeypatch, load(name), True, runtime="native", stop_time=stop)
    assert fast[0].values.tobytes() == two[0].values.tobytes() and fast[2] == two[2]


@pytest.mark.parametrize("step", [0.2, 0.4])
def test_terminate_simulation_same_end(monkeypatch, step):
    """Stair 3.0 asks to end the simulation (fmi3DoStep's terminateSimulation) at t = 9 s, inside a step for
    H = 0.4 s: the compiled loop ends the run where the Python loop does (TerminateRequested, the unit's
    lastSuccessfulTime in attrs["terminated"], the last row at the last communication point), same rows and
    counts; Dahlquist 2.0 beside it."""
    comps = {"dq": Component("dq", str(reference_fmu(2, "Dahlquist"))),
             "m": Component("m", str(reference_fmu(3, "Stair")))}
    system = System("stair", comps, [], experiment=Experiment(stop_time=10.0, step=step), outputs=["dq.x"])
    fast = run(monkeypatch, system, True, discard="fail")
    assert_same(fast, run(monkeypatch, system, False, discard="fail"))
    df, last = fast[0], 9.0 if step == 0.2 else 8.8  # the last row: the last communication point reached
    assert df.attrs["terminated"]["unit"] == "m" and df.attrs["terminated"]["time"] == pytest.approx(9.0, abs=1e-12)
    assert df.index[-1] == pytest.approx(last, abs=1e-12) and fast[2]["m"][0] == math.ceil(9.0 / step - 1e-9)


def blow_up() -> System:
    """Two of cosim's spring-mass units built as FMI 3.0 (m = 1 kg, k = 100 N/m) pushing each other with forces
    1e6 N/m times the other's position: the sum mode grows as exp(sqrt(1e6 - 100) t), about 995 /s, until (near
    t = 0.71 s) a state overflows inside an fmi3DoStep, which logs the state and answers fmi3Error."""
    mass = str(cosim.build.fmus_dir() / "SignalMass.fmu")  # runtime="native3" builds its FMI 3.0 twin
    comps = {"a": Component("a", mass, {"v0": 1.0}), "b": Component("b", mass)}
    conns = [Connection("a.x", "b.f", gain=1e6), Connection("b.x", "a.f", gain=1e6)]
    return System("blow-up", comps, conns, experiment=Experiment(stop_time=1.0, step=1e-3), outputs=["a.x", "b.x"])


@pytest.mark.parametrize("method", ["jacobi", "gauss-seidel", "jacobi-pc"])
def test_failing_fmi3_do_step_same_error(monkeypatch, method):
    """An fmi3DoStep that answers fmi3Error (after logging why) stops the compiled run with the Python loop's
    error message, partial rows, call counts and unit times: in a plain Jacobi step (handed back to the signal
    coupling) and in the stateful steps (Gauss-Seidel, Jacobi-PC: raised from the C loop's report)."""
    fast = run(monkeypatch, blow_up(), True, method=method, runtime="native3")
    assert_same(fast, run(monkeypatch, blow_up(), False, method=method, runtime="native3"))
    error = fast[4]
    assert error is not None and "unit 'a'" in error and "fmi3DoStep" in error and "became" in error, error
    assert 650 < len(fast[0]) < 760


@pytest.mark.parametrize("options", [{"method": "jacobi-pc"}, {"method": "gauss-seidel", "power": True},
                                     {"substeps": {"sprung": 3}, "extrapolation": 3}])
def test_checkpoint_resume_through_the_compiled_loop_fmi3(options, tmp_path, monkeypatch):
    """Checkpoints (fmi3SerializeFMUState) of a compiled run on FMI 3.0 units, a crash at 60 % of the run, the
    resume (compiled too): the uninterrupted run's results bit for bit."""
    from test_checkpoint import Crash

    from cosim.io.checkpoint import read

    monkeypatch.setenv("COSIM_FASTLOOP", "1")
    options = {"runtime": "native3", "stop_time": 0.4, **options}
    with Execution(load("quarter-car"), **options) as ex:
        ex.initialize()
        assert fastloop.why_not(ex) is None
    ref = cosim.simulate("quarter-car", progress=False, **options)
    ck = tmp_path / "c.ck"
    with pytest.raises(SimulationError, match="crash"):
        cosim.simulate("quarter-car", progress=False, checkpoint=ck, checkpoint_every=0.002, observers=[Crash(0.24)],
                       **options)
    assert 0 < read(ck)["step"] <= 0.6 * (len(ref) - 1)
    res = cosim.simulate("quarter-car", progress=False, resume=ck)
    assert res.index.equals(ref.index) and list(res.columns) == list(ref.columns)
    assert np.array_equal(res.to_numpy(), ref.to_numpy())


def test_fmi3_exchange_of_float32_stays_in_python():
    """A Float32 variable in an exchange (its FMI 3.0 block is not Float64 scalars) keeps the run in Python,
    named by why_not."""
    comps = {"dq": Component("dq", str(reference_fmu(3, "Dahlquist"))),
             "ft": Component("ft", str(reference_fmu(3, "Feedthrough")))}
    system = System("f32", comps, [Connection("dq.x", "ft.Float32_continuous_input")],
                    experiment=Experiment(stop_time=0.1, step=1e-2), outputs=["dq.x"])
    with Execution(system, discard="fail") as ex:
        ex.initialize()
        assert fastloop.why_not(ex) == ("FMI 3.0 exchange of variables other than Float64 scalars (Float32, arrays: "
                                        "moved in Python)")


@pytest.fixture(scope="module")
def cfail3(tmp_path_factory) -> str:
    """tests/c_fmus3/cfail3 compiled with gcc against fmpy's FMI 3.0 headers and packed as an FMU (its model
    description valid against the FMI 3.0 schema)."""
    import shutil
    import subprocess
    import zipfile
    from pathlib import Path

    import fmpy

    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    src, out = Path(__file__).with_name("c_fmus3"), tmp_path_factory.mktemp("cfail3")
    lib = out / "cfail3.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror",
                    f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(lib), str(src / "cfail3.c")], check=True)
    from lxml import etree

    from cosim.describe.schemas import fmi3_schema_file, violations

    assert violations(etree.parse(str(src / "cfail3.xml")).getroot(), fmi3_schema_file()) == []
    fmu = out / "cfail3.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(src / "cfail3.xml", "modelDescription.xml")
        z.write(lib, f"binaries/{fmpy.platform_tuple}/cfail3.so")
    return str(fmu)


@pytest.mark.parametrize("mode, expect", [(1, "fmi3DoStep returned discard"), (2, "step failed on purpose"),
                                          (3, None), (4, "returned early at t=0.5005 s")])
def test_fmi3_do_step_outcomes_same_as_python(monkeypatch, cfail3, mode, expect):
    """An FMI 3.0 unit whose fmi3DoStep, for the step from 0.5 s, answers fmi3Discard (1), logs an error and answers
    fmi3Error (2), sets terminateSimulation (3) or earlyReturn (4) after half the step: the compiled loop ends the
    run as the Python loop does (StepDiscarded, FmuError with the FMU's message, TerminateRequested at its
    lastSuccessfulTime 0.5005 s, StepDiscarded naming the early return), same rows, counts and unit times; the
    integrator's x is the sum of its held input times the step (exact for x' = u, u held)."""
    comps = {"dq": Component("dq", str(reference_fmu(3, "Dahlquist")), {"k": 0.7}),
             "f": Component("f", cfail3, {"fault_time": 0.5, "mode": float(mode)})}
    system = System("fail", comps, [Connection("dq.x", "f.u", gain=0.3)],
                    experiment=Experiment(stop_time=1.0, step=1e-3), outputs=["dq.x", "f.x"])
    fast = run(monkeypatch, system, True, discard="fail")
    assert_same(fast, run(monkeypatch, system, False, discard="fail"))
    df, _, state, _, error = fast
    if expect is None:
        end = df.attrs["terminated"]
        assert error is None and (end["unit"], end["time"]) == ("f", pytest.approx(0.5005, abs=1e-12))
    else:
        assert error is not None and "'f'" in error and expect in error, error
    assert len(df) == 501 and state["f"][0] == 501  # 500 steps, then the one that failed
    # x integrates the input held over each step: x(t_k) = sum of 0.3 dq.x(t_j) h over the steps before
    u = 0.3 * df["dq.x"].to_numpy()
    np.testing.assert_allclose(df["f.x"].to_numpy()[1:], np.cumsum(u[:-1] * 1e-3), rtol=1e-12, atol=1e-15)


@pytest.mark.long
def test_every_builtin_scenario_uses_the_compiled_loop_on_fmi3_units(built_fmus):
    """Every built-in scenario on cosim's units built as FMI 3.0 (runtime native3) runs compiled at its defaults."""
    import warnings

    from cosim.build import unit_sources
    from cosim.build.native import build_native, native_dir
    from cosim.describe.scenario import builtin_names

    build_native(unit_sources(), native_dir(3), fmi=3)  # incremental: up to date after `make fmus`
    for name in builtin_names():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Execution(load(name), stop_time=0.01, runtime="native3") as ex:
                ex.initialize()
                assert ex.units and all(u.fmi.version == 3 for u in ex.units.values()), name
                assert fastloop.why_not(ex) is None, (name, fastloop.why_not(ex))


@pytest.mark.parametrize("k_b", [0.8, -0.9])
def test_algebraic_loop_of_fmi3_units_bit_identical(monkeypatch, k_b):
    """Two Feedthrough 3.0 units in an algebraic loop (u1 = 0.5 y2 + 1, u2 = k_b y1; y = u directly): the
    compiled loop iterates the exchange as the Python loop does, bit for bit, to the fixed point
    y1 = 1 / (1 - 0.5 k_b) within the iteration's tolerance."""
    ft = str(reference_fmu(3, "Feedthrough"))
    comps = {"a": Component("a", ft), "b": Component("b", ft)}
    conns = [Connection("b.Float64_continuous_output", "a.Float64_continuous_input", gain=0.5, offset=1.0),
             Connection("a.Float64_continuous_output", "b.Float64_continuous_input", gain=k_b)]
    system = System("loop", comps, conns, experiment=Experiment(stop_time=0.05, step=1e-3),
                    outputs=["a.Float64_continuous_output", "b.Float64_continuous_output"])
    fast = run(monkeypatch, system, True, discard="fail")
    assert_same(fast, run(monkeypatch, system, False, discard="fail"))
    y1 = fast[0]["a.Float64_continuous_output"].to_numpy()
    np.testing.assert_allclose(y1[1:], 1.0 / (1.0 - 0.5 * k_b), rtol=1e-10)


def test_checkpoint_resume_of_reference_fmus_through_the_compiled_loop(tmp_path, monkeypatch):
    """The Reference FMUs 3.0 with Dahlquist 2.0 (third-party FMUs, discard="fail" so the compiled loop takes
    the run): checkpoints every 2 ms of wall time, a crash at 60 %, the compiled resume equals the uninterrupted
    compiled run bit for bit."""
    from test_checkpoint import Crash

    from cosim.io.checkpoint import read

    monkeypatch.setenv("COSIM_FASTLOOP", "1")
    write_mixed_reference_scenario(tmp_path, 0.001, mu_gain=0.5)
    monkeypatch.chdir(tmp_path)
    with Execution(load("mixed.toml"), discard="fail") as ex:
        ex.initialize()
        assert fastloop.why_not(ex) is None
    ref = cosim.simulate("mixed.toml", progress=False, discard="fail")
    assert len(ref) == 6001 and (ref["ball.v"].diff() > 1.0).sum() >= 3
    with pytest.raises(SimulationError, match="crash"):
        cosim.simulate("mixed.toml", progress=False, discard="fail", checkpoint="run.ck", checkpoint_every=0.002,
                       observers=[Crash(3.6)])
    assert 0 < read("run.ck")["step"] <= 3600
    res = cosim.simulate("mixed.toml", progress=False, resume="run.ck")
    assert res.index.equals(ref.index) and list(res.columns) == list(ref.columns)
    assert np.array_equal(res.to_numpy(), ref.to_numpy())
