"""Where cosim finds the unit sources and keeps what it builds.

In a checkout (``pyproject.toml`` and ``models/`` two folders above this file, an editable install too) the
unit sources are the project's ``models/`` and built FMUs go to its ``fmus/``. An installed wheel carries the
unit sources as package data (``cosim/_models``, copied from ``models/`` at build time) and builds its FMUs on
first use into a user cache, ``~/.cache/cosim/<version>/fmus`` (under ``$XDG_CACHE_HOME`` or ``$COSIM_CACHE``
when set), never into site-packages. ``$COSIM_MODELS`` and ``$COSIM_FMUS`` override both.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

_HERE = Path(__file__).resolve().parent
PACKAGE_DIR = _HERE
"""The folder of the cosim package (src/cosim in a checkout)."""
SOURCE_DIR = _HERE.parent
"""The folder holding the cosim package: what a child process puts on its PYTHONPATH to import it."""


@functools.cache
def checkout() -> Path | None:
    """The project folder when cosim runs from a checkout (source tree or editable install), else None (looked
    at once per process: the package does not move out of its tree while it runs; each FMU lookup asked 3 times)."""
    root = _HERE.parents[1]
    return root if (root / "pyproject.toml").is_file() and (root / "models").is_dir() else None


def user_cache() -> Path:
    """cosim's cache folder: $COSIM_CACHE, else $XDG_CACHE_HOME/cosim, else ~/.cache/cosim."""
    if os.environ.get("COSIM_CACHE"):
        return Path(os.environ["COSIM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cosim"


@functools.cache
def version() -> str:
    """The version of cosim's units (the one the FMUs report; the distribution's version)."""
    from .build.units_support import units_dir

    for line in (units_dir() / "__init__.py").read_text(encoding="utf-8").splitlines():
        if line.startswith("__version__"):
            return line.split("=", 1)[1].strip().strip("\"'")
    raise RuntimeError(f"{units_dir() / '__init__.py'}: no __version__")


def models_dir() -> Path:
    """The unit sources: $COSIM_MODELS, else the checkout's ``models/``, else the installed package data."""
    if os.environ.get("COSIM_MODELS"):
        return Path(os.environ["COSIM_MODELS"])
    root = checkout()
    return root / "models" if root is not None else _HERE / "_models"


def fmus_dir() -> Path:
    """Built FMUs: $COSIM_FMUS, else the checkout's ``fmus/``, else ``<user cache>/<version>/fmus``."""
    if os.environ.get("COSIM_FMUS"):
        return Path(os.environ["COSIM_FMUS"])
    root = checkout()
    return root / "fmus" if root is not None else user_cache() / version() / "fmus"
