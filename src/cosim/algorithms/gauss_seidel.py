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
from .fixed_step import Jacobi, step_units

if TYPE_CHECKING:
    from ..execution import Execution


def step_order(ex: Execution) -> list[str]:
    """Unit names in Gauss-Seidel order (sources first, cycles broken by fewest unresolved inputs)."""
    names = list(ex.units)
    feeds: dict[str, set[str]] = {n: set() for n in names}
    for ln in ex.wiring.links:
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

    def setup(self, execution: Execution) -> None:
        super().setup(execution)
        w = execution.wiring
        self.order = step_order(execution)
        index = {n: i for i, n in enumerate(self.order)}
        self.sequence = [execution.units[n] for n in self.order]
        self.slot_owner = np.zeros(len(w.slots), dtype=int)
        for (unit, _), i in w.slots.items():
            self.slot_owner[i] = index[unit]
        ext = self.extrapolation
        self.entries_of = {name: [k for k, e in enumerate(ext.entries) if e[0].name == name] for name in self.order}
        self.hist_t: deque[float] = deque(maxlen=MAX_ORDER + 1)
        self.hist_v: deque[np.ndarray] = deque(maxlen=MAX_ORDER + 1)
        self._remember(execution.time)

    def _remember(self, t: float) -> None:
        while self.hist_t and self.hist_t[-1] >= t:
            self.hist_t.pop()
            self.hist_v.pop()
        self.hist_t.append(t)
        self.hist_v.append(self.ex.wiring.values.copy())

    def rollback(self, t: float) -> None:
        super().rollback(t)
        self._remember(t)

    def _predict(self, t1: float) -> np.ndarray:
        """Polynomial extrapolation of every slot to ``t1`` (Lagrange through the last order+1 points)."""
        n = min(self.extrapolation.order, len(self.hist_t) - 1)
        ts = list(self.hist_t)[-n - 1:]
        vs = list(self.hist_v)[-n - 1:]
        return lagrange(ts, vs, t1)

    def _mixed_exchange(self, t1: float, done: int, guess: np.ndarray) -> None:
        """Exchange at t1 with real outputs of the first ``done`` units in order, ``guess`` for the others."""
        self.ex.wiring.exchange(t1, hold=(self.slot_owner >= done, guess))

    def _apply_unit(self, t: float, h: float, name: str) -> None:
        """Set the rate inputs of one unit only (through the samples recorded so far, including t+h)."""
        ext = self.extrapolation
        idx = self.entries_of[name]
        if not idx:
            return
        entries, history = ext.entries, ext.history
        ext.entries, ext.history = [entries[k] for k in idx], [history[k] for k in idx]
        try:
            ext.apply(t, h)
        finally:
            ext.entries, ext.history = entries, history

    def _advance(self, t: float, h: float, guess: np.ndarray | None = None) -> None:
        t1 = t + h
        ext = self.extrapolation
        if guess is None:
            guess = self._predict(t1)
        term = None
        monitor = self.ex.monitor
        for k, unit in enumerate(self.sequence):
            self._mixed_exchange(t1, k, guess)
            ext.record(t1)
            self._apply_unit(t, h, unit.name)
            if monitor is not None:
                monitor.inputs_applied(t, h, unit.name)
            term = step_units(self.ex, [unit], t, h, ext) or term
        self.ex.wiring.exchange(t1)
        ext.record(t1)
        self._remember(t1)
        if term is not None:
            raise term

    def step(self, t: float, h: float) -> float:
        passes = self.iterations
        ext = self.extrapolation
        if len(self.hist_t) <= ext.order:
            passes = max(passes, 1)
        if not self.can_rollback:
            passes = 0
        if passes:
            for unit in self.units:
                unit.save_state()
        guess = None
        for _ in range(passes):
            self._advance(t, h, guess)
            guess = self.ex.wiring.values.copy()
            for unit in self.units:
                unit.restore_state()
            self.ex.wiring.exchange(t)
            ext.record(t)
            self._remember(t)
        self._advance(t, h, guess)
        return h

    def describe(self) -> str:
        return (f"gauss-seidel (order {' -> '.join(self.order)}), rate-input interpolation, "
                f"prediction order {self.extrapolation.order}")
