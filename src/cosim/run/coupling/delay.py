"""Transport delay line: y(t) = u(t - d), with a bounded history buffer and cubic interpolation.

Initial history: u(t) = u(t0) for t < t0 (the first value seen). Interpolation is 4-point Lagrange
(exact for cubic signals), so delays that are not a multiple of the step are reproduced to O(H^4).
Memory holds only the samples within the delay window plus three, independent of run length.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence


def lagrange(xs: Sequence[float], ys: Sequence, x: float):
    """Value at ``x`` of the Lagrange polynomial through (xs, ys); ys may be floats or numpy arrays."""
    total = 0.0
    for a, (xa, ya) in enumerate(zip(xs, ys)):
        w = 1.0
        for b, xb in enumerate(xs):
            if b != a:
                w *= (x - xb) / (xa - xb)
        total = total + w * ya
    return total


class DelayLine:
    """History of one signal; :meth:`value` records (t, u) and returns u(t - delay)."""

    def __init__(self, delay: float) -> None:
        self.delay = float(delay)
        self.t: deque[float] = deque()
        self.u: deque[float] = deque()

    def value(self, t: float, u: float) -> float:
        """Record u at time t (replacing a sample at the same t) and return the delayed value."""
        if self.t and t <= self.t[-1]:
            while self.t and self.t[-1] >= t:
                self.t.pop()
                self.u.pop()
        self.t.append(t)
        self.u.append(u)
        target = t - self.delay
        while len(self.t) > 4 and self.t[2] <= target:
            self.t.popleft()
            self.u.popleft()
        return self.at(target)

    def at(self, target: float) -> float:
        """Interpolated value at ``target`` from the stored history."""
        ts, us = self.t, self.u
        if target <= ts[0]:
            return us[0]
        if target >= ts[-1]:
            return us[-1]
        # find the interval [ts[j], ts[j+1]] holding target
        j = 0
        while ts[j + 1] < target:
            j += 1
        lo = max(0, min(j - 1, len(ts) - 4))
        xs = [ts[k] for k in range(lo, min(lo + 4, len(ts)))]
        ys = [us[k] for k in range(lo, min(lo + 4, len(ts)))]
        return lagrange(xs, ys, target)

    def __len__(self) -> int:
        return len(self.t)
