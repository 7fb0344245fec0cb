"""What each system adds to the generic commands ``cosim modes | bode | report`` (and others), by scenario name.

The core imports no system. A system is a package ``cosim.systems.<name>`` (found with
:mod:`importlib.resources` / :mod:`pkgutil`, so a non-editable install works) that, when imported, calls

    from cosim.describe.registry import register
    register("quarter-car", modes=linear_modes, report=..., bode=..., report_arguments=...)

Entries (all optional; every callable takes keyword arguments only). ``parameters`` are the user's settings,
already checked against the scenario: an entry applies them whole to its monolithic model (values from
:func:`cosim.analysis.modes.parameter_values`) and to every run it makes
(:func:`cosim.analysis.settings.run_parameters`), never a selection of them. ``modes``, ``cosim_modes``,
``modes_detail`` and ``bode`` also get ``system``: the scenario as loaded (a user's file of the scenario's
name included), to take the values from and to run.

* ``modes(parameters=dict) -> list[dict]``: the modes of the scenario's *monolithic* linear model, each
  ``{"frequency_hz", "period_s", "damping_ratio", "label"}`` (see :func:`cosim.analysis.modes.mode`);
* ``cosim_modes(parameters=dict, step=float|None, runtime=str) -> list[dict]``: a system-specific
  identification of the co-simulated modes (e.g. hinge-consistent perturbations); default: the generic
  free-response identification of :mod:`cosim.analysis.modes`;
* ``modes_detail(parameters=dict, step=float|None, runtime=str) -> str``: a longer text report
  (``cosim modes --detail``);
* ``bode(**options) -> str`` and ``report(**options) -> str``: the options are the generic ones
  (``parameters``, ``step``, ``stop_time`` (report), ``runtime`` (bode), ``plot_dir``) plus the system's own,
  declared by
  ``bode_arguments(parser)`` / ``report_arguments(parser)`` (an :class:`argparse.ArgumentParser` to add to);
* ``metrics={name: fn(df, parameters=dict) -> float}``: scalar metrics of one run's result (``cosim sweep
  --metric NAME``); ``df`` the run's DataFrame (index time), ``parameters`` the run's settings as given.
  A metric may list the result columns it needs in ``fn.outputs`` (recorded in addition), and give
  ``fn.prepare()``: imports and other one-time work, done once before a local sweep's workers fork (they
  inherit it instead of each repeating it). ``df`` carries no ``attrs``. Repeated registrations add to the
  scenario's metrics (:func:`metrics`);
* ``geometry(shape, parameters=dict, system=System) -> [(xs, ys), ...]``: the system drawn (polylines in m)
  at the coordinates ``shape`` of a monolithic mode (its ``"shape"`` entry); the modes report animates each
  mode with it (``cosim modes --html``);
* ``energy=fn(values) -> array`` (J): the total energy of the scenario's system from the columns listed in
  ``fn.outputs`` (``values``: column -> array over the run); ``fn.conservative`` True (drift of either sign is
  implausible) or False (passive: only a gain); see :func:`cosim.run.invariants.energy_sum`. Checked with every
  result (``df.attrs["checks"]``);
* ``limits={name: fn(values, parameters=dict) -> list[cosim.run.invariants.Check]}``: modelling limits checked
  with every result (``fn.outputs``: the columns read; repeated registrations add);
* any other name (``averaging``, ``bench``, ...) for commands a system adds.

A system package that defines ``SCENARIO`` and a ``modes`` function but does not call :func:`register`
gets its ``modes`` registered for ``SCENARIO`` (convention; called without arguments when it takes no
``parameters``).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import warnings
from collections.abc import Callable
from importlib import resources

_REGISTRY: dict[str, dict[str, Callable]] = {}
_IMPORTED: dict[str, BaseException | None] = {}  # system package -> import error (None: imported)
SYSTEMS_PACKAGE = "cosim.systems"


def register(scenario: str, **entries: Callable) -> None:
    """Register (or extend) what a system provides for ``scenario`` (``metrics`` dicts are merged)."""
    entry = _REGISTRY.setdefault(scenario, {})
    for key, value in entries.items():
        if value is None:
            continue
        if key in ("metrics", "limits"):
            entry.setdefault(key, {}).update(value)
        else:
            entry[key] = value


def system_names() -> list[str]:
    """Names of the system packages under ``cosim/systems`` (not imported)."""
    root = resources.files("cosim") / "systems"
    if not root.is_dir():
        return []
    return sorted(m.name for m in pkgutil.iter_modules([str(root)]) if m.ispkg)


def _import_system(name: str) -> None:
    if name in _IMPORTED:
        return
    try:
        module = importlib.import_module(f"{SYSTEMS_PACKAGE}.{name}")  # the one place the core loads a system
    except Exception as exc:  # noqa: BLE001 - one broken system must not break the commands of the others
        _IMPORTED[name] = exc
        warnings.warn(f"system {name!r} could not be imported: {exc}", stacklevel=2)
        return
    _IMPORTED[name] = None
    scenario, modes = getattr(module, "SCENARIO", None), getattr(module, "modes", None)
    if isinstance(scenario, str) and callable(modes) and "modes" not in _REGISTRY.get(scenario, {}):
        register(scenario, modes=_convention(modes))


def _convention(fn: Callable) -> Callable:
    if "parameters" in inspect.signature(fn).parameters:
        return fn

    def call(parameters: dict | None = None, **_: object) -> list[dict]:
        return fn()

    call.__doc__ = fn.__doc__
    return call


def _owner(scenario: str) -> str | None:
    """The system package whose folder holds the built-in scenario file (None: not a built-in scenario)."""
    from .scenario import builtin_file

    path = builtin_file(scenario)
    if path is None:
        return None
    folder = path.parent
    return folder.name if folder.parent.name == "systems" else None


def discover() -> dict[str, dict[str, Callable]]:
    """Import every system package; the whole registry (scenario -> entries)."""
    for name in system_names():
        _import_system(name)
    return _REGISTRY


def entries(scenario: str) -> dict[str, Callable]:
    """What is registered for ``scenario`` (the owning system is imported first; all systems if not found)."""
    owner = _owner(str(scenario))
    if owner is not None:
        _import_system(owner)
    if str(scenario) not in _REGISTRY:
        discover()
    return dict(_REGISTRY.get(str(scenario), {}))


def lookup(scenario: str, what: str) -> Callable | None:
    """The registered ``what`` of ``scenario`` or None."""
    return entries(scenario).get(what)


def providers(what: str) -> list[str]:
    """Scenarios that register ``what`` (all systems imported)."""
    return sorted(s for s, e in discover().items() if what in e)


def checks_for(scenario: str) -> dict:
    """What the system of ``scenario`` registers for the checks of every result (:mod:`cosim.run.invariants`):
    ``energy`` (a function or None) and ``limits`` (a list). Only the system owning a built-in scenario of that
    name is imported (a user's own scenario imports none; a system registered in this process is found)."""
    owner = _owner(str(scenario))
    if owner is not None:
        _import_system(owner)
    entry = _REGISTRY.get(str(scenario), {})
    return {"energy": entry.get("energy"), "limits": list(entry.get("limits", {}).values())}


def metrics(scenario: str) -> dict[str, Callable]:
    """The metrics registered for ``scenario`` (name -> fn(df, parameters=...) -> float)."""
    return dict(entries(scenario).get("metrics", {}))
