"""The shared coupling core: the hinge method's signal side is Jacobi's (start-up corrector, power hooks,
sub-steps), measured at the scenario defaults (no fade-in road)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.describe.scenario import load
from cosim.errors import UserError
from cosim.run.algorithms import Capabilities, available_methods, make_method
from cosim.run.execution import Execution
from cosim.systems.hinge import bench as bh
from cosim.systems.quarter_car.reference import QuarterCarParams, simulate_reference
from cosim.systems.tractor_semitrailer import reference as ref

HERE = Path(__file__).resolve().parent
STEPS = (2e-3, 1e-3, 5e-4)


def _order(steps, errors) -> float:
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


def _quarter_car(method: str, h: float, **kw):
    return cosim.simulate("quarter-car", stop_time=1.0, step=h, method=method, extrapolation=3, progress=False, **kw)


def test_constraint_method_start_up_order_on_the_quarter_car(built_fmus):
    """Quarter car through the constraint method (no hinges), cubic extrapolation, H = 2, 1, 0.5 ms: the
    same signal coupling as Jacobi, so the same numbers bit for bit and coupling order >= 3.5 (measured
    3.1e-6, 1.9e-7, 1.2e-8, order 4.01; before the shared core: 2.7e-4, 6.6e-5, 1.7e-5, order 2.0)."""
    p = QuarterCarParams(A=0.01, f=2.0)
    errors = []
    for h in STEPS:
        a, b = _quarter_car("constraint", h), _quarter_car("jacobi", h)
        assert a.values.tobytes() == b.values.tobytes()
        r = simulate_reference(p, a.index.values)
        errors.append(float(np.max(np.abs(a["sprung.x"] - r["sprung.x"])) / np.max(np.abs(r["sprung.x"]))))
    print(f"\nquarter car, constraint, cubic: {[f'{e:.2e}' for e in errors]}, order {_order(STEPS, errors):.2f}")
    assert _order(STEPS, errors) >= 3.5, errors
    assert errors[-1] <= 2e-8, errors


def test_power_bond_residuals_of_the_constraint_method_equal_jacobi(built_fmus):
    """Power-bond residuals on the quarter car (1 s, H = 1 ms, cubic): the constraint method reports
    Jacobi's, bit for bit (measured 4.4e-7 J; before the shared core the hinge method never told the
    monitor its inputs and reported -2.6e-3 J on the same trajectory)."""
    a, b = _quarter_car("constraint", 1e-3, power=True), _quarter_car("jacobi", 1e-3, power=True)
    cols = [c for c in a.columns if c.endswith(".residual")]
    assert len(cols) == 3
    assert a[cols].values.tobytes() == b[cols].values.tobytes()
    worst = max(abs(a[c].iloc[-1]) for c in cols)
    print(f"\nresidual work after 1 s: {worst:.3e} J")
    assert 0.0 < worst <= 1e-6


def _roads():
    return ref.roads_module()


def _tractor_errors(stop: float, h: float) -> dict[str, float]:
    """Scenario defaults (sine road 0.01 m, 10 m, 20 m/s, no fade-in, cubic extrapolation) against the
    linear monolithic reference from rest; max error over amplitude per result."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with Execution(load("tractor-semitrailer"), stop_time=stop, step=h) as ex:
            ex.initialize()
            ex.run()
            df = ex.result()
    r = ref.simulate_linear(ref.TractorParams.from_json(), _roads().Sine(0.01, 10.0), 20.0, df.index.to_numpy(),
                            x0=np.zeros(12))
    return {c: float(np.max(np.abs(df[c].to_numpy() - r[c].to_numpy())) / np.max(np.abs(r[c].to_numpy())))
            for c in ref.RESULT_NAMES}


def test_tractor_default_road_order_and_accuracy(built_fmus):
    """Tractor-semitrailer at the scenario defaults (no fade-in), 1 s: worst result error 1.1e-4, 6.5e-6,
    4.0e-7 at H = 2, 1, 0.5 ms, order 4.03 (>= 3.5 asserted; before: order 2); every result <= 1e-4 of its
    amplitude at 1 ms."""
    worst = []
    for h in STEPS:
        err = _tractor_errors(1.0, h)
        worst.append(max(err.values()))
        if h == 1e-3:
            assert max(err.values()) <= 1e-4, err
    print(f"\ntractor, default road: {[f'{e:.2e}' for e in worst]}, order {_order(STEPS, worst):.2f}")
    assert _order(STEPS, worst) >= 3.5, worst


@pytest.mark.long
def test_tractor_default_road_30s(built_fmus):
    """The 30 s drive at the defaults (no fade-in), 1 ms: every result within 1e-4 of its amplitude."""
    err = _tractor_errors(30.0, 1e-3)
    print(f"\ntractor 30 s default road: worst {max(err.values()):.2e}")
    assert max(err.values()) <= 1e-4, err


def test_substeps_are_honoured_for_hinge_joined_units(built_fmus):
    """hinge-two-mass, H = 1 ms, substeps a = 4: a takes exactly 4 doSteps for each of b's (both in every
    trial of the constraint solve), the hinge stays closed (<= 1e-10 m) and the error stays at the
    single-rate level (within 10 %; measured 1.8e-11 m both)."""
    counts, errors = {}, {}
    for sub in (None, {"a": 4}):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Execution(load("hinge-two-mass"), step=1e-3, stop_time=2.0, substeps=sub) as ex:
                ex.initialize()
                ex.run()
                df = ex.result()
                counts[bool(sub)] = {n: u.fmi_calls["doStep"] for n, u in ex.units.items()}
        assert df["hinge.joint.gap"].max() <= 1e-10
        xr, _ = bh.reference_two_mass(df.index.values)
        errors[bool(sub)] = float(np.max(np.abs(df["a.hinge.x"].values - xr)))
    print(f"\nsub-steps: doSteps {counts}, errors {errors}")
    assert counts[True]["a"] == 4 * counts[True]["b"]
    assert counts[True]["b"] == counts[False]["b"] == counts[False]["a"]
    assert errors[True] <= 1.1 * errors[False] + 1e-12


def test_registry_options_and_capabilities():
    """Every method is registered with an options dataclass and declares its capabilities."""
    methods = available_methods()
    assert list(methods)[:8] == ["jacobi", "jacobi-pc", "gauss-seidel", "adaptive", "ecco", "constraint",
                                 "baumgarte", "penalty"]
    assert make_method("jacobi-pc").iterations == 1
    assert make_method("adaptive", rtol=1e-5).options.rtol == 1e-5
    assert make_method("constraint").capabilities == Capabilities(hinges=True, compiled=True)
    assert make_method("baumgarte").capabilities == Capabilities(hinges=True)
    assert make_method("jacobi").capabilities == Capabilities(compiled=True)
    assert make_method("gauss-seidel").capabilities.compiled
    assert not make_method("adaptive").capabilities.compiled
    assert make_method("ecco").capabilities.needs_power and make_method("ecco").capabilities.variable_step
    assert make_method("adaptive", control="energy").capabilities.needs_power
    assert not make_method("adaptive").capabilities.needs_power
    with pytest.raises(UserError, match="unknown option"):
        make_method("jacobi", rtol=1e-3)
    with pytest.raises(UserError, match="applies to variable-step methods"):
        Execution(load("quarter-car"), stop_time=0.01, rtol=1e-3)


@pytest.mark.parametrize("fault_time", [0.0005, 0.0025])
def test_failure_inside_the_start_up_window_reports_like_a_step(built_fmus, tmp_path, monkeypatch, fault_time):
    """A unit raising inside the start-up window (cubic: the first 3 steps are run ahead twice) does not
    leave the run in the window: the window is abandoned, every unit rolled back to t0, and the failure is
    reported by the real step that meets it, with the rows before it kept (fault at 0.5 ms: no row after
    t0; at 2.5 ms: the rows at 0, 1 and 2 ms). The compiled loop's window (its failed doStep handed to the
    Python step) reports what the Python loop's does, the same rows bit for bit."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10 (pyproject: tomli there)
        import tomli as tomllib

    from cosim.describe.scenario import builtin_path, from_dict
    from cosim.errors import SimulationError

    path = builtin_path("quarter-car")
    data = tomllib.loads(path.read_text())
    data["components"]["f"] = {"fmu": str(built_fmus["FaultInjector"].resolve()),
                               "parameters": {"u": 1.0, "fault_time": fault_time}}
    system = from_dict(data, path)
    with pytest.raises(SimulationError) as info:
        cosim.simulate(system, stop_time=0.02, step=1e-3, extrapolation=3, progress=False)
    assert "injected fault" in str(info.value) and "'f'" in str(info.value)
    rows = info.value.partial.index.values
    np.testing.assert_allclose(rows, np.arange(int(fault_time / 1e-3) + 1) * 1e-3, atol=1e-12)
    monkeypatch.setenv("COSIM_FASTLOOP", "0")
    with pytest.raises(SimulationError) as python_loop:
        cosim.simulate(system, stop_time=0.02, step=1e-3, extrapolation=3, progress=False)
    assert str(python_loop.value) == str(info.value)
    assert python_loop.value.partial.to_numpy().tobytes() == info.value.partial.to_numpy().tobytes()


def test_compiled_loop_loads_where_gcc_is():
    """A C compiler on PATH means the compiled loop must load (a version or build mismatch would silently
    send every run to the Python loop and skip the byte-for-byte tests)."""
    import shutil

    from cosim.run import fastloop

    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.skip("no C compiler")
    assert fastloop.load() is not None, fastloop.load_error()
