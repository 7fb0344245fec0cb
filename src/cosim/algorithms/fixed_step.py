"""Fixed-step coupling methods. Each method is one class with the same protocol (like solve_ivp's
method classes): ``setup(execution)`` once after the units are initialized, then ``step(t, h)`` per macro
step, which advances every unit to t+h, performs the exchange at t+h and returns the step taken.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..coupling.extrapolation import RateExtrapolator
from ..errors import TerminateRequested

if TYPE_CHECKING:
    from ..execution import Execution
    from ..unit import Unit


def step_units(ex: Execution, units: list[Unit], t: float, h: float,
               extrapolation: RateExtrapolator | None = None) -> TerminateRequested | None:
    """``do_step`` every unit over [t, t+h] (components with ``substeps`` N take N sub-steps with their
    rate inputs evaluated along the step). A termination request does not stop the others: it is
    returned after all units stepped, so the exchange at t+h can still be made."""
    from .multirate import substep_unit

    term = None
    for unit in units:
        try:
            n = ex.substeps.get(unit.name, 1) if ex.substeps else 1
            if n > 1:
                substep_unit(unit, t, h, n, extrapolation)
            else:
                unit.do_step(t, h)
        except TerminateRequested as exc:
            term = term or exc
    return term


class Algorithm:
    """Protocol of a coupling method (subclass and register in :data:`METHODS`)."""

    name = "base"
    variable = False  # True: the method chooses its steps (``next_step`` after each ``step``)

    def setup(self, execution: Execution) -> None:
        self.ex = execution

    def step(self, t: float, h: float) -> float:
        raise NotImplementedError

    def rollback(self, t: float) -> None:
        """The units were restored to their states at ``t`` (discard retry): forget newer history."""
        self.ex.wiring.exchange(t)

    def describe(self) -> str:
        return self.name


class Jacobi(Algorithm):
    """All units step in parallel from the values exchanged at t; rate inputs extrapolated (order 0-2).

    ``iterations`` > 0 makes every step a predictor-corrector: after the predictor the units are rolled
    back (FMU state) and stepped again with the rate inputs *interpolated* through the predicted values
    at t+h. Whatever ``iterations`` is, the first ``order`` steps, which lack the history extrapolation
    needs, are corrected this way when all units can roll back; otherwise the start-up error of a
    lower-order first step limits the global order to 2.
    """

    name = "jacobi"

    def __init__(self, iterations: int = 0) -> None:
        self.iterations = int(iterations)

    def setup(self, execution: Execution) -> None:
        super().setup(execution)
        self.extrapolation = RateExtrapolator(execution.wiring, execution.extrapolation)
        self.extrapolation.record(execution.time)
        self.units = list(execution.units.values())
        self.can_rollback = all(u.can_rollback for u in self.units)

    def _advance(self, t: float, h: float) -> None:
        self.extrapolation.apply(t, h)
        if self.ex.monitor is not None:
            self.ex.monitor.inputs_applied(t, h)
        resume, self._resume = self._resume, None
        if resume is None:
            term = step_units(self.ex, self.units, t, h, self.extrapolation)
        else:
            term = self._resume_step(resume, t, h)
        self.ex.wiring.exchange(t + h)
        self.extrapolation.record(t + h)
        if term is not None:
            raise term

    _resume: tuple[int, int, int] | None = None

    def _resume_step(self, resume: tuple[int, int, int], t: float, h: float) -> TerminateRequested | None:
        """Finish a step the compiled loop (:mod:`cosim.fastloop`) began: units before ``j`` have stepped,
        unit ``j``'s fmi2DoStep failed with ``status``; raise its error as ``step_units`` would, then step the
        rest."""
        j, status, errors_before = resume
        unit = self.units[j]
        unit.fmi_calls["doStep"] += 1
        term = None
        try:
            unit._step_failed(t, status, errors_before)
        except TerminateRequested as exc:
            term = exc
        rest = step_units(self.ex, self.units[j + 1:], t, h, self.extrapolation)
        return term or rest

    def rollback(self, t: float) -> None:
        super().rollback(t)
        self.extrapolation.record(t)

    def step(self, t: float, h: float) -> float:
        ext = self.extrapolation
        passes = self.iterations
        if len(ext.times) <= ext.order and ext.entries:
            passes = max(passes, 1)
        if not self.can_rollback:
            passes = 0
        for unit in self.units:
            if passes:
                unit.save_state()
        for _ in range(passes):
            self._advance(t, h)
            for unit in self.units:
                unit.restore_state()
            self.ex.wiring.exchange(t)
        self._advance(t, h)
        return h

    def describe(self) -> str:
        it = f", {self.iterations} corrector iteration(s)" if self.iterations else ""
        return f"jacobi, rate-input extrapolation order {self.extrapolation.order}{it}"


class JacobiPC(Jacobi):
    """Jacobi with one predictor-corrector iteration per step (needs FMU rollback)."""

    name = "jacobi-pc"

    def __init__(self, iterations: int = 1) -> None:
        super().__init__(iterations)


METHODS: dict[str, type[Algorithm]] = {"jacobi": Jacobi, "jacobi-pc": JacobiPC}


def available_methods() -> dict[str, type[Algorithm]]:
    """All registered methods by name, including those defined in sibling modules (imported on first use,
    which keeps ``import cosim`` light)."""
    if "gauss-seidel" not in METHODS:
        _register_more()
    return METHODS


def _register_more() -> None:
    from .adaptive import ECCO, Adaptive
    from .constraint import HINGE_METHODS  # constraint, baumgarte, penalty (hinge coupling)
    from .gauss_seidel import GaussSeidel

    METHODS.update({"gauss-seidel": GaussSeidel, "adaptive": Adaptive, "ecco": ECCO, **HINGE_METHODS})


def make_method(method: str | Algorithm | type[Algorithm]) -> Algorithm:
    """A coupling method from its name, class or instance."""
    from ..errors import UserError

    methods = available_methods()
    if isinstance(method, Algorithm):
        return method
    if isinstance(method, type) and issubclass(method, Algorithm):
        return method()
    if method not in methods:
        raise UserError(f"unknown method {method!r} (choose from {', '.join(methods)})")
    return methods[method]()
