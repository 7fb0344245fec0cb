"""The one path by which a user's settings reach every run of an analysis (``cosim modes | bode | report |
averaging | poincare | lyapunov | bifurcation``, and the systems' own identifications).

An analysis runs the scenario many times with settings of its own (initial perturbations, the forcing
switched off, an approximation it documents as its default). The parameters of each run are composed in
one order, lowest first:

1. the scenario file and the units' defaults (applied by the execution);
2. ``defaults``: what the analysis takes when the user says nothing (e.g. the balloon's modes use the
   first approximation, ``aero.reactions = 0``);
3. ``user``: every ``--set`` of the command line (or ``parameters=`` of the Python call), untouched;
4. ``required``: what defines the analysis's run (the perturbed initial conditions, the forcing held at
   rest): a user setting of one of these names is overridden, as the analysis's docs say.

The monolithic side of an analysis takes its parameter values from the same composition
(:func:`cosim.analysis.modes.parameter_values`), so both sides see one set of values.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..describe.system import System
from ..run.config import RunConfig, build


def run_parameters(user: Mapping | None = None, *, defaults: Mapping | None = None,
                   required: Mapping | None = None) -> dict:
    """The parameters of one analysis run: ``defaults`` < ``user`` < ``required`` (the module docstring)."""
    return {**(defaults or {}), **(user or {}), **(required or {})}


def run_config(user: Mapping | None = None, *, defaults: Mapping | None = None, required: Mapping | None = None,
               config: RunConfig | None = None, **options: Any) -> RunConfig:
    """The :class:`cosim.RunConfig` of one analysis run: ``config`` with ``options`` (its fields, checked as
    :func:`cosim.simulate` checks them) and the parameters of :func:`run_parameters`; no progress bar (an
    analysis runs many short runs)."""
    return build(config, **{"progress": False, **options},
                 parameters=run_parameters(user, defaults=defaults, required=required))


def check_parameters(system: System, parameters: Mapping | None, runtime: str = "auto") -> None:
    """Refuse, before any run, a setting naming no parameter of ``system`` (unknown component or variable,
    value out of range): the same one-line :class:`cosim.errors.UserError` as ``cosim run`` (exit 2)."""
    from ..run.execution import Execution

    # checks the names, types and ranges; loads no FMU
    Execution(system, run_config(parameters, stop_time=max(system.experiment.stop_time, 1.0), runtime=runtime))
