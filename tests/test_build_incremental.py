"""Incremental builds (cosim.build.cache) through the real ``cosim build`` command: unchanged units are "up to
date" (content hash of script, support package and build tool; not modification times), a changed script
rebuilds that unit only, a changed support file rebuilds all, a replaced FMU is rebuilt, --force rebuilds."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

MODELS = Path(__file__).resolve().parents[1] / "models"


def build(*args: str) -> dict[str, str]:
    res = subprocess.run([sys.executable, "-m", "cosim.cli", "build", *args], capture_output=True, text=True,
                         timeout=900)
    assert res.returncode == 0, res.stderr
    status = {}
    for line in res.stdout.splitlines():
        word, _, path = line.rpartition(" ")
        status[Path(path).stem] = word
    return status


@pytest.fixture()
def models(tmp_path) -> Path:
    """A models folder of its own: the support package and the two oscillator units."""
    root = tmp_path / "models"
    shutil.copytree(MODELS / "cosim_units", root / "cosim_units", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(MODELS / "oscillators", root / "oscillators", ignore=shutil.ignore_patterns("__pycache__"))
    return root


@pytest.mark.parametrize("native", [False, True], ids=["pythonfmu", "native"])
def test_unchanged_units_are_not_rebuilt(models, tmp_path, native):
    out = tmp_path / "fmus"
    opts = ["--native"] if native else []
    run = [*opts, "--out", str(out), "--models", str(models)]
    assert build(*run) == {"SignalMass": "built", "SignalSpringMass": "built"}
    fmu = out / "SignalMass.fmu"
    first = fmu.read_bytes()
    mtime = fmu.stat().st_mtime_ns
    assert build(*run) == {"SignalMass": "up to date", "SignalSpringMass": "up to date"}
    assert fmu.stat().st_mtime_ns == mtime
    script = models / "oscillators" / "sig_mass.py"
    os.utime(script, ns=(mtime + 10**9, mtime + 10**9))  # a newer time alone changes nothing
    assert build(*run) == {"SignalMass": "up to date", "SignalSpringMass": "up to date"}
    script.write_text(script.read_text() + "\n# changed\n")
    assert build(*run) == {"SignalMass": "built", "SignalSpringMass": "up to date"}
    support = models / "cosim_units" / "mechanics.py"
    support.write_text(support.read_text() + "\n# changed\n")
    assert build(*run) == {"SignalMass": "built", "SignalSpringMass": "built"}
    fmu.write_bytes(first[:100])  # an FMU that is not the one built is built again
    assert build(*run) == {"SignalMass": "built", "SignalSpringMass": "up to date"}
    assert build(*run, "--force") == {"SignalMass": "built", "SignalSpringMass": "built"}


def test_concurrent_native_builds_of_one_folder_compile_each_unit_once(models, tmp_path):
    """Two ``cosim build --native`` commands started together into one folder (as two test workers do): the
    folder's lock lets one compile, the other then finds both units up to date; no temporary file is left and
    every FMU is a complete archive."""
    import zipfile

    out = tmp_path / "fmus"
    cmd = [sys.executable, "-m", "cosim.cli", "build", "--native", "--out", str(out), "--models", str(models)]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    words: dict[str, list[str]] = {}
    for proc in procs:
        stdout, stderr = proc.communicate(timeout=900)
        assert proc.returncode == 0, stderr
        for line in stdout.splitlines():
            word, _, path = line.rpartition(" ")
            words.setdefault(Path(path).stem, []).append(word)
    assert {name: sorted(w) for name, w in words.items()} == {"SignalMass": ["built", "up to date"],
                                                             "SignalSpringMass": ["built", "up to date"]}
    assert not list(out.glob("*.part")) and not list(out.glob(".*.part"))
    for name in words:
        with zipfile.ZipFile(out / f"{name}.fmu") as z:
            assert z.testzip() is None and f"binaries/linux64/{name}.so" in z.namelist()
