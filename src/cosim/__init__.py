"""cosim: co-simulation of vehicle multibody systems built from FMI 2.0 Co-Simulation units.

Public API: :func:`simulate`, :func:`sweep`, :func:`load`, :func:`parameters`, :func:`report_html`, :class:`System`,
:class:`Execution`, :class:`RunConfig` (every run option, :mod:`cosim.runconfig`).
"""

from .api import simulate
from .execution import Execution
from .htmlreport import report_html
from .parameters import parameters
from .paths import version as _version
from .runconfig import RunConfig
from .scenario import load
from .sweep import sweep
from .system import System

__all__ = ["simulate", "sweep", "load", "parameters", "report_html", "System", "Execution", "RunConfig"]

__version__ = _version()  # one source, the units' version (pyproject: the distribution cosim-toolkit's version)
