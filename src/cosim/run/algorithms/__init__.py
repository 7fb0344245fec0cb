"""Coupling methods and their registry.

Every method is an :class:`~cosim.run.algorithms.context.Algorithm` subclass with an ``Options`` dataclass
and :class:`~cosim.run.algorithms.context.Capabilities`; it works on a
:class:`~cosim.run.algorithms.context.Context` (units, exchange plan, clock, hooks). Built-in methods:

========================  ==================================================================
``jacobi`` (default)      parallel steps, rate-input extrapolation 0-3, start-up corrector
``jacobi-pc``             Jacobi with a predictor-corrector pass every step
``gauss-seidel``          sequential steps, rate inputs interpolated through the new outputs
``adaptive``, ``ecco``    variable steps (error control with rollback; energy residual PI control)
``constraint``            hinges: predictor/corrector constraint forces (Jacobi for the signals)
``baumgarte``, ``penalty`` hinge fallbacks without rollback / without W
========================  ==================================================================

:func:`register` adds a method (a class, or ``"module:Class"`` imported on first use, which keeps
``import cosim`` light); :func:`make_method` builds one from a name, class or instance and options.
"""

from __future__ import annotations

import importlib
from typing import Any

from .context import Algorithm, Capabilities, Clock, Context, Hooks

_REGISTRY: dict[str, type[Algorithm] | str] = {
    "jacobi": "cosim.run.algorithms.fixed_step:Jacobi",
    "jacobi-pc": "cosim.run.algorithms.fixed_step:JacobiPC",
    "gauss-seidel": "cosim.run.algorithms.gauss_seidel:GaussSeidel",
    "adaptive": "cosim.run.algorithms.adaptive:Adaptive",
    "ecco": "cosim.run.algorithms.adaptive:ECCO",
    "constraint": "cosim.run.algorithms.constraint:HingeCoupling",
    "baumgarte": "cosim.run.algorithms.constraint:BaumgarteCoupling",
    "penalty": "cosim.run.algorithms.constraint:PenaltyCoupling",
}


def register(name: str, cls: type[Algorithm] | str) -> None:
    """Make method ``name`` available to ``simulate(method=name)``, the CLI and scenario files."""
    _REGISTRY[name] = cls


def _resolve(name: str) -> type[Algorithm]:
    entry = _REGISTRY[name]
    if isinstance(entry, str):
        module, _, attr = entry.partition(":")
        entry = _REGISTRY[name] = getattr(importlib.import_module(module), attr)
    return entry


def available_methods() -> dict[str, type[Algorithm]]:
    """All registered methods by name."""
    return {name: _resolve(name) for name in list(_REGISTRY)}


def make_method(method: str | Algorithm | type[Algorithm], **options: Any) -> Algorithm:
    """A coupling method from its name, class or instance; ``options`` are fields of its ``Options``."""
    from ...errors import UserError

    if isinstance(method, Algorithm):
        if options:
            method.set_options(**options)
        return method
    if isinstance(method, type) and issubclass(method, Algorithm):
        return method(**options)
    if method not in _REGISTRY:
        raise UserError(f"unknown method {method!r} (choose from {', '.join(_REGISTRY)})")
    return _resolve(method)(**options)


__all__ = ["Algorithm", "Capabilities", "Clock", "Context", "Hooks", "available_methods", "make_method",
           "register"]
