"""Process-wide caches of the Python runtime that outlive the re-imports of a bundled package.

cosim drops an FMU's modules from ``sys.modules`` when the last pythonfmu unit of the process is freed, and the next
unit imports them again (:mod:`cosim.fmi.unpack`), so a cache kept in a module of this package lasts one
``cosim.simulate`` call only. A package bundled into an FMU is named by its content (``cosim_units_<hash>``,
:mod:`cosim.build.bundle`): its caches live in the module ``sys.modules["_cosim_units_shared"]``, by that name, and
serve every later import of the same bytes. An unbundled package (``cosim_units``, imported from the sources) keeps
them in this module. What is cached is a pure function of its key (traced and compiled equations of a unit class
whose module name is content-hashed too, exact-step propagators of a matrix and a step size), so a hit gives the
very values a miss computes. Nothing cached may reach an FMU state: a state is pickled by class name, and a class of
an earlier import is not the one that name finds (tables, for example, are built per instance).
"""

from __future__ import annotations

import re
import sys
import types
from typing import Any

HASHED = re.compile(r"_[0-9a-f]{12}$")  # a bundled module's name: its stem and 12 hex digits of its content's hash
_REGISTRY = "_cosim_units_shared"
_LOCAL: dict[str, dict] = {}


def package_is_hashed() -> bool:
    """True when this package was bundled under its content-hashed name."""
    return bool(HASHED.search(__name__.split(".")[0]))


def cache(kind: str) -> dict:
    """The cache ``kind`` of this package's content (process-wide when bundled, else of this import)."""
    if not package_is_hashed():
        return _LOCAL.setdefault(kind, {})
    reg = sys.modules.get(_REGISTRY)
    if reg is None:
        reg = types.ModuleType(_REGISTRY, "process-wide caches of bundled cosim_units packages (cosim_units.shared)")
        reg.caches = {}
        sys.modules[_REGISTRY] = reg
    return reg.caches.setdefault((__name__.split(".")[0], kind), {})


def remember(store: dict, key: Any, value: Any, limit: int) -> Any:
    """Put ``value`` under ``key``, dropping the oldest entries beyond ``limit``; returns ``value``."""
    store[key] = value
    while len(store) > limit:
        try:
            del store[next(iter(store))]
        except (RuntimeError, KeyError):  # another thread (units of two FMUs) changed the store meanwhile
            break
    return value
