"""Build the Python FMU units of ``models/`` with pythonfmu.

Every top-level ``models/*.py`` script is one unit. Each FMU bundles the support package
``models/cosim_units`` (unique name, never imports cosim) so it runs where cosim is not installed.
FMUs are built with state save/restore and serialization enabled and ``needsExecutionTool=false``.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from pathlib import Path

from .errors import UserError

PROJECT_ROOT = Path(__file__).resolve().parents[2]
SUPPORT_PACKAGE = "cosim_units"


def models_dir() -> Path:
    """The unit sources: $COSIM_MODELS, else the project's ``models/``."""
    return Path(os.environ.get("COSIM_MODELS", PROJECT_ROOT / "models"))


def fmus_dir() -> Path:
    """Where built FMUs go and are looked up: $COSIM_FMUS, else the project's ``fmus/``."""
    return Path(os.environ.get("COSIM_FMUS", PROJECT_ROOT / "fmus"))


def unit_sources(src: Path | None = None) -> list[Path]:
    """All unit scripts (one FMU each) in ``src``."""
    src = src or models_dir()
    if not src.is_dir():
        raise UserError(f"{src}: models folder not found (set COSIM_MODELS or pass --models)")
    return sorted(p for p in src.glob("*.py") if not p.name.startswith("_"))


def build_unit(script: Path, out: Path) -> Path:
    """Build one unit script into ``out``; returns the FMU path (named after the model class)."""
    from pythonfmu import FmuBuilder

    out.mkdir(parents=True, exist_ok=True)
    support = script.parent / SUPPORT_PACKAGE
    sink = io.StringIO()
    loaded = set(sys.modules)
    try:
        with contextlib.redirect_stdout(sink):
            fmu = FmuBuilder.build_FMU(
                script, dest=out, project_files=[support] if support.is_dir() else [],
                canGetAndSetFMUstate=True, canSerializeFMUstate=True, needsExecutionTool=False,
            )
    finally:
        # pythonfmu imports the script at build time; an FMU instantiated later in this process must not
        # find that module in sys.modules (its wrapper then corrupts it and the process can crash).
        for name in set(sys.modules) - loaded:
            if name == script.stem:
                del sys.modules[name]
    return Path(fmu)


def build_all(out: Path | None = None, src: Path | None = None) -> list[Path]:
    """Build every unit of ``src`` (default ``models/``) into ``out`` (default ``fmus/``)."""
    out = out or fmus_dir()
    return [build_unit(script, out) for script in unit_sources(src)]


def find_fmu(name: str, search: list[Path]) -> Path:
    """Locate ``name`` (an .fmu file name or path) in ``search`` then ``fmus/``; build it if missing.

    A missing FMU whose model class is in ``models/`` is built on demand, so a fresh checkout runs.
    """
    candidate = Path(name)
    if candidate.is_absolute() and candidate.exists():
        return candidate
    for folder in [*search, fmus_dir()]:
        if (folder / candidate).exists():
            return folder / candidate
    stem = candidate.stem
    try:
        scripts = unit_sources()
    except UserError:
        scripts = []
    for script in scripts:
        if _class_name(script) == stem:
            return build_unit(script, fmus_dir())
    places = ", ".join(str(p) for p in [*search, fmus_dir()])
    raise UserError(f"FMU {name!r} not found in {places}; run `cosim build` or fix the path")


def _class_name(script: Path) -> str | None:
    import ast

    tree = ast.parse(script.read_text())
    classes = [n.name for n in tree.body if isinstance(n, ast.ClassDef)]
    return classes[-1] if classes else None
