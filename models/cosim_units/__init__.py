"""Support package bundled into every cosim FMU (must not import cosim).

A build bundles it as ``cosim_units_<hash>`` (``cosim.build.bundle``): the name is derived from the package's
content, so FMUs built from different support code each import their own copy in a host process, and
FMUs with identical code share one. The master and the native build import it as ``cosim_units``.
"""

from __future__ import annotations

import os
import sys

__version__ = "0.2.0"


class _LivePath(list):
    """The package's ``__path__``, following its content to a live folder.

    A copy shared by several FMUs was imported from the first FMU's unpack folder, which a host may remove
    while later FMUs run (fmpy removes it after each simulation). Submodules imported later and data files
    are then read from another FMU's folder of the same name on ``sys.path`` (pythonfmu puts every FMU's
    resources there): the hashed name fixes the content. A package without a hash in its name (the master's
    ``cosim_units``) keeps its folder."""

    def __iter__(self):  # noqa: ANN204 - list's signature
        if __name__.startswith("cosim_units_") and not any(os.path.isdir(p) for p in list.__iter__(self)):
            live = [os.path.join(e, __name__) for e in sys.path if isinstance(e, str)]
            live = [p for p in live if os.path.isfile(os.path.join(p, "__init__.py"))]
            if live:
                self[:] = live[:1]
        return list.__iter__(self)


__path__ = _LivePath(__path__)  # noqa: PLW0127 - replaces the import system's list


def folder() -> str:
    """The folder the package's files are read from (a live one: see :class:`_LivePath`)."""
    return next(iter(__path__))
