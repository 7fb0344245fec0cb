"""Multirate stepping: a component takes N equal sub-steps per macro step.

Set per component (scenario ``[components.X] substeps = N`` or ``simulate(..., substeps={"X": N})``).
Inputs without a rate companion are held over the macro step (they only change at communication
points). Rate inputs are evaluated *along* the step: the master's polynomial p(s) = c0 + c1 s + c2 s^2
(the same one the coupling method fitted for the macro step, through extrapolated or, for
Gauss-Seidel, interpolated samples) is restricted to each sub-step [s_j, s_j + d] and passed as the
linear function with the same zeroth and first moments there:

    value_j = p(s_j) - c2 d^2 / 6,    rate_j = p'(s_j) + c2 d

so a double integrator driven through N sub-steps gets exactly what one step with p would give, and a
unit whose own integration depends on the input's curvature sees it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..coupling.extrapolation import RateExtrapolator
    from ..unit import Unit


def polynomial(ext: RateExtrapolator, k: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients (c0, c1, c2) about ``t`` of entry ``k``'s polynomial, as RateExtrapolator.apply fits it."""
    order = min(ext.order, len(ext.times) - 1)
    ts = ext.times[len(ext.times) - order - 1:]
    f = ext.history[k][len(ext.times) - order - 1:]
    if order == 0:
        return f[-1].copy(), np.zeros_like(f[-1]), np.zeros_like(f[-1])
    a0, a1 = t - ts[-1], t - ts[-2]
    d1 = (f[-1] - f[-2]) / (ts[-1] - ts[-2])
    d2 = np.zeros_like(d1)
    if order == 2:
        d12 = (f[-2] - f[-3]) / (ts[-2] - ts[-3])
        d2 = (d1 - d12) / (ts[-1] - ts[-3])
    return f[-1] + d1 * a0 + d2 * a0 * a1, d1 + d2 * (a0 + a1), d2


def substep_unit(unit: Unit, t: float, h: float, n: int, ext: RateExtrapolator | None) -> None:
    """Step ``unit`` over [t, t+h] in ``n`` equal sub-steps, rate inputs evaluated along the step."""
    entry = None
    if ext is not None and ext.entries:
        for k, e in enumerate(ext.entries):
            if e[0] is unit:
                entry = k
                break
    d = h / n
    coeffs = polynomial(ext, entry, t) if entry is not None else None
    for j in range(n):
        s = j * d
        if coeffs is not None:
            c0, c1, c2 = coeffs
            value = c0 + c1 * s + c2 * s * s - c2 * d * d / 6.0
            rate = c1 + 2.0 * c2 * s + c2 * d
            ext.entries[entry][1].set(np.concatenate([value, rate]))
        unit.do_step(t + s, d if j < n - 1 else h - s)
