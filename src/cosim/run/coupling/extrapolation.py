"""Input extrapolation through *rate inputs*.

A unit may declare an input ``f`` together with a rate input ``f_rate`` (its slope within the step; the
unit then uses f(t+s) = f + f_rate * s for s in [0, H]). Before each step the master fits a polynomial
p(s) = sum_k c_k s^k of order 0 to 3 through the last delivered values of ``f`` (interpolating,
any step sizes; scaled Vandermonde system) and passes the linear function a + b s with the same zeroth and first
moments over the step (int p ds and int (H - s) p ds over [0, H]). Per monomial s^k that is

    a_k = (2 - 2k) H^k / ((k + 1)(k + 2)),   b_k = 6k H^(k-1) / ((k + 1)(k + 2))

(k = 2: value c0 - c2 H^2 / 6, rate c1 + c2 H), which makes position and velocity of a double integrator
driven by p exact at t+H; the coupling error is then of order ``order + 1`` in H. Order 0 is plain
zero-order hold (rate 0). Inputs without a rate companion are held constant over the step.
"""

from __future__ import annotations

from itertools import accumulate
from math import comb
from typing import TYPE_CHECKING

import numpy as np

from ..state import State, arrays_of

if TYPE_CHECKING:
    from ..fastloop import CompiledRates
    from .wiring import ExchangePlan, RateInput

MAX_ORDER = 3
# weights and coefficient matrices on a fixed-step grid, by (kind, nodes in steps, step): pure functions of the
# key, so one process-wide table serves every run (a sweep's runs, repeated calls: no new Vandermonde inverses)
_GRID_CACHE: dict[tuple, np.ndarray] = {}
_GRID_CACHE_SIZE = 256


def _cached(key: tuple, make) -> np.ndarray:
    """The read-only array of ``key`` in the grid cache, made by ``make()`` the first time."""
    m = _GRID_CACHE.get(key)
    if m is None:
        if len(_GRID_CACHE) >= _GRID_CACHE_SIZE:
            _GRID_CACHE.clear()
        m = make()
        m.setflags(write=False)
        _GRID_CACHE[key] = m
    return m


def _coefficients(nodes: np.ndarray, scale: float) -> np.ndarray:
    """Matrix C with c = C f: monomial coefficients about 0 of the polynomial through (nodes, f), from the
    Vandermonde system of the nodes divided by ``scale`` (which keeps it well conditioned)."""
    inv = np.linalg.inv(np.vander(nodes / scale, len(nodes), increasing=True))
    return inv / scale ** np.arange(len(nodes))[:, None]


def moment_weights(n: int, h: float) -> np.ndarray:
    """(2, n + 1): value a_k and rate b_k of the moment-matched line per monomial s^k over [0, h]."""
    k = np.arange(n + 1)
    den = (k + 1) * (k + 2)
    return np.stack([(2 - 2 * k) * h**k / den, 6 * k * h ** np.maximum(k - 1, 0) / den])


def fit(times: list[float], values: list[np.ndarray], t: float, order: int) -> np.ndarray:
    """Coefficients c (rows c_0..c_n, n = min(order, samples - 1)) of p(t + s) = sum_k c_k s^k through
    the ``n + 1`` most recent samples (any spacing)."""
    n = min(order, len(times) - 1)
    nodes = np.asarray(times[len(times) - n - 1:], dtype=float) - t
    scale = float(np.max(np.abs(nodes))) or 1.0
    return apply_matrix(_coefficients(nodes, scale), values[len(values) - n - 1:])


def apply_matrix(m: np.ndarray, samples) -> np.ndarray:
    """sum_q m[:, q] samples[q], term by term in q (rows of the result: m's rows; the compiled loop repeats
    this arithmetic)."""
    out = m[:, 0:1] * np.asarray(samples[0], dtype=float)
    for q in range(1, len(samples)):
        out = out + m[:, q:q + 1] * np.asarray(samples[q], dtype=float)
    return out


def shift_factors(n: int, s: float) -> np.ndarray:
    """(n, n) factors comb(k, m) s^(k - m) (zero for k < m) of :func:`shift`."""
    f = np.zeros((n, n))
    for m in range(n):
        for k in range(m, n):
            f[m, k] = comb(k, m) * s ** (k - m)
    return f


def shift(c: np.ndarray, s: float) -> np.ndarray:
    """Coefficients about ``s`` of the polynomial with coefficients ``c`` about 0."""
    n = len(c)
    f = shift_factors(n, s)
    return np.array([sum(f[m, k] * c[k] for k in range(m, n)) for m in range(n)])


def moment_matched(c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(value, rate) of the linear function with the same zeroth and first moments over [0, h] as the
    polynomial with coefficients ``c`` (see the module docstring)."""
    value, rate = apply_matrix(moment_weights(len(c) - 1, h), c)
    return value, rate


class RateExtrapolator:
    """Sets every rate input from the history of its companion input, one batched call per unit.

    Works on an :class:`~cosim.run.coupling.wiring.ExchangePlan`: ``entries`` are its ``rate_inputs``;
    ``times`` and ``history`` (per entry, the delivered values at each time) hold the last ``order + 1``
    communication points. The value and rate of a step are sum_i w_i * sample_i over the samples,
    oldest first, evaluated term by term (the compiled loop repeats exactly this arithmetic).
    """

    def __init__(self, plan: ExchangePlan, order: int, kept: dict | None = None) -> None:
        if order not in range(MAX_ORDER + 1):
            raise ValueError(f"extrapolation order must be 0 to {MAX_ORDER}, got {order}")
        self.order = order
        self.plan = plan
        self.entries: list[RateInput] = list(plan.rate_inputs)
        self.times: list[float] = []
        self.history: list[list[np.ndarray]] = [[] for _ in self.entries]
        # predicted samples after the last recorded time (the start-up window, see SignalCoupling.start_up)
        self.future_times: list[float] = []
        self.future: list[list[np.ndarray]] = [[] for _ in self.entries]
        self._compiled: CompiledRates | None | bool = None  # built at the first apply (False: none)
        self._kept = kept  # a pool's plans (Execution.plans): the compiled rates of the last run over these entries
        ends = list(accumulate(len(e.slots) for e in self.entries))
        self._spans = list(zip([0, *ends[:-1]], ends))  # each entry's inputs in the samples side by side

    def set_future(self, times: list[float], samples: list[list[np.ndarray]]) -> None:
        """Predicted samples at ``times`` (after the last recorded one) that the fits also pass through,
        until a recorded sample reaches their time (each record drops the future samples up to it)."""
        self.future_times = list(times)
        self.future = [list(s) for s in samples]

    def get_state(self) -> State:
        """The samples (times in s; per entry a (samples, inputs) array) and the start-up future samples."""
        widths = [len(e.slots) for e in self.entries]
        return {"order": self.order, "times": list(self.times), "future_times": list(self.future_times),
                "history": [arrays_of(h, w) for h, w in zip(self.history, widths)],
                "future": [arrays_of(f, w) for f, w in zip(self.future, widths)]}

    def set_state(self, state: State) -> None:
        """Take a state of :meth:`get_state` from an extrapolator over the same plan and order."""
        if state["order"] != self.order or len(state["history"]) != len(self.entries):
            raise ValueError(f"extrapolation: saved order {state['order']} with {len(state['history'])} rate-input "
                             f"groups, expected order {self.order} with {len(self.entries)}")
        self.times = [float(t) for t in state["times"]]
        self.future_times = [float(t) for t in state["future_times"]]
        self.history = [[row.copy() for row in np.asarray(a, dtype=float)] for a in state["history"]]
        self.future = [[row.copy() for row in np.asarray(a, dtype=float)] for a in state["future"]]

    def _nodes(self) -> tuple[list[float], list[list[np.ndarray]]]:
        if not self.future_times:
            return self.times, self.history
        return self.times + self.future_times, [h + f for h, f in zip(self.history, self.future)]

    def record(self, t: float) -> None:
        """Store the values delivered at communication point ``t`` (call after each exchange)."""
        while self.future_times and self.future_times[0] <= t:
            del self.future_times[0]
            for f in self.future:
                del f[0]
        if self.times and t <= self.times[-1]:  # a rollback or a repeated point replaces newer samples
            while self.times and self.times[-1] >= t:
                self.times.pop()
                for h in self.history:
                    h.pop()
        values = self.plan.values
        self.times.append(t)
        for k, e in enumerate(self.entries):
            self.history[k].append(e.gains * values[e.slots] + e.offsets)
        if len(self.times) > self.order + 1:
            del self.times[0]
            for h in self.history:
                del h[0]

    @property
    def short(self) -> bool:
        """True while the history holds fewer than ``order + 1`` samples (the start-up steps) and there
        are rate inputs: the fit then has a lower order than asked for."""
        return bool(self.entries) and len(self.times) + len(self.future_times) <= self.order

    def polynomial(self, k: int, t: float, h: float | None = None) -> np.ndarray:
        """Coefficients c_0..c_n about ``t`` of entry ``k``'s fit (see :func:`fit`). With the step ``h``
        and sample times on the grid t + j h (up to rounding, as in :meth:`weights`) the nodes are snapped
        and the coefficient matrix is cached (:meth:`grid_coefficients`)."""
        times, samples = self._nodes()
        if h is not None:
            n = min(self.order, len(times) - 1)
            u = [(x - t) / h for x in times[len(times) - n - 1:]]
            snapped = [round(x) for x in u]
            if all(abs(x - r) <= 1e-9 for x, r in zip(u, snapped)):
                return apply_matrix(self.grid_coefficients(snapped, h), samples[k][len(times) - n - 1:])
        return fit(times, samples[k], t, self.order)

    def grid_coefficients(self, steps: list[int], h: float) -> np.ndarray:
        """Cached matrix C with c = C f for samples at whole steps ``steps`` (in steps of ``h``) of the step
        start (:func:`fit` with those nodes)."""
        nodes = np.array(steps, float) * h
        return _cached(("c", tuple(steps), h), lambda: _coefficients(nodes, float(np.max(np.abs(nodes))) or 1.0))

    def weights(self, t: float, h: float, times: list[float] | None = None) -> np.ndarray:
        """(2, samples) weights giving (value, rate) for [t, t+h] from the stored samples (or samples at
        ``times``, s): fit and moment matching are linear in the samples and every entry shares the sample
        times, so they are computed once per step (moment weights times the fit's coefficient matrix). On a
        fixed-step grid the nodes are whole steps up to rounding (|u - round(u)| <= 1e-9 with
        u = (t_i - t) / h): they are snapped and the weights cached per (nodes, h)."""
        times = self._nodes()[0] if times is None else times
        n = min(self.order, len(times) - 1)
        first = len(times) - n - 1
        u = [(x - t) / h for x in times[first:]]
        snapped = [round(x) for x in u]
        if not all(abs(x - r) <= 1e-9 for x, r in zip(u, snapped)):
            return self._weights(np.array(u), h, first, len(times))
        return self.grid_weights(first, len(times), snapped, h)

    def grid_weights(self, first: int, count: int, steps: list[int], h: float) -> np.ndarray:
        """The cached (2, count) weights of samples ``first``.. at whole steps ``steps`` (relative to the
        step start, in steps of ``h``): what :meth:`weights` returns on a fixed-step grid."""
        return _cached(("w", first, count, tuple(steps), h),
                       lambda: self._weights(np.array(steps, float), h, first, count))

    def _weights(self, u: np.ndarray, h: float, first: int, count: int) -> np.ndarray:
        w = np.zeros((2, count))
        w[:, first:] = moment_weights(len(u) - 1, h) @ _coefficients(u * h, h)
        return w

    @staticmethod
    def combine(w: np.ndarray, samples: list[np.ndarray]) -> np.ndarray:
        """[values..., rates...] = sum_i w[:, i] samples[i], term by term in sample order."""
        out = w[:, 0:1] * samples[0]  # row 0 values, row 1 rates
        for i in range(1, len(samples)):
            out += w[:, i:i + 1] * samples[i]  # in place: the same additions, no new array per term
        return out.ravel()

    def apply(self, t: float, h: float, entries: list[int] | None = None) -> None:
        """Set value and rate of every rate input (or of the entries ``entries``) for the step [t, t+h].

        The polynomial passes through the ``order + 1`` most recent samples; these may include a
        predicted sample at t+h (predictor-corrector), which turns extrapolation into interpolation.
        """
        if not self.entries:
            return
        w = self.weights(t, h)
        samples = self._nodes()[1]
        if entries is None:  # in C where the compiled loop could set them (cosim.run.fastloop.CompiledRates)
            fast = self._compiled
            if fast is None:
                from ..fastloop import compiled_rates

                fast = self._compiled = compiled_rates(self.entries, 2 * MAX_ORDER + 2, self._kept) or False
            if fast and w.shape[1] <= fast.samples:
                fast(w, samples)
                return
        if entries is not None or len(self.entries) == 1:
            for k in range(len(self.entries)) if entries is None else entries:
                self.entries[k].block.set(self.combine(w, samples[k]))
            return
        # every entry at once: combine over the entries' samples side by side is the same products and sums,
        # element by element and in sample order, as combine per entry (30 numpy calls instead of ~120)
        out = self.combine(w, [np.concatenate(column) for column in zip(*samples)]).reshape(2, -1)
        for e, (a, b) in zip(self.entries, self._spans):
            e.block.set(out[:, a:b].ravel())  # [values..., rates...] of the entry, as combine gives them

