"""``cosim validate`` and FMUs that cannot be loaded (issue 11 items 6-7, issue 12), through the real CLI:

* the Reference FMUs (standard-conformant, no units) pass with advice lines only, exit 0;
* deliberately broken copies (a corrupt shared library, a truncated model description, a pythonfmu model
  script that raises on import) give one error line each, exit 1, and the FMUs after them are still checked;
* a binary with a missing dependency (a C FMU built here against a library that is then absent) is one line
  naming the FMU, the library and the missing dependency, from ``cosim run`` (exit 2) and ``validate``;
* ``cosim run`` reports a corrupt binary and a raising model script in one line, exit 2 (also ``--isolate``);
* ``cosim validate --isolate`` survives an FMU that crashes (SIGSEGV in fmi2DoStep): one line, next FMU checked.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from cosim.build.cfmu import FMI_HEADER_DIR

ROOT = Path(__file__).resolve().parents[1]


def _reference_fmus() -> Path:
    """The Modelica Reference FMUs (FMI 2.0): $COSIM_REFERENCE_FMUS, else the vendored tests/data/reference-fmus
    (else ../shared/fmus/reference beside the checkout)."""
    if os.environ.get("COSIM_REFERENCE_FMUS"):
        return Path(os.environ["COSIM_REFERENCE_FMUS"])
    from shared import REFERENCE_FMUS

    return REFERENCE_FMUS / "fmi2"


REFERENCE = _reference_fmus()
needs_reference = pytest.mark.skipif(not REFERENCE.is_dir(), reason=f"Reference FMUs not found at {REFERENCE} "
                                                                      "(set COSIM_REFERENCE_FMUS)")


def cosim(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, timeout=300,
                          env=env)


def _copy(src: Path, dst: Path, edit) -> Path:
    """A copy of the FMU ``src`` with each member's bytes passed through ``edit(name, data)``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, edit(item.filename, zin.read(item)))
    return dst


def _lines(out: str, fmu: Path) -> list[str]:
    return [ln for ln in out.splitlines() if ln.startswith(f"{fmu}: ")]


def _script_name(fmu: Path) -> str:
    """The file name of the model script a pythonfmu FMU bundles (``<stem>_<hash>.py``, docs/interop.md)."""
    with zipfile.ZipFile(fmu) as z:
        return f"{z.read('resources/slavemodule.txt').decode().strip()}.py"


def _broken_copies(built_fmus: dict[str, Path], native_fmus: dict[str, Path], tmp: Path) -> dict[str, Path]:
    corrupt = _copy(native_fmus["SignalMass"], tmp / "CorruptBinary.fmu",
                    lambda n, d: b"not an ELF file " * 64 if n.endswith(".so") else d)
    bad_xml = _copy(built_fmus["QuarterCarRoad"], tmp / "BadXml.fmu",
                    lambda n, d: d[:300] if n == "modelDescription.xml" else d)
    script = f"resources/{_script_name(built_fmus['SignalMass'])}"
    raising = _copy(built_fmus["SignalMass"], tmp / "RaisingScript.fmu",
                    lambda n, d: d + b'\nraise RuntimeError("deliberately broken on import")\n'
                    if n == script else d)
    return {"corrupt": corrupt, "bad_xml": bad_xml, "raising": raising}


@needs_reference
def test_validate_passes_the_reference_fmus_with_advice_only():
    """No unit and no description are allowed by FMI 2.0: advice lines, then ``ok``, exit 0; the dynamic
    checks ran (before, the 21 "no unit declared" lines were errors and skipped them)."""
    fmus = sorted(REFERENCE.glob("*.fmu"))
    assert len(fmus) == 6
    res = cosim("validate", *map(str, fmus))
    assert res.returncode == 0, res.stdout + res.stderr
    lines = res.stdout.splitlines()
    assert all(": advice: " in ln or ln.endswith((": ok", " advice)")) for ln in lines), lines
    assert [ln.split(": ok")[0] for ln in lines if ": ok" in ln] == list(map(str, fmus))
    bouncing = _lines(res.stdout, REFERENCE / "BouncingBall.fmu")
    assert bouncing == [f"{REFERENCE / 'BouncingBall.fmu'}: advice: no unit declared for 2 Real variable(s): time, e",
                        f"{REFERENCE / 'BouncingBall.fmu'}: ok (1 advice)"]
    assert "error" not in res.stdout and res.stderr == ""


def test_validate_reports_each_broken_fmu_on_one_line_and_checks_the_others(built_fmus, native_fmus, tmp_path):
    """Broken copies interleaved with good FMUs: one error line per broken one, naming the FMU and the cause,
    every good one still validated (ok), exit 1, no traceback."""
    broken = _broken_copies(built_fmus, native_fmus, tmp_path)
    broken["not_zip"] = tmp_path / "NotAZip.fmu"
    broken["not_zip"].write_bytes(b"not a zip archive")
    good = [built_fmus["QuarterCarRoad"], native_fmus["QuarterCarSprung"], built_fmus["FaultInjector"]]
    order = [broken["corrupt"], good[0], broken["bad_xml"], broken["raising"], good[1], broken["not_zip"], good[2]]
    res = cosim("validate", *map(str, order))
    assert res.returncode == 1
    assert "Traceback" not in res.stdout + res.stderr
    expected = {
        broken["corrupt"]: "error: cannot load binaries/linux64/SignalMass.so: invalid ELF header",
        broken["bad_xml"]: "error: modelDescription.xml: malformed XML at line 2,",
        broken["raising"]: f"error: its model script {_script_name(broken['raising'])} raises on import: "
                           f"RuntimeError: deliberately broken on import (at {_script_name(broken['raising'])}:",
        broken["not_zip"]: "error: not a readable FMU (not a zip file",
    }
    for fmu, text in expected.items():
        lines = _lines(res.stdout, fmu)
        assert len(lines) == 1 and lines[0].startswith(f"{fmu}: {text}"), lines
    for fmu in good:
        assert _lines(res.stdout, fmu) == [f"{fmu}: ok"], res.stdout
    assert [ln.split(": ")[0] for ln in res.stdout.splitlines()] == list(map(str, order))


def test_validate_advice_does_not_fail_an_fmu(built_fmus, tmp_path):
    """A variable without a unit (allowed by the standard) is advice: exit 0."""
    no_units = _copy(built_fmus["QuarterCarRoad"], tmp_path / "NoUnits.fmu",
                     lambda n, d: d.replace(b' unit="m/s"', b"") if n == "modelDescription.xml" else d)
    res = cosim("validate", str(no_units))
    assert res.returncode == 0, res.stdout
    assert res.stdout.splitlines() == [f"{no_units}: advice: no unit declared for 1 Real variable(s): v",
                                       f"{no_units}: ok (1 advice)"]


@pytest.mark.parametrize("isolate", [False, True])
@pytest.mark.parametrize("case", ["corrupt", "raising"])
def test_run_reports_an_fmu_that_cannot_load_in_one_line(built_fmus, native_fmus, tmp_path, case, isolate):
    """A one-component scenario on a broken copy, in process and with ``--isolate`` (the load fails in the
    worker): one line naming the component, the FMU and the cause, exit 2 (the FMU is bad input)."""
    fmu = _broken_copies(built_fmus, native_fmus, tmp_path)[case]
    scenario = tmp_path / "one.toml"
    scenario.write_text(f'name = "one"\n[experiment]\nstop_time = 0.01\nstep = 0.001\n'
                        f'[components.m]\nfmu = "{fmu}"\n')
    res = cosim("run", str(scenario), *(["--isolate"] if isolate else []))
    assert res.returncode == 2, res.stderr
    cause = {"corrupt": "cannot load binaries/linux64/SignalMass.so: invalid ELF header (not a shared library",
             "raising": f"its model script {_script_name(fmu)} raises on import: RuntimeError: deliberately broken"
             if case == "raising" else ""}[case]
    assert res.stderr.splitlines() == [res.stderr.strip()], res.stderr
    assert res.stderr.startswith(f"cosim: error: component m: {fmu}: {cause}"), res.stderr


# ---------------------------------------------------------------------------------------------- dependency
def _fmu_with_dependency(tmp: Path) -> tuple[Path, Path]:
    """tests/c_fmus/cgain.c linked against libcosimdep.so (built here, in its own folder, not in the FMU):
    returns (the FMU, the folder holding the library)."""
    gcc = shutil.which("gcc")
    dep = tmp / "dep"
    dep.mkdir()
    (dep / "cosimdep.c").write_text("double cosimdep_one(void) { return 1.0; }\n")
    subprocess.run([gcc, "-shared", "-fPIC", "-o", str(dep / "libcosimdep.so"), str(dep / "cosimdep.c")], check=True)
    src = ROOT / "tests" / "c_fmus"
    guid = ET.parse(src / "cgain.xml").getroot().get("guid")
    lib = tmp / "cgain.so"
    subprocess.run([gcc, "-shared", "-fPIC", "-O2", f"-I{FMI_HEADER_DIR}", f"-I{src}", f'-DCFMU_GUID="{guid}"',
                    "-o", str(lib), str(src / "cgain.c"), "-lm", "-Wl,--no-as-needed", f"-L{dep}", "-lcosimdep"],
                   check=True)
    fmu = tmp / "NeedsDep.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(src / "cgain.xml", "modelDescription.xml")
        z.write(lib, "binaries/linux64/cgain.so")
    return fmu, dep


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_missing_dependency_is_one_line_from_run_and_validate(built_fmus, tmp_path):
    """The FMU is fine when the loader finds libcosimdep.so (LD_LIBRARY_PATH: validate ok, exit 0); without it
    ``validate`` gives one line naming the FMU, its binary and the missing library (exit 1, the next FMU still
    checked) and ``cosim run`` of a one-component scenario the same line after the component (exit 2)."""
    fmu, dep = _fmu_with_dependency(tmp_path)
    found = cosim("validate", str(fmu), env={**os.environ, "LD_LIBRARY_PATH": str(dep)})
    assert found.returncode == 0 and found.stdout.splitlines() == [f"{fmu}: ok"], found.stdout + found.stderr
    cause = ("cannot load binaries/linux64/cgain.so: missing dependency libcosimdep.so (not found by the dynamic "
             "loader: install it or add its folder to LD_LIBRARY_PATH)")
    other = built_fmus["QuarterCarRoad"]
    res = cosim("validate", str(fmu), str(other))
    assert res.returncode == 1
    assert res.stdout.splitlines() == [f"{fmu}: error: {cause}", f"{other}: ok"], res.stdout
    scenario = tmp_path / "gain.toml"
    scenario.write_text(f'name = "gain"\n[experiment]\nstop_time = 0.1\nstep = 0.01\n'
                        f'[components.g]\nfmu = "{fmu}"\nparameters = {{ k = 2.0 }}\n')
    run = cosim("run", str(scenario))
    assert run.returncode == 2
    assert run.stderr == f"cosim: error: component g: {fmu}: {cause}\n"
    ok = cosim("run", str(scenario), env={**os.environ, "LD_LIBRARY_PATH": str(dep)})
    assert ok.returncode == 0, ok.stderr


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_validate_isolate_survives_an_fmu_that_crashes(built_fmus, tmp_path):
    """``--isolate``: tests/c_fmus/cgain.c changed here to write through a null pointer in fmi2DoStep. Its
    dynamic checks die in the worker (SIGSEGV): one error line, and the next FMU is still validated."""
    src = ROOT / "tests" / "c_fmus"
    code = (src / "cgain.c").read_text()
    step = code.index("static fmi2Status model_step")
    at = code.index("return model_update(c, 0);", step)
    (tmp_path / "ccrash.c").write_text(code[:at] + "*(volatile int *)0 = 0;\n    " + code[at:])
    guid = ET.parse(src / "cgain.xml").getroot().get("guid")
    lib = tmp_path / "cgain.so"
    subprocess.run([shutil.which("gcc"), "-shared", "-fPIC", "-O2", f"-I{FMI_HEADER_DIR}", f"-I{src}",
                    f'-DCFMU_GUID="{guid}"', "-o", str(lib), str(tmp_path / "ccrash.c"), "-lm"], check=True)
    crash = tmp_path / "Crash.fmu"
    with zipfile.ZipFile(crash, "w") as z:
        z.write(src / "cgain.xml", "modelDescription.xml")
        z.write(lib, "binaries/linux64/cgain.so")
    other = built_fmus["QuarterCarRoad"]
    res = cosim("validate", "--isolate", str(crash), str(other))
    assert res.returncode == 1
    assert res.stdout.splitlines() == [f"{crash}: error: unit 'validate' failed at t=0 s: fmi2DoStep: worker "
                                       "process ended by SIGSEGV (segmentation fault)", f"{other}: ok"], res.stdout
