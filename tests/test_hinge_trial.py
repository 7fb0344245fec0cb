"""The constraint hinge's trials outside the compiled loop (the steps the Python loop takes: here every step, the
compiled loop switched off with ``_python_loop``) in C (fastloop.CompiledTrial, ``cosim_trial``): the same results,
FMI calls, unit times and errors as the Python calls (HingeCoupling._restore, HingeSet.set_forces,
SignalCoupling.step, HingeSet.read_pv)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from cosim.describe.scenario import load
from cosim.run import fastloop
from cosim.run.execution import Execution


def _spy(monkeypatch) -> list[int]:
    """Counts the trials (``cosim_trial``) and the whole solves (``cosim_solve``) made in C."""
    made = [0, 0]
    call, solve = fastloop.CompiledTrial.__call__, fastloop.CompiledTrial.solve

    def counted(self, *args):
        made[0] += 1
        return call(self, *args)

    def solved(self, *args):
        made[1] += 1
        return solve(self, *args)

    monkeypatch.setattr(fastloop.CompiledTrial, "__call__", counted)
    monkeypatch.setattr(fastloop.CompiledTrial, "solve", solved)
    return made


def _python_loop(monkeypatch) -> None:
    """Every step in the Python loop (no compiled loop, which makes a whole run's steps, the start-up window's too)."""
    monkeypatch.setattr(fastloop, "runner", lambda ex, n_total: None)


def _run(monkeypatch, name: str, step: float, stop: float, runtime: str, in_c: bool):
    """(frame, FMI calls and time per unit, the method's cost, work and largest gap, trials made in C), every step
    in the Python loop."""
    made = _spy(monkeypatch)
    _python_loop(monkeypatch)
    if not in_c:
        monkeypatch.setattr(fastloop, "compiled_trial", lambda method, kept=None: None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with Execution(load(name), stop_time=stop, step=step, runtime=runtime) as ex:
            ex.initialize()
            ex.run()
            alg = ex.algorithm
            state = ({n: (dict(u.fmi_calls), u.time) for n, u in ex.units.items()}, dict(alg.cost),
                     alg.work.tobytes(), alg.max_violation)
            return ex.result(), state, list(made)


@pytest.mark.parametrize("name, step, stop, runtime", [
    ("tractor-semitrailer", 1e-3, 1e-3, "native"), ("tractor-semitrailer", 2e-3, 0.02, "native"),
    ("hinge-two-mass", 1e-3, 0.01, "native"), ("hinge-chain", 1e-3, 5e-3, "native"),
    ("tractor-semitrailer", 1e-3, 5e-3, "python")])
def test_trials_in_c_keep_every_bit_and_call(monkeypatch, name, step, stop, runtime):
    """A one-step call (start-up window and first step), twice the step over 10 steps, a second scenario (quadratic
    extrapolation, other units), a chain of three hinges (G with cross blocks, 12 probe trials) and the pythonfmu
    units: every bit, the hinge records, the doStep / getState / setState counts, the units' times and the
    corrector's cost (corrections, probes: the Broyden updates in C too) equal those of the Python trials."""
    if fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    with monkeypatch.context() as m:
        df_c, state_c, made_c = _run(m, name, step, stop, runtime, in_c=True)
    with monkeypatch.context() as m:
        df_py, state_py, made_py = _run(m, name, step, stop, runtime, in_c=False)
    # every step's solve (probes, corrections, Broyden updates) went to C, the window's too (the tractor)
    assert made_c[1] >= round(stop / step) + (6 if name == "tractor-semitrailer" else 0) and made_py == [0, 0], made_c
    assert list(df_c.columns) == list(df_py.columns)
    assert df_c.index.values.tobytes() == df_py.index.values.tobytes()
    assert df_c.values.tobytes() == df_py.values.tobytes()
    assert df_c.attrs["hinge"] == df_py.attrs["hinge"]
    assert state_c == state_py


def _trial(monkeypatch, fast: bool, force: float):
    """One trial of hinge-two-mass's joined units from t = 0 with the force ``force`` (N): (outcome, hinge points
    or None, FMI calls and time per unit, trial in C)."""
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
    with Execution(load("hinge-two-mass"), stop_time=0.01, runtime="native") as ex:
        ex.initialize()
        alg = ex.algorithm
        for u in alg.c_units:
            u.save_state()
        alg.lam0[:] = force
        try:
            alg._trial(0.0, 1e-3, alg.c_dofs, again=True)
            outcome = "ok"
        except Exception as exc:  # noqa: BLE001 - compared between the two paths
            outcome = f"{type(exc).__name__}: {exc}"
        pv = None if outcome != "ok" else np.concatenate(alg._trial_pv).tobytes()
        return outcome, pv, {n: (dict(u.fmi_calls), u.time) for n, u in ex.units.items()}, bool(alg._compiled_trial)


@pytest.mark.parametrize("force", [2.5, math.nan])
def test_a_trial_in_c_fails_as_in_python(monkeypatch, force):
    """A restore, force and trial: with a finite force the same hinge points; with a NaN force unit a's doStep
    fails (its state becomes NaN): the same FmuError naming unit, time and cause, the same calls counted (b not
    stepped) and the same unit times."""
    if fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    with monkeypatch.context() as m:
        fast = _trial(m, True, force)
    with monkeypatch.context() as m:
        slow = _trial(m, False, force)
    assert fast[3] and not slow[3]
    assert fast[:3] == slow[:3]
    if math.isnan(force):
        assert fast[0].startswith("FmuError: unit 'a' failed at t=0 s: fmi2DoStep returned error"), fast[0]
        assert fast[2]["b"][0]["doStep"] == 0
    else:
        assert fast[0] == "ok" and fast[1] is not None


@pytest.mark.parametrize("shared", [False, True])
def test_isolated_joined_units_make_their_trials_in_python(monkeypatch, shared):
    """Beside the tested path: hinge-two-mass with its units in workers (one each, or one shared worker) keeps its
    trials in Python (no C trial made) and gives the in-process run's bits (a first version asked an isolated
    unit for its FMI library and failed at t = 0)."""
    import cosim

    made = _spy(monkeypatch)
    _python_loop(monkeypatch)  # in process: the Python loop's steps with their trials in C
    kw = dict(stop_time=0.02, step=1e-3, progress=False, runtime="native")
    ref = cosim.simulate("hinge-two-mass", **kw)
    in_process = list(made)
    iso = cosim.simulate("hinge-two-mass", isolate=True, isolate_shared=shared, **kw)
    assert in_process[1] > 0 and made == in_process
    assert len(iso) == 21 and np.array_equal(iso.to_numpy(), ref.to_numpy())


def _failing_window(monkeypatch, fast: bool, loop: bool = True):
    """The tractor with a NaN kingpin force carried into the first step (``lam_end``, the predictor's force with fewer
    than three coefficients): (error, FMI calls and time per unit, cost, solves made in C by cosim_solve); ``loop``
    False: the Python loop's steps only."""
    made = _spy(monkeypatch)
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
    if not loop:
        _python_loop(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with Execution(load("tractor-semitrailer"), stop_time=0.01, step=1e-3, runtime="native") as ex:
            ex.initialize()
            alg = ex.algorithm
            alg.lam_end[:] = math.nan
            with pytest.raises(Exception) as info:  # noqa: PT011 - compared between the two paths
                ex.run()
            calls = {n: (dict(u.fmi_calls), u.time) for n, u in ex.units.items()}
            return f"{type(info.value).__name__}: {info.value}", calls, dict(alg.cost), made[1]


@pytest.mark.parametrize("loop", [True, False])
def test_a_failure_inside_the_window_in_c_is_the_python_one(monkeypatch, loop):
    """A NaN force inside the start-up window: the tractor's doStep fails in the window's first solve (in C: the
    compiled loop's window step, or cosim_solve from the Python loop), the window is abandoned and every unit rolled
    back to t0, then the real first step fails the same way (with a history short of samples: in the Python loop,
    its solve by cosim_solve): the same error naming unit, time and call, the same doStep / getState / setState
    counts and unit times, the same cost as the Python solve's (COSIM_FASTLOOP=0)."""
    if fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    with monkeypatch.context() as m:
        fast = _failing_window(m, True, loop)
    with monkeypatch.context() as m:
        slow = _failing_window(m, False)
    assert fast[3] == (1 if loop else 2) and slow[3] == 0  # the window's first solve (compiled loop or cosim_solve)
    assert fast[:3] == slow[:3]
    assert "unit 'tractor' failed at t=0 s: fmi2DoStep returned error" in fast[0], fast[0]
    # the tractor failed first in both solves: the trailer never stepped; every unit restored once (the window's end)
    calls = fast[1]
    assert calls["tractor"][0]["doStep"] == 2 and calls["trailer"][0]["doStep"] == 0
    assert {c[0]["setState"] for c in calls.values()} == {1}


def _faulty(monkeypatch, fault: Path, fast: bool):
    """The tractor beside a FaultInjector unit (no hinge joins it) failing in its doStep to 1.5 ms (the start-up
    window's second step): (error, FMI calls and time per unit, cost, other units' steps made in C)."""
    from cosim.describe.scenario import builtin_path, from_dict

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10 (pyproject: tomli there)
        import tomli as tomllib

    path = builtin_path("tractor-semitrailer")
    data = tomllib.loads(path.read_text())
    data["components"]["f"] = {"fmu": str(fault.resolve()), "parameters": {"u": 1.0, "fault_time": 0.0015}}
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
    made = [0]
    steps = fastloop.CompiledTrial.steps

    def counted(self, *args):
        made[0] += 1
        return steps(self, *args)

    monkeypatch.setattr(fastloop.CompiledTrial, "steps", counted)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with Execution(from_dict(data, path), stop_time=0.01, step=1e-3, runtime="native") as ex:
            ex.initialize()
            with pytest.raises(Exception) as info:  # noqa: PT011 - compared between the two paths
                ex.run()
            calls = {n: (dict(u.fmi_calls), u.time) for n, u in ex.units.items()}
            return f"{type(info.value).__name__}: {info.value}", calls, dict(ex.algorithm.cost), made[0]


def test_a_failing_other_unit_in_the_window_fails_as_in_python(monkeypatch, built_fmus):
    """Beside the joined units: a unit no hinge joins raising in its doStep inside the start-up window (its steps
    in C: CompiledTrial.steps) abandons the window as in Python, and the first real step that reaches the fault
    reports it: the same error naming unit and cause, the same counts and unit times as with COSIM_FASTLOOP=0."""
    if fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    with monkeypatch.context() as m:
        fast = _faulty(m, built_fmus["FaultInjector"], True)
    with monkeypatch.context() as m:
        slow = _faulty(m, built_fmus["FaultInjector"], False)
    assert fast[3] >= 2 and slow[3] == 0
    assert fast[:3] == slow[:3]
    assert "injected fault" in fast[0] and "'f'" in fast[0], fast[0]
