"""Fault-injection unit for the hinge's state calls (tests): mass A of the 1-D hinge test whose
``fmi2GetFMUstate`` or ``fmi2SetFMUstate`` fails on purpose.

The body is :class:`cosim_units.points.PointBody` with axis x and one hinge point ``hinge`` (as
``HingeMassA``). Once the unit's time has reached ``fault_time`` (s), the state call named by
``fault_call`` ("get" or "set"; "none": no fault) raises inside the unit: the base class catches the
exception, logs it through the FMU logger with fmi2Error and pythonfmu still returns fmi2OK, the one way a
pythonfmu unit reports a failed state call. The master must stop there (the compiled loop as the Python loop,
with the same message and rows), not go on with a wrong state.

Python runtime only (``native = False``): the fault is Python code in the FMU's state callbacks.
"""

from typing import Any

from cosim_units.points import PointBody


class StateFaultMass(PointBody):
    """1-D point mass (axis x, hinge point ``hinge``, ground spring-damper) whose FMU state calls fail from
    ``fault_time`` (s) on; SI units."""

    native = False  # Python runtime only: no native FMU is built (see the module docstring)
    axes = ("x",)
    points = ("hinge",)

    def declare(self, d) -> None:
        super().declare(d)
        d.parameter("fault_time", 1e30, "s", "unit time from which the state call fault_call fails")
        d.choice("fault_call", "get", ("get", "set", "none"), "FMU state call that fails")

    def _fault(self, call: str) -> None:
        names = [v.name for v in self._spec.reals]
        mode = self._str[[v.name for v in self._spec.strings].index("fault_call")]
        if mode == call and self.time >= self._r[names.index("fault_time")]:
            raise RuntimeError(f"injected state fault: fmi2{call.capitalize()}FMUstate at t={self.time:.6g} s")

    def _get_fmu_state(self) -> dict[str, Any]:
        try:
            self._fault("get")
        except Exception as exc:  # noqa: BLE001 - reported as the base class reports a failed state call
            self._fail("get_fmu_state", exc)
            return {}
        return super()._get_fmu_state()

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            self._fault("set")
        except Exception as exc:  # noqa: BLE001
            self._fail("set_fmu_state", exc)
            return
        super()._set_fmu_state(state)
