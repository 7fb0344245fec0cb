"""The built FMUs outside cosim: validation, fmpy alone, a fresh process without cosim, libcosimpy,
and a non-Python C host with libpython preloaded."""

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
import zipfile
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.unit import ModelInfo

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
    from cosim.unit import Unit
    fmpy.simulate_fmu(sys.argv[1], stop_time=0.1, output_interval=0.05)  # fmpy alone
    u = Unit(sys.argv[1], "viacosim")  # and through cosim's own FMI layer
    u.setup(0.0); u.enter_initialization(); u.exit_initialization(); u.do_step(0.0, 0.05); u.free()
    print("done")
""")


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


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_fmu_runs_in_a_c_host_with_libpython_preloaded(built_fmus, tmp_path):
    """The README's recipe for non-Python tools: LD_PRELOAD=libpython, PYTHONPATH with numpy."""
    import fmpy

    host = tmp_path / "fmi_host"
    subprocess.run(["gcc", "-O1", "-o", str(host), str(ROOT / "tests" / "hosts" / "fmi_host.c"),
                    "-I", str(Path(fmpy.__file__).parent / "c-code"), "-ldl"], check=True)
    fmu = built_fmus["QuarterCarRoad"]
    unzip = tmp_path / "fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unzip)
    info = ModelInfo.read(fmu)
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    env = {"PATH": os.environ.get("PATH", ""), "LD_PRELOAD": str(libpython),
           "PYTHONPATH": str(Path(__import__("numpy").__file__).parents[1]),
           "PYTHONHOME": sys.base_prefix}
    res = subprocess.run([str(host), str(unzip / "binaries" / "linux64" / "QuarterCarRoad.so"), info.guid,
                          (unzip / "resources").as_uri(), str(info.variables["x"].vr), "10", "0.01"],
                         capture_output=True, text=True, timeout=120, env=env)
    assert res.returncode == 0, res.stderr
    rows = [tuple(map(float, line.split())) for line in res.stdout.splitlines()]
    assert len(rows) == 10
    for t, x in rows:
        assert x == pytest.approx(0.01 * math.sin(2 * math.pi * 2.0 * t), abs=1e-15)
