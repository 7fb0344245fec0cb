"""Gauss-Seidel coupling: units step one after the other and later units see the new outputs.

Order (:func:`step_order`): unit-level graph (A -> B when an output of A feeds an input of B, delayed
links excluded); Kahn's topological order, sources first; a cycle is broken by taking next the unit with
the fewest inputs from units not yet placed (ties: declaration order).

One macro step [t, t+H]:

1. Every output is *predicted* at t+H by a polynomial through its last values at the communication
   points (order = extrapolation order; or, for a corrector pass, the previous pass's values at t+H).
2. For each unit in order: an exchange at t+H uses the real outputs of the units already stepped and the
   predictions of the others; its rate inputs are then fitted through the samples at t-H, t *and* this
   new sample at t+H - interpolation instead of extrapolation - and the unit steps.
3. The exchange at t+H with all units stepped.

Like Jacobi, the first ``order`` steps (short history) are repeated once as a corrector when all units
can roll back, so the start-up error does not limit the order.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING

import numpy as np

from ..coupling.delay import lagrange
from ..coupling.extrapolation import MAX_ORDER
from ..state import State, arrays_of
from .context import Capabilities, Context, steps_like
from .fixed_step import Jacobi

if TYPE_CHECKING:
    from ...fmi.unit import Unit


def step_order(ctx: Context | object) -> list[str]:
    """Unit names in Gauss-Seidel order (sources first, cycles broken by fewest unresolved inputs).
    Takes a :class:`Context` (or anything with ``units`` and ``plan``, or an execution)."""
    units: dict[str, Unit] = ctx.units
    plan = ctx.plan if isinstance(ctx, Context) else ctx.wiring.plan
    names = list(units)
    feeds: dict[str, set[str]] = {n: set() for n in names}
    for ln in plan.links:
        if ln.delay == 0.0 and ln.src[0] != ln.dst[0]:
            feeds[ln.dst[0]].add(ln.src[0])
    order: list[str] = []
    left = list(names)
    while left:
        ready = [n for n in left if not (feeds[n] - set(order))]
        pick = ready[0] if ready else min(left, key=lambda n: (len(feeds[n] - set(order)), names.index(n)))
        order.append(pick)
        left.remove(pick)
    return order


class GaussSeidel(Jacobi):
    """Sequential (Gauss-Seidel) coupling with rate-input interpolation through the new outputs."""

    name = "gauss-seidel"

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(compiled=True)

    def engine_step(self) -> str | None:
        return "gauss-seidel" if steps_like(self, GaussSeidel, ("step", "_advance", "_predict")) else None

    def load_history(self, times: list[float], values: list[np.ndarray]) -> None:
        """Replace the history of exchanged values (the compiled loop hands back its own)."""
        self.hist_t.clear()
        self.hist_v.clear()
        self.hist_t.extend(times)
        self.hist_v.extend(values)

    def setup(self, ctx: Context) -> None:
        super().setup(ctx)
        plan = ctx.plan
        self.order = step_order(ctx)
        index = {n: i for i, n in enumerate(self.order)}
        self.sequence = [ctx.units[n] for n in self.order]
        self.slot_owner = np.zeros(len(plan.slots), dtype=int)
        for (unit, _), i in plan.slots.items():
            self.slot_owner[i] = index[unit]
        self.hist_t: deque[float] = deque(maxlen=MAX_ORDER + 1)
        self.hist_v: deque[np.ndarray] = deque(maxlen=MAX_ORDER + 1)
        self._remember(ctx.clock.time)

    def _remember(self, t: float) -> None:
        while self.hist_t and self.hist_t[-1] >= t:
            self.hist_t.pop()
            self.hist_v.pop()
        self.hist_t.append(t)
        self.hist_v.append(self.ctx.plan.values.copy())

    def rollback(self, t: float) -> None:
        super().rollback(t)
        self._remember(t)

    def get_state(self) -> State:
        """Jacobi's state and the history of exchanged values (times in s, one row of slots per time)."""
        return {**super().get_state(), "hist_t": list(self.hist_t),
                "hist_v": arrays_of(list(self.hist_v), len(self.ctx.plan.values))}

    def set_state(self, state: State) -> None:
        super().set_state(state)
        self.load_history([float(t) for t in state["hist_t"]],
                          [row.copy() for row in np.asarray(state["hist_v"], dtype=float)])

    def _predict(self, t1: float) -> np.ndarray:
        """Polynomial extrapolation of every slot to ``t1`` (Lagrange through the last order+1 points)."""
        n = min(self.extrapolation.order, len(self.hist_t) - 1)
        ts = list(self.hist_t)[-n - 1:]
        vs = list(self.hist_v)[-n - 1:]
        return lagrange(ts, vs, t1)

    def _advance(self, t: float, h: float, guess: np.ndarray | None = None) -> None:
        t1 = t + h
        sig = self.signals
        if guess is None:
            guess = self._predict(t1)
        term = None
        for k, unit in enumerate(self.sequence):
            # real outputs of the units already stepped, predictions for the others
            sig.exchange(t1, hold=(self.slot_owner >= k, guess))
            sig.apply(t, h, unit.name)  # this unit's rate inputs, through the samples including t+h
            term = sig.step([unit], t, h) or term
        sig.exchange(t1)
        self._remember(t1)
        if term is not None:
            raise term

    def step(self, t: float, h: float) -> float:
        sig = self.signals
        passes = self.iterations
        if len(self.hist_t) <= self.extrapolation.order:
            passes = max(passes, 1)
        if not self.can_rollback:
            passes = 0
        if passes:
            for unit in self.units:
                unit.save_state()
        guess = None
        for _ in range(passes):
            self._advance(t, h, guess)
            guess = self.ctx.plan.values.copy()
            for unit in self.units:
                unit.restore_state()
            sig.exchange(t)
            self._remember(t)
        self._advance(t, h, guess)
        return h

    def describe(self) -> str:
        return (f"gauss-seidel (order {' -> '.join(self.order)}), rate-input interpolation, "
                f"prediction order {self.extrapolation.order}")
