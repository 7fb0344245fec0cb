"""The compiled Jacobi loop (cosim.run.fastloop) gives bit-identical results and the same errors as the Python loop."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.build.cfmu import build_c_fmu
from cosim.describe.system import Component, Connection, Experiment, System
from cosim.errors import SimulationError
from cosim.io.observers import Observer
from cosim.run import fastloop
from cosim.run.execution import Execution

pytestmark = pytest.mark.skipif(fastloop.load() is None, reason="compiled loop unavailable (no gcc)")


@pytest.fixture(scope="module")
def cfmus(tmp_path_factory) -> dict[str, str]:
    out = tmp_path_factory.mktemp("cfmus")
    return {n: str(build_c_fmu(n, out)) for n in ("cgain", "cintegrator", "coscillator", "cterminate", "cdiscard")}


class Rows(Observer):
    """Keeps every observed row (decimated by ``every``)."""

    def start(self, columns, units, meta):
        self.rows = []

    def record(self, t, values):
        self.rows.append((t, values.copy()))


def run(monkeypatch, system: System, fast: bool, every: int = 1, **kw):
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
    rows = Rows(every=every)
    kw.setdefault("runtime", "python")  # the pythonfmu units, as these tests were written for (native: their own)
    with Execution(system, observers=[rows], **kw) as ex:
        ex.recorder.every = every
        ex.initialize()
        assert (fastloop.why_not(ex) is None) == fast
        error = None
        try:
            ex.run()
            df = ex.result()
        except SimulationError as exc:
            error, df = str(exc), exc.partial
        state = {n: (u.fmi_calls["doStep"], u.time) for n, u in ex.units.items()}
        return df, rows.rows, state, ex.time, error


def assert_same(a, b):
    df_a, rows_a, state_a, time_a, err_a = a
    df_b, rows_b, state_b, time_b, err_b = b
    assert err_a == err_b
    assert list(df_a.columns) == list(df_b.columns)
    assert df_a.index.values.tobytes() == df_b.index.values.tobytes()
    assert df_a.values.tobytes() == df_b.values.tobytes()  # bit-identical, signed zeros included
    assert df_a.attrs == df_b.attrs
    assert len(rows_a) == len(rows_b)
    for (ta, va), (tb, vb) in zip(rows_a, rows_b):
        assert ta == tb and va.tobytes() == vb.tobytes()
    assert state_a == state_b and time_a == time_b


def chain(fmu: str, n: int, stop: float) -> System:
    comps = {f"g{i}": Component(f"g{i}", fmu, {"u": 1.5} if i == 0 else {"k": 0.5 + 0.1 * i}) for i in range(n)}
    conns = [Connection(f"g{i - 1}.y", f"g{i}.u", gain=1.0 if i % 2 else 1.3, offset=0.0 if i % 3 else -0.25)
             for i in range(1, n)]
    return System("chain", comps, conns, experiment=Experiment(stop_time=stop, step=1e-3))


@pytest.mark.parametrize("every", [1, 7])
def test_gain_chain_bit_identical(monkeypatch, cfmus, every):
    system = chain(cfmus["cgain"], 6, 9.0037)  # > one batch, last step shortened
    assert_same(run(monkeypatch, system, True, every), run(monkeypatch, system, False, every))


def test_oscillator_feedback_bit_identical(monkeypatch, cfmus):
    comps = {"osc": Component("osc", cfmus["coscillator"], {"x0": 0.1}),
             "amp": Component("amp", cfmus["cgain"], {"k": -0.3})}
    conns = [Connection("osc.x", "amp.u", gain=2.0), Connection("amp.y", "osc.F", gain=3.0, offset=0.01)]
    system = System("osc", comps, conns, experiment=Experiment(stop_time=2.0, step=1e-3))
    assert_same(run(monkeypatch, system, True), run(monkeypatch, system, False))


def test_pythonfmu_chain_bit_identical(monkeypatch):
    system = chain("BenchGain.fmu", 3, 0.5)
    assert_same(run(monkeypatch, system, True), run(monkeypatch, system, False))


def test_terminate_request_same_end(monkeypatch, cfmus):
    comps = {"a": Component("a", cfmus["cterminate"], {"u": 1.0, "stop_at": 0.6543}),
             "b": Component("b", cfmus["cintegrator"], {"u": 2.0})}
    system = System("term", comps, [], experiment=Experiment(stop_time=2.0, step=1e-3))
    fast, slow = run(monkeypatch, system, True, discard="fail"), run(monkeypatch, system, False, discard="fail")
    assert "terminated" in fast[0].attrs
    assert_same(fast, slow)


def test_discarded_step_same_error(monkeypatch, cfmus):
    comps = {"a": Component("a", cfmus["cintegrator"], {"u": 1.0}),
             "d": Component("d", cfmus["cdiscard"], {"u": 1.0, "max_step": 1e-4}),
             "b": Component("b", cfmus["cintegrator"], {"u": 3.0})}
    system = System("disc", comps, [], experiment=Experiment(stop_time=1.0, step=1e-3))
    fast, slow = run(monkeypatch, system, True, discard="fail"), run(monkeypatch, system, False, discard="fail")
    assert fast[4] and "discard" in fast[4]
    assert_same(fast, slow)


def test_non_finite_value_same_error(monkeypatch, cfmus):
    comps = {"a": Component("a", cfmus["cintegrator"], {"u": 1e307, "x0": 1.79e308})}
    system = System("inf", comps, [], experiment=Experiment(stop_time=1.0, step=1e-3))
    fast, slow = run(monkeypatch, system, True, discard="fail"), run(monkeypatch, system, False, discard="fail")
    assert fast[4] and "inf" in fast[4]
    assert_same(fast, slow)


def test_recorder_block_equals_rows():
    from cosim.io.observers import Recorder

    rng = np.random.default_rng(1)
    rows = rng.standard_normal((10000, 3))
    a, b = Recorder(every=3), Recorder(every=3)
    for r in (a, b):
        r.start(["x", "y"], {}, {})
    for row in rows:
        a.observe(float(row[0]), row[1:].copy())
    for lo, hi in ((0, 5), (5, 4100), (4100, 10000)):
        fastloop.deliver(b, rows[lo:hi])
    assert a.frame().values.tobytes() == b.frame().values.tobytes()
    assert a.frame().index.values.tobytes() == b.frame().index.values.tobytes()


@pytest.mark.parametrize("order, step, stop", [(0, 1e-3, 0.5), (1, 3e-4, 0.49995), (2, 1e-4, 0.3), (3, 1e-3, 1.0)])
def test_rate_extrapolation_bit_identical(monkeypatch, built_fmus, order, step, stop):
    """Quarter car (pythonfmu units, rate inputs) with extrapolation 0-3: the start-up window runs in
    Python, then the compiled loop sets the rate inputs from its own history; last step shortened in one
    case (a batch of its own with its weights). Same bytes, same doStep counts."""
    from cosim.describe.scenario import load

    system = load("quarter-car")
    kw = dict(extrapolation=order, step=step, stop_time=stop)
    assert_same(run(monkeypatch, system, True, **kw), run(monkeypatch, system, False, **kw))


def _python_steps(monkeypatch) -> list[float]:
    """The end times of the macro steps the Python loop makes (Stepping._macro_step), appended as they are made."""
    from cosim.run.stepping import Stepping

    made: list[float] = []
    macro_step = Stepping._macro_step

    def counted(self, t, h, t_next):
        made.append(t_next)
        return macro_step(self, t, h, t_next)

    monkeypatch.setattr(Stepping, "_macro_step", counted)
    return made


def _windows_made(monkeypatch) -> list[tuple[int, int]]:
    """What FastRunner.window returned (runs made whole, steps of the next run made), appended call by call."""
    made: list[tuple[int, int]] = []
    window = fastloop.FastRunner.window

    def spy(self, *args, **kwargs):
        out = window(self, *args, **kwargs)
        made.append(out)
        return out

    monkeypatch.setattr(fastloop.FastRunner, "window", spy)
    return made


@pytest.mark.parametrize("name, kw, in_c, joined", [
    ("quarter-car", {"extrapolation": 1, "step": 3e-4, "stop_time": 0.49995}, True, True),  # 0.5 steps short
    # 0.3 steps short: the weights' nodes off the whole steps (not snapped), from the times C records
    ("quarter-car", {"extrapolation": 2, "step": 1e-3, "stop_time": 0.2003}, True, True),
    ("hinge-two-mass", {"stop_time": 2.0}, True, True),  # short by rounding (1.1e-16 s): the predictor's h
    ("tractor-semitrailer", {"stop_time": 10.0}, True, True),  # by rounding (5.5e-16 s), as a sweep's 10 s drive
    ("tractor-semitrailer", {"stop_time": 0.01}, True, True),  # 10 steps: one batch after the window's start-up
    # 3e-12 h short, as the 30 s drive (2.3e-12 h): the predictor sees it as shorter (linear), the learned
    # correction holds (within 1e-9 h)
    ("tractor-semitrailer", {"stop_time": 0.3 - 3e-15}, True, True),
    # 0.4 steps: a new step size, its Jacobian measured in C in a batch of its own
    ("tractor-semitrailer", {"stop_time": 0.4004}, True, False),
    ("quarter-car", {"extrapolation": 2, "step": 1e-3, "stop_time": 0.2005, "method": "jacobi-pc"}, False, False)])
def test_shortened_last_step(monkeypatch, built_fmus, name, kw, in_c, joined):
    """The last step of a run whose stop time is off the grid: the compiled loop takes it in the batch of the steps
    before it where only its rate inputs' weights (for its length) and the hinge's force predictor (quadratic
    within 1e-12 h of the step, else linear) differ (``joined``), as a batch of its own where the hinge's learned
    correction does not hold (beyond 1e-9 h: its Jacobian measured), where the method's step allows (Jacobi, the
    hinge); corrector passes stay in Python. Same bytes, counts and times as the Python loop either way."""
    import warnings

    from cosim.describe.scenario import load

    python_steps = _python_steps(monkeypatch)
    joins: list[bool] = []
    join_last = fastloop.FastRunner._join_last
    monkeypatch.setattr(fastloop.FastRunner, "_join_last", lambda self, *a: joins.append(join_last(self, *a))
                        or joins[-1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fast = run(monkeypatch, load(name), True, **kw)
        last_in_python = bool(python_steps) and python_steps[-1] == kw["stop_time"]
        slow = run(monkeypatch, load(name), False, **kw)
    assert_same(fast, slow)
    assert last_in_python is not in_c and fast[0].index[-1] == kw["stop_time"]
    assert any(joins) is joined


@pytest.mark.parametrize("name, kw, python_steps", [
    ("hinge-two-mass", {}, 0), ("hinge-chain", {}, 0),
    ("tractor-semitrailer", {}, 0),  # extrapolation order 3: the start-up window's runs of three steps in C
    ("tractor-semitrailer", {"extrapolation": 1}, 0), ("tractor-semitrailer", {"extrapolation": 0}, 0),
    # shorter than its start-up: the window in C (its steps past the stop time, as in Python), every step in Python
    ("tractor-semitrailer", {"stop_time": 0.003}, 3), ("tractor-semitrailer", {"stop_time": 0.001}, 1),
    ("quarter-car", {"extrapolation": 3}, 0), ("quarter-car", {}, 0),  # Jacobi: the window and start-up in C
    # corrector passes (they read a full history): the window's step and the start-up step after it in Python
    ("quarter-car", {"method": "jacobi-pc", "extrapolation": 2}, 2)])
def test_runs_are_compiled_from_the_first_step(monkeypatch, built_fmus, name, kw, python_steps):
    """The compiled loop takes a hinge run from its first step: the Jacobian measured (no learned correction yet),
    the linear force predictor until three steps are known, then the quadratic one, in one batch; with rate inputs
    the start-up window's runs (the window steps: no rows, residual record or force coefficients; the history
    growing, then through the first run's predicted samples) and the start-up steps after them, each with its own
    weights; a plain Jacobi run's window and start-up steps too. Same bytes, counts and times as the Python loop."""
    import warnings

    from cosim.describe.scenario import load

    made = _python_steps(monkeypatch)
    kw = {"stop_time": 0.05, **kw}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fast = run(monkeypatch, load(name), True, runtime="native", **kw)
        in_python = len(made)
        slow = run(monkeypatch, load(name), False, runtime="native", **kw)
    assert_same(fast, slow)
    assert in_python == python_steps


@pytest.mark.parametrize("runtime, kw", [("native", {}), ("native", {"extrapolation": 1}),
                                         ("native", {"extrapolation": 2, "step": 2e-3}),
                                         ("python", {"stop_time": 0.012})])
def test_the_hinge_window_whole_in_c_is_its_runs_and_rollbacks(monkeypatch, built_fmus, runtime, kw):
    """The tractor's start-up window made by one C call (cosim_run_window: both runs, each with its rollback) against
    its runs made one by one (FastRunner.window per run, the rollbacks in Python) and against the Python loop: the
    same bytes, attributes, every unit's doStep / getState / setState counts and times; a pooled second run the same
    as a fresh one. The whole window is what the compiled loop takes (two runs made, none left)."""
    import warnings

    from cosim.describe.scenario import load
    from cosim.fmi.unit import UnitPool

    if fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    made = _windows_made(monkeypatch)
    kw = {"stop_time": 0.03, "runtime": runtime, **kw}

    def one(fast: bool, pool=None):
        monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Execution(load("tractor-semitrailer"), pool=pool, **kw) as ex:
                ex.initialize()
                ex.run()
                df = ex.result()
                calls = {n: (dict(u.fmi_calls), u.time) for n, u in ex.units.items()}
        return df, calls

    whole = one(True)
    assert made == [(2, 0)]
    with monkeypatch.context() as m:  # the per-run path: the later runs' weights refused
        m.setattr(fastloop.FastRunner, "_next_runs", lambda self, *a: False)
        made.clear()
        per_run = one(True)
        assert made == [(0, 3 if "extrapolation" not in kw else kw["extrapolation"])] * 2
    slow = one(False)
    pool = UnitPool()
    try:
        one(True, pool)
        pooled = one(True, pool)
    finally:
        pool.close()
    for other in (per_run, slow, pooled):
        assert whole[0].values.tobytes() == other[0].values.tobytes()
        assert whole[0].index.values.tobytes() == other[0].index.values.tobytes()
        assert whole[0].attrs == other[0].attrs
    assert whole[1] == per_run[1] == slow[1]
    assert {c[0]["setState"] for c in whole[1].values()} >= {2}  # every unit rolled back after each run


def _beside_a_fault_mass(monkeypatch, built_fmus, parameters: dict, fast: bool) -> tuple[str | None, dict]:
    """A 10 ms tractor run at 1 ms (native) beside a StateFaultMass ``f`` with ``parameters`` (no hinge joins it,
    nothing connected), in the compiled loop or (``fast`` False) the Python loop: (the run's error or None, every
    unit's FMI calls and time)."""
    import warnings

    from cosim.describe.scenario import builtin_path, from_dict

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10 (pyproject: tomli there)
        import tomli as tomllib

    path = builtin_path("tractor-semitrailer")
    data = tomllib.loads(path.read_text())
    data["components"]["f"] = {"fmu": str(built_fmus["StateFaultMass"].resolve()), "parameters": dict(parameters)}
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with Execution(from_dict(data, path), stop_time=0.01, step=1e-3, runtime="native") as ex:
            ex.initialize()
            assert (fastloop.why_not(ex) is None) == fast
            try:
                ex.run()
                error = None
            except SimulationError as exc:
                error = str(exc)
            return error, {n: (dict(u.fmi_calls), u.time) for n, u in ex.units.items()}


def test_a_failed_rollback_of_the_whole_window_is_the_python_one(monkeypatch, built_fmus):
    """The tractor beside a StateFaultMass (no hinge joins it, nothing connected) whose fmi2SetFMUstate fails from
    2 ms on: the whole window's first rollback in C (cosim_run_window) stops at it; the run then fails as with
    COSIM_FASTLOOP=0 (the window abandoned, every unit rolled back again, the second set failing too): the same error
    naming unit, time and call, the same FMI calls and unit times of every unit. Beside it, fault_call "none": the
    same unit runs through, and the window was made whole."""
    if fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    made = _windows_made(monkeypatch)

    def one(fast: bool, call: str):
        return _beside_a_fault_mass(monkeypatch, built_fmus, {"fault_time": 0.002, "fault_call": call}, fast)

    fast, slow = one(True, "set"), one(False, "set")
    assert fast == slow
    assert fast[0].startswith("unit 'f' failed at t=0.003 s: fmi2SetFMUstate"), fast[0]
    assert fast[1]["f"][0]["setState"] == 2 and fast[1]["f"][1] == 0.003
    made.clear()
    clean = one(True, "none")
    assert made == [(2, 0)] and clean == one(False, "none") and clean[0] is None


@pytest.mark.parametrize("after, stops", [(4, "the second run"), (1, "the first run"), (6, "after the window")])
def test_a_later_window_run_that_stops_in_c_is_the_python_one(monkeypatch, built_fmus, after, stops):
    """The tractor beside a StateFaultMass (no hinge joins it) whose fmi2DoStep fails after ``after`` steps (counted
    over its life, its rollbacks included): 4, in the start-up window's second run (its second step), which
    cosim_run_window makes after the first run and its rollback; beside it 1, in the first run, and 6, in the run's
    first steps after the window. Each time the run fails as with COSIM_FASTLOOP=0 (the window abandoned where it
    fails, every unit rolled back to t0, the steps without it): the same error naming unit, time and call, the same
    FMI calls and unit times of every unit."""
    if fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    made = _windows_made(monkeypatch)
    stopped: list[tuple[int | None, int]] = []  # (runs the whole window made, the step that failed), per failure
    failed = fastloop.FastRunner._hinge_failed

    def spy(self, k):
        stopped.append((int(self._runs_done[0]) if hasattr(self, "_runs_done") else None, k))
        return failed(self, k)

    monkeypatch.setattr(fastloop.FastRunner, "_hinge_failed", spy)

    def one(fast: bool):
        return _beside_a_fault_mass(monkeypatch, built_fmus,
                                    {"fault_time": 0.0, "fault_call": "step", "fault_after": after}, fast)

    fast = one(True)
    in_c = list(made)
    slow = one(False)
    assert fast == slow, stops
    assert fast[0] is not None and "unit 'f' failed" in fast[0] and "injected step fault: fmi2DoStep" in fast[0]
    if after == 6:  # the window made whole (its six steps of f), the seventh step the run's first: t = 0
        assert in_c == [(2, 0)] and fast[0].startswith("unit 'f' failed at t=0 s"), fast[0]
    else:  # the whole window in C: its first run made (or not), the next run stopped at its step after % 3; the
        # window raised from there, none returned; then the run's first step failed too, at t = 0
        assert stopped[0] == (after // 3, after % 3), stopped
        assert in_c == [] and fast[1]["f"][0]["doStep"] == after + 2, (in_c, fast[1]["f"])
        assert fast[0].startswith("unit 'f' failed at t=0 s"), fast[0]


def test_rate_extrapolation_every_7_and_substep_free(monkeypatch, built_fmus):
    from cosim.describe.scenario import load

    system = load("quarter-car")
    kw = dict(extrapolation=3, step=5e-4, stop_time=2.5)
    assert_same(run(monkeypatch, system, True, every=7, **kw), run(monkeypatch, system, False, every=7, **kw))


def test_every_builtin_scenario_uses_the_compiled_loop(built_fmus, native_fmus):
    import warnings

    from cosim.describe.scenario import builtin_names, load

    names = builtin_names()
    assert {"quarter-car", "oscillator-chain", "hinge-two-mass", "hinge-pitch", "hinge-chain",
            "tractor-semitrailer"} <= set(names)
    for name in names:
        for runtime in ("python", "native"):  # native units never discard: same compiled steps
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                with Execution(load(name), stop_time=0.01, runtime=runtime) as ex:
                    ex.initialize()
                    assert fastloop.why_not(ex) is None, (name, runtime, fastloop.why_not(ex))


@pytest.mark.parametrize("name, stop, kw", [
    ("hinge-two-mass", 1.0, {}), ("hinge-two-mass", 0.4999, {"step": 2e-3}), ("hinge-pitch", 0.3, {}),
    ("hinge-chain", 0.3, {}), ("tractor-semitrailer", 0.4, {}), ("tractor-semitrailer", 0.3, {"extrapolation": 2})])
def test_constraint_hinge_bit_identical(monkeypatch, built_fmus, name, stop, kw):
    """The constraint hinge in C (predictor, trials with state save/restore, Broyden update, dense solve,
    power bonds and the hinge columns): same bytes, doStep counts and unit times as the Python loop; the
    FMU-state calls and corrections agree too."""
    import warnings

    from cosim.describe.scenario import load

    def with_calls(fast):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = run(monkeypatch, load(name), fast, stop_time=stop, **kw)
        return out

    fast, slow = with_calls(True), with_calls(False)
    assert_same(fast, slow)
    assert any(c.startswith("hinge.") for c in fast[0].columns)


def test_constraint_hinge_state_calls_and_cost_agree(monkeypatch, built_fmus):
    import warnings

    from cosim.describe.scenario import load

    out = {}
    for fast in (True, False):
        monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Execution(load("tractor-semitrailer"), stop_time=0.3) as ex:
                ex.initialize()
                ex.run()
                out[fast] = ({n: dict(u.fmi_calls) for n, u in ex.units.items()}, dict(ex.algorithm.cost),
                             ex.algorithm.max_violation, ex.algorithm.work.tobytes())
    assert out[True] == out[False]


@pytest.mark.parametrize("name, stop", [("quarter-car", 0.3), ("tractor-semitrailer", 0.3), ("oscillator-chain", 1.0)])
def test_power_monitor_bit_identical(monkeypatch, built_fmus, name, stop):
    """power=True: the compiled loop reads the applied forces after the rate inputs are set and updates the
    monitor (power, residual work, |P| dt) in place; same bytes as the Python loop, monitor state too."""
    import warnings

    from cosim.describe.scenario import load

    out = []
    for fast in (True, False):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out.append(run(monkeypatch, load(name), fast, stop_time=stop, power=True))
    assert_same(*out)
    if name != "oscillator-chain":
        assert any(c.endswith(".residual") for c in out[0][0].columns)


@pytest.mark.parametrize("mode", ["raise", "nan"])
def test_fault_in_a_compiled_hinge_run_same_error_and_rows(monkeypatch, built_fmus, mode):
    """hinge-two-mass plus a FaultInjector unit that raises a Python exception (or returns NaN) at 0.3 s:
    the compiled hinge loop stops where the Python loop stops, with the same message and the same partial
    rows (the host survives)."""
    import warnings

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10 (pyproject: tomli there)
        import tomli as tomllib

    from cosim.describe.scenario import builtin_path, from_dict

    path = builtin_path("hinge-two-mass")
    data = tomllib.loads(path.read_text())
    data["components"]["f"] = {"fmu": str(built_fmus["FaultInjector"].resolve()),
                               "parameters": {"u": 1.0, "fault_time": 0.3, "mode": mode}}
    system = from_dict(data, path)
    out = []
    for fast in (True, False):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out.append(run(monkeypatch, system, fast, stop_time=1.0))
    assert out[0][4] and ("injected fault" in out[0][4] if mode == "raise" else "returned nan" in out[0][4])
    assert 250 <= len(out[0][0]) <= 402
    assert_same(*out)


@pytest.mark.parametrize("call", ["get", "set"])
def test_failed_state_call_in_a_compiled_hinge_run_same_error_and_rows(monkeypatch, built_fmus, call):
    """hinge-two-mass with mass a replaced by StateFaultMass, whose fmi2GetFMUstate (or fmi2SetFMUstate) logs
    an error and still returns fmi2OK once its time reaches 0.3 s (pythonfmu's way of failing a state call):
    the compiled hinge loop stops at the step where the Python loop stops, with the same message naming the
    unit and the call, and the same partial rows. Beside it, fault_call "none": the same unit runs the whole
    2 s in both loops, bit-identical to each other and to HingeMassA's run (same equations)."""
    import warnings

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10 (pyproject: tomli there)
        import tomli as tomllib

    from cosim.describe.scenario import builtin_path, from_dict

    path = builtin_path("hinge-two-mass")
    data = tomllib.loads(path.read_text())
    base = from_dict(data, path)
    data["components"]["a"]["fmu"] = str(built_fmus["StateFaultMass"].resolve())
    out, clean = [], []
    for mode, into in ((call, out), ("none", clean)):
        data["components"]["a"]["parameters"].update(fault_time=0.3, fault_call=mode)
        system = from_dict(data, path)
        for fast in (True, False):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                into.append(run(monkeypatch, system, fast, stop_time=1.0))
    error = out[0][4]
    what = f"fmi2{call.capitalize()}FMUstate"
    assert error and error.startswith(f"unit 'a' failed at t=0.3 s: {what}"), error
    assert f"injected state fault: {what}" in error, error
    assert 0.299 - 1e-12 <= out[0][0].index[-1] <= 0.3 + 1e-12  # stopped in the 0.3 s step, not later
    assert_same(*out)
    assert clean[0][4] is None and len(clean[0][0]) == 1001
    assert_same(*clean)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = run(monkeypatch, base, True, stop_time=1.0)
    assert plain[0].values.tobytes() == clean[0][0].values.tobytes()


@pytest.mark.parametrize("delay", [5e-3, 12.3e-3, 0.4e-3])
def test_transport_delay_bit_identical(monkeypatch, cfmus, delay):
    """C oscillator with delayed feedback through a C gain (delay a multiple of the step, not one, and
    shorter than a step): the compiled loop keeps the delay lines in ring buffers with the same cubic
    interpolation; same bytes, and the delay lines hold the same samples afterwards."""
    comps = {"osc": Component("osc", cfmus["coscillator"], {"x0": 0.1}),
             "amp": Component("amp", cfmus["cgain"], {"k": -0.3})}
    conns = [Connection("osc.x", "amp.u", gain=2.0, delay=delay), Connection("amp.y", "osc.F", gain=3.0, offset=0.01)]
    system = System("delayed", comps, conns, experiment=Experiment(stop_time=5.0037, step=1e-3))
    lines = {}
    out = []
    for fast in (True, False):
        monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
        out.append(run(monkeypatch, system, fast))
        with Execution(system) as ex:
            ex.initialize()
            ex.run()
            lines[fast] = [(list(d.t), [float(u) for u in d.u]) for d in ex.wiring.delays.values()]
    assert_same(*out)
    assert lines[True] == lines[False] and len(lines[True][0][0]) <= delay / 1e-3 + 6


@pytest.mark.parametrize("name, kw", [("quarter-car", {"extrapolation": 3, "step": 1e-3, "stop_time": 0.5}),
                                      ("quarter-car", {"extrapolation": 0, "step": 1e-3, "stop_time": 0.2,
                                                       "power": True}),
                                      ("quarter-car", {"extrapolation": 2, "step": 3e-4, "stop_time": 0.20005}),
                                      ("oscillator-chain", {"stop_time": 1.0})])
def test_jacobi_pc_bit_identical(monkeypatch, built_fmus, name, kw):
    """jacobi-pc (one corrector pass per step: every unit saved, stepped, restored, re-exchanged at t and
    stepped again with the rate inputs interpolated through the predicted sample) in C: same bytes,
    same FMU-state calls."""
    from cosim.describe.scenario import load

    out = [run(monkeypatch, load(name), fast, method="jacobi-pc", **kw) for fast in (True, False)]
    assert_same(*out)
    calls = []
    for fast in (True, False):
        monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
        with Execution(load(name), method="jacobi-pc", **kw) as ex:
            ex.initialize()
            ex.run()
            calls.append({n: dict(u.fmi_calls) for n, u in ex.units.items()})
    assert calls[0] == calls[1]
    steps = round(kw["stop_time"] / kw.get("step", 1e-3))
    assert all(c["getState"] >= steps and c["setState"] >= steps for c in calls[0].values())


@pytest.mark.parametrize("method, order", [("jacobi", 2), ("jacobi", 3), ("jacobi", 0), ("jacobi-pc", 2)])
def test_multirate_bit_identical(monkeypatch, built_fmus, method, order):
    """Sub-steps (sprung 4, unsprung 2): the compiled loop re-expands each unit's rate-input polynomial about
    every sub-step start (grid coefficient matrix, shift factors, moment weights) as SignalCoupling.substep
    does; same bytes and doStep counts (4x and 2x)."""
    from cosim.describe.scenario import load

    kw = dict(method=method, extrapolation=order, step=1e-3, stop_time=0.3,
              substeps={"sprung": 4, "unsprung": 2})
    fast, slow = (run(monkeypatch, load("quarter-car"), f, **kw) for f in (True, False))
    assert_same(fast, slow)
    assert fast[2]["sprung"][0] == 2 * fast[2]["unsprung"][0] == 4 * fast[2]["road"][0]


@pytest.mark.parametrize("kw", [{"extrapolation": 2}, {"extrapolation": 3, "power": True}, {"extrapolation": 0},
                                {"extrapolation": 2, "substeps": {"sprung": 3}}])
def test_gauss_seidel_bit_identical(monkeypatch, built_fmus, kw):
    """Gauss-Seidel in C: predictions (Lagrange through the method's history), one exchange per unit with
    the new outputs of the units already stepped and the predictions of the others, that unit's rate inputs
    interpolated through the t+h sample, its power hook, then its step; same bytes and doStep counts."""
    from cosim.describe.scenario import load

    kw = dict(method="gauss-seidel", step=1e-3, stop_time=0.3, **kw)
    fast, slow = (run(monkeypatch, load("quarter-car"), f, **kw) for f in (True, False))
    assert_same(fast, slow)


def test_a_subclass_with_its_own_step_runs_in_python(built_fmus):
    """The compiled loop mirrors the built-in steps only: a Jacobi subclass that overrides ``step`` keeps
    its own step (and the Python loop)."""
    from cosim.describe.scenario import load
    from cosim.run.algorithms.fixed_step import Jacobi

    class Halving(Jacobi):
        name = "halving"
        calls = 0

        def step(self, t, h):
            Halving.calls += 1
            return super().step(t, h)

    with Execution(load("quarter-car"), stop_time=0.01, step=1e-3, method=Halving()) as ex:
        ex.initialize()
        assert "overrides its step" in fastloop.why_not(ex)
        ex.run()
    assert Halving.calls == 10


@pytest.mark.parametrize("k_b", [0.5, -0.9])
def test_algebraic_loop_bit_identical(monkeypatch, cfmus, k_b):
    """Two feedthrough gains in a loop (a.y -> b.u, b.y + 1 -> a.u, y = k u) next to an oscillator: the
    compiled exchange iterates to the fixed point like Wiring.exchange (tolerance 1e-12 (1 + |value|), at
    most 100 passes); same bytes, and the fixed point a.y = k_a / (1 - k_a k_b) to 1e-11."""
    comps = {"a": Component("a", cfmus["cgain"], {"k": 0.8}), "b": Component("b", cfmus["cgain"], {"k": k_b}),
             "osc": Component("osc", cfmus["coscillator"], {"x0": 0.1})}
    conns = [Connection("a.y", "b.u"), Connection("b.y", "a.u", offset=1.0)]
    system = System("loop", comps, conns, experiment=Experiment(stop_time=0.5, step=1e-3))
    fast, slow = run(monkeypatch, system, True), run(monkeypatch, system, False)
    assert_same(fast, slow)
    assert fast[0]["a.y"].iloc[-1] == pytest.approx(0.8 / (1 - 0.8 * k_b), rel=1e-11)


@pytest.mark.parametrize("name, substeps, stop", [("hinge-two-mass", {"a": 4}, 1.0),
                                                  ("tractor-semitrailer", {"tractor": 2, "front_tire": 3}, 0.3)])
def test_hinge_with_substeps_bit_identical(monkeypatch, built_fmus, name, substeps, stop):
    """Sub-steps in a constraint-hinge run: the joined units sub-step in every trial with their hinge
    forces lambda0 + lambda1 s set per sub-step, the other units with their rate-input polynomial; same
    bytes, doStep and FMU-state counts as the Python loop."""
    import warnings

    from cosim.describe.scenario import load

    out, calls = [], []
    for fast in (True, False):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out.append(run(monkeypatch, load(name), fast, stop_time=stop, substeps=substeps))
            with Execution(load(name), stop_time=stop, substeps=substeps) as ex:
                ex.initialize()
                ex.run()
                calls.append({n: dict(u.fmi_calls) for n, u in ex.units.items()})
    assert_same(*out)
    assert calls[0] == calls[1]


def test_exchange_and_inputs_outside_the_loop_run_in_c_with_python_values(monkeypatch, built_fmus):
    """The exchanges, rate inputs and power-monitor reads made outside the compiled loop (initialization, the
    hinge's start-up window) run in C (fastloop.CompiledExchange, CompiledRates, CompiledPower) and leave every
    slot, every unit's inputs and the monitor's arrays bit for bit as the Python plan does: the tractor after
    initialization, then the same exchange, apply and read again in Python on the same units."""
    from cosim.describe.scenario import load

    monkeypatch.setenv("COSIM_FASTLOOP", "1")
    with Execution(load("tractor-semitrailer"), stop_time=0.01, runtime="native") as ex:
        ex.initialize()
        wiring, ext, mon = ex.wiring, ex.algorithm.extrapolation, ex.monitor
        assert isinstance(wiring._compiled, fastloop.CompiledExchange)
        ext.record(5e-4)  # two samples: a first-order fit, the start-up's second step
        c_blocks = []
        for fast in (True, False):
            if not fast:
                wiring._compiled, ext._compiled, mon._compiled = False, False, False
            wiring.values[:] = 0.0
            mon.applied[:], mon.rate[:] = np.nan, -1.0
            assert wiring.exchange(1e-3) == 1
            ext.apply(1e-3, 1e-3)
            mon.inputs_applied(1e-3, 1e-3)
            blocks = [e.block.values.tobytes() for e in ext.entries] + [op.block.values.tobytes()
                                                                         for op in wiring.plan.ops]
            got = (wiring.values.tobytes(), mon.applied.tobytes(), mon.rate.tobytes(), blocks)
            if fast:
                assert isinstance(ext._compiled, fastloop.CompiledRates)
                assert isinstance(mon._compiled, fastloop.CompiledPower)
                c_blocks = got
        assert got == c_blocks
        assert np.all(np.isfinite(mon.applied)) and np.any(wiring.values != 0.0)


def test_a_failed_exchange_outside_the_loop_raises_the_python_error(monkeypatch, cfmus):
    """A set the FMU refuses (a link into an output, which the pre-run checks would reject) made by the exchange
    in C raises the same FmuError, message included, as the Python plan."""
    from cosim.errors import FmuError
    from cosim.fmi.unit import Unit
    from cosim.run.coupling.wiring import Link, Wiring

    messages = []
    for fast in ("1", "0"):
        monkeypatch.setenv("COSIM_FASTLOOP", fast)
        units = {n: Unit(cfmus["cgain"], n) for n in ("a", "b")}
        try:
            for u in units.values():
                u.setup(0.0, 1.0, None)
                u.enter_initialization()
                u.exit_initialization()
            wiring = Wiring(units, [Link(("a", "y"), ("b", "y"))], [("b", "y")])
            with pytest.raises(FmuError) as info:
                wiring.exchange(0.0)
            assert (wiring._compiled is not False) == (fast == "1")
            messages.append(str(info.value))
        finally:
            for u in units.values():
                u.free()
    assert messages[0] == messages[1] and "fmi2SetReal" in messages[0]


def _pooled(system: System, pool, **kw):
    """One run on the pool's units: (the result, the delay lines' samples after it, the kept tables' ops)."""
    with Execution(system, pool=pool, progress=False, **kw) as ex:
        ex.initialize()
        assert fastloop.why_not(ex) is None
        ex.run()
        lines = [(list(d.t), [float(u) for u in d.u]) for d in ex.wiring.delays.values()]
        kept = None
        if pool is not None:  # the loop's tables; the trials', rate inputs' and bonds' compiled calls (or None)
            kept = (ex.plans["fastloop",][1]["_cops"], *(ex.plans.get((k,), (None, None))[1]
                                                         for k in ("trial", "rates", "power")))
        return ex.result(), lines, kept


def test_pooled_runs_keep_the_compiled_tables_for_the_same_structure_only():
    """A pool's run takes the compiled loop's tables of the last run (FastRunner._tables: the units' instances, the
    ops with their delay rings, the rate inputs, the hinge's and the power bonds' blocks), and the compiled trials,
    rate inputs and bond reads of the steps outside the loop (CompiledTrial, CompiledRates, CompiledPower), when
    its structure is the same (the same unit objects and instances, plan, step, delays, method), and builds its own
    otherwise. Each pooled run equals a run on new instances bit for bit, its delay lines too: parameter values
    change (kept), twice the step (built anew), another delay (another System: built anew), power columns shown
    (the same bonds: kept), a unit instantiated anew after a failed run. The tractor's runs are 3 steps, shorter than
    their start-up (order 3): the Python loop makes them, with the compiled trials, rate inputs and bond reads (a
    longer run makes every step in C and builds the rate inputs' and bond reads' none)."""
    import dataclasses

    from cosim.fmi.unit import UnitPool
    from tests.test_sweep import _resolved

    chain = _resolved("oscillator-chain", "native")  # cosim's own units: reset and kept by the pool
    def delayed_by(delay: float) -> System:
        return dataclasses.replace(chain, connections=[dataclasses.replace(chain.connections[0], delay=delay),
                                                       *chain.connections[1:]])
    delayed, longer = delayed_by(5e-3), delayed_by(12.3e-3)
    pool = UnitPool()
    kept = []
    for system, kw in ((delayed, {}), (delayed, {"parameters": {"mass1.m": 1.5}}), (delayed, {"step": 2e-3}),
                       (delayed, {"step": 2e-3}), (longer, {})):
        got, lines, tables = _pooled(system, pool, stop_time=0.5037, **kw)
        fresh, fresh_lines, _ = _pooled(system, None, stop_time=0.5037, **kw)
        assert got.values.tobytes() == fresh.values.tobytes() and got.index.equals(fresh.index)
        assert lines == fresh_lines and lines and len(lines[0][0]) > 2
        kept.append(tables[0])
    assert kept[1] is kept[0] and kept[2] is not kept[1] and kept[3] is kept[2] and kept[4] is not kept[3]
    pool.close()

    from cosim.errors import SimulationError

    tractor = _resolved("tractor-semitrailer", "native")
    pool = UnitPool()
    kept = []
    cases = [{"parameters": {"vehicle.speed": 12.0}}, {"parameters": {"vehicle.speed": 21.0}},
             {"parameters": {"vehicle.speed": 21.0}, "power": True}, {"parameters": {"vehicle.speed": 21.0}},
             {"step": 2e-3}, "fail", {"parameters": {"vehicle.speed": 12.0}}]
    for kw in cases:
        if kw == "fail":  # the road unit logs an error: freed, the next run instantiates it anew
            with pytest.raises(SimulationError):
                _pooled(tractor, pool, stop_time=0.1, parameters={"road.kind": "table",
                                                                  "road.table_file": "/nonexistent/road.csv"})
            continue
        got, _, tables = _pooled(tractor, pool, stop_time=0.003, **kw)
        fresh = _pooled(tractor, None, stop_time=0.003, **kw)[0]
        assert got.values.tobytes() == fresh.values.tobytes() and list(got.columns) == list(fresh.columns)
        kept.append(tables)
    assert all(x is not None for x in kept[0])
    other = UnitPool()
    # every step in C: no compiled rate inputs or bond reads (the compiled trials hold the loop's hinge blocks)
    assert _pooled(tractor, other, stop_time=0.1)[2][2:] == (None, None)
    other.close()
    for part in range(4):  # the loop's tables and the compiled trials, rate inputs and bond reads
        same = [k[part] for k in kept]
        assert same[1] is same[0] and same[2] is same[0] and same[3] is same[0]  # the monitor's bonds are the same
        assert same[5] is not same[0]  # a new road unit
        if part == 0:
            assert same[4] is not same[3] and same[5] is not same[4]  # twice the step: the delay rings' room
        else:
            assert same[4] is same[3]  # the same units and blocks (the step is the run's own)
    pool.close()


def test_pooled_runs_with_an_isolated_unit_build_their_compiled_trials():
    """The tractor with its road unit isolated (no FMI instance in this process: the trials' other units stay in
    Python) run on a pool twice: the same bits as in process; the isolated unit is a new worker's each run (the
    pool keeps in-process units), so the compiled trials are built anew for it."""
    from cosim.fmi.unit import UnitPool
    from tests.test_sweep import _resolved

    tractor = _resolved("tractor-semitrailer", "native")
    tractor.components["road"].isolate = True
    pool = UnitPool()
    kept = []
    for speed in (12.0, 21.0):
        kw = {"stop_time": 0.05, "parameters": {"vehicle.speed": speed}}
        with Execution(tractor, pool=pool, progress=False, **kw) as ex:
            ex.initialize()
            ex.run()
            got = ex.result()
            kept.append(ex.plans["trial",][1])
        with Execution(_resolved("tractor-semitrailer", "native"), progress=False, **kw) as ex:
            ex.initialize()
            ex.run()
            assert got.values.tobytes() == ex.result().values.tobytes()
    assert kept[0] is not kept[1] and kept[0].others == [] and kept[1].others == []
    pool.close()
