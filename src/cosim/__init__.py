"""cosim: co-simulation of vehicle multibody systems built from FMI 2.0 Co-Simulation units.

Public API: :func:`simulate`, :func:`sweep`, :func:`load`, :func:`parameters`, :func:`report_html`, :class:`System`,
:class:`Execution`.
"""

from .api import simulate
from .execution import Execution
from .htmlreport import report_html
from .parameters import parameters
from .scenario import load
from .sweep import sweep
from .system import System

__all__ = ["simulate", "sweep", "load", "parameters", "report_html", "System", "Execution"]
from importlib.metadata import version as _version

__version__ = _version("cosim")
