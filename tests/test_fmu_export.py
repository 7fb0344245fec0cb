"""The built FMUs outside cosim: validation, fmpy alone, a fresh process without cosim, libcosimpy,
and a non-Python C host with libpython preloaded; all FMUs side by side in one host process."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest
from hosts.c_host import compile_host, host_env, rows, run_host  # tests/hosts (pytest puts tests/ on the path)
from omsim import omsimulator, python_fmu_env, run

from cosim.build import build_units
from cosim.cli import main
from cosim.fmi.unit import ModelInfo

ROOT = Path(__file__).resolve().parents[1]


def _run_py(code: str, env: dict | None = None, args: tuple = ()) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120,
                          env=env)


def test_every_built_fmu_passes_cosim_validate(built_fmus, capsys):
    assert main(["validate", *map(str, built_fmus.values())]) == 0
    out = capsys.readouterr().out
    assert out.count(": ok") == len(built_fmus)


def test_units_declared_in_model_description(built_fmus):
    for path in built_fmus.values():
        info = ModelInfo.read(path)
        assert info.can_get_set_state, path.name
        for v in info.variables.values():
            if v.type == "Real":
                assert v.unit, f"{path.name}: {v.name} has no unit"
                assert v.description.endswith(f"[{v.unit}]"), f"{path.name}: {v.name} description lacks unit"


SIMULATE = textwrap.dedent("""
    import json, os, sys
    import fmpy
    for repeat in range(2):  # instantiate, free, instantiate again in one process
        r = fmpy.simulate_fmu(sys.argv[1], stop_time=0.5, output_interval=0.1)
    print(json.dumps({n: float(r[n][-1]) for n in r.dtype.names}), flush=True)
""")


def test_quarter_car_fmus_run_with_fmpy_simulate_fmu(built_fmus):
    """fmpy.simulate_fmu alone, each FMU twice in a fresh process that exits normally: repeated
    instantiation crashed before the units compensated pythonfmu 0.7's reference-count bug
    (cosim_units.wrapper_lifetime)."""
    out = {}
    for name, path in built_fmus.items():
        if name.startswith("QuarterCar"):
            res = _run_py(SIMULATE, args=(str(path),))
            assert res.returncode == 0, f"{name}: {res.stderr}"
            out[name] = json.loads(res.stdout)
    assert len(out) == 5
    assert out["QuarterCarRoad"]["x"] == pytest.approx(0.01 * math.sin(2 * math.pi * 2.0 * 0.5), abs=1e-15)
    # no force on the sprung mass: free fall from rest, exact
    assert out["QuarterCarSprung"]["x"] == pytest.approx(-0.5 * 9.81 * 0.5**2, rel=1e-14)


def test_fmu_runs_where_cosim_is_not_installed(built_fmus, tmp_path):
    """Fresh process whose sys.path has only the stdlib and fmpy's and numpy's folders."""
    site = Path(sysconfig.get_paths()["purelib"])
    allowed = tmp_path / "site"
    allowed.mkdir()
    for pkg in ("fmpy", "numpy", "numpy.libs", "attr", "attrs", "lxml"):
        if (site / pkg).exists():
            (allowed / pkg).symlink_to(site / pkg)
    code = textwrap.dedent(f"""
        import sys
        sys.path = [p for p in sys.path if 'site-packages' not in p] + [{str(allowed)!r}]
        for name in ('cosim', 'cosim_units'):
            try:
                __import__(name)
            except ImportError:
                pass
            else:
                raise SystemExit(name + ' importable: test is void')
        import fmpy
        r = fmpy.simulate_fmu({str(built_fmus['QuarterCarSprung'])!r}, stop_time=1.0, output_interval=0.5,
                              start_values={{'f_bottom': 0.694 * 9.81 + 0.694}})
        print(r['x'][-1], r['v'][-1])
    """)
    res = subprocess.run([sys.executable, "-I", "-S", "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr + res.stdout
    x, v = map(float, res.stdout.split())
    assert x == pytest.approx(0.5, rel=1e-12)  # a = 1 m/s^2: x = t^2 / 2, v = t
    assert v == pytest.approx(1.0, rel=1e-12)


VALGRIND_HOST = textwrap.dedent("""
    import sys
    import fmpy
    from cosim.fmi.unit import Unit
    fmpy.simulate_fmu(sys.argv[1], stop_time=0.1, output_interval=0.05)  # fmpy alone
    u = Unit(sys.argv[1], "viacosim")  # and through cosim's own FMI layer
    u.setup(0.0); u.enter_initialization(); u.exit_initialization(); u.do_step(0.0, 0.05); u.free()
    print("done")
""")


@pytest.mark.long  # 90-105 s under valgrind: make test-long
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_no_invalid_memory_access_at_process_exit(built_fmus):
    """Regression: pythonfmu 0.7's library destructor released its freed interpreter guard again at exit
    (use after free; glibc aborted with 'corrupted double-linked list' about once in a few hundred runs,
    valgrind reports it every run). cosim_units.wrapper_lifetime resets the guard first. Valgrind must
    find no invalid access in any FMU library, and the process must exit 0."""
    env = {**os.environ, "PYTHONMALLOC": "malloc"}
    res = subprocess.run(["valgrind", "--error-exitcode=99", "--num-callers=20", sys.executable, "-c",
                          VALGRIND_HOST, str(built_fmus["QuarterCarSprung"])],
                         capture_output=True, text=True, timeout=600, env=env)
    assert "done" in res.stdout, res.stderr[-3000:]
    blocks = re.split(r"^==\d+== *$", res.stderr, flags=re.M)  # valgrind separates reports by empty lines
    in_fmu = [b for b in blocks if re.search(r"== (Invalid|Mismatched)", b) and "binaries/linux64" in b]
    assert not in_fmu, "\n".join(in_fmu)[:3000]
    assert "finalizePythonInterpreter" not in res.stderr


LIBCOSIM = textwrap.dedent("""
    import sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    ex = CosimExecution.from_step_size(step_size=int(1e-3 * 1e9))
    road = ex.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="road"))
    mass = ex.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[2], instance_name="mass"))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ex.simulate_until(target_time=int(0.25 * 1e9))
    r = obs.last_real_values(slave_index=road, variable_references=[int(sys.argv[3])])
    m = obs.last_real_values(slave_index=mass, variable_references=[int(sys.argv[4])])
    print("RESULT", r[0], m[0])
""")


def test_fmus_run_in_libcosimpy(built_fmus):
    road, mass = built_fmus["QuarterCarRoad"], built_fmus["QuarterCarSprung"]
    vr_road = ModelInfo.read(road).variables["x"].vr
    vr_mass = ModelInfo.read(mass).variables["x"].vr
    res = _run_py(LIBCOSIM, args=(str(road), str(mass), str(vr_road), str(vr_mass)))
    assert res.returncode == 0, res.stderr
    line = next(ln for ln in res.stdout.splitlines() if ln.startswith("RESULT"))  # libcosim logs to stdout
    x_road, x_mass = map(float, line.split()[1:])
    assert x_road == pytest.approx(0.01 * math.sin(2 * math.pi * 2.0 * 0.25), abs=1e-14)
    assert x_mass == pytest.approx(-0.5 * 9.81 * 0.25**2, rel=1e-12)


A_ROAD, F_ROAD, G = 0.01, 2.0, 9.81  # quarter-car road amplitude (m) and frequency (Hz), gravity (m/s^2)


def _road(t: float) -> float:
    """Road displacement x_r = A sin(2 pi f t) (m), eq. (4) (Zhu & Liang)."""
    return A_ROAD * math.sin(2 * math.pi * F_ROAD * t)


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc to compile tests/hosts/fmi_host.c")
    return compile_host(tmp_path_factory.mktemp("host"))


def test_fmu_runs_in_a_c_host_with_libpython_preloaded(built_fmus, c_host, tmp_path):
    """The README's recipe for non-Python tools: LD_PRELOAD=libpython, PYTHONPATH with numpy."""
    res = run_host(c_host, [(built_fmus["QuarterCarRoad"], "x")], tmp_path, 10, 0.01)
    assert res.returncode == 0, res.stderr
    out = rows(res.stdout)
    assert len(out) == 10
    for t, x in out:
        assert x == pytest.approx(_road(t), abs=1e-15)


QUARTER_CAR = [("QuarterCarRoad", "x"), ("QuarterCarSprung", "x"), ("QuarterCarSuspension", "force"),
               ("QuarterCarTire", "force"), ("QuarterCarUnsprung", "x")]
OTHERS = [("TsRoad", "front_z"), ("HingeMassA", "hinge.x"), ("SignalMass", "x")]


def _check_quarter_car_columns(out: list[tuple[float, ...]]) -> None:
    """Columns t, road x, sprung x, suspension force, tire force, unsprung x of unconnected quarter-car FMUs:
    road exact, masses in free fall from rest (x = -g t^2 / 2), elements at rest (force 0)."""
    for t, road, sprung, susp, tire, unsprung, *rest in out:
        assert road == pytest.approx(_road(t), abs=1e-15)
        assert sprung == pytest.approx(-0.5 * G * t * t, rel=1e-12)
        assert unsprung == pytest.approx(-0.5 * G * t * t, rel=1e-12)
        assert susp == 0.0 and tire == 0.0
        assert all(math.isfinite(y) for y in rest)


def _fmu_list(built_fmus, names):
    missing = [n for n, _ in names if n not in built_fmus]
    assert not missing, missing
    return [(built_fmus[n], var) for n, var in names]


@pytest.mark.parametrize("reverse", [False, True], ids=["load-order", "reverse-order"])
def test_several_fmus_at_once_in_the_c_host(built_fmus, c_host, tmp_path, reverse):
    """Eight pythonfmu FMUs of four systems held at once by one C host, instantiated in load order or the
    reverse (the library that starts Python is then the first or the last loaded); exit status 0 (the
    former exit hook aborted 10 runs in 10 with 'corrupted double-linked list' here)."""
    res = run_host(c_host, _fmu_list(built_fmus, QUARTER_CAR + OTHERS), tmp_path, 20, 0.005, reverse=reverse)
    assert res.returncode == 0, res.stderr[-3000:]
    out = rows(res.stdout)
    assert len(out) == 20 and len(out[0]) == 9
    _check_quarter_car_columns(out)


@pytest.mark.long
def test_c_host_with_several_fmus_twenty_runs_no_crash(built_fmus, c_host, tmp_path):
    """20 runs of the C host holding eight pythonfmu FMUs (alternately instantiated in load order and the
    reverse): 0 crashes, every exit status 0, the same numbers each run."""
    fmus = _fmu_list(built_fmus, QUARTER_CAR + OTHERS)
    codes, outputs = [], []
    for k in range(20):
        res = run_host(c_host, fmus, tmp_path, 10, 0.01, reverse=bool(k % 2))
        codes.append(res.returncode)
        outputs.append(res.stdout)
    assert codes == [0] * 20, codes
    assert len(set(outputs)) == 1
    _check_quarter_car_columns(rows(outputs[0]))


@pytest.mark.long
@pytest.mark.skipif(shutil.which("valgrind") is None,
                    reason="valgrind not installed (apt-get install -y valgrind)")
def test_c_host_with_two_fmus_no_invalid_memory_access(built_fmus, c_host, tmp_path):
    """valgrind on the C host holding two pythonfmu FMUs to its exit: no invalid read, write or free.
    (The former exit hook: one invalid read in the second library's finalizePythonInterpreter, called from
    the atexit hook during the first library's Py_Finalize, after the second's static destructor.)
    Python's own uninitialised-value reports under valgrind are not memory access errors and are ignored."""
    env = {**host_env(), "PYTHONMALLOC": "malloc"}
    fmus = _fmu_list(built_fmus, QUARTER_CAR[:2])
    res = run_host(c_host, fmus, tmp_path, 5, 0.01, prefix=("valgrind", "--num-callers=30"), env=env, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    out = rows(res.stdout)
    assert len(out) == 5
    for t, road, sprung in out:
        assert road == pytest.approx(_road(t), abs=1e-15)
        assert sprung == pytest.approx(-0.5 * G * t * t, rel=1e-12)
    bad = re.findall(r"== (Invalid (?:read|write|free)|Mismatched free)", res.stderr)
    assert not bad, res.stderr[-6000:]
    assert "ERROR SUMMARY" in res.stderr  # valgrind ran to the end


SIDE_BY_SIDE_FMPY = textwrap.dedent("""
    import json, sys
    import fmpy
    fmus = sys.argv[1:]
    out = []
    for path in fmus + fmus[::-1]:  # build order, then the reverse: each FMU twice, from a new unpack folder
        r = fmpy.simulate_fmu(path, stop_time=0.02, output_interval=0.01)
        out.append([path, {n: float(r[n][-1]) for n in r.dtype.names}])
    packages = sorted(n for n in sys.modules if n.startswith("cosim_units") and "." not in n)
    print("RESULT", json.dumps({"runs": out, "packages": packages}))
""")


def _result(stdout: str):
    return json.loads(next(ln for ln in stdout.splitlines() if ln.startswith("RESULT"))[len("RESULT "):])


def _check_both_passes(result: dict, built_fmus: dict[str, Path], t_end: float) -> None:
    """Each FMU's values in the reverse pass equal those of the build-order pass (the reverse pass re-runs
    every FMU from a new unpack folder after the others); quarter-car road and sprung mass analytic."""
    runs = result["runs"]
    n = len(built_fmus)
    assert len(runs) == 2 * n
    forward, backward = runs[:n], runs[n:][::-1]
    for (p1, v1), (p2, v2) in zip(forward, backward):
        assert p1 == p2 and v1 == v2, Path(p1).stem
    values = {Path(p).stem: v for p, v in forward}
    assert values["QuarterCarRoad"]["x"] == pytest.approx(_road(t_end), abs=1e-15)
    assert values["QuarterCarSprung"]["x"] == pytest.approx(-0.5 * G * t_end**2, rel=1e-12)


def test_all_fmus_one_after_another_in_one_fmpy_process(built_fmus):
    """Every pythonfmu FMU of `cosim build`, simulated by fmpy one after another in one process, in build
    order and then in the reverse (before: 6 of 42 ran; the rest failed with "No module named
    'cosim_units.mechanics'" from the first FMU's removed folder). All share one support package,
    cosim_units_<hash>, and no FMU imports a plain cosim_units."""
    res = _run_py(SIDE_BY_SIDE_FMPY, args=tuple(str(p) for p in built_fmus.values()))
    assert res.returncode == 0, res.stderr[-3000:]
    result = _result(res.stdout)
    _check_both_passes(result, built_fmus, 0.02)
    assert len(result["packages"]) == 1 and re.fullmatch(r"cosim_units_[0-9a-f]{12}", result["packages"][0])


SIDE_BY_SIDE_LIBCOSIM = textwrap.dedent("""
    import json, sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.ERROR)
    fmus = sys.argv[1:]
    out = []
    for path in fmus + fmus[::-1]:
        ex = CosimExecution.from_step_size(step_size=int(0.005 * 1e9))
        idx = ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name="u"))
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        assert ex.simulate_until(target_time=int(0.02 * 1e9)), path
        real = [v for v in ex.slave_variables(idx) if v.type == 0]
        vals = obs.last_real_values(slave_index=idx, variable_references=[v.reference for v in real])
        out.append([path, {v.name.decode(): float(x) for v, x in zip(real, vals)}])
        del ex
    print("RESULT", json.dumps({"runs": out}))
""")


@pytest.mark.long
def test_all_fmus_one_after_another_in_libcosim(built_fmus):
    """The same in libcosim (libcosimpy): one execution per FMU, build order then the reverse, in one
    process (before: "No module named 'cosim_units.hanging'", then a segfault)."""
    res = _run_py(SIDE_BY_SIDE_LIBCOSIM, args=tuple(str(p) for p in built_fmus.values()))
    assert res.returncode == 0, res.stderr[-3000:]
    _check_both_passes(_result(res.stdout), built_fmus, 0.02)


def test_one_fmu_per_system_one_after_another_in_libcosim(built_fmus):
    """Default-suite companion of the test above: one FMU of each system (8), both orders."""
    firsts: dict[str, Path] = {}
    for name, path in built_fmus.items():
        firsts.setdefault(re.match(r"[A-Z][a-z]+", name).group(), path)
    chosen = {n: p for n, p in built_fmus.items() if p in firsts.values() or n in ("QuarterCarSprung",)}
    res = _run_py(SIDE_BY_SIDE_LIBCOSIM, args=tuple(str(p) for p in chosen.values()))
    assert res.returncode == 0, res.stderr[-3000:]
    _check_both_passes(_result(res.stdout), chosen, 0.02)


OFFSET = 0.25  # m, the constant by which the second build's support code differs


BROKEN = "COSIM_TEST_BROKEN_SCRIPT"  # set: the third build's script raises on import (not at build time)


@pytest.fixture(scope="module")
def two_builds(tmp_path_factory) -> tuple[Path, Path, Path]:
    """QuarterCarRoad built from one script: from models' support code, from a copy whose road adds the
    constant OFFSET to the sine displacement, and (third) with a script that raises on import when $BROKEN
    is set."""
    root = tmp_path_factory.mktemp("twobuilds")
    out = []
    for label, offset in (("a", None), ("b", OFFSET), ("c", None)):
        models = root / label / "models"
        (models / "quarter_car").mkdir(parents=True)
        shutil.copy(ROOT / "models" / "quarter_car" / "qc_road.py", models / "quarter_car")
        if label == "c":
            with open(models / "quarter_car" / "qc_road.py", "a") as fh:
                fh.write(f"\nimport os\nif os.environ.get({BROKEN!r}):\n    raise RuntimeError('broken on purpose')\n")
        shutil.copytree(ROOT / "models" / "cosim_units", models / "cosim_units",
                        ignore=shutil.ignore_patterns("__pycache__"))
        if offset is not None:
            mech = models / "cosim_units" / "mechanics.py"
            old = "sine_x, sine_v = a * m.sin(w * t), "
            text = mech.read_text()
            assert text.count(old) == 1
            mech.write_text(text.replace(old, f"sine_x, sine_v = a * m.sin(w * t) + {offset!r}, "))
        out.append(build_units([models / "quarter_car" / "qc_road.py"], root / label / "fmus")[0])
    return out[0], out[1], out[2]


TWO_AT_ONCE = textwrap.dedent("""
    import json, shutil, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    units = []
    for path in sys.argv[1:]:  # both instantiated, then stepped side by side
        md = read_model_description(path)
        u = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="u%d" % len(units))
        u.instantiate(); u.setupExperiment(startTime=0.0); u.enterInitializationMode(); u.exitInitializationMode()
        vr = next(v.valueReference for v in md.modelVariables if v.name == "x")
        units.append((u, vr))
    rows, t, h = [], 0.0, 0.01
    for k in range(5):
        for u, _ in units:
            u.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        rows.append([t] + [u.getReal([vr])[0] for u, vr in units])
    for u, _ in units:
        u.terminate(); u.freeInstance()
    print("RESULT", json.dumps(rows))
""")


def test_two_builds_with_different_support_code_in_one_process(two_builds):
    """Two builds of QuarterCarRoad whose support code differs by a constant, in one fmpy process: held at
    once, and one after another (each twice), each gives its own answer (before, the second ran the first
    build's support code)."""
    a, b = map(str, two_builds[:2])
    res = _run_py(TWO_AT_ONCE, args=(a, b))
    assert res.returncode == 0, res.stderr[-3000:]
    for t, xa, xb in _result(res.stdout):
        assert xa == pytest.approx(_road(t), abs=1e-15)
        assert xb == pytest.approx(_road(t) + OFFSET, abs=1e-15)
    code = SIMULATE.replace("for repeat in range(2):", "for path in sys.argv[1:]:").replace("sys.argv[1]", "path")
    code = code.replace("print(json.dumps({n: float(r[n][-1]) for n in r.dtype.names}), flush=True)",
                        "    print(float(r['x'][-1]), flush=True)")
    res = _run_py(code, args=(a, b, a, b))
    assert res.returncode == 0, res.stderr[-3000:]
    xs = list(map(float, res.stdout.split()))
    assert xs[0] == xs[2] == pytest.approx(_road(0.5), abs=1e-15)
    assert xs[1] == xs[3] == pytest.approx(_road(0.5) + OFFSET, abs=1e-15)


def test_two_builds_with_different_support_code_in_the_c_host(two_builds, c_host, tmp_path):
    """The same two builds held at once by the C host (two libraries of one model identifier)."""
    res = run_host(c_host, [(two_builds[0], "x"), (two_builds[1], "x")], tmp_path, 5, 0.01)
    assert res.returncode == 0, res.stderr[-3000:]
    for t, xa, xb in rows(res.stdout):
        assert xa == pytest.approx(_road(t), abs=1e-15)
        assert xb == pytest.approx(_road(t) + OFFSET, abs=1e-15)


FAIL_THEN_RUN = textwrap.dedent("""
    import sys
    import fmpy
    try:
        fmpy.simulate_fmu(sys.argv[1], stop_time=0.02, output_interval=0.01)
    except Exception as exc:
        print("FAILED", exc, flush=True)
    held = len(sys.modules["_cosim_wrapper_lifetime"].libraries)  # wrapper libraries whose guard is handled
    r = fmpy.simulate_fmu(sys.argv[2], stop_time=0.5, output_interval=0.1)
    print("HELD", held, len(sys.modules["_cosim_wrapper_lifetime"].libraries), flush=True)
    print("RESULT", float(r["x"][-1]), flush=True)
""")


def test_a_failed_instantiation_does_not_crash_the_host_at_exit(two_builds, c_host, tmp_path):
    """An FMU whose script raises on import fails to instantiate (before the unit's __init__ runs): its
    wrapper's guard is still handled (by the script's first line), so the host exits normally. fmpy: the
    failure, then another FMU runs, exit 0; C host: the failure, exit status 1 (its own), no SIGABRT."""
    good, _, broken = map(str, two_builds)
    res = _run_py(FAIL_THEN_RUN, env={**os.environ, BROKEN: "1"}, args=(broken, good))
    assert res.returncode == 0, res.stderr[-3000:]
    assert "FAILED" in res.stdout
    assert "HELD 1 2" in res.stdout  # the failed FMU's library is handled, then the good one's
    assert float(res.stdout.split("RESULT")[1]) == pytest.approx(_road(0.5), abs=1e-15)
    for k, fmus in enumerate(([two_builds[2], two_builds[0]], [two_builds[0], two_builds[2]])):
        res = run_host(c_host, [(f, "x") for f in fmus], tmp_path / str(k), 5, 0.01, env={**host_env(), BROKEN: "1"})
        assert res.returncode == 1, res.stderr[-3000:]
        assert f"fmu{k}: instantiate failed" in res.stderr


QC_CONNECTIONS = [("road.x", "tire.x_bottom"), ("road.v", "tire.v_bottom"), ("unsprung.x", "tire.x_top"),
                  ("unsprung.v", "tire.v_top"), ("tire.f_top", "unsprung.f_bottom"),
                  ("unsprung.x", "suspension.x_bottom"), ("unsprung.v", "suspension.v_bottom"),
                  ("suspension.f_bottom", "unsprung.f_top"), ("sprung.x", "suspension.x_top"),
                  ("sprung.v", "suspension.v_top"), ("suspension.f_top", "sprung.f_bottom")]


def _omsimulator_quarter_car_ssp(tool: Path, built_fmus, folder: Path) -> Path:
    """The quarter car's five pythonfmu FMUs and eleven connections as an SSP written by OMSimulator itself
    (its Lua API: oms_export), so that the exit test does not depend on how OMSimulator reads cosim's SSDs
    (issue 22 section 2)."""
    parts = {"road": "QuarterCarRoad", "tire": "QuarterCarTire", "unsprung": "QuarterCarUnsprung",
             "suspension": "QuarterCarSuspension", "sprung": "QuarterCarSprung"}
    lines = ['oms_setTempDirectory("./oms_tmp/")', 'oms_newModel("quarter_car")',
             'oms_addSystem("quarter_car.root", oms_system_wc)']
    lines += [f'oms_addSubModel("quarter_car.root.{n}", "{built_fmus[m]}")' for n, m in parts.items()]
    lines += [f'oms_addConnection("quarter_car.root.{a}", "quarter_car.root.{b}")' for a, b in QC_CONNECTIONS]
    lines += ['oms_export("quarter_car", "quarter_car.ssp")', 'oms_delete("quarter_car")']
    (folder / "export.lua").write_text("\n".join(lines) + "\n")
    res = run(tool, ["export.lua"], folder, env=python_fmu_env())
    assert res.returncode == 0 and (folder / "quarter_car.ssp").is_file(), res.stdout[-2000:] + res.stderr[-2000:]
    return folder / "quarter_car.ssp"


@pytest.mark.long
def test_quarter_car_ssp_of_pythonfmu_fmus_ten_runs_in_omsimulator(built_fmus, tmp_path):
    """OMSimulator's command-line tool (a C++ host: the first wrapper starts Python) on a quarter-car SSP of
    five pythonfmu FMUs, 10 runs: 0 crashes, exit status 0 (the former exit hook: 9 aborts in 10), and the
    road displacement in its result file exact (1e-12 m, its CSV prints 12 digits)."""
    tool = omsimulator()
    ssp = _omsimulator_quarter_car_ssp(tool, built_fmus, tmp_path)
    codes, last = [], None
    for k in range(10):
        result = tmp_path / f"r{k}.csv"
        res = run(tool, [ssp.name, f"--resultFile={result.name}", "--stepSize=0.001", "--stopTime=0.1"],
                  tmp_path, env=python_fmu_env())
        codes.append(res.returncode)
        if res.returncode == 0:
            last = result
    assert codes == [0] * 10, codes
    header, *lines = last.read_text().splitlines()
    names = [h.strip().strip('"') for h in header.split(",")]
    values = [float(x) for x in lines[-1].split(",")]
    row = dict(zip(names, values))
    assert row["time"] == pytest.approx(0.1, abs=1e-9)
    assert row["quarter_car.root.road.x"] == pytest.approx(_road(row["time"]), abs=1e-12)
    assert all(math.isfinite(v) for v in values)


def test_bundle_renames_every_cosim_units_name_and_keeps_line_numbers():
    """cosim.build.bundle: NAME tokens renamed (imports and their uses), strings and comments not, the prelude on the
    docstring's (or __future__ import's) line, so every statement keeps its line number and column."""
    from cosim.build.bundle import add_prelude, rename_imports

    src = ('"""Doc about cosim_units."""\nfrom __future__ import annotations  # cosim_units\n'
           "import cosim_units.mechanics\nfrom cosim_units.form import FormUnit\n"
           "x = cosim_units.mechanics.PointMass  # cosim_units\ns = 'cosim_units is text'\n")
    out = add_prelude(rename_imports(src, "cosim_units_0123456789ab", "t.py"), "import p; p.f(__file__)")
    lines = out.splitlines()
    assert lines[0] == '"""Doc about cosim_units."""'
    assert lines[1] == "from __future__ import annotations; import p; p.f(__file__)  # cosim_units"
    assert lines[2:5] == ["import cosim_units_0123456789ab.mechanics",
                          "from cosim_units_0123456789ab.form import FormUnit",
                          "x = cosim_units_0123456789ab.mechanics.PointMass  # cosim_units"]
    assert lines[5] == "s = 'cosim_units is text'"
    compile(out, "t.py", "exec")  # still valid Python
    assert add_prelude("x = 1\n", "import p") == "import p; x = 1\n"  # no docstring: before the first statement


def test_bundle_refuses_a_dynamic_import_it_cannot_rename():
    """A module path of the package in a string (importlib.import_module("cosim_units.x")) would escape the
    renaming and load a host's own cosim_units: the build refuses it in one line naming file and line."""
    from cosim.build.bundle import rename_imports
    from cosim.errors import UserError

    with pytest.raises(UserError, match=r"^u\.py:2: the module path 'cosim_units\.roads' cannot be renamed"):
        rename_imports("import importlib\nm = importlib.import_module('cosim_units.roads')\n", "cosim_units_x", "u.py")


def test_package_name_follows_the_support_code(tmp_path):
    """The bundled name is a hash of the package's files: a one-byte change gives another name, a copy the
    same name (byte-code caches ignored)."""
    from cosim.build.bundle import package_name

    a, b = tmp_path / "a" / "cosim_units", tmp_path / "b" / "cosim_units"
    shutil.copytree(ROOT / "models" / "cosim_units", a, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(a, b)
    (b / "__pycache__").mkdir(exist_ok=True)
    (b / "__pycache__" / "x.pyc").write_bytes(b"junk")
    assert package_name(a) == package_name(b)
    assert re.fullmatch(r"cosim_units_[0-9a-f]{12}", package_name(a))
    (b / "ship.py").write_text((b / "ship.py").read_text() + " ")
    assert package_name(a) != package_name(b)


def test_build_refuses_a_dynamic_import_in_one_line(tmp_path):
    """`cosim build` of a unit whose script imports the support package by a string: exit 2, one line
    naming the script and its line (checked before the build process starts)."""
    models = tmp_path / "models"
    (models / "quarter_car").mkdir(parents=True)
    shutil.copytree(ROOT / "models" / "cosim_units", models / "cosim_units",
                    ignore=shutil.ignore_patterns("__pycache__"))
    script = models / "quarter_car" / "qc_road.py"
    script.write_text((ROOT / "models" / "quarter_car" / "qc_road.py").read_text()
                      + "\nimport importlib\nroads = importlib.import_module('cosim_units.roads')\n")
    res = subprocess.run([str(Path(sys.executable).parent / "cosim"), "build", "--models", str(models),
                          "--out", str(tmp_path / "fmus")], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    row = script.read_text().splitlines().index("roads = importlib.import_module('cosim_units.roads')") + 1
    assert len(lines) == 1 and f"{script}:{row}: the module path 'cosim_units.roads' cannot be renamed" in lines[0]


def test_unit_source_sees_through_the_hashed_bundle(built_fmus, two_builds):
    """cosim.build.unit_source (runtime replacement by content) undoes the bundle's renaming: every built
    FMU's source digest equals that of its models/ script; the build from changed support code differs."""
    from cosim.build import _unit_script, script_digest, unit_source

    for name, path in built_fmus.items():
        source = unit_source(path)
        assert source is not None and re.fullmatch(r"cosim_units_[0-9a-f]{12}", source.package), name
        assert source.digest == script_digest(_unit_script(name)), name
    a, b = unit_source(two_builds[0]), unit_source(two_builds[1])
    assert a.digest == script_digest(_unit_script("QuarterCarRoad")) and b.digest != a.digest
    assert a.package != b.package
