"""Fault-injection unit for the hinge's state calls (tests): mass A of the 1-D hinge test whose
``fmi2GetFMUstate``, ``fmi2SetFMUstate`` or ``fmi2DoStep`` fails on purpose.

The body is :class:`cosim_units.points.PointBody` with axis x and one hinge point ``hinge`` (as
``HingeMassA``). Once the unit's time has reached ``fault_time`` (s), the call named by ``fault_call``
("get" or "set", a state call; "step", the step; "none": no fault) raises inside the unit after
``fault_after`` such calls succeeded (counted over the instance's life: a restored state does not reset the
count, so a start-up window's second run can fail where its first did not). The base class catches the
exception and logs it through the FMU logger with fmi2Error; pythonfmu then returns fmi2OK for a state call,
the one way a pythonfmu unit reports a failed state call, and fmi2Error for a step. The master must stop there
(the compiled loop as the Python loop, with the same message and rows), not go on with a wrong state.

Python runtime only (``native = False``): the fault is Python code in the FMU's state callbacks.
"""

from typing import Any, ClassVar

from cosim_units.points import PointBody


class StateFaultMass(PointBody):
    """1-D point mass (axis x, hinge point ``hinge``, ground spring-damper) whose FMU state calls fail from
    ``fault_time`` (s) on; SI units."""

    native = False  # Python runtime only: no native FMU is built (see the module docstring)
    axes = ("x",)
    points = ("hinge",)

    def declare(self, d) -> None:
        super().declare(d)
        d.parameter("fault_time", 1e30, "s", "unit time from which the call fault_call fails")
        d.choice("fault_call", "get", ("get", "set", "step", "none"), "FMI call that fails (FMU state calls, doStep)")
        d.parameter("fault_after", 0.0, "1", "calls of fault_call from fault_time on that succeed before it fails",
                    min=0.0)

    _made: ClassVar[dict[int, int]] = {}  # per instance: its calls of fault_call from fault_time on (not its state)

    def _fault(self, call: str) -> None:
        names = [v.name for v in self._spec.reals]
        mode = self._str[[v.name for v in self._spec.strings].index("fault_call")]
        if mode == call and self.time >= self._r[names.index("fault_time")]:
            made = self._made.get(id(self), 0)
            self._made[id(self)] = made + 1
            if made >= self._r[names.index("fault_after")]:
                what = "step fault: fmi2DoStep" if call == "step" else f"state fault: fmi2{call.capitalize()}FMUstate"
                raise RuntimeError(f"injected {what} at t={self.time:.6g} s")

    def _step(self, t: float, h: float) -> None:
        self._fault("step")
        super()._step(t, h)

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
