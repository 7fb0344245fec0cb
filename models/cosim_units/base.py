"""Common base class of every cosim FMU unit (pythonfmu ``Fmi2Slave``).

What the base adds to pythonfmu, and why:

* Exception safety. An exception escaping a pythonfmu callback returns fmi2Fatal, loses its message and
  can crash the host. Every callback is wrapped: the exception is logged through the FMU logger with
  status error and the callback reports failure (``do_step`` returns False, getters return NaN).
* SI units. Each variable is declared with a unit string (any product of SI symbols, parsed by
  :mod:`.dimensions`); the unit is written into the description text *and* into ``modelDescription.xml``
  (``UnitDefinitions`` and the ``unit`` attribute), which pythonfmu's API lacks.
* Direct feedthrough. Outputs declare the inputs they depend on; the dependency lists are written into
  ``ModelStructure`` so a master can order algebraic evaluations. Outputs are ``initial="calculated"``
  (no start value: their values exist after initialization) and listed in ``InitialUnknowns`` with the
  parameters and inputs they are computed from, when the unit declares them (``initial=[...]``).
* Ports and rate inputs. Mechanical ports and "rate" inputs (slope of an input within a step) are written
  as a ``VendorAnnotations/Tool[@name='cosim']`` block; other tools ignore it.
* Full-state rollback. ``_get_fmu_state`` copies every instance attribute (not only registered
  variables), so restoring a state gives a bit-identical continuation.

Units in the unit form (:class:`cosim_units.form.FormUnit`) derive from this class for its exception-safe
fault reporting and the pythonfmu lifetime workarounds. A unit written directly on :class:`Unit` (hand-written
``step``) exists in the Python runtime only: it sets the class attribute ``native = False`` and
``cosim build --native`` skips it with a note (``models/bench/fault_unit.py``).

Order of calls (FMI 2.0 CS): instantiate -> setup_experiment -> enter_initialization_mode -> set
parameters/inputs -> exit_initialization_mode (calls :meth:`Unit.initialize`) -> [set inputs -> do_step
(calls :meth:`Unit.step`) -> get outputs]* -> terminate.
"""

from __future__ import annotations

import copy
import math
import pickle
import traceback
from collections.abc import Callable
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .dimensions import UnitError, dimension, fmi_base_unit
from .wrapper_lifetime import hold_library, hold_module_dict

# Attributes of the pythonfmu machinery that are not model state.
_NOT_STATE = frozenset(
    {"vars", "log_queue", "guid", "instance_name", "resources", "visible", "_meta", "_getters", "_setters"}
)


class _Meta:
    """Declarations collected while variables are registered (build-time XML extras)."""

    def __init__(self) -> None:
        self.units: dict[str, str] = {}
        self.depends: dict[str, list[str]] = {}
        self.initial: dict[str, list[str] | None] = {}
        self.ports: list[dict[str, str]] = []
        self.rates: dict[str, str] = {}
        self.choices: dict[str, tuple[str, ...]] = {}


class Unit(Fmi2Slave):
    """Exception-safe pythonfmu slave with units, dependencies, ports and full-state rollback.

    Subclasses declare variables in ``__init__`` with :meth:`parameter`, :meth:`input`, :meth:`output`
    and implement :meth:`initialize` (optional) and :meth:`step`.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls._hold_module_dict()

    @classmethod
    def _hold_module_dict(cls) -> None:
        """Compensate the wrapper's release of the module dictionary (see :mod:`.wrapper_lifetime`): one
        reference when the class is defined and one per instance (one instance per instantiation)."""
        hold_module_dict(cls.__module__)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._hold_module_dict()
        hold_library(self.resources)
        self._meta = _Meta()
        self._getters: dict[int, Callable[[], float]] = {}
        self._setters: dict[int, Callable[[float], None]] = {}
        self.time = 0.0
        self.fault: str = ""

    # ------------------------------------------------------------------ declarations
    def register_variable(self, var: Any, nested: bool = True) -> None:
        """pythonfmu's registration with value references numbered from 1 (pythonfmu starts at 0), as the
        unit-form units number theirs: OMSimulator reads FMI 3.0 ``dependencies`` as one-based indices and
        refuses 0, and one numbering serves both FMI versions. Variables here are always flat (``nested``
        is ignored: their getters and setters are given or read the attribute of the same name)."""
        vr = len(self.vars) + 1
        self.vars[vr] = var
        var.value_reference = vr
        if var.getter is None:
            var.getter = lambda: getattr(self, var.local_name)
        if var.setter is None and hasattr(self, var.local_name) and var.variability != Fmi2Variability.constant:
            var.setter = lambda v: setattr(self, var.local_name, v)

    def _declare(
        self,
        name: str,
        causality: Fmi2Causality,
        unit: str,
        description: str,
        start: float,
        variability: Fmi2Variability,
        getter: Callable[[], float] | None,
        setter: Callable[[float], None] | None,
    ) -> None:
        try:
            dimension(unit)
        except UnitError as exc:
            raise ValueError(f"{type(self).__name__}.{name}: {exc}") from None
        attr = name.replace(".", "_")
        if getter is None:
            setattr(self, attr, float(start))

            def getter(attr: str = attr) -> float:
                return getattr(self, attr)

        if setter is None and causality != Fmi2Causality.output:

            def setter(value: float, attr: str = attr) -> None:
                setattr(self, attr, float(value))

        initial = Fmi2Initial.calculated if causality == Fmi2Causality.output else None
        var = Real(
            name,
            causality=causality,
            description=f"{description} [{unit}]",
            variability=variability,
            initial=initial,
            getter=getter,
            setter=setter,
        )
        self.register_variable(var, nested=False)
        self._getters[var.value_reference] = getter
        if setter is not None:
            self._setters[var.value_reference] = setter
        self._meta.units[name] = unit

    def parameter(self, name: str, start: float, unit: str, description: str, tunable: bool = False) -> None:
        """Declare a real parameter stored in attribute ``name`` (dots become underscores)."""
        variability = Fmi2Variability.tunable if tunable else Fmi2Variability.fixed
        self._declare(name, Fmi2Causality.parameter, unit, description, start, variability, None, None)

    def string_parameter(self, name: str, start: str, description: str, choices: tuple[str, ...]) -> None:
        """Declare a fixed string parameter restricted to ``choices`` (checked at initialization)."""
        setattr(self, name, start)

        def setter(value: str) -> None:
            setattr(self, name, str(value))

        var = String(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                     description=f"{description}; one of {', '.join(choices)}",
                     getter=lambda: getattr(self, name), setter=setter)
        self.register_variable(var, nested=False)
        self._meta.choices[name] = choices

    def input(self, name: str, start: float, unit: str, description: str, rate_of: str | None = None) -> None:
        """Declare a continuous real input; ``rate_of`` marks it as the time slope of another input."""
        self._declare(name, Fmi2Causality.input, unit, description, start, Fmi2Variability.continuous, None, None)
        if rate_of is not None:
            self._meta.rates[rate_of] = name

    def output(
        self,
        name: str,
        unit: str,
        description: str,
        getter: Callable[[], float] | None = None,
        depends: list[str] | tuple[str, ...] = (),
        start: float = 0.0,
        initial: list[str] | tuple[str, ...] | None = None,
    ) -> None:
        """Declare a continuous output (``initial="calculated"``): ``depends`` lists the inputs it depends on
        directly, ``initial`` the parameters and inputs its value after initialization is computed from (None:
        not declared, every parameter and input assumed). ``start`` is the attribute's value before
        initialization (not written into the model description)."""
        self._declare(name, Fmi2Causality.output, unit, description, start, Fmi2Variability.continuous, getter, None)
        self._meta.depends[name] = list(depends)
        self._meta.initial[name] = None if initial is None else list(initial)

    def port(self, name: str, kind: str, **variables: str) -> None:
        """Declare a mechanical port: ``kind`` is 'body' (x, v, a out; f in) or 'element' (x, v in; f out).

        Sign convention: x, v, a positive along the port axis (up for vertical ports); f is the force the
        element applies *on the body* at the port, positive along the axis. Power into the body: f * v.
        """
        self._meta.ports.append({"name": name, "kind": kind, **variables})

    # ------------------------------------------------------------------ hooks for subclasses
    def initialize(self) -> None:
        """Called once when initialization mode ends (parameters and inputs are final)."""

    def step(self, t: float, h: float) -> None:
        """Advance the unit's own dynamics from ``t`` over ``h`` seconds."""
        raise NotImplementedError

    # ------------------------------------------------------------------ exception-safe FMI callbacks
    def _fail(self, where: str, exc: BaseException) -> None:
        self.fault = f"{where}: {type(exc).__name__}: {exc}"
        self.log(f"{self.fault}\n{traceback.format_exc()}", Fmi2Status.error)

    def exit_initialization_mode(self) -> bool:
        try:
            for name, choices in self._meta.choices.items():
                if getattr(self, name) not in choices:
                    raise ValueError(f"{name}={getattr(self, name)!r} is not one of {', '.join(choices)}")
            self.initialize()
            return True
        except Exception as exc:  # noqa: BLE001 - must never escape into the host
            self._fail("exit_initialization_mode", exc)
            return False

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if self.fault:
                self.log(f"unit is in error since {self.fault}", Fmi2Status.error)
                return False
            self.step(current_time, step_size)
            self.time = current_time + step_size
            return True
        except Exception as exc:  # noqa: BLE001
            self._fail(f"do_step(t={current_time:.9g} s, h={step_size:.3g} s)", exc)
            return False

    def get_real(self, vrs: list[int]) -> list[float]:
        try:
            getters = self._getters
            return [float(getters[vr]()) for vr in vrs]
        except Exception as exc:  # noqa: BLE001
            self._fail("get_real", exc)
            return [math.nan] * len(vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        try:
            setters = self._setters
            for vr, value in zip(vrs, values):
                setters[vr](value)
        except Exception as exc:  # noqa: BLE001
            self._fail("set_real", exc)

    def get_integer(self, vrs: list[int]) -> list[int]:
        try:
            return super().get_integer(vrs)
        except Exception as exc:  # noqa: BLE001
            self._fail("get_integer", exc)
            return [0] * len(vrs)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        try:
            super().set_integer(vrs, values)
        except Exception as exc:  # noqa: BLE001
            self._fail("set_integer", exc)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        try:
            return super().get_boolean(vrs)
        except Exception as exc:  # noqa: BLE001
            self._fail("get_boolean", exc)
            return [False] * len(vrs)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        try:
            super().set_boolean(vrs, values)
        except Exception as exc:  # noqa: BLE001
            self._fail("set_boolean", exc)

    def get_string(self, vrs: list[int]) -> list[str]:
        try:
            return super().get_string(vrs)
        except Exception as exc:  # noqa: BLE001
            self._fail("get_string", exc)
            return [""] * len(vrs)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        try:
            super().set_string(vrs, values)
        except Exception as exc:  # noqa: BLE001
            self._fail("set_string", exc)

    def _get_fmu_state(self) -> dict[str, Any]:
        try:
            return copy.deepcopy({k: v for k, v in self.__dict__.items() if k not in _NOT_STATE})
        except Exception as exc:  # noqa: BLE001
            self._fail("get_fmu_state", exc)
            return {}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            self.__dict__.update(copy.deepcopy(state))
        except Exception as exc:  # noqa: BLE001
            self._fail("set_fmu_state", exc)

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return pickle.loads(state)

    # ------------------------------------------------------------------ build-time XML
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's description plus units, output dependencies, initial unknowns, the cosim annotation;
        generationTool names cosim (the Python runtime, as for the unit form)."""
        from . import __version__

        root = super().to_xml(model_options or {})
        root.set("generationTool", f"cosim {__version__} (python runtime)")
        meta = self._meta
        names = [v.name for v in self.vars.values()]
        index = {n: i + 1 for i, n in enumerate(names)}
        for sv in root.iter("ScalarVariable"):
            real = sv.find("Real")
            if real is not None and sv.get("name") in meta.units:
                real.set("unit", meta.units[sv.get("name")])
        position = list(root).index(root.find("CoSimulation")) + 1
        unit_defs = Element("UnitDefinitions")
        for unit in sorted(set(meta.units.values())):
            u = SubElement(unit_defs, "Unit", {"name": unit})
            SubElement(u, "BaseUnit", fmi_base_unit(unit))
        root.insert(position, unit_defs)
        annotations = Element("VendorAnnotations")
        tool = SubElement(annotations, "Tool", {"name": "cosim"})
        block = SubElement(tool, "CosimUnit")  # the schema allows one element per Tool
        ports = SubElement(block, "Ports")
        for p in meta.ports:
            SubElement(ports, "Port", p)
        rates = SubElement(block, "Rates")
        for of, rate in meta.rates.items():
            SubElement(rates, "Rate", {"input": of, "rate": rate})
        root.insert(list(root).index(root.find("ModelVariables")), annotations)
        outputs = root.find("ModelStructure/Outputs")
        if outputs is not None:
            for unknown in outputs:
                name = names[int(unknown.get("index")) - 1]
                deps = meta.depends.get(name, [])
                unknown.set("dependencies", " ".join(str(index[d]) for d in deps))
                if deps:
                    unknown.set("dependenciesKind", " ".join("dependent" for _ in deps))
            initial = SubElement(root.find("ModelStructure"), "InitialUnknowns")
            for unknown in outputs:  # every output is initial="calculated"
                attrs = {"index": unknown.get("index")}
                known = meta.initial.get(names[int(attrs["index"]) - 1])
                if known is not None:
                    attrs["dependencies"] = " ".join(str(i) for i in sorted(index[d] for d in known))
                SubElement(initial, "Unknown", attrs)
        return root
