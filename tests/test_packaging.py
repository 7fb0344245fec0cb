"""Packaging: an editable install into a fresh venv prints no setuptools warnings, and every package under
src/ is installed (automatic discovery, so a new subpackage cannot be forgotten)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SETUPTOOLS_WARNING = re.compile(r"SetuptoolsDeprecationWarning|SetuptoolsWarning|BuildBackendWarning|"
                                r"InformationOnly|is deprecated|Package would be ignored|Editable installation\.")


def test_editable_install_prints_no_setuptools_warnings(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    # -v shows the build backend's own output with any pip version; --no-deps: the build is what is checked
    res = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-v", "--no-deps", "-e", str(ROOT)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    found = [line for line in (res.stdout + res.stderr).splitlines() if SETUPTOOLS_WARNING.search(line)]
    assert found == []
    probe = ("import importlib.util as u; "
             "print(u.find_spec('cosim_units').origin, u.find_spec('cosim_units.data') is not None)")
    out = subprocess.run([str(venv / "bin" / "python"), "-c", probe], capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == [str(ROOT / "src" / "cosim_units" / "__init__.py"), "True"], out.stderr


def test_every_package_folder_is_discovered():
    from setuptools import find_namespace_packages

    found = set(find_namespace_packages(str(ROOT / "src"), include=["cosim*"], exclude=["*.__pycache__"]))
    folders = {".".join(p.parent.relative_to(ROOT / "src").parts) for p in (ROOT / "src").rglob("__init__.py")}
    assert folders <= found and {"cosim.fmi.isolation", "cosim_units", "cosim_units.data"} <= found
