"""Input extrapolation through *rate inputs*.

A unit may declare an input ``f`` together with a rate input ``f_rate`` (its slope within the step; the
unit then uses f(t+s) = f + f_rate * s for s in [0, H]). Before each step the master fits a polynomial
p of order 0, 1 or 2 through the last delivered values of ``f`` (Newton divided differences, any step
sizes) and passes the linear function with the same zeroth and first moments over the step:

    p(s) = c0 + c1 s + c2 s^2  ->  value = c0 - c2 H^2 / 6,  rate = c1 + c2 H

which makes position and velocity of a double integrator driven by p exact at t+H. Order 0 is plain
zero-order hold (rate 0). Inputs without a rate companion are held constant over the step.
"""

from __future__ import annotations

import numpy as np

from ..unit import Unit
from .wiring import Wiring


def fit(times: list[float], values: list[np.ndarray], t: float, order: int
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients (c0, c1, c2) with p(t + s) = c0 + c1 s + c2 s^2 through the ``order + 1`` most recent
    samples (Newton divided differences on any spacing, re-expanded about ``t``)."""
    order = min(order, len(times) - 1)
    ts = times[len(times) - order - 1:]
    f = values[len(values) - order - 1:]
    if order <= 0:
        return f[-1].copy(), np.zeros_like(f[-1]), np.zeros_like(f[-1])
    a0, a1 = t - ts[-1], t - ts[-2]
    d1 = (f[-1] - f[-2]) / (ts[-1] - ts[-2])
    d2 = np.zeros_like(d1)
    if order == 2:
        d2 = (d1 - (f[-2] - f[-3]) / (ts[-2] - ts[-3])) / (ts[-1] - ts[-3])
    return f[-1] + d1 * a0 + d2 * a0 * a1, d1 + d2 * (a0 + a1), d2


def moment_matched(c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(value, rate) of the linear function with the same zeroth and first moments over [0, h] as p."""
    return c0 - c2 * h * h / 6.0, c1 + c2 * h


class RateExtrapolator:
    """Sets every rate input from the history of its companion input, one batched call per unit."""

    def __init__(self, wiring: Wiring, order: int) -> None:
        if order not in (0, 1, 2):
            raise ValueError(f"extrapolation order must be 0, 1 or 2, got {order}")
        self.order = order
        self.wiring = wiring
        groups: dict[str, list[int]] = {}
        for i, ln in enumerate(wiring.links):
            unit = wiring.units[ln.dst[0]]
            if ln.dst[1] in unit.info.rates:
                groups.setdefault(ln.dst[0], []).append(i)
        self.entries: list[tuple[Unit, object, np.ndarray, np.ndarray, np.ndarray]] = []
        for name, idx in groups.items():
            unit = wiring.units[name]
            names = [wiring.links[i].dst[1] for i in idx] + [unit.info.rates[wiring.links[i].dst[1]] for i in idx]
            src = np.array([wiring.slots[wiring.links[i].src] for i in idx])
            gain = np.array([wiring.links[i].gain for i in idx])
            off = np.array([wiring.links[i].offset for i in idx])
            self.entries.append((unit, unit.block(names), src, gain, off))
        self.times: list[float] = []
        self.history: list[list[np.ndarray]] = [[] for _ in self.entries]

    def record(self, t: float) -> None:
        """Store the values delivered at communication point ``t`` (call after each exchange)."""
        if self.times and t <= self.times[-1]:  # a rollback or a repeated point replaces newer samples
            while self.times and self.times[-1] >= t:
                self.times.pop()
                for h in self.history:
                    h.pop()
        values = self.wiring.values
        self.times.append(t)
        for k, (_, _, src, gain, off) in enumerate(self.entries):
            self.history[k].append(gain * values[src] + off)
        if len(self.times) > 3:
            del self.times[0]
            for h in self.history:
                del h[0]

    def polynomial(self, k: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Coefficients (c0, c1, c2) about ``t`` of entry ``k``'s fit (see :func:`fit`)."""
        return fit(self.times, self.history[k], t, self.order)

    def apply(self, t: float, h: float) -> None:
        """Set value and rate of every rate input for the step [t, t+h].

        The polynomial passes through the ``order + 1`` most recent samples; these may include a
        predicted sample at t+h (predictor-corrector), which turns extrapolation into interpolation.
        """
        for k, (_, block, _, _, _) in enumerate(self.entries):
            block.set(np.concatenate(moment_matched(*self.polynomial(k, t), h)))
