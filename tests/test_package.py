"""The installable package: a wheel and an sdist built with ``python -m build`` install into a fresh venv
without the checkout, where ``cosim run quarter-car`` works in both runtimes (FMUs built on first use into the
user cache, not site-packages) and ``cosim build --out DIR`` works; the metadata is complete. The checkout
keeps its own ``models/`` and ``fmus/`` (cosim.paths)."""

from __future__ import annotations

import email
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pandas as pd
import pytest

import cosim
from cosim import paths

ROOT = Path(__file__).resolve().parents[1]
if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - 3.10
    import tomli as tomllib

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_checkout_uses_its_own_models_and_fmus(monkeypatch):
    for var in ("COSIM_MODELS", "COSIM_FMUS"):
        monkeypatch.delenv(var, raising=False)
    assert paths.checkout() == ROOT
    assert paths.models_dir() == ROOT / "models" and paths.fmus_dir() == ROOT / "fmus"
    monkeypatch.setenv("COSIM_FMUS", str(ROOT / "elsewhere"))
    monkeypatch.setenv("COSIM_MODELS", str(ROOT / "src"))
    assert paths.fmus_dir() == ROOT / "elsewhere" and paths.models_dir() == ROOT / "src"


def test_user_cache_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("COSIM_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert paths.user_cache() == tmp_path / "cosim"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert paths.user_cache() == Path.home() / ".cache" / "cosim"
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "c"))
    assert paths.user_cache() == tmp_path / "c"


def test_metadata_is_complete():
    project = PYPROJECT["project"]
    assert project["name"] == "cosim-toolkit"  # "cosim" on PyPI is another project
    assert project["scripts"] == {"cosim": "cosim.cli:run"}
    assert {"Homepage", "Documentation", "Source", "Issues", "Changelog"} <= set(project["urls"])
    tested = f"Programming Language :: Python :: {sys.version_info.major}.{sys.version_info.minor}"
    assert tested in project["classifiers"]
    assert project["license"] == "MIT" and project["readme"] == "README.md"
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    first = re.search(r"^## \[?(\d+\.\d+\.\d+)\]?", changelog, re.M)
    assert first and first.group(1) == cosim.__version__  # this release's entry comes first


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "COSIM_MODELS", "COSIM_FMUS", "COSIM_CACHE", "PYTHONHOME")}
    return {**env, **extra}


def _sh(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 1200) -> subprocess.CompletedProcess:
    res = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{cmd}: exit {res.returncode}\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}"
    return res


@pytest.mark.long
def test_wheel_and_sdist_install_and_run_outside_the_checkout(tmp_path, native_fmus):
    """6-11 minutes on the shared 2-core machine (measured 352 s, 653 s): build, a fresh venv with the wheel's
    dependencies from the index (pip's cache reused), runs from a folder outside the checkout with an empty user
    cache; then the sdist installed over it."""
    pytest.importorskip("build", reason="python -m build needs the 'build' package (test extra)")
    dist, work, cache = tmp_path / "dist", tmp_path / "work", tmp_path / "cache"
    work.mkdir()
    env = _clean_env()
    _sh([sys.executable, "-m", "build", "--outdir", dist, ROOT], cwd=tmp_path, env=env)
    version = cosim.__version__
    wheel = dist / f"cosim_toolkit-{version}-py3-none-any.whl"
    sdist = dist / f"cosim_toolkit-{version}.tar.gz"
    assert wheel.is_file() and sdist.is_file(), sorted(p.name for p in dist.iterdir())

    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        meta = email.message_from_bytes(z.read(f"cosim_toolkit-{version}.dist-info/METADATA"))
    assert meta["Name"] == "cosim-toolkit" and meta["Version"] == version
    assert meta["License-Expression"] == "MIT" and meta["Requires-Python"]
    assert len(meta.get_all("Project-URL")) >= 5 and "Programming Language :: Python :: 3.11" in meta.get_all(
        "Classifier")
    for needed in ["cosim/_models/quarter_car/qc_sprung.py", "cosim/_models/cosim_units/data/quarter-car.json",
                   "cosim/build/native/template.c", "cosim/build/native/runtime.h", "cosim/run/_fastloop.c",
                   "cosim/run/_fastloop.h",
                   "cosim/systems/quarter_car/quarter-car.toml", "cosim_units/data/quarter-car.json"]:
        assert needed in names, needed
    assert not [n for n in names if n.endswith(".fmu") or n.endswith(".so")]  # FMUs are built on first use

    venv = tmp_path / "venv"
    _sh([sys.executable, "-m", "venv", venv], cwd=tmp_path, env=env)
    py, exe = venv / "bin" / "python", venv / "bin" / "cosim"
    _sh([py, "-m", "pip", "install", "-q", wheel], cwd=tmp_path, env=env)
    run_env = _clean_env(XDG_CACHE_HOME=str(cache))
    where = _sh([py, "-c", "import cosim, cosim.paths as p; print(cosim.__file__); print(p.checkout())"],
                cwd=work, env=run_env).stdout.split()
    assert where[0].startswith(str(venv)) and where[1] == "None"

    fmus = cache / "cosim" / version / "fmus"
    for runtime in ("python", "native"):
        out = work / f"{runtime}.csv"
        res = _sh([exe, "run", "quarter-car", "--runtime", runtime, "--stop-time", "0.2", "--out", out], cwd=work,
                  env=run_env)
        assert f"{runtime} runtime" in res.stdout + res.stderr
        # the same numbers as the checkout's own build of the same sources, to the last digit written
        here = cosim.simulate("quarter-car", stop_time=0.2, runtime=runtime, progress=False)
        got = pd.read_csv(out, index_col="time")
        pd.testing.assert_frame_equal(got, here[got.columns].rename_axis("time"), check_exact=False, rtol=1e-15,
                                      atol=0)
    assert {f"QuarterCar{n}.fmu" for n in ("Road", "Tire", "Unsprung", "Suspension", "Sprung")} <= {
        p.name for p in fmus.iterdir()}
    assert list((fmus / "native").glob("QuarterCar*.fmu"))
    site = next((venv / "lib").glob("python*/site-packages"))
    assert not list(site.rglob("*.fmu"))  # nothing built into site-packages

    built = work / "built"
    res = _sh([exe, "build", "--out", built], cwd=work, env=run_env)
    models = {p.stem for p in (site / "cosim" / "_models").glob("*/*.py") if p.parent.name != "cosim_units"}
    assert len(list(built.glob("*.fmu"))) == len(models) >= 40, res.stdout[-2000:]

    # the sdist builds and installs too (over the wheel) and runs
    _sh([py, "-m", "pip", "install", "-q", "--force-reinstall", "--no-deps", sdist], cwd=tmp_path, env=env)
    res = _sh([exe, "run", "quarter-car", "--runtime", "python", "--stop-time", "0.05"], cwd=work, env=run_env)
    assert "python runtime" in res.stdout + res.stderr
