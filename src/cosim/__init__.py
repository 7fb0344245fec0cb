"""cosim: co-simulation of vehicle multibody systems built from FMI 2.0 Co-Simulation units.

Public API: :func:`simulate`, :func:`load`, :class:`System`, :class:`Execution`.
"""

from .api import simulate
from .execution import Execution
from .scenario import load
from .system import System

__all__ = ["simulate", "load", "System", "Execution"]
from importlib.metadata import version as _version

__version__ = _version("cosim")
