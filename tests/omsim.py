"""OMSimulator 3.0 (``../shared/tools/omsimulator``, see its README) for the interoperability tests.

One small helper shared by every test that runs cosim's FMUs or SSPs in OMSimulator's command-line tool:
:func:`omsimulator` finds the installation (``$COSIM_OMSIMULATOR``, an ``omsinstall`` folder) or unpacks
the archive once per machine into the temporary folder, and skips the calling test with the reason when
neither is possible; :func:`run` runs the tool. pythonfmu FMUs need libpython preloaded and numpy
importable in its process (:func:`python_fmu_env`), as in any non-Python host.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import tarfile
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ARCHIVES = ROOT.parent / "shared" / "tools" / "omsimulator"


def _install() -> Path | str:
    """The ``omsinstall`` folder, or why there is none."""
    given = os.environ.get("COSIM_OMSIMULATOR")
    if given:
        folder = Path(given)
        found = (folder / "bin" / "OMSimulator").is_file()
        return folder if found else f"COSIM_OMSIMULATOR={given}: no bin/OMSimulator there"
    archives = sorted(ARCHIVES.glob("omsimulator-*-linux64.tgz"))
    if not archives:
        return f"OMSimulator not set up: no omsimulator-*-linux64.tgz in {ARCHIVES} (or set COSIM_OMSIMULATOR)"
    target = Path(tempfile.gettempdir()) / f"cosim-{archives[-1].name.removesuffix('.tgz')}"
    if not (target / "omsinstall" / "bin" / "OMSimulator").is_file():
        partial = Path(tempfile.mkdtemp(prefix=target.name + ".", dir=target.parent))
        with tarfile.open(archives[-1]) as tar:
            tar.extractall(partial, filter="fully_trusted")
        try:
            partial.rename(target)  # atomic: a concurrent test session unpacked it first, then this fails
        except OSError:
            import shutil

            shutil.rmtree(partial, ignore_errors=True)
    return target / "omsinstall"


def omsimulator() -> Path:
    """The command-line tool ``bin/OMSimulator``; skips the calling test (with the reason) if unavailable."""
    folder = _install()
    if isinstance(folder, str):
        pytest.skip(folder)
    tool = folder / "bin" / "OMSimulator"
    probe = subprocess.run([str(tool), "--version"], capture_output=True, text=True, timeout=60)
    if probe.returncode != 0:
        pytest.skip(f"{tool} does not run here: {(probe.stderr or probe.stdout).strip()[-300:]}")
    return tool


def python_fmu_env() -> dict[str, str]:
    """Environment for OMSimulator running pythonfmu FMUs: this interpreter's libpython preloaded, numpy
    importable (the recipe of docs/interop.md)."""
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    return {"PATH": os.environ.get("PATH", ""), "LD_PRELOAD": str(libpython), "PYTHONHOME": sys.base_prefix,
            "PYTHONPATH": str(Path(__import__("numpy").__file__).parents[1])}


def run(tool: Path, args: list[str], cwd: Path, env: dict[str, str] | None = None,
        timeout: float = 600) -> subprocess.CompletedProcess:
    """Run OMSimulator with ``args`` in ``cwd`` (it writes its temporary folders there)."""
    return subprocess.run([str(tool), *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout)
