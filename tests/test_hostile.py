"""Hostile and bad input: one line, the right exit code, no traceback, bounded time and memory.

Every case goes through the real command line (``cosim.cli.main``, in-process for speed; a few through a
real subprocess) with real files: FMU archives crafted from a real built FMU (zip bombs, zip-slip and
absolute entries, symbolic links, DTD entity expansion, 1e5 variables, non-UTF-8 bytes, duplicate value
references, no binary for this platform), SSP archives with the same faults, a binary ``.toml`` file and
out-of-range parameter values. Each temp folder the tests use is a per-test ``TMPDIR``.
"""

from __future__ import annotations

import io
import re
import stat
import subprocess
import sys
import time
import warnings
import zipfile
from pathlib import Path

import pytest

from cosim.cli import main

BASE = "SignalSpringMass.fmu"  # a real pythonfmu build of models/oscillators/sig_spring_mass.py

SCENARIO = """
name = "hostile"
[experiment]
stop_time = 0.01
step = 1e-3
[components.mass1]
fmu = "SignalMass.fmu"
[components.mass2]
fmu = "{fmu}"
[[connections]]
from = "mass1.v"
to = "mass2.v_in"
[[connections]]
from = "mass2.f"
to = "mass1.f"
"""

LAUGHS = ('<!DOCTYPE lolz [<!ENTITY lol "lol">'
          + "".join(f'<!ENTITY lol{i} "{("&lol%s;" % (i - 1 if i > 1 else "")) * 10}">' for i in range(1, 10))
          + "]>")


@pytest.fixture(autouse=True)
def own_tmpdir(tmp_path, monkeypatch):
    """A per-test TMPDIR, so that the unpacked-folder counts see only this test's folders."""
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


def run_cli(capsys, *args: str) -> tuple[int, list[str]]:
    """``cosim ARGS`` in this process: (exit code, stderr lines). An escaping exception fails the test."""
    code = main(list(args))
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return code, err.strip().splitlines()


def one_line(capsys, code_expected: int, *args: str) -> str:
    code, lines = run_cli(capsys, *args)
    assert code == code_expected, (code, lines)
    assert len(lines) == 1, lines
    return lines[0]


def craft(built_fmus, tmp_path: Path, name: str, md=None, add=(), drop=lambda n: False) -> Path:
    """A copy of the real FMU BASE as ``name``: ``md(text) -> text`` rewrites modelDescription.xml, ``add`` is
    a list of (ZipInfo or name, bytes) entries appended, ``drop(name)`` leaves entries out."""
    src = built_fmus[Path(BASE).stem]
    out = tmp_path / name
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as o:
        for info in z.infolist():
            if drop(info.filename):
                continue
            data = z.read(info)
            if info.filename == "modelDescription.xml" and md is not None:
                data = md(data.decode())
                data = data if isinstance(data, bytes) else data.encode()
            o.writestr(info, data)
        for entry, data in add:
            o.writestr(entry, data, compress_type=zipfile.ZIP_DEFLATED)
    return out


def scenario(tmp_path: Path, fmu: str) -> str:
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(fmu=fmu))
    return str(path)


def symlink_entry(name: str, target: str) -> tuple[zipfile.ZipInfo, bytes]:
    info = zipfile.ZipInfo(name)
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    return info, target.encode()


def _entry_headers(data: bytearray, name: str, local: bool = True):
    """(the general purpose flags' offset, the name's offset) of every header of entry ``name`` in the zip bytes
    ``data``: its central directory header and, with ``local``, its local header."""
    kinds = ((b"PK\x03\x04", 6, 26, 30),) if local else ()
    for sig, flags, length, start in (*kinds, (b"PK\x01\x02", 8, 28, 46)):
        at = data.find(sig)
        while at >= 0:
            n = int.from_bytes(data[at + length:at + length + 2], "little")
            if bytes(data[at + start:at + start + n]) == name.encode():
                yield at + flags, at + start
            at = data.find(sig, at + 4)


def encrypted(path: Path, name: str) -> None:
    """Set the 'encrypted' flag (general purpose bit 0) of entry ``name`` of the zip file ``path``, in its local and
    central directory headers: zipfile then asks for a password to read it (its writer always clears the flag)."""
    data = bytearray(path.read_bytes())
    for flags, _ in list(_entry_headers(data, name)):
        data[flags] |= 0x01
    path.write_bytes(bytes(data))


def nul_named(path: Path, name: str) -> None:
    """Make the first byte of entry ``name``'s name a NUL byte in the central directory of the zip file ``path``:
    zipfile ends a name at its first NUL, so the entry has an empty name (what the SSP fuzz test of ``make
    test-long`` found: zipfile's own ``is_dir`` then failed with an IndexError)."""
    data = bytearray(path.read_bytes())
    for _, start in list(_entry_headers(data, name, local=False)):
        data[start] = 0
    path.write_bytes(bytes(data))


FMU_CASES = {
    "zip-bomb": dict(add=[("resources/bomb.bin", bytes(8 << 20))], expect="ratio above 200"),
    "zip-slip": dict(add=[("../../escaped.txt", b"x")], expect="contains '..'"),
    "absolute-path": dict(add=[("/tmp/cosim-absolute.txt", b"x")], expect="is an absolute path"),
    "symlink": dict(add=[symlink_entry("resources/link", "/etc/passwd")], expect="is a symbolic link"),
    "entity-expansion": dict(md=lambda t: t.replace("<fmiModelDescription", LAUGHS + "<fmiModelDescription", 1),
                             expect="document type declaration"),
    "non-utf8-name": dict(md=lambda t: t.replace('name="kc"', 'name="k\udcffc"'), expect="malformed XML"),
    "duplicate-vr": dict(md=lambda t: t.replace('name="s0" valueReference="10"', 'name="s0" valueReference="9"'),
                         expect="variables 'kc' and 's0' share Real value reference 9"),  # numbered from 1
    "no-binary": dict(drop=lambda n: n.startswith("binaries/"), add=[("binaries/win64/SignalSpringMass.dll", b"MZ")],
                      expect="no binary for this platform (binaries/linux64/SignalSpringMass.so is missing); the "
                             "FMU has binaries for: win64"),
}


@pytest.mark.parametrize("damage, says", [(encrypted, "zip entry '{entry}' is encrypted; refused"),
                                          (nul_named, "a zip entry has an empty name (a damaged archive?); refused")])
def test_damaged_zip_entries_are_one_line_user_errors(built_fmus, tmp_path, capsys, monkeypatch, damage, says):
    """An FMU and an SSP archive with an entry flagged encrypted, or whose central directory gives it an empty name
    (its first byte NUL): what the SSP fuzz test of ``make test-long`` found, zipfile's RuntimeError (a password
    asked for) and IndexError (its own is_dir) escaping. One line naming the archive (and an entry that has a
    name), exit code 2, nothing extracted."""
    fmu = craft(built_fmus, tmp_path, "Damaged.fmu", add=[("resources/key.bin", b"123456789")])
    damage(fmu, "resources/key.bin")
    line = one_line(capsys, 2, "run", scenario(tmp_path, "Damaged.fmu"))
    assert "Damaged.fmu: " + says.format(entry="resources/key.bin") in line, line
    monkeypatch.setenv("COSIM_SSP_CACHE", str(tmp_path / "cache"))
    ssp = Path(_ssp(tmp_path, [("SystemStructure.ssd", SSD.format(dtd="", body="")), ("resources/m.fmu", b"x" * 9)]))
    damage(ssp, "resources/m.fmu")
    line = one_line(capsys, 2, "run", str(ssp))
    assert "hostile.ssp: " + says.format(entry="resources/m.fmu") in line, line
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").rglob("*.fmu"))


@pytest.mark.parametrize("case", list(FMU_CASES))
def test_hostile_fmu_is_one_line_user_error(built_fmus, tmp_path, capsys, case):
    spec = dict(FMU_CASES[case])
    expect = spec.pop("expect")
    md = spec.pop("md", None)
    if md is not None:  # write the non-UTF-8 byte itself: surrogateescape turns \udcff back into 0xff
        spec["md"] = (lambda f: lambda t: f(t).encode("utf-8", "surrogateescape"))(md)
    craft(built_fmus, tmp_path, "Hostile.fmu", **spec)
    line = one_line(capsys, 2, "run", scenario(tmp_path, "Hostile.fmu"))
    assert "Hostile.fmu" in line and expect in line, line
    code, lines = run_cli(capsys, "check", scenario(tmp_path, "Hostile.fmu"))  # the report lists every problem
    assert code == 2 and any("Hostile.fmu" in x and expect in x for x in lines), lines
    assert not (tmp_path.parent / "escaped.txt").exists() and not Path("/tmp/cosim-absolute.txt").exists()


def test_total_uncompressed_size_limit(built_fmus, tmp_path, capsys, monkeypatch):
    craft(built_fmus, tmp_path, "Big.fmu", add=[("resources/data.bin", bytes(range(256)) * 4096)])
    with zipfile.ZipFile(built_fmus["SignalMass"]) as z:  # the other unit stays below the limit
        limit = sum(i.file_size for i in z.infolist()) + 500_000
    monkeypatch.setenv("COSIM_MAX_ARCHIVE_BYTES", str(limit))
    line = one_line(capsys, 2, "run", scenario(tmp_path, "Big.fmu"))
    assert f"Big.fmu: more than {limit} bytes uncompressed (zip bomb?)" in line


def test_1e5_variables_refused_in_bounded_time_and_memory(built_fmus, tmp_path):
    """A real subprocess: CPU time (what the refusal costs, whatever else the machine runs) and peak memory of the
    whole command are measured."""
    extra = "".join(f'<ScalarVariable name="p{i}" valueReference="{1000 + i}" causality="parameter" '
                    f'variability="fixed" initial="exact"><Real start="1.0"/></ScalarVariable>'
                    for i in range(100_000))
    craft(built_fmus, tmp_path, "Huge.fmu", md=lambda t: t.replace("</ModelVariables>", extra + "</ModelVariables>"))
    code = ("import resource, sys; from cosim.cli import main; "
            f"c = main(['run', {scenario(tmp_path, 'Huge.fmu')!r}]); "
            "u = resource.getrusage(resource.RUSAGE_SELF); print(u.ru_utime + u.ru_stime, u.ru_maxrss); sys.exit(c)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert re.search(r"Huge.fmu: 1000\d\d variables, more than cosim's limit of 20000; refused", r.stderr)
    seconds, rss_kb = map(float, r.stdout.split())
    assert seconds < 10.0, seconds  # CPU s of the whole interpreter (imports included): about 3 s idle
    assert rss_kb < 800 * 1024, rss_kb  # whole interpreter with numpy, pandas, lxml: ~300 MB measured


def _ssp(tmp_path: Path, entries: list) -> str:
    path = tmp_path / "hostile.ssp"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for entry, data in entries:
            z.writestr(entry, data)
    return str(path)


SSD = ('<?xml version="1.0" encoding="UTF-8"?>{dtd}<ssd:SystemStructureDescription '
       'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="x">'
       '<ssd:System name="x">{body}</ssd:System></ssd:SystemStructureDescription>')

SSP_CASES = {
    "zip-bomb": ([("SystemStructure.ssd", SSD.format(dtd="", body="")), ("resources/bomb.bin", bytes(8 << 20))],
                 "ratio above 200"),
    "zip-slip": ([("SystemStructure.ssd", SSD.format(dtd="", body="")), ("../escaped.txt", b"x")], "contains '..'"),
    "symlink": ([("SystemStructure.ssd", SSD.format(dtd="", body="")), symlink_entry("resources/a.fmu", "/etc")],
                "is a symbolic link"),
    "entity-expansion": ([("SystemStructure.ssd", SSD.format(dtd=LAUGHS, body="&lol9;"))],
                         "document type declaration"),
    "non-utf8": ([("SystemStructure.ssd", SSD.format(dtd="", body="").encode().replace(b'name="x"', b'name="\xff"'))],
                 "malformed XML"),
}


@pytest.mark.parametrize("case", list(SSP_CASES))
def test_hostile_ssp_is_one_line_user_error(tmp_path, capsys, monkeypatch, case):
    monkeypatch.setenv("COSIM_SSP_CACHE", str(tmp_path / "cache"))
    entries, expect = SSP_CASES[case]
    line = one_line(capsys, 2, "run", _ssp(tmp_path, entries))
    assert "hostile.ssp" in line and expect in line, line
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_binary_toml_is_one_line_user_error(tmp_path, capsys):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe" + bytes(range(256)))
    line = one_line(capsys, 2, "run", str(path))
    assert f"{path}: not a UTF-8 text file (byte 0x89 at offset 0)" in line


def test_non_utf8_set_name_is_one_line_user_error():
    r = subprocess.run([sys.executable, "-m", "cosim.cli", "run", "quarter-car", "--set", b"spr\xffung.m=1"],
                       capture_output=True, timeout=120)
    err = r.stderr.decode("utf-8", "replace")
    assert r.returncode == 2 and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and "unknown component" in err, err


def test_unpacked_folders_removed_after_hostile_runs(built_fmus, tmp_path, capsys, own_tmpdir):
    craft(built_fmus, tmp_path, "Hostile.fmu", add=[symlink_entry("resources/link", "/etc/passwd")])
    one_line(capsys, 2, "run", scenario(tmp_path, "Hostile.fmu"))
    assert [p.name for p in own_tmpdir.iterdir() if re.match(r"cosim_", p.name)] == []


def test_archive_checks_are_fast(tmp_path):
    """The checks read only the zip directory: a 20 000-entry archive is checked in well under a second of CPU."""
    from cosim.fmi.archive import check_zip

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for i in range(20_000):
            z.writestr(f"resources/f{i}.txt", b"")
    t = time.process_time()  # CPU time of this process: other processes (a second test worker) do not count
    with zipfile.ZipFile(buf) as z:
        assert len(check_zip(z, Path("many.zip"))) == 20_000
    assert time.process_time() - t < 1.0


@pytest.mark.parametrize("setting, expect", [
    ("sprung.m=-5", "parameter sprung.m = -5.0 kg (from --set): must be > 0 (range (0, inf)), declared by "
                    "QuarterCarSprung.fmu"),
    ("sprung.m=0", "parameter sprung.m = 0.0 kg (from --set): must be > 0 (range (0, inf))"),
    ("road.amplitude=inf", "parameter road.amplitude = inf m (from --set): must be a finite number"),
    ("road.frequency=nan", "parameter road.frequency = nan Hz (from --set): must be a finite number"),
    ("suspension.c=-1", "parameter suspension.c = -1.0 N.s/m (from --set): outside the range [0, inf)"),
    ("tire.liftoff=2", "parameter tire.liftoff = 2.0 (from --set): outside the range [0, 1]"),
], ids=["negative-mass", "zero-mass", "inf", "nan", "negative-damping", "above-max"])
def test_parameter_out_of_range_is_user_error(capsys, setting, expect):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning leaks either
        line = one_line(capsys, 2, "run", "quarter-car", "--stop-time", "0.01", "--set", setting)
    assert expect in line, line


def test_scenario_value_out_of_range_names_the_file(tmp_path, capsys):
    from cosim.describe.scenario import builtin_path

    text = builtin_path("quarter-car").read_text()
    path = tmp_path / "qc.toml"
    fmu = 'fmu = "QuarterCarSprung.fmu"'
    path.write_text(text.replace(fmu, fmu + "\nparameters = { m = -1.0 }"))
    line = one_line(capsys, 2, "run", str(path), "--stop-time", "0.01")
    assert f"parameter sprung.m = -1.0 kg (from components.sprung.parameters in {path}): must be > 0" in line, line


def test_zero_mass_refused_for_every_runtime(capsys):
    for runtime in ("python", "native"):
        line = one_line(capsys, 2, "run", "quarter-car", "--runtime", runtime, "--set", "unsprung.m=0")
        assert "ZeroDivisionError" not in line and "parameter unsprung.m = 0.0 kg" in line, line



@pytest.mark.parametrize("runtime", ["python", "native"])
def test_run_failure_is_one_line_naming_unit_time_and_cause(capsys, native_fmus, runtime):
    """A mass inside its range but so small that the forces overflow: a run failure, exit 1."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning about the overflow leaks
        line = one_line(capsys, 1, "run", "quarter-car", "--stop-time", "0.01", "--runtime", runtime,
                        "--set", "sprung.m=1e-300")
    assert re.search(r"run failed: unit '\w+' failed at t=[0-9.e-]+ s: fmi2\w+ returned error \(.+\)", line), line


def test_zero_mass_refused_for_the_fmi3_native_units(capsys):
    """The FMI 3.0 build of the native units carries the same ranges (min="0" and the <Positive> annotation)."""
    import shutil

    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    from cosim.build import unit_sources
    from cosim.build.native import build_native, native_dir

    build_native([p for p in unit_sources() if p.parent.name == "quarter_car"], native_dir(3), fmi=3)
    line = one_line(capsys, 2, "run", "quarter-car", "--runtime", "native", "--fmi", "3", "--set", "sprung.m=0")
    assert "parameter sprung.m = 0.0 kg (from --set): must be > 0 (range (0, inf))" in line, line


def test_singular_equilibrium_is_one_line_naming_the_unknowns(tmp_path, capsys):
    """quarter-car with an unknown that acts on nothing (road.frequency, the road held at rest): the Jacobian of
    the equilibrium solve is singular; one line naming it and the residuals it cannot set, exit 2."""
    import cosim.describe.scenario

    root = Path(__file__).resolve().parents[1]
    src = cosim.describe.scenario.builtin_path("quarter-car").read_text()
    src = re.sub(r'fmu = "(\w+\.fmu)"', lambda m: f'fmu = "{root / "fmus" / m.group(1)}"', src)
    path = tmp_path / "singular.toml"
    path.write_text(src.replace('unknowns = ["suspension.delta", "tire.delta"]',
                                'unknowns = ["suspension.delta", "road.frequency"]'))
    line = one_line(capsys, 2, "run", str(path), "--stop-time", "0.01")
    assert line.startswith(f"cosim: error: {path}: [equilibrium]: the equilibrium is singular (Jacobian condition ")
    assert "a change of the unknowns road.frequency (component road) moves no residual" in line
    assert "the residuals sprung.a, unsprung.a (components sprung, unsprung)" in line
