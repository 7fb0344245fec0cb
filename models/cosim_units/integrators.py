"""Fixed-step integrators shared by the units (scalar tuples, no numpy on the hot path)."""

from __future__ import annotations

from collections.abc import Callable

State = tuple[float, ...]


def rk4(rhs: Callable[[State, float], State], y: State, h: float, n: int) -> State:
    """Classical RK4 over [0, h] in ``n`` equal sub-steps; ``rhs(y, s)`` with s (s) the time in the step."""
    dt = h / n
    for i in range(n):
        s = i * dt
        k1 = rhs(y, s)
        k2 = rhs(tuple(a + 0.5 * dt * b for a, b in zip(y, k1)), s + 0.5 * dt)
        k3 = rhs(tuple(a + 0.5 * dt * b for a, b in zip(y, k2)), s + 0.5 * dt)
        k4 = rhs(tuple(a + dt * b for a, b in zip(y, k3)), s + dt)
        y = tuple(a + dt * (b1 + 2.0 * b2 + 2.0 * b3 + b4) / 6.0 for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4))
    return y
