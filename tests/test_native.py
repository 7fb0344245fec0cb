"""Acceptance of the native runtime (issue 8): the C FMUs generated from the unit form, built fresh per
session (``native_fmus`` fixture, real gcc builds into fmus/native), checked against standards and
other hosts, and against the pythonfmu build of the same units.

* every native FMU: ``cosim validate``, fmpy's validation, the FMU Compliance Checker (0 warnings, 0
  errors), ``fmpy.simulate_fmu``, libc/libm only (readelf); the quarter car's native SSP in libcosimpy;
  the plain C host of tests/hosts without LD_PRELOAD/PYTHONPATH;
* both runtimes agree to 1e-12 relative on every built-in scenario through cosim's master;
* state save/restore and serialization continue bit-identically in both runtimes;
* honest model descriptions; bad calls return fmi2Error with a message and never crash the host;
* ``cosim build --native`` failures (no compiler, untranslatable constructs) exit 2 with one message.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import warnings
import zipfile
from pathlib import Path

import call_sequences
import fmucheck
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from fmucheck import FMUCHECK
from hosts.ssp_hosts import bound_parameters, run_libcosim  # tests/hosts (pytest puts tests/ on the path)

import cosim
from cosim.build import build_unit, find_fmu, unit_sources
from cosim.build.native import build_native
from cosim.cli import main
from cosim.describe.scenario import builtin_names, load
from cosim.fmi.unit import ModelInfo, Unit

ROOT = Path(__file__).resolve().parents[1]
REL_TOL = 1e-12  # both runtimes, every result of every built-in scenario


def _run_py(code: str, *args: str, env: dict | None = None, timeout: int = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=timeout,
                          env=env)


def _python_only(model: str) -> bool:
    """True for a unit whose class sets ``native = False`` (a hand-written unit: no native build)."""
    import ast

    from cosim.build import _unit_script

    tree = ast.parse(_unit_script(model).read_text())
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == model)
    return any(isinstance(s, ast.Assign) and [getattr(t, "id", None) for t in s.targets] == ["native"]
               and isinstance(s.value, ast.Constant) and s.value.value is False for s in cls.body)


def _unit_form_python_fmus(built_fmus: dict[str, Path]) -> dict[str, Path]:
    """The pythonfmu builds of the units written in the unit form (all but the ``native = False`` units)."""
    return {n: p for n, p in built_fmus.items() if not _python_only(n)}


# ---------------------------------------------------------------------------------------------- build
def test_every_unit_form_unit_has_a_fresh_native_build(built_fmus, native_fmus):
    """The fixture built one native FMU per unit-form unit (and nothing for the Python-only units)."""
    assert set(native_fmus) == set(_unit_form_python_fmus(built_fmus))
    assert {"QuarterCarSprung", "QuarterCarRoad", "SignalMass", "BenchGain"} <= set(native_fmus)
    for path in native_fmus.values():
        assert path.parent == ROOT / "fmus" / "native" or path.parent.name == "native"
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
        assert {"modelDescription.xml", f"binaries/linux64/{path.stem}.so", "sources/model.c"} <= names


# ---------------------------------------------------------------------------------------------- standards
def test_every_native_fmu_passes_cosim_validate_and_fmpy_validation(native_fmus, capsys):
    problems = {name: validate_fmu(str(p)) for name, p in native_fmus.items()}
    assert not {n: p for n, p in problems.items() if p}, problems
    assert main(["validate", *map(str, native_fmus.values())]) == 0
    out = capsys.readouterr().out
    assert out.count(": ok") == len(native_fmus), out


@pytest.mark.skipif(not FMUCHECK.is_file(), reason=f"FMU Compliance Checker not found at {FMUCHECK} "
                                                   "(set COSIM_FMUCHECK)")
def test_every_native_fmu_passes_the_fmu_compliance_checker(native_fmus, tmp_path):
    """``fmuCheck.linux64 -k cs`` (default experiment): 0 warnings, 0 errors, no problem reported by the FMU.
    The checker exits 0 even when it cannot load an FMU, so its summary is parsed; no summary fails."""
    failures = {}
    for name, path in native_fmus.items():
        counts, problem = fmucheck.check(path, tmp_path / name, env={"PATH": os.environ.get("PATH", "")})
        if problem:
            failures[name] = f"warnings, errors, FMU-reported = {counts}: {problem}"
    assert not failures, failures


def test_every_native_fmu_links_only_libc_and_libm(native_fmus):
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("needs readelf (binutils)")
    allowed = re.compile(r"^(libc\.so\.\d+|libm\.so\.\d+)$")
    for name, path in native_fmus.items():
        with zipfile.ZipFile(path) as z:
            lib = z.read(f"binaries/linux64/{name}.so")
        so = Path(os.environ.get("TMPDIR", "/tmp")) / f"cosim-readelf-{os.getpid()}-{name}.so"
        so.write_bytes(lib)
        try:
            out = subprocess.run([readelf, "-d", str(so)], capture_output=True, text=True, check=True).stdout
        finally:
            so.unlink()
        needed = re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out)
        assert needed, f"{name}: no NEEDED entries parsed from readelf -d"
        assert all(allowed.match(n) for n in needed), f"{name}: NEEDED {needed}"
        assert "libpython" not in out


# ---------------------------------------------------------------------------------------------- other hosts
FMPY_SIMULATE = textwrap.dedent("""
    import json, sys
    import numpy as np
    import fmpy
    out = {}
    for path in sys.argv[1:]:
        r = fmpy.simulate_fmu(path)  # the default experiment
        cols = [n for n in r.dtype.names if n != 'time']
        data = np.array([r[n] for n in cols], dtype=float)
        out[path] = {"rows": len(r), "stop": float(r['time'][-1]), "cols": len(cols),
                     "finite": bool(np.all(np.isfinite(data)))}
    print(json.dumps(out))
""")


def test_every_native_fmu_runs_in_fmpy_simulate_fmu(native_fmus):
    """fmpy alone (a fresh process without cosim imported), each FMU's DefaultExperiment: finite results."""
    res = _run_py(FMPY_SIMULATE, *map(str, native_fmus.values()))
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    for name, path in native_fmus.items():
        r = out[str(path)]
        stop = read_model_description(str(path)).defaultExperiment.stopTime
        assert r["finite"] and r["rows"] > 2, (name, r)
        assert r["stop"] == pytest.approx(float(stop), rel=1e-9), (name, r)


def _libcosim_algorithm(ssp: Path, h: float, n: int, cols: list[str]) -> np.ndarray:
    """libcosim's fixed-step algorithm replayed through cosim's FMI layer (:class:`cosim.fmi.unit.Unit`) on the
    FMUs, parameter bindings and connections of the archive: step every unit, read (what its observer reports),
    then copy every connection's output to its input. An element's feedthrough output is read before its
    new inputs are set, which cosim's master does not do (it exchanges through the feedthrough within the
    step), so cosim's Jacobi differs from libcosim by the algorithm (2.5e-2 relative on unsprung.v at
    0.2 s), not by the FMUs."""
    from xml.etree import ElementTree as ET

    from cosim.describe.ssp import load_ssp

    ssd = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
    system = load_ssp(ssp)
    bound = bound_parameters(ssp)
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    conns = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.iter(ssd + "Connection")]
    units = {name: Unit(c.fmu, name) for name, c in system.components.items()}

    def transfer() -> None:
        values = [units[a].get_value(x) for a, x, _, _ in conns]
        for (_, _, b, y), v in zip(conns, values):
            units[b].set_value(y, v)

    try:
        for name, u in units.items():
            u.setup(0.0)
            for k, v in bound.get(name, {}).items():
                u.set_value(k, v)
            u.enter_initialization()
        transfer()
        for u in units.values():
            u.exit_initialization()
        transfer()
        rows = []
        for k in range(n):
            for u in units.values():
                u.do_step(k * h, h)
            rows.append([(k + 1) * h] + [units[c.split(".")[0]].get_value(c.split(".", 1)[1]) for c in cols])
            transfer()
    finally:
        for u in units.values():
            u.terminate()
            u.free()
    return np.array(rows)


def test_quarter_car_native_ssp_runs_in_libcosim_like_cosim(native_fmus, tmp_path, monkeypatch):
    """``cosim export quarter-car --ssp X --runtime native`` (every FMU in it native) run by libcosimpy for
    2000 steps of 0.1 ms gives the numbers of cosim's FMI layer running libcosim's algorithm on the same
    archive (:func:`_libcosim_algorithm`; both start from the deltas of cosim's equilibrium solve bound in the
    SSP). Tolerance 1e-12 of each column's max; measured 1.4e-14 (libcosim
    computes time in integer nanoseconds, the road's sine sees it)."""
    pytest.importorskip("libcosimpy")
    monkeypatch.setenv("COSIM_SSP_CACHE", str(tmp_path / "cache"))
    ssp = tmp_path / "qc-native.ssp"
    res = subprocess.run([sys.executable, "-m", "cosim.cli", "export", "quarter-car", "--ssp", str(ssp),
                          "--runtime", "native"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    with zipfile.ZipFile(ssp) as z:
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
        for fmu in fmus:
            md = zipfile.ZipFile(z.open(fmu)).read("modelDescription.xml")
            assert b"(native runtime)" in md and b'needsExecutionTool="false"' in md, fmu
    assert len(fmus) == 5
    cols = ["road.x", "tire.f_top", "unsprung.x", "unsprung.v", "suspension.f_top", "sprung.x", "sprung.v",
            "sprung.a"]
    h, n = 1e-4, 2000
    lib = run_libcosim(ssp, h, n, cols)
    ref = _libcosim_algorithm(ssp, h, n, cols)
    assert lib.shape == ref.shape == (n, len(cols) + 1)
    np.testing.assert_allclose(lib[:, 0], ref[:, 0], rtol=0, atol=1e-12)
    scale = np.abs(ref[:, 1:]).max(axis=0)
    assert np.all(scale > 0), dict(zip(cols, scale))
    rel = np.abs(lib[:, 1:] - ref[:, 1:]).max(axis=0) / scale
    assert rel.max() <= REL_TOL, dict(zip(cols, rel))
    # and cosim's own master on the same archive starts identically (first step, before the algorithms differ)
    from cosim.describe.ssp import load_ssp

    ours = cosim.simulate(load_ssp(ssp), stop_time=h, extrapolation=0, progress=False)  # solves the same deltas
    first = ours[["unsprung.x", "unsprung.v", "sprung.x", "sprung.v"]].to_numpy()[1]
    np.testing.assert_array_equal(first, lib[0, [3, 4, 6, 7]])


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
@pytest.mark.parametrize("model, output", [("QuarterCarRoad", "x"), ("QuarterCarSprung", "x")])
def test_native_fmu_runs_in_the_plain_c_host_without_python(native_fmus, tmp_path, model, output):
    """tests/hosts/fmi_host.c with only PATH in its environment (no LD_PRELOAD, no PYTHONPATH, no
    PYTHONHOME): the same numbers, bit for bit, as cosim's Unit stepping the same FMU."""
    import fmpy

    host = tmp_path / "fmi_host"
    subprocess.run(["gcc", "-O1", "-o", str(host), str(ROOT / "tests" / "hosts" / "fmi_host.c"),
                    "-I", str(Path(fmpy.__file__).parent / "c-code"), "-ldl"], check=True)
    fmu = native_fmus[model]
    unzip = tmp_path / "fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unzip)
    info = ModelInfo.read(fmu)
    steps, h = 50, 0.01
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}
    res = subprocess.run([str(host), str(unzip / "binaries" / "linux64" / f"{model}.so"), info.guid,
                          (unzip / "resources").as_uri(), str(info.variables[output].vr), str(steps), repr(h)],
                         capture_output=True, text=True, timeout=120, env=env)
    assert res.returncode == 0, res.stderr
    rows = [tuple(map(float, line.split())) for line in res.stdout.splitlines()]
    assert len(rows) == steps
    unit = Unit(fmu, "ref")
    try:
        unit.setup(0.0)
        unit.enter_initialization()
        unit.exit_initialization()
        t, ref = 0.0, []
        for _ in range(steps):
            unit.do_step(t, h)
            t += h
            ref.append((t, unit.get_value(output)))
    finally:
        unit.terminate()
        unit.free()
    assert rows == ref  # %.17g round-trips doubles: bit-identical
    assert max(abs(y) for _, y in rows) > 1e-4  # the output does move


# ---------------------------------------------------------------------------------------------- runtimes agree
def _scenario_units(name: str) -> dict[str, ModelInfo]:
    system = load(name)
    folder = [Path(system.source).parent] if getattr(system, "source", None) else []
    return {c: ModelInfo.read(find_fmu(comp.fmu, folder, "python")) for c, comp in system.components.items()}


@pytest.mark.parametrize("scenario", builtin_names())
def test_both_runtimes_agree_on_every_result_of_every_builtin_scenario(built_fmus, native_fmus, scenario):
    """Each built-in scenario through cosim's master with its own method, step and extrapolation, stopped at
    min(its stop time, 1 s) to keep the suite fast (quarter car 1 s = 10 000 steps of 0.1 ms; tractor 30 s
    -> 1 s). Every column: max |python - native| / max |python| <= 1e-12 (measured: 0 for all but
    hinge-two-mass, 1.1e-16). The equilibrium solve agrees too. Scenarios with units not in the unit form
    (no native build) are xfailed, naming them."""
    infos = _scenario_units(scenario)
    missing = sorted({f"{c} ({i.model_name})" for c, i in infos.items() if i.model_name not in native_fmus})
    if missing:
        pytest.xfail(f"{scenario}: not yet in the unit form, no native build: {', '.join(missing)}")
    stop = min(load(scenario).experiment.stop_time, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        py = cosim.simulate(scenario, stop_time=stop, progress=False, runtime="python")
        nat = cosim.simulate(scenario, stop_time=stop, progress=False, runtime="native")
    assert py.attrs["runtime"] == "python" and nat.attrs["runtime"] == "native"
    assert list(py.columns) == list(nat.columns) and len(py) == len(nat) > 10
    np.testing.assert_array_equal(py.index.values, nat.index.values)
    a, b = py.to_numpy(), nat.to_numpy()
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    scale = np.abs(a).max(axis=0)
    diff = np.abs(a - b).max(axis=0)
    rel = np.where(scale > 0, diff / np.where(scale > 0, scale, 1.0), diff)
    worst = int(np.argmax(rel))
    assert rel[worst] <= REL_TOL, f"{scenario}: {py.columns[worst]} differs by {rel[worst]:.3g} relative"
    eq_py, eq_nat = py.attrs.get("equilibrium") or {}, nat.attrs.get("equilibrium") or {}
    assert set(eq_py) == set(eq_nat)
    for k in eq_py:
        assert eq_nat[k] == pytest.approx(eq_py[k], rel=REL_TOL, abs=1e-300), k


# ---------------------------------------------------------------------------------------------- state
STATE_FMPY = textwrap.dedent("""
    import json, math, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path, spec = sys.argv[1], json.loads(sys.argv[2])
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName='s')
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode(); fmu.exitInitializationMode()
    ins = [vr[n] for n in spec['inputs']]; outs = [vr[n] for n in spec['outputs']]
    h = spec['h']
    def run(k0, n):
        rows = []
        for k in range(k0, k0 + n):
            fmu.setReal(ins, [a * (1.0 + math.sin(0.3 * k)) for a in spec['inputs'].values()])
            fmu.doStep(k * h, h)
            rows.append([x.hex() for x in fmu.getReal(outs)])
        return rows
    run(0, spec['k'])
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    first = run(spec['k'], spec['n'])
    fmu.setFMUstate(state)
    restored = run(spec['k'], spec['n'])
    state2 = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(state2)
    deserialized = run(spec['k'], spec['n'])
    fmu.freeFMUstate(state); fmu.freeFMUstate(state2)
    fmu.terminate(); fmu.freeInstance()
    print(json.dumps({'first': first, 'restored': restored, 'deserialized': deserialized, 'bytes': len(blob)}))
""")

STATE_UNIT = textwrap.dedent("""
    import json, math, sys
    from cosim.fmi.unit import Unit
    path, spec = sys.argv[1], json.loads(sys.argv[2])
    u = Unit(path, 's')
    u.setup(0.0); u.enter_initialization(); u.exit_initialization()
    ins, outs = u.block(list(spec['inputs'])), u.block(spec['outputs'])
    h = spec['h']
    def run(k0, n):
        rows = []
        for k in range(k0, k0 + n):
            ins.set([a * (1.0 + math.sin(0.3 * k)) for a in spec['inputs'].values()])
            u.do_step(k * h, h)
            rows.append([float(x).hex() for x in outs.get()])
        return rows
    run(0, spec['k'])
    u.save_state()
    first = run(spec['k'], spec['n'])
    u.restore_state()
    restored = run(spec['k'], spec['n'])
    u.restore_state()  # the rollback point survives a restore
    again = run(spec['k'], spec['n'])
    u.terminate(); u.free()
    print(json.dumps({'first': first, 'restored': restored, 'deserialized': again}))
""")

STATE_CASES = {
    "QuarterCarSprung": {"inputs": {"f_bottom": 9.0}, "outputs": ["x", "v", "a"], "h": 1e-3, "k": 20, "n": 50},
    "SignalMass": {"inputs": {"f": 3.0}, "outputs": ["x", "v"], "h": 1e-3, "k": 20, "n": 50},
    "SignalSpringMass": {"inputs": {"v_in": 0.5}, "outputs": ["x", "v", "f"], "h": 1e-3, "k": 20, "n": 50},
}


@pytest.mark.parametrize("model", sorted(STATE_CASES))
def test_state_save_restore_and_serialization_continue_bit_identically(built_fmus, native_fmus, model):
    """Step k, save the state (fmpy: also serialize to bytes), step n, restore, step n, (deserialize, restore,
    step n): the three continuations are identical bits, in both runtimes, through fmpy's FMU2Slave and
    through cosim's Unit.save_state/restore_state. Each run is a fresh process (pythonfmu keeps
    per-process state). The two runtimes' continuations also agree (measured: bit-identical)."""
    spec = STATE_CASES[model]
    if model not in native_fmus:
        pytest.xfail(f"{model} has no native build")
    missing = set(spec["inputs"]) - set(ModelInfo.read(native_fmus[model]).variables)
    assert not missing, missing
    results = {}
    for runtime, path in (("python", built_fmus[model]), ("native", native_fmus[model])):
        for layer, code in (("fmpy", STATE_FMPY), ("unit", STATE_UNIT)):
            res = _run_py(code, str(path), json.dumps(spec))
            assert res.returncode == 0, f"{runtime}/{layer}: {res.stderr[-3000:]}"
            r = json.loads(res.stdout.strip().splitlines()[-1])
            assert len(r["first"]) == spec["n"]
            assert r["first"] == r["restored"] == r["deserialized"], f"{runtime}/{layer}"
            assert len({tuple(row) for row in r["first"]}) > 1  # the state does evolve
            results[runtime, layer] = r["first"]
    py = np.array([[float.fromhex(x) for x in row] for row in results["python", "fmpy"]])
    nat = np.array([[float.fromhex(x) for x in row] for row in results["native", "fmpy"]])
    assert np.abs(py - nat).max() <= REL_TOL * np.abs(py).max()
    assert results["python", "fmpy"] == results["python", "unit"]
    assert results["native", "fmpy"] == results["native", "unit"]


STATE_STRINGS = textwrap.dedent("""
    import ctypes, json, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    from cosim.fmi.fmi2 import make_callbacks
    path = sys.argv[1]
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    log = []
    cb, _ = make_callbacks(lambda inst, status, cat, msg: log.append([status, msg]))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName='s')
    fmu.instantiate(callbacks=cb); fmu.setupExperiment(startTime=0.0)
    f = [vr['table_file']]
    long, short = 'x' * 1500 + 'TAIL', 'y'
    get = lambda: fmu.getString(f)[0].decode()
    put = lambda text: fmu.setString(f, [text])
    out = {}
    put(long); s1 = fmu.getFMUstate(); b_long = fmu.serializeFMUstate(s1)
    put(short)
    fmu.fmi2GetFMUstate(fmu.component, ctypes.byref(s1))  # saved in place over the long string
    s2 = fmu.getFMUstate()  # a new state
    out['in_place_equals_new'] = fmu.serializeFMUstate(s1) == fmu.serializeFMUstate(s2)
    out['tail_left'] = b'TAIL' in fmu.serializeFMUstate(s1)
    fmu.setFMUstate(fmu.deSerializeFMUstate(b_long)); out['deserialized'] = get()
    fmu.setFMUstate(s2); out['restored_short'] = get()
    out['instance_tail_left'] = b'TAIL' in fmu.serializeFMUstate(fmu.getFMUstate())
    bad = bytearray(b_long)
    at = bad.find(b'x' * 1500)
    bad[at:at + 2048] = b'z' * 2048  # no terminator in the string's 2048 bytes
    try:
        fmu.deSerializeFMUstate(bytes(bad)); out['unterminated'] = 0
    except FMICallException as exc:
        out['unterminated'] = exc.status
    out['message'] = log[-1][1] if log else ''
    out['after'] = get()
    fmu.enterInitializationMode(); fmu.exitInitializationMode(); fmu.doStep(0.0, 1e-3)
    out['tau1'], out['L'], out['N'], out['speed'] = fmu.getReal([vr[n] for n in ('tau1', 'L', 'N', 'speed')])
    fmu.terminate(); fmu.freeInstance()
    print(json.dumps(out))
""")


def test_free_strings_of_saved_states_restore_serialize_and_are_checked(native_fmus):
    """The native FMU state copies only the used bytes of its 2 kB free strings (every byte after a string's
    terminator is kept zero). TsRoad's table_file through fmpy in a child process: a state saved in place over
    one holding a longer string serializes to the bytes of a new state and keeps nothing of the old string;
    restoring and deserializing give back each string; serialized bytes whose string has no terminator are
    refused with fmi2Error (3) and a message, and the instance goes on (tau1 = (L + N) / V after a step)."""
    res = _run_py(STATE_STRINGS, str(native_fmus["TsRoad"]))
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["in_place_equals_new"] and not out["tail_left"] and not out["instance_tail_left"], out
    assert out["deserialized"] == "x" * 1500 + "TAIL" and out["restored_short"] == "y"
    assert out["unterminated"] == 3 and "not a serialized state of TsRoad" in out["message"], out
    assert out["after"] == "y"
    assert out["tau1"] == pytest.approx((out["L"] + out["N"]) / out["speed"], rel=1e-15) and out["tau1"] > 0


CALL_SEQUENCE = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, sys.argv[1])
    from call_sequences import run_random_calls
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    out = {}
    for runtime, path in (('python', sys.argv[2]), ('native', sys.argv[3])):
        md = read_model_description(path)
        reals = [v for v in md.modelVariables if v.type == 'Real']
        ins = [v.valueReference for v in reals if v.causality == 'input']
        outs = [v.valueReference for v in reals if v.causality == 'output']
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName='seq')
        fmu.instantiate(); fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode(); fmu.exitInitializationMode()
        seen = []
        run_random_calls(fmu, ins, outs, {}, 7, lambda k, vrs, got: seen.append([x.hex() for x in got]))
        out[runtime] = seen
        fmu.terminate(); fmu.freeInstance()
    print(json.dumps(out))
""")


@pytest.mark.parametrize("model", ["TsTractor", "TsFrontTire", "TsRoad"])
def test_outputs_after_any_call_sequence_are_the_python_runtimes_bits(built_fmus, native_fmus, model):
    """The native runtime computes its outputs in groups (codegen.output_groups: those reading no input, the
    others), each only when read and not valid for the current values. 400 random calls (inputs set to new
    values, the same values or signed zeros; outputs and inputs read in random subsets; steps; a state saved
    and restored) give the same bits in both runtimes, in a child process through fmpy: a unit with two groups
    and states (the tractor), a stateless one that a step does not change (a tyre), one reading the time."""
    res = _run_py(CALL_SEQUENCE, call_sequences.FOLDER, str(built_fmus[model]), str(native_fmus[model]))
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert len(out["native"]) > 100 and out["native"] == out["python"]
    assert len({tuple(row) for row in out["native"]}) > 50  # the values do change


# ---------------------------------------------------------------------------------------------- description
def test_model_descriptions_are_honest(built_fmus, native_fmus, tmp_path):
    """generationTool names cosim and its version and the runtime; the GUID is the same for both runtimes and
    across builds; state get/set and serialization, a DefaultExperiment; needsExecutionTool true for the
    pythonfmu build and false for the native one."""
    for name, native in native_fmus.items():
        python = built_fmus[name]
        mds = {"native": read_model_description(str(native)), "python": read_model_description(str(python))}
        for runtime, md in mds.items():
            assert md.generationTool == f"cosim {cosim.__version__} ({runtime} runtime)", (name, md.generationTool)
            cs = md.coSimulation
            assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate, (name, runtime)
            assert cs.needsExecutionTool is (runtime == "python"), (name, runtime, cs.needsExecutionTool)
            de = md.defaultExperiment
            assert de is not None and float(de.stopTime) > 0 and float(de.stepSize) > 0, (name, runtime)
            assert md.modelName == name and cs.modelIdentifier == name
        assert mds["native"].guid == mds["python"].guid, name
        assert re.fullmatch(r"\{[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}", mds["native"].guid)
    # stable: a second build of the same sources (both runtimes) gives the same GUIDs
    scripts = {s.stem: s for s in unit_sources()}
    for script in (scripts["qc_sprung"], scripts["sig_mass"]):
        (again,), _ = build_native([script], tmp_path / "native")
        py_again = build_unit(script, tmp_path / "python")
        guid = read_model_description(str(again)).guid
        assert guid == read_model_description(str(native_fmus[again.stem])).guid
        assert read_model_description(str(py_again)).guid == guid
    # the GUIDs tell the units apart
    guids = [read_model_description(str(p)).guid for p in native_fmus.values()]
    assert len(set(guids)) == len(guids)


# ---------------------------------------------------------------------------------------------- robustness
ROBUST = textwrap.dedent("""
    import json, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    from cosim.fmi.fmi2 import make_callbacks
    sprung, road = sys.argv[1], sys.argv[2]
    out = {}
    def slave(path, guid=None):
        md = read_model_description(path)
        log = []
        cb, _ = make_callbacks(lambda inst, status, cat, msg: log.append([status, msg]))
        fmu = FMU2Slave(guid=guid or md.guid, unzipDirectory=extract(path),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName='robust')
        fmu._cb = cb
        vr = {v.name: v.valueReference for v in md.modelVariables}
        return fmu, cb, log, vr
    def case(name, fn):
        fmu, cb, log, vr = slave(*fn.args) if hasattr(fn, 'args') else slave(sprung)
        status = 0
        try:
            fn(fmu, cb, vr)
        except FMICallException as exc:
            status = exc.status
        except Exception as exc:
            status = repr(exc)
        out[name] = {'status': status, 'log': log}
        print(name, 'survived', flush=True)
    def init(fmu, cb):
        fmu.instantiate(callbacks=cb); fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode(); fmu.exitInitializationMode()
    def wrong_guid(fmu, cb, vr):
        fmu.instantiate(callbacks=cb)
    wrong_guid.args = (sprung, '{00000000-0000-0000-0000-000000000000}')
    def step_before_init(fmu, cb, vr):
        fmu.instantiate(callbacks=cb); fmu.doStep(0.0, 1e-3)
    def nan_step(fmu, cb, vr):
        init(fmu, cb); fmu.doStep(0.0, float('nan'))
    def nan_input(fmu, cb, vr):
        init(fmu, cb); fmu.setReal([vr['f_bottom']], [float('nan')]); fmu.doStep(0.0, 1e-3)
    def set_output(fmu, cb, vr):
        init(fmu, cb); fmu.setReal([vr['x']], [1.0])
    def vr_out_of_range(fmu, cb, vr):
        init(fmu, cb); fmu.getReal([99999])
    def set_vr_out_of_range(fmu, cb, vr):
        init(fmu, cb); fmu.setReal([99999], [1.0])
    def fixed_after_init(fmu, cb, vr):
        init(fmu, cb); fmu.setReal([vr['m']], [1.0])
    def bad_choice(fmu, cb, vr):
        fmu.instantiate(callbacks=cb); fmu.setupExperiment(startTime=0.0); fmu.setString([vr['kind']], ['wave'])
    bad_choice.args = (road,)
    def negative_mass(fmu, cb, vr):
        fmu.instantiate(callbacks=cb); fmu.setupExperiment(startTime=0.0); fmu.setReal([vr['m']], [-5.0])
        fmu.enterInitializationMode(); fmu.exitInitializationMode()
    def step_after_failure(fmu, cb, vr):
        fmu.instantiate(callbacks=cb); fmu.setupExperiment(startTime=0.0); fmu.setReal([vr['m']], [-5.0])
        fmu.enterInitializationMode()
        try:
            fmu.exitInitializationMode()
        except FMICallException:
            pass
        fmu.doStep(0.0, 1e-3)
    def bad_state(fmu, cb, vr):
        init(fmu, cb); fmu.deSerializeFMUstate(b'garbage bytes, not a state')
    for f in (wrong_guid, step_before_init, nan_step, nan_input, set_output, vr_out_of_range, set_vr_out_of_range,
              fixed_after_init, bad_choice, negative_mass, step_after_failure, bad_state):
        case(f.__name__, f)
    print('RESULT ' + json.dumps(out), flush=True)
""")

ROBUST_EXPECT = {
    "wrong_guid": "wrong GUID {00000000-0000-0000-0000-000000000000}",
    "step_before_init": "fmi2DoStep: not allowed before initialization",
    "nan_step": "fmi2DoStep: invalid time 0 or step nan",
    "nan_input": "state",
    "set_output": "fmi2SetReal: x is an output and cannot be set",
    "vr_out_of_range": "fmi2GetReal: no Real with value reference 99999",
    "set_vr_out_of_range": "fmi2SetReal: no Real with value reference 99999",
    "fixed_after_init": "fmi2SetReal: m is a fixed parameter and cannot be set after initialization",
    "bad_choice": "kind='wave' is not one of sine",
    "negative_mass": "m must be > 0 kg, got -5",
    "step_after_failure": "fmi2DoStep: not allowed before initialization ends",
    "bad_state": "fmi2DeSerializeFMUstate: not a serialized state of QuarterCarSprung",
}


def test_bad_calls_return_error_with_a_message_and_never_crash(native_fmus):
    """fmpy's low-level FMU2Slave in a child process (a crash would show as a signal exit): each bad call
    returns fmi2Error (3), or NULL for fmi2Instantiate, with one logged error naming what is wrong."""
    res = _run_py(ROBUST, str(native_fmus["QuarterCarSprung"]), str(native_fmus["QuarterCarRoad"]))
    assert res.returncode == 0, f"child died ({res.returncode}) after: {res.stdout[-2000:]}\n{res.stderr[-2000:]}"
    out = json.loads(next(ln for ln in res.stdout.splitlines() if ln.startswith("RESULT "))[7:])
    assert set(out) == set(ROBUST_EXPECT)
    for name, expect in ROBUST_EXPECT.items():
        r = out[name]
        if name == "wrong_guid":
            assert r["status"] == "Exception('Failed to instantiate model')", r
        else:
            assert r["status"] == 3, (name, r)
        errors = [msg for status, msg in r["log"] if status == 3]
        assert errors and expect in errors[-1], (name, r["log"])
    assert re.search(r"do_step\(t=0 s, h=0.001 s\): state \w+ became nan", out["nan_input"]["log"][-1][1])


# ---------------------------------------------------------------------------------------------- build errors
def test_build_native_without_a_c_compiler_prints_one_line_and_exits_2(tmp_path):
    env = {**os.environ, "CC": "/nonexistent/cc"}
    res = subprocess.run([sys.executable, "-m", "cosim.cli", "build", "--native", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stderr + res.stdout
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "no C compiler" in lines[0] and "/nonexistent/cc" in lines[0], res.stderr
    assert not list(tmp_path.glob("*.fmu"))


UNTRANSLATABLE = {
    "branchy.py": '''
"""A spring whose output branches in Python on a state-dependent value."""
from cosim_units.form import FormUnit


class Branchy(FormUnit):
    def declare(self, d):
        d.parameter("k", 100.0, "N/m", "stiffness")
        d.input("x", 0.0, "m", "stretch")
        d.output("force", "N", "spring force")

    def outputs(self, v, m):
        if v.x > 0:
            return {"force": v.k * v.x}
        return {"force": 0.0 * v.k * v.x}
''',
    "numpycall.py": '''
"""A spring calling numpy on a traced value."""
import numpy as np
from cosim_units.form import FormUnit


class UsesNumpy(FormUnit):
    def declare(self, d):
        d.parameter("k", 100.0, "N/m", "stiffness")
        d.input("x", 0.0, "m", "stretch")
        d.output("force", "N", "spring force")

    def outputs(self, v, m):
        return {"force": v.k * np.sin(v.x)}
''',
}


def test_untranslatable_unit_fails_both_builds_with_one_line(tmp_path):
    """A Python ``if`` on a traced value, a numpy call and a dimension error: ``cosim build --native --models
    DIR`` and ``cosim build --models DIR`` (pythonfmu) both exit 2 with the same line per unit, naming the
    unit, the construct and the source line, no traceback and no FMU."""
    models = tmp_path / "models"
    models.mkdir()
    shutil.copytree(ROOT / "models" / "cosim_units", models / "cosim_units",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for name, text in {**UNTRANSLATABLE, "wrongdim.py": WRONG_DIMENSION, "typo.py": TYPO}.items():
        (models / name).write_text(text.lstrip("\n"))
    exe = [sys.executable, "-m", "cosim.cli", "build"]
    lines = {}
    for runtime, extra in (("native", ["--native"]), ("python", [])):
        res = subprocess.run([*exe, *extra, "--models", str(models), "--out", str(tmp_path / runtime)],
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 2, res.stdout + res.stderr
        assert "Traceback" not in res.stdout + res.stderr
        assert not list((tmp_path / runtime).glob("*.fmu")) if (tmp_path / runtime).exists() else True
        lines[runtime] = [ln.strip() for ln in res.stderr.splitlines()[1:]]
        assert len(lines[runtime]) == 4, res.stderr
    assert lines["native"] == lines["python"]
    err = "\n".join(lines["python"])
    branch_line = UNTRANSLATABLE["branchy.py"].lstrip("\n").splitlines().index("        if v.x > 0:") + 1
    numpy_line = next(i for i, ln in enumerate(UNTRANSLATABLE["numpycall.py"].lstrip("\n").splitlines(), 1)
                      if "np.sin" in ln)
    assert f"branchy.py: unit Branchy: a Python branch (if/while/and/or/not/bool) on a traced value at " \
           f"branchy.py:{branch_line}: if v.x > 0:; use m.where(condition, a, b)" in lines["python"], err
    assert "unit UsesNumpy: a numpy call (np.sin)" in err and f"numpycall.py:{numpy_line}:" in err, err
    # dimensions as the unit declares them, base SI beside (the issue: kg/s2 alone, not N/m)
    assert "wrongdim.py: unit WrongDim: output force is declared in N but its equation gives N/m (kg/s2)" \
        in lines["python"], err
    assert "typo.py: NameError: name 'Tru' is not defined at typo.py:7: d.output(\"force\", \"N\", " \
           "\"spring force\", positive=Tru)" in lines["python"], err


TYPO = '''
"""A spring with a typing error in its declaration."""
from cosim_units.form import FormUnit


class Typo(FormUnit):
    def declare(self, d):
        d.output("force", "N", "spring force", positive=Tru)

    def outputs(self, v, m):
        return {"force": 0.0}
'''


WRONG_DIMENSION = '''
"""A spring whose force forgets the stretch: k alone, in N/m."""
from cosim_units.form import FormUnit


class WrongDim(FormUnit):
    def declare(self, d):
        d.parameter("k", 100.0, "N/m", "stiffness")
        d.parameter("c", 1.0, "N.s/m", "damping")
        d.input("x", 0.0, "m", "stretch")
        d.output("force", "N", "spring force")

    def outputs(self, v, m):
        return {"force": v.k}
'''


@pytest.mark.parametrize("kind", ["iso8608", "polynomial"])
def test_tables_are_built_in_initialization_mode_in_both_runtimes(built_fmus, native_fmus, kind):
    """Outputs read in initialization mode (an equilibrium solve) use the tables built from the current
    parameters, in both runtimes: the road height under the axles is the same non-zero value, and it
    follows a parameter change made in initialization mode."""
    values = {}
    for runtime, fmus in (("python", built_fmus), ("native", native_fmus)):
        unit = Unit(fmus["TsRoad"], f"road-{runtime}")
        unit.setup(0.0)
        unit.enter_initialization()
        unit.set_value("kind", kind)
        unit.set_value("coefficients", "0.01, 0.02, -0.03")
        unit.set_value("s0", 37.5)
        first = unit.get_value("front_z")
        unit.set_value("seed", 7.0)
        unit.set_value("coefficients", "0.02, 0.01")
        second = unit.get_value("front_z")
        unit.exit_initialization()
        after = unit.get_value("front_z")
        values[runtime] = (first, second, after)
        unit.terminate()
        unit.free()
    assert values["python"] == values["native"]
    first, second, after = values["native"]
    assert first != 0.0 and second != first and after == second
