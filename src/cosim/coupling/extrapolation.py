"""Input extrapolation through *rate inputs*.

A unit may declare an input ``f`` together with a rate input ``f_rate`` (its slope within the step; the
unit then uses f(t+s) = f + f_rate * s for s in [0, H]). Before each step the master fits a polynomial
p(s) = sum_k c_k s^k of order 0 to 3 through the last delivered values of ``f`` (Newton divided
differences, any step sizes) and passes the linear function a + b s with the same zeroth and first
moments over the step (int p ds and int (H - s) p ds over [0, H]). Per monomial s^k that is

    a_k = (2 - 2k) H^k / ((k + 1)(k + 2)),   b_k = 6k H^(k-1) / ((k + 1)(k + 2))

(k = 2: value c0 - c2 H^2 / 6, rate c1 + c2 H), which makes position and velocity of a double integrator
driven by p exact at t+H; the coupling error is then of order ``order + 1`` in H. Order 0 is plain
zero-order hold (rate 0). Inputs without a rate companion are held constant over the step.
"""

from __future__ import annotations

from math import comb

import numpy as np

from ..unit import Unit
from .wiring import Wiring

MAX_ORDER = 3


def fit(times: list[float], values: list[np.ndarray], t: float, order: int) -> np.ndarray:
    """Coefficients c (rows c_0..c_n, n = min(order, samples - 1)) of p(t + s) = sum_k c_k s^k through
    the ``n + 1`` most recent samples (Newton divided differences on any spacing, expanded about ``t``)."""
    n = min(order, len(times) - 1)
    ts = times[len(times) - n - 1:]
    dd = [np.asarray(v, dtype=float) for v in values[len(values) - n - 1:]]
    for j in range(1, n + 1):  # dd[i] becomes f[ts[i-j], ..., ts[i]]
        for i in range(n, j - 1, -1):
            dd[i] = (dd[i] - dd[i - 1]) / (ts[i] - ts[i - j])
    # Newton form p = dd[0] + (x - ts[0]) (dd[1] + (x - ts[1]) (dd[2] + ...)), x = t + s: Horner from the
    # innermost factor, c holding ascending powers of s
    c = np.zeros((n + 1, *dd[0].shape))
    c[0] = dd[n]
    for i in range(n - 1, -1, -1):  # c <- c * (s + a) + dd[i], a = t - ts[i]
        a = t - ts[i]
        c[1:] = c[1:] * a + c[:-1]
        c[0] = c[0] * a + dd[i]
    return c


def shift(c: np.ndarray, s: float) -> np.ndarray:
    """Coefficients about ``s`` of the polynomial with coefficients ``c`` about 0."""
    n = len(c)
    return np.array([sum(comb(k, m) * s ** (k - m) * c[k] for k in range(m, n)) for m in range(n)])


def moment_matched(c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(value, rate) of the linear function with the same zeroth and first moments over [0, h] as the
    polynomial with coefficients ``c`` (see the module docstring)."""
    value = np.zeros_like(c[0])
    rate = np.zeros_like(c[0])
    for k in range(len(c)):
        den = (k + 1) * (k + 2)
        value = value + c[k] * ((2 - 2 * k) * h**k / den)
        if k:
            rate = rate + c[k] * (6 * k * h ** (k - 1) / den)
    return value, rate


class RateExtrapolator:
    """Sets every rate input from the history of its companion input, one batched call per unit."""

    def __init__(self, wiring: Wiring, order: int) -> None:
        if order not in range(MAX_ORDER + 1):
            raise ValueError(f"extrapolation order must be 0 to {MAX_ORDER}, got {order}")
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
        self._weight_cache: dict[tuple, np.ndarray] = {}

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
        if len(self.times) > self.order + 1:
            del self.times[0]
            for h in self.history:
                del h[0]

    def polynomial(self, k: int, t: float) -> np.ndarray:
        """Coefficients c_0..c_n about ``t`` of entry ``k``'s fit (see :func:`fit`)."""
        return fit(self.times, self.history[k], t, self.order)

    def weights(self, t: float, h: float) -> np.ndarray:
        """(2, samples) weights giving (value, rate) for [t, t+h] from the stored samples: fit and moment
        matching are linear in the samples and every entry shares the sample times, so they are computed
        once per step. With nodes u_i = (t_i - t) / h and Vandermonde V_ik = u_i^k, the fitted coefficients
        are c_k = h^-k (V^-1 f)_k, so w = V^-T [a; b] with the moment weights a_k, b_k of the unit step.
        On a fixed-step grid the nodes are integers up to rounding (|u - round(u)| <= 1e-9): they are
        snapped and the weights cached per (nodes, h)."""
        n = min(self.order, len(self.times) - 1)
        first = len(self.times) - n - 1
        u = [(x - t) / h for x in self.times[first:]]
        snapped = [round(x) for x in u]
        if all(abs(x - r) <= 1e-9 for x, r in zip(u, snapped)):
            key = (first, len(self.times), tuple(snapped), h)
            w = self._weight_cache.get(key)
            if w is None:
                if len(self._weight_cache) > 64:
                    self._weight_cache.clear()
                w = self._weight_cache[key] = self._solve_weights(np.array(snapped, float), h, first)
            return w
        return self._solve_weights(np.array(u), h, first)

    def _solve_weights(self, u: np.ndarray, h: float, first: int) -> np.ndarray:
        k = np.arange(len(u))
        ab = np.stack([(2 - 2 * k) / ((k + 1) * (k + 2)), 6 * k / ((k + 1) * (k + 2)) / h])
        w = np.zeros((2, len(self.times)))
        w[:, first:] = np.linalg.solve(np.vander(u, len(u), increasing=True).T, ab.T).T
        return w

    def apply(self, t: float, h: float) -> None:
        """Set value and rate of every rate input for the step [t, t+h].

        The polynomial passes through the ``order + 1`` most recent samples; these may include a
        predicted sample at t+h (predictor-corrector), which turns extrapolation into interpolation.
        """
        if not self.entries:
            return
        w = self.weights(t, h)
        for k, (_, block, _, _, _) in enumerate(self.entries):
            block.set((w @ np.array(self.history[k])).ravel())
