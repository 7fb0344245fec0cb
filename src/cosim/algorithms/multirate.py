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


def substep_unit(unit: Unit, t: float, h: float, n: int, ext: RateExtrapolator | None) -> None:
    """Step ``unit`` over [t, t+h] in ``n`` equal sub-steps, rate inputs evaluated along the step."""
    entry = None
    if ext is not None and ext.entries:
        for k, e in enumerate(ext.entries):
            if e[0] is unit:
                entry = k
                break
    d = h / n
    coeffs = ext.polynomial(entry, t) if entry is not None else None
    for j in range(n):
        s = j * d
        if coeffs is not None:
            c0, c1, c2 = coeffs
            value = c0 + c1 * s + c2 * s * s - c2 * d * d / 6.0
            rate = c1 + 2.0 * c2 * s + c2 * d
            ext.entries[entry][1].set(np.concatenate([value, rate]))
        unit.do_step(t + s, d if j < n - 1 else h - s)
