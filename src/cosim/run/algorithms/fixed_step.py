"""Fixed-step Jacobi coupling (``jacobi``, ``jacobi-pc``).

Every method follows the protocol of :class:`~cosim.run.algorithms.context.Algorithm` (like solve_ivp's
method classes): ``setup(context)`` once after the units are initialized, then ``step(t, h)`` per macro
step, which advances every unit to t+h, performs the exchange at t+h and returns the step taken. The
signal side of a step (extrapolation with its start-up corrector, delays, sub-steps, power hooks) is the
shared :class:`~cosim.run.coupling.signals.SignalCoupling`.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..state import State
from .context import Algorithm, Capabilities, Context, steps_like


@dataclass
class JacobiOptions:
    """``iterations``: predictor-corrector passes per step (0: plain Jacobi; needs FMU rollback)."""

    iterations: int = 0


class Jacobi(Algorithm):
    """All units step in parallel from the values exchanged at t; rate inputs extrapolated (order 0-3).

    ``iterations`` > 0 makes every step a predictor-corrector: after the predictor the units are rolled
    back (FMU state) and stepped again with the rate inputs *interpolated* through the predicted values
    at t+h. Whatever ``iterations`` is, the first ``order`` steps, which lack the history extrapolation
    needs, are corrected this way when all units can roll back (the start-up corrector of
    :class:`~cosim.run.coupling.signals.SignalCoupling`); otherwise the start-up error of a lower-order first
    step limits the global order to 2.
    """

    name = "jacobi"
    Options = JacobiOptions

    def __init__(self, iterations: int | JacobiOptions | None = None, **fields) -> None:
        if isinstance(iterations, int):
            fields["iterations"] = iterations
            iterations = None
        super().__init__(iterations, **fields)

    def configure(self) -> None:
        self.iterations = int(self.iterations)

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(compiled=True)

    def engine_step(self) -> str | None:
        return "jacobi" if steps_like(self, Jacobi, ("step", "_advance")) else None

    def setup(self, ctx: Context) -> None:
        super().setup(ctx)
        self.signals = ctx.signals()
        self.extrapolation = self.signals.extrapolation
        self.units = list(ctx.units.values())
        self.can_rollback = all(u.can_rollback for u in self.units)

    def _advance(self, t: float, h: float) -> None:
        sig = self.signals
        sig.apply(t, h)
        term = sig.step(self.units, t, h)
        sig.exchange(t + h)
        if term is not None:
            raise term

    def rollback(self, t: float) -> None:
        self.signals.rollback(t)

    def get_state(self) -> State:
        """The signal coupling's state (:meth:`cosim.run.coupling.signals.SignalCoupling.get_state`)."""
        return {"signals": self.signals.get_state()}

    def set_state(self, state: State) -> None:
        self.signals.set_state(state["signals"])

    def start_up(self, t: float, h: float, compiled=None) -> bool:
        return self.signals.start_up(t, h, self.units, self._advance, None, compiled)

    def step(self, t: float, h: float) -> float:
        self.start_up(t, h)
        passes = self.signals.passes(self.iterations, self.units)
        for unit in self.units:
            if passes:
                unit.save_state()
        for _ in range(passes):
            self._advance(t, h)
            for unit in self.units:
                unit.restore_state()
            self.signals.exchange(t, record=False)
        self._advance(t, h)
        return h

    def describe(self) -> str:
        it = f", {self.iterations} corrector iteration(s)" if self.iterations else ""
        return f"jacobi, rate-input extrapolation order {self.extrapolation.order}{it}"


class JacobiPC(Jacobi):
    """Jacobi with one predictor-corrector iteration per step (needs FMU rollback)."""

    name = "jacobi-pc"
    Options = JacobiOptions

    def __init__(self, iterations: int | JacobiOptions | None = 1, **fields) -> None:
        super().__init__(iterations, **fields)


def available_methods():
    """All registered methods by name (see :mod:`cosim.run.algorithms`)."""
    from . import available_methods as _available

    return _available()


def make_method(method, **options):
    """A coupling method from its name, class or instance (see :func:`cosim.run.algorithms.make_method`)."""
    from . import make_method as _make

    return _make(method, **options)


__all__ = ["Algorithm", "Jacobi", "JacobiPC", "available_methods", "make_method"]
