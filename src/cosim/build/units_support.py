"""The units' support package ``cosim_units`` seen from the master: found, read, never imported by name.

The FMUs bundle their own copy of ``cosim_units``; a ``cosim_units`` imported into the master's process
would shadow theirs. So the master finds the package's folder (:func:`units_dir`), reads its data files
(:func:`units_data`: each parameter value has one source, shared by units, references and reports) and,
where a reference must evaluate the units' own functions (roads, balloon physics), loads a module of it
under a private package name (:func:`units_module`).
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from ..paths import PACKAGE_DIR

_PRIVATE = "_cosim_units_for_cosim"


def units_dir() -> Path:
    """Folder of the unit support package cosim_units: installed beside cosim (``src/cosim_units`` links to
    ``models/cosim_units`` in a checkout), else the project's ``models/cosim_units``. Never what
    ``sys.modules`` holds: that is a pythonfmu FMU's bundled copy, in an unpack folder removed with the run."""
    here = PACKAGE_DIR
    for folder in (here.parent / "cosim_units", here.parents[1] / "models" / "cosim_units"):
        if (folder / "__init__.py").is_file():
            return folder
    raise FileNotFoundError(f"cosim_units not found beside {here} (reinstall cosim)")


def units_data(name: str) -> dict[str, Any]:
    """The data file ``cosim_units/data/<name>.json`` (SI values)."""
    return json.loads((units_dir() / "data" / f"{name}.json").read_text(encoding="utf-8"))


def units_module(name: str) -> ModuleType:
    """Module ``cosim_units.<name>`` loaded from the units' folder under a private package name."""
    if _PRIVATE not in sys.modules:
        folder = units_dir()
        spec = importlib.util.spec_from_file_location(_PRIVATE, folder / "__init__.py",
                                                      submodule_search_locations=[str(folder)])
        package = importlib.util.module_from_spec(spec)
        sys.modules[_PRIVATE] = package
        spec.loader.exec_module(package)
    return importlib.import_module(f"{_PRIVATE}.{name}")
