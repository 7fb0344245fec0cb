"""Process isolation (cosim.fmi.isolation): units in worker processes give the in-process results bit for bit, and a
unit that crashes, aborts, hangs or allocates without bound fails the run with one line naming the unit, the FMI
call, the time and the cause, keeps the rows so far, and never takes the master down.

Fault units: the C FMU tests/c_fmus/cfault.c (integer parameter ``mode``) and the pythonfmu unit
models/bench/fault_unit.py (string parameter ``mode``), both faulting in the first step ending after
``fault_time`` = 0.5 s of a 0.1 s grid, so the rows t = 0, 0.1, ..., 0.5 are computed before the fault.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.build.cfmu import build_all_c_fmus
from cosim.describe.scenario import builtin_names, load
from cosim.errors import FmuError, SimulationError, UserError, WorkerFailure
from cosim.fmi.isolation import IsolatedUnit
from cosim.fmi.unit import Unit
from cosim.run.execution import Execution
from cosim.run.fastloop import why_not

COSIM = [sys.executable, "-m", "cosim.cli"]


@pytest.fixture(scope="module")
def cf(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return build_all_c_fmus(tmp_path_factory.mktemp("c_fmus"))


def fault_scenario(path: Path, fmu: Path, mode: int | str, isolate: bool = True, fault_time: float = 0.5) -> Path:
    """Fault unit ``f`` (isolated) beside an in-process C integrator ``i`` (x = 2 t), 1 s on a 0.1 s grid."""
    mode_text = f'"{mode}"' if isinstance(mode, str) else str(mode)
    path.write_text(
        f'name = "isolation"\n[experiment]\nstop_time = 1.0\nstep = 0.1\n'
        f'[components.f]\nfmu = "{fmu}"\nisolate = {"true" if isolate else "false"}\n'
        f'parameters = {{ "u" = 1.0, "mode" = {mode_text}, "fault_time" = {fault_time} }}\n'
        f'[components.i]\nfmu = "{fmu.parent / "cintegrator.fmu"}"\nparameters = {{ "u" = 2.0 }}\n')
    return path


def assert_same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Bit-identical frames: same columns, index and every value (NaN-free)."""
    assert list(a.columns) == list(b.columns)
    assert np.array_equal(a.index.values, b.index.values)
    assert np.array_equal(a.values, b.values), float(np.max(np.abs(a.values - b.values)))


# ------------------------------------------------------------------ bit-identical results
@pytest.mark.parametrize("runtime", ["python", "native"])
def test_quarter_car_isolated_is_bit_identical(runtime, built_fmus, native_fmus):
    """Every unit of the quarter car in a worker (Python loop) against the in-process compiled loop."""
    kw = dict(stop_time=0.05, progress=False, runtime=runtime)
    ref = cosim.simulate("quarter-car", **kw)
    again = cosim.simulate("quarter-car", **kw)
    iso = cosim.simulate("quarter-car", isolate=True, **kw)
    assert len(ref) == 501
    assert_same(ref, again)
    assert_same(ref, iso)
    assert iso.attrs["equilibrium"] == ref.attrs["equilibrium"]


def test_isolate_cores_auto_takes_one_core_where_processes_outnumber_cores_or_share_a_worker():
    """The rule of isolate_cores="auto" (cosim.fmi.isolation.cores.one_core) for machines other than this one, and the
    CPU the calling thread runs on, which the pin takes."""
    from cosim.fmi.isolation import cores

    assert cores.one_core("auto", 5, False, 2) and cores.one_core("auto", 5, False, 5)  # 6 processes, 5 cores
    assert not cores.one_core("auto", 5, False, 6) and not cores.one_core("auto", 5, False, 64)
    assert cores.one_core("auto", 1, True, 64)  # a shared worker alternates with the master: nothing to overlap
    assert cores.one_core("one", 5, False, 64) and not cores.one_core("all", 1, True, 1)
    assert cores.current_cpu() in os.sched_getaffinity(0)


@pytest.mark.parametrize("cores, shared", [("one", False), ("all", False), ("auto", False), ("auto", True),
                                           ("all", True)])
def test_isolate_cores_places_master_and_workers_and_gives_the_cores_back(cores, shared, native_fmus):
    """isolate_cores (cosim.fmi.isolation.cores): 'one' holds the master's thread and every worker on the core the
    master ran on, 'all' leaves them every core the master may use, 'auto' takes one core for a shared worker and
    where the workers and the master outnumber the cores. Once the execution closes the master's thread has its
    cores back; the results are the in-process ones bit for bit whichever the placement."""
    allowed = os.sched_getaffinity(0)
    kw = dict(stop_time=0.01, progress=False, runtime="native")
    ref = cosim.simulate("quarter-car", **kw)
    with Execution(load("quarter-car"), isolate=True, isolate_shared=shared, isolate_cores=cores, **kw) as ex:
        ex.initialize()
        master = os.sched_getaffinity(0)
        workers = {u.pid: os.sched_getaffinity(u.pid) for u in ex.units.values()}
        ex.run()
        got = ex.result()
    assert os.sched_getaffinity(0) == allowed
    assert len(workers) == (1 if shared else 5)
    one = cores == "one" or (cores == "auto" and (shared or len(workers) + 1 > len(allowed)))
    assert (len(master) == 1 and master <= allowed) if one else master == allowed, (cores, master, allowed)
    assert all(w == master for w in workers.values()), workers
    assert_same(ref, got)


@pytest.mark.parametrize("loop", ["1", "0"])
@pytest.mark.parametrize("runtime", ["python", "native"])
def test_quarter_car_in_one_shared_worker_is_bit_identical_with_one_wake_per_macro_step(runtime, loop, built_fmus,
                                                                                       native_fmus, monkeypatch):
    """isolate_shared: the five units in one worker process (one pid), the in-process results bit for bit. The
    worker runs each exchange whole (its three dependency levels: positions, forces, accelerations), so a macro
    step is one frame (road's, the first unit of the plan) carrying every unit's sets and step, then the
    exchange: one write to the worker and one wait (a worker per unit needs a wait per level, 7 frames, test
    below). The worker serves those frames in C (FMI 2.0 units, native and pythonfmu: the frame loop's library is
    mapped) or, with COSIM_FRAMELOOP=0, in Python: the same results and frames."""
    ref = cosim.simulate("quarter-car", stop_time=0.02, progress=False, runtime=runtime)
    monkeypatch.setenv("COSIM_FRAMELOOP", loop)
    with Execution(load("quarter-car"), stop_time=0.02, runtime=runtime, isolate=True, isolate_shared=True) as ex:
        ex.initialize()
        assert len({u.pid for u in ex.units.values()}) == 1
        before = {n: u.frames for n, u in ex.units.items()}
        steps = {n: u.fmi_calls["doStep"] for n, u in ex.units.items()}
        writes = ex.units["road"].writes
        ex.run()
        per_step = {n: round((u.frames - before[n]) / (u.fmi_calls["doStep"] - steps[n]))
                    for n, u in ex.units.items()}
        wakes = (ex.units["road"].writes - writes) / (ex.units["road"].fmi_calls["doStep"] - steps["road"])
        assert frame_loop_mapped(ex.units["road"]) == (loop == "1")
        shared = ex.result()
    assert len(ref) == 201
    assert_same(ref, shared)
    assert per_step == {"road": 1, "tire": 0, "unsprung": 0, "suspension": 0, "sprung": 0}
    # beyond one per step: the rate extrapolation's start-up (states got, set and freed: 20 writes in 204 steps)
    assert 1.0 <= wakes <= 1.12, wakes
    with pytest.raises(UserError, match=r"isolate_shared \(--isolate-shared\): no unit is isolated"):
        Execution(load("quarter-car"), isolate_shared=True)


def test_quarter_car_isolated_costs_one_frame_per_unit_step(native_fmus):
    """With a worker per unit the workers make the exchange among themselves (UnitsExchange: each waits for the
    outputs it needs on the others' progress words), so a macro step of the quarter car (Jacobi, power monitor)
    is one frame per unit: its queued sets (the rate inputs, the sets after its last get of the exchange before),
    the power monitor's read-back check, its step, then its part of the exchange; the master waits once. Before
    batching it was 21 frames per macro step, then 11, then 9, then 7 (one master wait per dependency level)."""
    with Execution(load("quarter-car"), stop_time=0.01, step=1e-4, runtime="native", isolate=True) as ex:
        ex.initialize()
        before = {n: u.frames for n, u in ex.units.items()}
        steps = {n: u.fmi_calls["doStep"] for n, u in ex.units.items()}
        ex.run()
        per_step = {n: (u.frames - before[n]) / (u.fmi_calls["doStep"] - steps[n]) for n, u in ex.units.items()}
        assert type(ex.wiring._worker).__name__ == "UnitsExchange"
    assert {n: round(v) for n, v in per_step.items()} == dict.fromkeys(per_step, 1)
    assert all(abs(v - 1) < 0.2 for v in per_step.values()), per_step  # start-up and rollbacks: a few more


def test_prefetch_never_gives_a_stale_value(cf):
    """A feedthrough gain (y = k u) and an integrator, in process and isolated, through a changing pattern of
    sets, steps and gets: a get after a set sees the set (never the prefetch made before it), a prefetch whose
    block the master does not read next time is just unused, and every value agrees bit for bit."""
    runs = []
    for cls in (Unit, IsolatedUnit, "shared"):  # shared: both units in one worker process
        if cls == "shared":
            gain = IsolatedUnit(cf["cgain"], "g", shared=True)
            integ = IsolatedUnit(cf["cintegrator"], "i", share=gain)
            assert gain.pid == integ.pid
        else:
            gain, integ = cls(cf["cgain"], "g"), cls(cf["cintegrator"], "i")
        for unit in (gain, integ):
            unit.setup(0.0)
            unit.enter_initialization()
            unit.exit_initialization()
        gu, gy, iu, ix = gain.block(["u"]), gain.block(["y"]), integ.block(["u"]), integ.block(["x"])
        seen = []
        t, h = 0.0, 0.1
        start = getattr(gain, "frames", 0)
        for k in range(12):
            for unit in (gain, integ):
                unit.do_step(t, h)
            t += h
            if k % 5 != 3:  # the usual reads right after the step (prefetched from the second step on)
                seen += [float(gy.get()[0]), float(ix.get()[0])]
            gu.set([1.5 * k + 0.25])
            seen.append(float(gy.get()[0]))  # after the set: its own round trip, the new u
            iu.set([seen[-1]])
            if k % 4 == 1:
                seen.append(float(ix.get()[0]))  # after a set of the integrator's input: not stepped yet
        runs.append(seen)
        if cls is not Unit:
            # 12 steps and 12 gets after a set; a get right after a step only where the last step's reads gave no
            # prefetch: the first step and those after the two steps (k = 3, 8) not followed by reads
            assert gain.frames - start == 12 + 12 + 3
        for unit in (gain, integ):
            unit.terminate()
            unit.free()
    assert runs[0] == runs[1] == runs[2]
    assert runs[0][-1] == pytest.approx(1.5 * 11 + 0.25, rel=1e-15)


@pytest.mark.long
@pytest.mark.parametrize("runtime", ["python", "native"])
@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_scenario_isolated_is_bit_identical(name, runtime, built_fmus, native_fmus):
    """30 macro steps of every built-in scenario with every unit in a worker, and with them all in one shared
    worker, against the in-process run."""
    system = load(name)
    kw = dict(stop_time=system.experiment.start_time + 30 * system.experiment.step, progress=False, runtime=runtime)
    ref = cosim.simulate(name, **kw)
    assert len(ref) == 31
    assert_same(ref, cosim.simulate(name, isolate=True, **kw))
    assert_same(ref, cosim.simulate(name, isolate=True, isolate_shared=True, **kw))


def test_seeded_iso_road_hinged_run_one_isolated_unit_is_bit_identical(built_fmus):
    """Tractor-semitrailer on a seeded ISO 8608 road (constraint hinge: FMU states saved and restored every step),
    the road unit isolated: the same results as in process, and the same again for the same seed."""
    params = {"road.kind": "iso8608", "road.seed": 7}
    kw = dict(stop_time=0.1, progress=False, parameters=params)
    ref = cosim.simulate("tractor-semitrailer", **kw)
    system = load("tractor-semitrailer")
    system.components["road"].isolate = True
    iso = cosim.simulate(system, **kw)
    assert_same(ref, iso)
    assert_same(ref, cosim.simulate("tractor-semitrailer", **kw))
    other = cosim.simulate("tractor-semitrailer", stop_time=0.1, progress=False,
                           parameters={**params, "road.seed": 8})
    assert not np.array_equal(other.values, ref.values)  # the seed matters, so the agreement above is not vacuous


def test_discard_retry_and_termination_cross_the_process_boundary(cf, tmp_path):
    """cdiscard (fmi2Discard, rollback by save/restore_state) and cterminate (fmi2Terminated) isolated: the same
    retried rows and the same end of run as in process."""
    text = (f'name = "x"\n[experiment]\nstop_time = 0.5\nstep = 0.05\n'
            f'[components.d]\nfmu = "{cf["cdiscard"]}"\nparameters = {{ "u" = 2.0, "max_step" = 0.01 }}\n'
            f'[components.t]\nfmu = "{cf["cterminate"]}"\nparameters = {{ "u" = 1.0, "stop_at" = 0.33 }}\n')
    path = tmp_path / "x.toml"
    path.write_text(text)
    ref = cosim.simulate(str(path), progress=False)
    iso = cosim.simulate(str(path), progress=False, isolate=True)
    assert_same(ref, iso)
    assert iso.attrs["retried_steps"] == ref.attrs["retried_steps"] > 0
    assert iso.attrs["terminated"] == ref.attrs["terminated"]
    assert ref.attrs["terminated"]["unit"] == "t" and abs(ref.attrs["terminated"]["time"] - 0.33) < 1e-12


from shared import reference_fmu  # noqa: E402 - tests/shared.py: vendored Reference FMUs

FEEDTHROUGH = reference_fmu(2, "Feedthrough")


@pytest.mark.skipif(not FEEDTHROUGH.exists(), reason="Reference FMU Feedthrough not found")
def test_every_fmi_type_crosses_the_process_boundary(tmp_path):
    """Two Reference FMU Feedthrough units (Real, Integer, Boolean, String, Enumeration connected; an input table
    driving a): typed blocks go through the pipe, Real blocks through shared memory; the same typed results."""
    outs = ["Float64_continuous_output", "Int32_output", "Boolean_output", "String_output", "Enumeration_output"]
    lines = ['name = "typed"', 'input = "signals.csv"', "[experiment]", "stop_time = 2.0", "step = 0.25",
             "[components.a]", f'fmu = "{FEEDTHROUGH}"', "[components.b]", f'fmu = "{FEEDTHROUGH}"']
    for o in outs:
        lines += ["[[connections]]", f'from = "a.{o}"', f'to = "b.{o.replace("output", "input")}"']
    (tmp_path / "s.toml").write_text("\n".join(lines) + "\n")
    (tmp_path / "signals.csv").write_text(
        "time,a.Float64_continuous_input,a.Int32_input,a.Boolean_input,a.String_input,a.Enumeration_input\n"
        "0,0,0,false,first,1\n1,2,5,true,second,2\n2,0,1,0,third,1\n")
    ref = cosim.simulate(str(tmp_path / "s.toml"), progress=False)
    iso = cosim.simulate(str(tmp_path / "s.toml"), progress=False, isolate=True)
    pd.testing.assert_frame_equal(ref, iso, check_exact=True)
    assert iso["b.String_output"].tolist() == iso["a.String_output"].tolist()
    assert set(iso["b.String_output"]) == {"first", "second", "third"}
    assert iso["b.Int32_output"].tolist() == [0, 0, 0, 0, 5, 5, 5, 5, 1]


@pytest.mark.skipif(not (FEEDTHROUGH.parents[1] / "fmi3" / "BouncingBall.fmu").exists(),
                    reason="Reference FMUs (FMI 3.0) not found")
def test_fmi3_units_isolated(tmp_path):
    """FMI 3.0 Reference FMUs BouncingBall and Dahlquist in workers: the in-process results bit for bit, and a
    worker killed from outside is reported with the FMI 3.0 call."""
    fmi3 = FEEDTHROUGH.parents[1] / "fmi3"
    path = tmp_path / "f3.toml"
    path.write_text(f'name = "f3"\n[experiment]\nstop_time = 1.0\nstep = 0.1\n[components.b]\n'
                    f'fmu = "{fmi3 / "BouncingBall.fmu"}"\n[components.d]\nfmu = "{fmi3 / "Dahlquist.fmu"}"\n')
    ref = cosim.simulate(str(path), progress=False)
    pd.testing.assert_frame_equal(ref, cosim.simulate(str(path), progress=False, isolate=True), check_exact=True)
    assert len(ref) == 11 and ref["b.h"].iloc[0] == 1.0
    with Execution(load(str(path)), isolate=True) as ex:
        ex.initialize()
        os.kill(ex.units["b"].pid, signal.SIGKILL)
        with pytest.raises(SimulationError, match=r"unit 'b' failed at t=0 s: fmi3\w+: worker process ended by "
                                                  r"SIGKILL \(killed\)"):
            ex.run()


def test_isolated_units_run_in_the_python_loop(cf, tmp_path):
    """The compiled loop needs the units' ctypes handles: with an isolated unit it names the reason."""
    plain = load(str(fault_scenario(tmp_path / "p.toml", cf["cfault"], 0, isolate=False)))
    with Execution(plain, discard="fail") as ex:  # cfault may discard: no states saved for a retry
        ex.initialize()
        assert why_not(ex) is None
    with Execution(plain, discard="fail", isolate=True) as ex:
        ex.initialize()
        assert why_not(ex) == "isolated units"
        assert isinstance(ex.units["f"], IsolatedUnit) and isinstance(ex.units["i"], IsolatedUnit)
    one = load(str(fault_scenario(tmp_path / "s.toml", cf["cfault"], 0)))  # isolate = true for f only
    with Execution(one, discard="fail") as ex:
        ex.initialize()
        assert why_not(ex) == "isolated units"
        assert isinstance(ex.units["f"], IsolatedUnit) and not isinstance(ex.units["i"], IsolatedUnit)


# ------------------------------------------------------------------ faults: the CLI in a subprocess
FAULTS = [("c", 1, "SIGSEGV"), ("c", 2, "abort (SIGABRT)"), ("c", 3, "no reply within 1 s"),
          ("c", 4, "memory limit 200 MB exceeded"), ("python", "segfault", "SIGSEGV"),
          ("python", "abort", "abort (SIGABRT)"), ("python", "hang", "no reply within 1 s"),
          ("python", "memory", "memory limit 200 MB exceeded")]


@pytest.mark.parametrize("kind,mode,cause", FAULTS, ids=[f"{k}-{m}" for k, m, _ in FAULTS])
def test_fault_fails_the_run_in_one_line_and_keeps_the_rows(kind, mode, cause, cf, built_fmus, tmp_path):
    fmu = cf["cfault"] if kind == "c" else built_fmus["FaultInjector"].resolve()
    if kind == "python":  # the scenario's in-process integrator is a C FMU next to cfault
        (tmp_path / "cintegrator.fmu").write_bytes(cf["cintegrator"].read_bytes())
        fmu = Path(tmp_path / "FaultInjector.fmu")
        fmu.write_bytes(built_fmus["FaultInjector"].read_bytes())
    s = fault_scenario(tmp_path / "s.toml", fmu, mode)
    out = tmp_path / "out.csv"
    timeout = 1 if mode in (3, "hang") else 30
    start = time.monotonic()
    proc = subprocess.run([*COSIM, "run", str(s), "--out", str(out), "--call-timeout", str(timeout),
                           "--memory-limit", "200"], capture_output=True, text=True, timeout=120)
    elapsed = time.monotonic() - start
    print(proc.stderr)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert lines[0].startswith("cosim: run failed: unit 'f' failed at t=0.5 s: fmi2DoStep: ")
    assert cause in lines[0] and "6 rows computed so far kept" in lines[0]
    df = pd.read_csv(out, index_col=0)
    np.testing.assert_allclose(df.index.values, np.arange(6) * 0.1, atol=1e-12)
    np.testing.assert_allclose(df["i.x"], 2.0 * df.index.values, atol=1e-12)
    np.testing.assert_allclose(df["f.x"], df.index.values, atol=1e-12)
    if timeout == 1:
        assert elapsed < 60  # the hang is cut by the deadline (its detection time: the API test below)


def test_ctrl_c_during_a_hang_stops_at_once(cf, tmp_path):
    """SIGINT while an isolated unit hangs (deadline 60 s): the CLI kills the worker and stops within a second,
    exit code 130, one line, the rows so far kept."""
    s = fault_scenario(tmp_path / "s.toml", cf["cfault"], 3)
    out = tmp_path / "out.csv"
    proc = subprocess.Popen([*COSIM, "run", str(s), "--out", str(out)], stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "TMPDIR": str(tmp_path)})  # the worker's folder lands here
    deadline = time.monotonic() + 60
    while not any("injected hang" in p.read_text() for p in tmp_path.glob("cosim_worker_f_*/worker.log")):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    start = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - start < 2.0
    assert proc.returncode == 130
    assert err.strip().splitlines() == [f"cosim: interrupted by SIGINT at t=0.5 s; 6 rows computed so far kept in "
                                        f"{out}"], err
    assert len(pd.read_csv(out)) == 6
    assert not list(tmp_path.glob("cosim_worker_f_*"))  # the worker's folder went with it


# ------------------------------------------------------------------ faults: the API in this process
def test_hang_is_detected_after_the_deadline_and_the_master_goes_on(cf, tmp_path):
    s = fault_scenario(tmp_path / "s.toml", cf["cfault"], 3)
    with Execution(load(str(s)), call_timeout=0.5) as ex:
        ex.initialize()
        worker = ex.units["f"].pid
        start = time.monotonic()
        with pytest.raises(SimulationError) as info:
            ex.run()
        detected = time.monotonic() - start
    assert isinstance(info.value.__cause__, WorkerFailure)
    failure = info.value.__cause__
    assert (failure.unit, failure.time, failure.call) == ("f", 0.5, "fmi2DoStep")
    assert failure.cause == "no reply within 0.5 s (worker killed)"
    assert str(info.value) == "unit 'f' failed at t=0.5 s: fmi2DoStep: no reply within 0.5 s (worker killed)"
    assert 0.5 <= detected < 0.5 + 1.5  # five steps before the fault cost milliseconds
    assert len(info.value.partial) == 6
    assert not Path(f"/proc/{worker}").exists()
    df = cosim.simulate(str(fault_scenario(tmp_path / "ok.toml", cf["cfault"], 3, fault_time=5.0)),
                        progress=False, call_timeout=0.5)
    np.testing.assert_allclose(df["f.x"].iloc[-1], 1.0, atol=1e-12)  # the same master runs the next scenario


API_FAULTS = [("c", 1, "worker process ended by SIGSEGV (segmentation fault); worker said: cfault: injected segfault "
                       "at t = 0.5 s"),
              ("c", 2, "worker process ended by abort (SIGABRT); worker said: cfault: injected abort at t = 0.5 s"),
              ("c", 4, "memory limit 100 MB exceeded (worker ended by SIGSEGV"),
              ("python", "segfault", "worker process ended by SIGSEGV (segmentation fault)"),
              ("python", "abort", "worker process ended by abort (SIGABRT)"),
              ("python", "hang", "no reply within 1 s (worker killed)"),
              ("python", "memory", "memory limit 100 MB exceeded (")]


def test_shared_worker_polls_its_pipes_before_sleeping_only_where_both_have_a_core(monkeypatch):
    """protocol.spin_budget: a shared worker and its master poll before a blocking read when the process may run on
    two cores or more, a worker per unit never (its five workers would take each other's cores); COSIM_ISOLATION_SPIN_US
    overrides it, and a value that is not a number >= 0 is refused in one line. poll_readable returns as soon as the
    pipe has data, and gives up after its budget."""
    from cosim.fmi.isolation import protocol

    monkeypatch.delenv(protocol.SPIN_ENV, raising=False)
    cores = len(os.sched_getaffinity(0))
    assert protocol.spin_budget(True) == (protocol.SPIN_S if cores >= 2 else 0.0)
    assert protocol.spin_budget(False) == 0.0
    monkeypatch.setenv(protocol.SPIN_ENV, "0")
    assert protocol.spin_budget(True) == 0.0
    monkeypatch.setenv(protocol.SPIN_ENV, "50")
    assert protocol.spin_budget(False) == pytest.approx(50e-6)
    for bad in ("fast", "-1", "inf", "nan"):
        monkeypatch.setenv(protocol.SPIN_ENV, bad)
        with pytest.raises(UserError, match=rf"COSIM_ISOLATION_SPIN_US='{bad}': expected .* a number >= 0"):
            protocol.spin_budget(True)
    r, w = os.pipe()
    try:
        t0 = time.perf_counter()
        assert not protocol.poll_readable(r, 0.002)
        assert time.perf_counter() - t0 >= 0.002
        os.write(w, b"x")
        t0 = time.perf_counter()
        assert protocol.poll_readable(r, 10.0)
        assert time.perf_counter() - t0 < 1.0
    finally:
        os.close(r)
        os.close(w)


@pytest.mark.parametrize("spin", ["0", "500"])
def test_shared_worker_with_and_without_polling_is_bit_identical(spin, native_fmus, monkeypatch):
    """The poll only delays a sleep: a shared native worker gives the in-process results bit for bit with it off
    and with a long one (500 us, beyond a macro step)."""
    monkeypatch.setenv("COSIM_ISOLATION_SPIN_US", spin)
    ref = cosim.simulate("quarter-car", stop_time=0.02, progress=False, runtime="native")
    assert_same(ref, cosim.simulate("quarter-car", stop_time=0.02, progress=False, runtime="native", isolate=True,
                                    isolate_shared=True))


@pytest.mark.parametrize("shared", [False, True], ids=["own worker", "shared worker"])
@pytest.mark.parametrize("kind,mode,cause", API_FAULTS, ids=[f"{k}-{m}" for k, m, _ in API_FAULTS])
def test_fault_through_the_api_raises_worker_failure(kind, mode, cause, shared, cf, built_fmus, tmp_path):
    """In this process: the run's SimulationError (its cause a WorkerFailure with unit, time, FMI call and
    cause) keeps the six rows, and this process goes on; the same with f and i in one shared worker, which runs
    the exchange (f's step goes ahead of it in the same write: the failure is still f's step, not the
    exchange)."""
    fmu = cf["cfault"]
    if kind == "python":
        (tmp_path / "cintegrator.fmu").write_bytes(cf["cintegrator"].read_bytes())
        fmu = tmp_path / "FaultInjector.fmu"
        fmu.write_bytes(built_fmus["FaultInjector"].read_bytes())
    s = fault_scenario(tmp_path / "s.toml", fmu, mode)
    with pytest.raises(SimulationError) as info:
        cosim.simulate(str(s), progress=False, memory_limit=100, call_timeout=1, isolate=shared,
                       isolate_shared=shared)
    assert str(info.value).startswith(f"unit 'f' failed at t=0.5 s: fmi2DoStep: {cause}")
    failure = info.value.__cause__
    assert isinstance(failure, WorkerFailure)
    assert (failure.unit, failure.time, failure.call) == ("f", 0.5, "fmi2DoStep")
    assert cause.startswith(failure.cause[:20])
    assert len(info.value.partial) == 6


def test_worker_killed_from_outside_fails_the_run(cf, tmp_path):
    """A worker killed by someone else (the OOM killer does this) between two calls: the next call says so."""
    s = fault_scenario(tmp_path / "s.toml", cf["cfault"], 0)
    with Execution(load(str(s))) as ex:
        ex.initialize()
        unit = ex.units["f"]
        os.kill(unit.pid, signal.SIGKILL)
        with pytest.raises(SimulationError) as info:
            ex.run()
    assert str(info.value).startswith("unit 'f' failed at t=0 s: fmi2")
    assert str(info.value).endswith("worker process ended by SIGKILL (killed)")
    assert len(info.value.partial) == 1


def test_a_failed_block_set_is_raised_by_the_next_call(cf):
    """Block sets are posted without waiting for their reply: an error an FMU returns from fmi2SetReal is raised,
    with the same message as in process, by the unit's next call (here its do_step), which is not made."""
    messages = []
    for cls in (Unit, IsolatedUnit):
        unit = cls(cf["cintegrator"], "i")
        unit.setup(0.0)
        unit.enter_initialization()
        unit.set_value("u", 1.0)  # a step would make x = 0.1
        unit.exit_initialization()
        block = unit.block(["x"])  # an output: fmi2SetReal refuses it
        with pytest.raises(FmuError) as info:
            block.set([1.0])
            assert cls is IsolatedUnit  # in process the set itself raised
            unit.do_step(0.0, 0.1)
        messages.append(str(info.value))
        assert unit.fmi_calls["doStep"] == (0 if cls is Unit else 1) and unit.get_value("x") == 0.0
        unit.terminate()
        unit.free()
    assert messages[0] == messages[1]
    assert "fmi2SetReal returned error" in messages[0] and "output x cannot be set" in messages[0]


def test_a_failed_set_before_a_posted_step_is_raised_before_its_results_are_used(native_fmus):
    """A native unit steps without waiting (it can only succeed or fail); the set travels in the step's frame.
    The worker stops the batch at the refused set, so the step is not made, and the unit's next call (the get
    of its result) raises the in-process message, naming the unit and the variable."""
    messages, after = [], []
    for cls in (Unit, IsolatedUnit):
        unit = cls(native_fmus["QuarterCarSprung"], "s")
        assert unit.info.never_discards
        unit.setup(0.0)
        unit.enter_initialization()
        unit.exit_initialization()
        x = unit.block(["x"])
        x0 = float(unit.block(["v"]).get()[0])
        with pytest.raises(FmuError) as info:
            x.set([1.0])  # an output: refused
            assert cls is IsolatedUnit
            unit.do_step(0.0, 1e-3)
            x.get()
        messages.append(str(info.value))
        after.append((unit.time, float(unit.block(["v"]).get()[0]) == x0))
        unit.terminate()
        unit.free()
    assert messages[0] == messages[1]
    assert messages[0].startswith("unit 's' failed at t=0 s: fmi2SetReal returned error")
    assert "x is an output and cannot be set" in messages[0]
    assert after == [(0.0, True), (0.0, True)]  # not stepped: the time and the state are those at t = 0


def test_a_get_requested_ahead_raises_the_error_of_the_set_it_carries_and_drops_its_own_if_never_made(cf):
    """IsolatedBlock.request posts the get's frame (the queued sets with it) without waiting. A refused set in it
    is raised, with the in-process message, by that get; a get that fails but is never made by the master (it
    asked ahead, then did something else) raises nothing, as in process the get never happened."""
    messages = []
    for cls in (Unit, IsolatedUnit):
        unit = cls(cf["cintegrator"], "i")
        unit.setup(0.0)
        unit.enter_initialization()
        unit.set_value("u", 1.0)
        unit.exit_initialization()
        x = unit.block(["x"])
        with pytest.raises(FmuError) as info:
            x.set([1.0])  # an output: refused
            assert cls is IsolatedUnit  # in process the set itself raised
            x.request()
            x.get()
        messages.append(str(info.value))
        unit.do_step(0.0, 0.1)
        if cls is IsolatedUnit:
            x.request()  # asked, never got: the next call goes on
        unit.do_step(0.1, 0.1)
        assert float(x.get()[0]) == pytest.approx(0.2, rel=1e-15)
        unit.terminate()
        unit.free()
    assert messages[0] == messages[1]
    assert "output x cannot be set" in messages[0]


def test_a_read_back_of_inputs_set_costs_no_frame_and_a_restore_forgets_the_values_set(native_fmus):
    """A cosim unit's inputs read back right after they are set (the power monitor does this) are answered by the
    master and checked in the worker; after a state restore (which brings back the inputs saved with the state)
    the get asks the worker. Every value agrees bit for bit with in process."""
    runs = []
    for cls in (Unit, IsolatedUnit):
        unit = cls(native_fmus["QuarterCarSprung"], "s")
        unit.setup(0.0)
        unit.enter_initialization()
        unit.exit_initialization()
        inputs = unit.block(["f_bottom", "f_bottom_rate"])
        force = unit.block(["f_bottom"])
        seen = []
        unit.save_state()  # with the inputs' start values (any call forgets the values set: sets come after)
        inputs.set([100.0, 2.5])
        frames = getattr(unit, "frames", 0)
        seen += list(inputs.get()) + list(force.get())
        if cls is IsolatedUnit:
            assert unit.frames == frames  # answered by the master
        unit.do_step(0.0, 1e-3)
        inputs.set([-7.25, 0.125])
        seen += list(force.get())
        unit.restore_state()  # back to the state saved with the start values
        seen += list(inputs.get())
        unit.do_step(0.0, 1e-3)
        seen += list(unit.block(["x", "v", "a"]).get())
        runs.append(seen)
        unit.terminate()
        unit.free()
    assert runs[0] == runs[1]
    assert runs[0][:4] == [100.0, 2.5, 100.0, -7.25] and runs[0][4] != -7.25


def deferred_scenario(path: Path, fmu: Path, mode: str, isolate: bool = True) -> Path:
    """The pythonfmu fault unit ``f`` fed by the in-process integrator ``i`` (f.u = i.x = 2 t), recording only
    f.y = 3 u (feedthrough) and i.x: nothing of f is read right after its step, so an isolated f's step waits
    and travels with the get of y after u is set (one frame per macro step)."""
    path.write_text(
        f'name = "deferred"\noutputs = ["f.y", "i.x"]\n[experiment]\nstop_time = 1.0\nstep = 0.1\n'
        f'[components.f]\nfmu = "{fmu}"\nisolate = {"true" if isolate else "false"}\n'
        f'parameters = {{ "mode" = "{mode}", "fault_time" = 0.5, "gain" = 3.0 }}\n'
        f'[components.i]\nfmu = "{fmu.parent / "cintegrator.fmu"}"\nparameters = {{ "u" = 2.0 }}\n'
        f'[[connections]]\nfrom = "i.x"\nto = "f.u"\ngain = 1.0\n')
    return path


@pytest.fixture
def fault_unit(cf, built_fmus, tmp_path) -> Path:
    (tmp_path / "cintegrator.fmu").write_bytes(cf["cintegrator"].read_bytes())
    fmu = tmp_path / "FaultInjector.fmu"
    fmu.write_bytes(built_fmus["FaultInjector"].read_bytes())
    return fmu


def test_a_step_travelling_with_the_next_get_costs_one_frame_and_gives_the_in_process_results(fault_unit, tmp_path):
    """f.y = 3 u isolated, its step deferred to the frame of the get after u is set: bit-identical to in process,
    y = 6 t (u = 2 t), and no frame of its own for the step."""
    ref = cosim.simulate(str(deferred_scenario(tmp_path / "ref.toml", fault_unit, "none", isolate=False)),
                         progress=False)
    iso_path = deferred_scenario(tmp_path / "iso.toml", fault_unit, "none")
    assert_same(ref, cosim.simulate(str(iso_path), progress=False))
    np.testing.assert_allclose(ref["f.y"], 3.0 * 2.0 * ref.index.values, atol=1e-12)
    with Execution(load(str(iso_path))) as ex:
        ex.initialize()
        f = ex.units["f"]
        frames, steps = f.frames, f.fmi_calls["doStep"]
        ex.run()
        # the discard retry saves f's state every step (cintegrator may discard): that frame, then the step
        # with the get of y (3 frames if the step went alone)
        assert (f.frames - frames) / (f.fmi_calls["doStep"] - steps) == 2.0


def test_a_step_travelling_with_the_next_get_fails_as_in_process(fault_unit, tmp_path):
    """The step's own error (mode "raise") is the in-process one with the same rows kept, also with f and i in
    one shared worker that runs the exchange (f's step frame goes ahead of it in the same write); a crash in it
    (mode "segfault") names fmi2DoStep at the step's start, not the get or the exchange it travelled with."""
    errors = []
    for isolate, shared in ((False, False), (True, False), (True, True)):
        with pytest.raises(SimulationError) as info:
            cosim.simulate(str(deferred_scenario(tmp_path / f"{isolate}.toml", fault_unit, "raise", isolate)),
                           progress=False, isolate=shared, isolate_shared=shared)
        errors.append(info.value)
    for other in errors[1:]:
        assert str(errors[0]) == str(other)
        assert_same(errors[0].partial, other.partial)
    assert str(errors[0]).startswith("unit 'f' failed at t=0.5 s: fmi2DoStep")
    assert len(errors[0].partial) == 6
    for shared in (False, True):
        with pytest.raises(SimulationError) as info:
            cosim.simulate(str(deferred_scenario(tmp_path / "crash.toml", fault_unit, "segfault")), progress=False,
                           isolate=shared, isolate_shared=shared)
        failure = info.value.__cause__
        assert isinstance(failure, WorkerFailure)
        assert (failure.unit, failure.time, failure.call) == ("f", 0.5, "fmi2DoStep")
        assert failure.cause.startswith("worker process ended by SIGSEGV")
        assert len(info.value.partial) == 6


def test_a_crash_in_a_shared_worker_names_the_unit_that_ran_and_ends_the_units_sharing_it(fault_unit, cf):
    """f (pythonfmu: its step is posted once the master reads x after it) and i share a worker; f's second step
    segfaults while the master waits for i's get, which came after it: the failure names f, its step and its
    time; i then says its worker is gone, and both free without error. Through the API the run fails with the
    line of a worker per unit and keeps the rows."""
    f = IsolatedUnit(fault_unit, "f", shared=True)
    i = IsolatedUnit(cf["cintegrator"], "i", share=f)
    assert f.pid == i.pid
    for unit in (f, i):
        unit.setup(0.0)
    f.set_value("mode", "segfault")
    f.set_value("fault_time", 0.15)
    f.set_value("u", 1.0)
    for unit in (f, i):
        unit.enter_initialization()
        unit.exit_initialization()
    fx, ix = f.block(["x"]), i.block(["x"])
    f.do_step(0.0, 0.1)
    assert fx.get()[0] == pytest.approx(0.1, rel=1e-12)  # u = 1: x = t
    f.do_step(0.1, 0.1)  # posted: x is read after f's steps
    with pytest.raises(WorkerFailure) as info:
        ix.get()
    assert (info.value.unit, info.value.time, info.value.call) == ("f", 0.1, "fmi2DoStep")
    assert info.value.cause.startswith("worker process ended by SIGSEGV")
    with pytest.raises(WorkerFailure, match=r"worker process already gone \(unit 'f' failed: worker process ended "
                                            "by SIGSEGV"):
        ix.get()
    assert not i.alive and not f.alive
    for unit in (f, i):
        unit.terminate()
        unit.free()
    s = fault_scenario(fault_unit.parent / "s.toml", cf["cfault"], 1)
    with pytest.raises(SimulationError) as run:
        cosim.simulate(str(s), progress=False, isolate=True, isolate_shared=True)
    assert str(run.value).startswith("unit 'f' failed at t=0.5 s: fmi2DoStep: worker process ended by SIGSEGV")
    assert len(run.value.partial) == 6


def test_bad_isolation_options_are_user_errors(cf, tmp_path):
    s = fault_scenario(tmp_path / "s.toml", cf["cfault"], 0)
    with pytest.raises(UserError, match="call timeout must be a positive number of s, got -1"):
        cosim.simulate(str(s), progress=False, call_timeout=-1)
    with pytest.raises(UserError, match=r"memory limit must be a number of MB >= 0 \(0: no limit\), got -1"):
        cosim.simulate(str(s), progress=False, memory_limit=-1)
    df = cosim.simulate(str(s), progress=False, memory_limit=0)  # 0: no limit, as IsolatedUnit takes it
    assert len(df) > 1
    bad = tmp_path / "bad.toml"
    bad.write_text(s.read_text().replace("isolate = true", 'isolate = "yes"'))
    with pytest.raises(UserError, match=r"components.f.isolate: expected true or false, got 'yes'"):
        load(str(bad))


# ------------------------------------------------------------------ worker lifetime
def test_worker_dies_with_the_master_and_its_folder_goes(cf, tmp_path):
    """A master killed by SIGKILL (no cleanup runs) takes its worker along (PR_SET_PDEATHSIG)."""
    script = (f"import sys, time\nfrom cosim.fmi.isolation import IsolatedUnit\n"
              f"u = IsolatedUnit({str(cf['cintegrator'])!r}, 'i')\nu.setup(0.0)\n"
              f"print(u.pid, u._process.folder, flush=True)\ntime.sleep(60)\n")
    master = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    pid, folder = master.stdout.readline().split()
    assert Path(f"/proc/{pid}").exists() and Path(folder).is_dir()
    master.kill()
    master.wait()
    deadline = time.monotonic() + 5
    while Path(f"/proc/{pid}").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not Path(f"/proc/{pid}").exists()
    # a freed unit's worker ends and its extraction folder (FMU unzipped in the worker) is removed
    unit = IsolatedUnit(cf["cintegrator"], "i")
    unit.setup(0.0)
    folder = Path(unit._process.folder)
    assert any(folder.glob("cosim_cintegrator.*"))  # the worker's extraction of the FMU
    unit.free()  # instantiated, never initialized: fmi2Terminate is not allowed there (FMI 2.0 state machine)
    assert not folder.exists() and not Path(f"/proc/{unit.pid}").exists()


def test_a_worker_that_cannot_start_leaves_no_descriptor_nor_folder(cf, tmp_path, monkeypatch):
    """A real Popen failure (no such interpreter): memfd, pipes and the worker folder are released."""
    import os

    from cosim.errors import WorkerFailure
    from cosim.fmi.isolation import IsolatedUnit

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    before = set(os.listdir("/proc/self/fd"))
    monkeypatch.setattr(sys, "executable", str(tmp_path / "no-such-python"))
    with pytest.raises(WorkerFailure, match="the worker process could not be started .*No such file"):
        IsolatedUnit(cf["cintegrator"], "i")
    monkeypatch.undo()
    assert set(os.listdir("/proc/self/fd")) <= before
    assert not list(tmp_path.glob("cosim_worker_*"))


@pytest.mark.parametrize("loop", ["1", "0"])
def test_an_exchange_run_by_a_shared_worker_fails_as_in_process_naming_the_unit_that_failed(loop, cf, monkeypatch):
    """Two integrators (x' = u, u = 2) in one shared worker, wired a.x -> b.u and a.x -> b.x: the worker runs
    the exchange whole (one write), and its refused set (b.x is an output: fmi2SetReal fails) is the in-process
    error, naming b (not a, whose frame the exchange travels as) and fmi2SetReal; the worker serves on, and the
    values it moved are the in-process ones bit for bit. Its frame loop runs the exchanges in C (native units) or,
    with COSIM_FRAMELOOP=0, the Python loop: the same."""
    monkeypatch.setenv("COSIM_FRAMELOOP", loop)
    seen = []
    for mode in ("in process", "shared"):
        if mode == "shared":
            a = IsolatedUnit(cf["cintegrator"], "a", shared=True)
            b = IsolatedUnit(cf["cintegrator"], "b", share=a)
        else:
            a, b = Unit(cf["cintegrator"], "a"), Unit(cf["cintegrator"], "b")
        good, bad = _stepped_pair(a, b)
        writes = getattr(a, "writes", 0)
        good.exchange(0.125)
        if mode == "shared":
            assert a.writes - writes == 1
        with pytest.raises(FmuError) as info:
            bad.exchange(0.125)
        if mode == "shared":
            assert frame_loop_mapped(a) == (loop == "1")
        b.do_step(0.125, 0.125)  # x = 0.25 + 0.125 * (3 * 0.25 + 0.5)
        seen.append((good.values.tolist(), str(info.value), info.value.unit, info.value.call, b.block(["x"]).get()[0]))
        for unit in (a, b):
            unit.terminate()
            unit.free()
    assert seen[0] == seen[1]
    assert seen[0][2:] == ("b", "fmi2SetReal", 0.25 + 0.125 * (3 * 0.25 + 0.5))


def chain_scenario(path: Path, fmu: Path, mode: str, isolate: bool = True) -> Path:
    """Two instances of the pythonfmu fault unit in a chain fed by the integrator i: f.u = i.x = 2 t, g.u = f.y
    (y = 3 u, feedthrough), recording f.y, g.y and i.x. With a worker per unit g's part of the exchange waits on
    f's progress word for f.y: a fault in f's step (at 0.5 s) happens while g waits for it."""
    path.write_text(
        f'name = "chain"\noutputs = ["f.y", "g.y", "i.x"]\n[experiment]\nstop_time = 1.0\nstep = 0.1\n'
        f'[components.f]\nfmu = "{fmu}"\nisolate = {"true" if isolate else "false"}\n'
        f'parameters = {{ "mode" = "{mode}", "fault_time" = 0.5, "gain" = 3.0 }}\n'
        f'[components.g]\nfmu = "{fmu}"\nisolate = {"true" if isolate else "false"}\n'
        f'parameters = {{ "mode" = "none", "gain" = 3.0 }}\n'
        f'[components.i]\nfmu = "{fmu.parent / "cintegrator.fmu"}"\nisolate = {"true" if isolate else "false"}\n'
        f'parameters = {{ "u" = 2.0 }}\n'
        f'[[connections]]\nfrom = "i.x"\nto = "f.u"\ngain = 1.0\n[[connections]]\nfrom = "f.y"\nto = "g.u"\n')
    return path


def live_workers() -> list[int]:
    """Worker processes of this process still alive (not zombies)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if int(stat[1]) == os.getpid() and stat[0] != "Z" and b"isolation.worker" in cmdline:
            pids.append(int(entry.name))
    return pids


def test_workers_per_unit_make_the_exchange_bit_identically_with_a_second_unit_of_one_fmu(fault_unit, tmp_path):
    """Two units of one FMU (f, g) and the integrator, each in its own worker: the exchange is made by the workers
    (UnitsExchange: g waits on f's progress word for f.y), one exchange frame per unit per macro step, bit-identical
    to in process (g.y = 9 * 2 t) at the default step and at twice it."""
    ref_path = chain_scenario(tmp_path / "ref.toml", fault_unit, "none", isolate=False)
    iso_path = chain_scenario(tmp_path / "iso.toml", fault_unit, "none")
    for step in (0.1, 0.2):
        ref = cosim.simulate(str(ref_path), progress=False, step=step)
        assert_same(ref, cosim.simulate(str(iso_path), progress=False, step=step))
        np.testing.assert_allclose(ref["g.y"], 9.0 * 2.0 * ref.index.values, atol=1e-12)
    with Execution(load(str(iso_path))) as ex:
        ex.initialize()
        assert type(ex.wiring._worker).__name__ == "UnitsExchange"
        g = ex.units["g"]
        frames, steps = g.frames, g.fmi_calls["doStep"]
        ex.run()
        # the discard retry saves every state each step (cintegrator may discard): that frame, then the exchange's
        assert (g.frames - frames) / (g.fmi_calls["doStep"] - steps) == 2.0
    assert live_workers() == []


@pytest.mark.parametrize("mode,cause", [("raise", "RuntimeError"), ("segfault", "worker process ended by SIGSEGV"),
                                        ("hang", "no reply within 1 s (worker killed)")])
def test_a_fault_while_another_worker_waits_for_its_outputs_fails_as_in_process(mode, cause, fault_unit, tmp_path):
    """f's step fails (raise), crashes (segfault) or hangs at 0.5 s while g's worker waits for f.y in the same
    exchange: the failure names f, fmi2DoStep and 0.5 s (not g, which waited), keeps the 6 rows of in process
    (the same message for "raise"), and no worker is left (g's part stopped by the abort word and freed)."""
    ref = None
    if mode == "raise":
        with pytest.raises(SimulationError) as info:
            cosim.simulate(str(chain_scenario(tmp_path / "ref.toml", fault_unit, mode, isolate=False)),
                           progress=False)
        ref = info.value
    start = time.monotonic()
    with pytest.raises(SimulationError) as info:
        cosim.simulate(str(chain_scenario(tmp_path / "iso.toml", fault_unit, mode)), progress=False, call_timeout=1)
    assert time.monotonic() - start < 30
    assert str(info.value).startswith("unit 'f' failed at t=0.5 s: fmi2DoStep")
    assert cause in str(info.value)
    assert len(info.value.partial) == 6
    if ref is not None:
        assert str(ref) == str(info.value)
        assert_same(ref.partial, info.value.partial)
    else:
        failure = info.value.__cause__
        assert isinstance(failure, WorkerFailure)
        assert (failure.unit, failure.time, failure.call) == ("f", 0.5, "fmi2DoStep")
    assert live_workers() == []


def test_an_exchange_made_by_workers_per_unit_fails_as_in_process_naming_the_unit_that_failed(cf):
    """The two integrators of the shared-worker test above, each in its own worker: the refused set (b.x is an
    output) names b and fmi2SetReal with the in-process message; b has no get in that exchange, so its set is
    made by the master after the parts and raised by b's next call (here its step, which is then not made), and
    the values moved are the in-process ones bit for bit."""
    seen = []
    for mode in ("in process", "per unit"):
        if mode == "per unit":
            a, b = IsolatedUnit(cf["cintegrator"], "a"), IsolatedUnit(cf["cintegrator"], "b")
        else:
            a, b = Unit(cf["cintegrator"], "a"), Unit(cf["cintegrator"], "b")
        good, bad = _stepped_pair(a, b)
        if mode == "per unit":
            assert type(good._worker).__name__ == "UnitsExchange"
        good.exchange(0.125)
        with pytest.raises(FmuError) as info:
            bad.exchange(0.125)
            b.do_step(0.125, 0.125)
        b.do_step(0.125, 0.125)  # x = 0.25 + 0.125 * (3 * 0.25 + 0.5)
        seen.append((good.values.tolist(), str(info.value), info.value.unit, info.value.call, b.block(["x"]).get()[0]))
        for unit in (a, b):
            unit.terminate()
            unit.free()
    assert seen[0] == seen[1]
    assert seen[0][2:] == ("b", "fmi2SetReal", 0.25 + 0.125 * (3 * 0.25 + 0.5))


def test_two_exchanges_of_workers_per_unit_over_the_same_units_alternate_without_a_stall(cf):
    """Two wirings over the same two isolated integrators, both made by the workers: a worker sleeps between frames
    on the bell of the last exchange it made a part of, so each exchange rings every bell of its units (else a
    switch would wait for the worker's 1 s safeguard); the values are the in-process ones bit for bit."""
    from cosim.run.coupling.wiring import Link, Wiring
    seen = []
    for isolated in (False, True):
        a, b = ((IsolatedUnit(cf["cintegrator"], n) if isolated else Unit(cf["cintegrator"], n)) for n in "ab")
        for unit in (a, b):
            unit.setup(0.0)
            unit.set_value("u", 2.0)
            unit.enter_initialization()
            unit.exit_initialization()
        one = Wiring({"a": a, "b": b}, [Link(("a", "x"), ("b", "u"), gain=3.0)], [("b", "x")])
        two = Wiring({"a": a, "b": b}, [Link(("b", "x"), ("a", "u"), gain=0.5)], [("a", "x")])
        if isolated:
            assert {type(w._worker).__name__ for w in (one, two)} == {"UnitsExchange"}
        start, values = time.monotonic(), []
        for k in range(10):
            for unit in (a, b):
                unit.do_step(0.125 * k, 0.125)
            for wiring in (one, two):
                wiring.exchange(0.125 * (k + 1))
                values.append(wiring.values.tolist())
        seen.append(values)
        assert time.monotonic() - start < 5.0
        for unit in (a, b):
            unit.terminate()
            unit.free()
    assert seen[0] == seen[1]


def _stepped_pair(a, b):
    """Units a and b (integrators, u = 2) initialized and stepped to 0.125 s; a good wiring (a.x -> b.u, gain 3,
    offset 0.5, b.x recorded) and a bad one (a.x -> b.x, an output set) over them."""
    from cosim.run.coupling.wiring import Link, Wiring

    for unit in (a, b):
        unit.setup(0.0)
        unit.set_value("u", 2.0)
        unit.enter_initialization()
        unit.exit_initialization()
        unit.do_step(0.0, 0.125)
    good = Wiring({"a": a, "b": b}, [Link(("a", "x"), ("b", "u"), gain=3.0, offset=0.5)], [("b", "x")])
    bad = Wiring({"a": a, "b": b}, [Link(("a", "x"), ("b", "x"))], [])
    return good, bad


def frame_loop_mapped(unit) -> bool:
    """The frame loop's library is loaded in ``unit``'s worker (it serves the exchange frames in C)."""
    return "_frameloop" in Path(f"/proc/{unit.pid}/maps").read_text()


@pytest.mark.parametrize("runtime", ["native", "python"])
@pytest.mark.parametrize("loop", ["1", "0"])
def test_native_workers_frame_loop_gives_the_python_loops_results(loop, runtime, native_fmus, monkeypatch):
    """The quarter car's units (native, and pythonfmu builds: h/iso8), each in its own worker: their workers serve
    the exchange frames in C (the frame loop's library is mapped in all five) or, with COSIM_FRAMELOOP=0, in Python;
    both give the in-process results bit for bit, at the default step and at twice it, one frame per unit per macro
    step either way."""
    ref = {h: cosim.simulate("quarter-car", runtime=runtime, stop_time=0.02, step=h, progress=False)
           for h in (1e-4, 2e-4)}
    monkeypatch.setenv("COSIM_FRAMELOOP", loop)
    for h, expected in ref.items():
        with Execution(load("quarter-car"), stop_time=0.02, step=h, runtime=runtime, isolate=True) as ex:
            ex.initialize()
            frames = sum(u.frames for u in ex.units.values())
            ex.run()
            assert [frame_loop_mapped(u) for u in ex.units.values()] == [loop == "1"] * 5
            assert 5.0 <= (sum(u.frames for u in ex.units.values()) - frames) / round(0.02 / h) < 6.0  # start-up
            assert_same(expected, ex.result())


@pytest.mark.parametrize("loop", ["1", "0"])
def test_native_frame_loop_failures_give_the_in_process_messages(loop, cf, native_fmus, monkeypatch):
    """Failures inside frames the C frame loop runs: a native mass (SignalMass, its step deferred into the exchange
    frame) whose force input the exchange set to inf fails its fmi2DoStep (state not finite), and a native gain
    (BenchGain, y = k u) whose set of u and y before its get of y in its part is refused (y is an output). Each
    error is the in-process one (message, unit, call, time); the values moved before are the in-process ones,
    and the workers serve on (terminate, free). A worker serves its frames in C from the one after its first part
    (m's step travels with its second exchange frame; g makes a good exchange first). COSIM_FRAMELOOP=0: the same
    through the Python loop."""
    from cosim.run.coupling.wiring import Link, Wiring

    monkeypatch.setenv("COSIM_FRAMELOOP", loop)
    seen = []
    for isolated in (False, True):
        make = IsolatedUnit if isolated else Unit
        a, m = make(cf["cintegrator"], "a"), make(native_fmus["SignalMass"], "m")
        g = make(native_fmus["BenchGain"], "g")
        for unit in (a, m, g):
            unit.setup(0.0)
            if unit is a:
                unit.set_value("u", 2.0)
            unit.enter_initialization()
            unit.exit_initialization()
        for unit in (a, m, g):
            unit.do_step(0.0, 0.125)
        push = Wiring({"a": a, "m": m}, [Link(("a", "x"), ("m", "f"), gain=float("inf"))], [("m", "x")])
        good = Wiring({"a": a, "g": g}, [Link(("a", "x"), ("g", "u"), gain=3.0)], [("g", "y")])
        refuse = Wiring({"a": a, "g": g}, [Link(("a", "x"), ("g", "u")), Link(("a", "x"), ("g", "y"))], [("g", "y")])
        if isolated:
            assert {type(w._worker).__name__ for w in (push, good, refuse)} == {"UnitsExchange"}
            assert refuse._worker.trailing == []  # g's refused set is in its part, before its get of y
        push.exchange(0.125)  # m.f = inf, set by the master after the parts, travels with m's next frame
        values = push.values.tolist()
        with pytest.raises(FmuError) as stepped:
            m.do_step(0.125, 0.125)  # in process it fails here; isolated the step travels with the next exchange
            push.exchange(0.25)
        if isolated:
            assert frame_loop_mapped(m) == (loop == "1")
        good.exchange(0.125)  # g's first part (in Python); its worker serves the next frames in C
        values.append(good.values.tolist())
        with pytest.raises(FmuError) as refused:
            refuse.exchange(0.125)
        if isolated:
            assert frame_loop_mapped(g) == (loop == "1")
        seen.append([values] + [(str(e.value), e.value.unit, e.value.call, e.value.time) for e in (stepped, refused)])
        for unit in (a, m, g):
            unit.terminate()
            unit.free()
    assert seen[0] == seen[1]
    assert seen[0][1][1:3] == ("m", "fmi2DoStep") and "state" in seen[0][1][0]
    assert seen[0][2][1:3] == ("g", "fmi2SetReal") and "y is an output" in seen[0][2][0]


def test_the_frame_loops_boundary_matches_gcc_and_the_protocol(tmp_path):
    """The ctypes Structures cosim.run.cabi reads from _frameloop.h have gcc's layout (every field's offset and size,
    every struct's size), and the header's protocol constants are cosim.fmi.isolation.protocol's."""
    from cosim.fmi.isolation import frameloop, protocol

    abi = frameloop.ABI
    lines = ["#include <stdio.h>", "#include <stddef.h>", '#include "_frameloop.h"', "int main(void) {"]
    for name, st in abi.structs.items():
        lines.append(f'    printf("{name} - %zu 0\\n", sizeof({name}));')
        lines += [f'    printf("{name} {f} %zu %zu\\n", offsetof({name}, {f}), sizeof((({name} *)0)->{f}));'
                  for f, _ in st._fields_]
    (tmp_path / "abi.c").write_text("\n".join(lines + ["    return 0;", "}"]))
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-I", str(frameloop.HEADER.parent), "-o",
                    str(tmp_path / "abi"), str(tmp_path / "abi.c")], check=True)
    out = subprocess.run([str(tmp_path / "abi")], capture_output=True, text=True, check=True).stdout.split()
    rows = [out[i:i + 4] for i in range(0, len(out), 4)]
    got = [(n, f, ctypes.sizeof(abi.structs[n]) if f == "-" else getattr(abi.structs[n], f).offset,
            0 if f == "-" else getattr(abi.structs[n], f).size) for n, f, _a, _b in rows]
    assert got == [(n, f, int(a), int(b)) for n, f, a, b in rows]
    assert len(rows) == sum(len(s._fields_) + 1 for s in abi.structs.values()) == 5 + 5 + 6 + 11 + 7 + 31
    for key in ("OP_BATCH", "REC_SET", "REC_GET", "REC_STEP", "REC_CHECK", "REC_EXCHANGE", "REC_JOIN", "REC_PART",
                "REC_WAIT", "REPLY_OK", "COUNTER_WORD", "ABORT_WORD", "DUMMY_WORD"):
        assert abi.constants[f"FL_{key}"] == getattr(protocol, key), key
