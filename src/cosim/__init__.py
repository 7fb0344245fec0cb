"""cosim: co-simulation of vehicle multibody systems built from FMI 2.0 Co-Simulation units.

Public API: :func:`simulate`, :func:`sweep`, :func:`load`, :class:`System`, :class:`Execution`.
"""

from .api import simulate
from .execution import Execution
from .scenario import load
from .sweep import sweep
from .system import System

__all__ = ["simulate", "sweep", "load", "System", "Execution"]
from importlib.metadata import version as _version

__version__ = _version("cosim")
