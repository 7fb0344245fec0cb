"""cosim: co-simulation of vehicle multibody systems built from FMI 2.0 Co-Simulation units.

Public API: :func:`simulate`, :func:`sweep`, :func:`load`, :func:`parameters`, :func:`report_html`, :class:`System`,
:class:`Execution`, :class:`RunConfig` (every run option, :mod:`cosim.run.config`).
"""

from .analysis.sweep import sweep
from .api import simulate
from .describe.parameters import parameters
from .describe.scenario import load
from .describe.system import System
from .paths import version as _version
from .report.html import report_html
from .run.config import RunConfig
from .run.execution import Execution

__all__ = ["simulate", "sweep", "load", "parameters", "report_html", "System", "Execution", "RunConfig"]

__version__ = _version()  # one source, the units' version (pyproject: the distribution cosim-toolkit's version)
