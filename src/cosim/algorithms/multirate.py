"""Multirate stepping: a component takes N equal sub-steps per macro step.

Set per component (scenario ``[components.X] substeps = N`` or ``simulate(..., substeps={"X": N})``).
Inputs without a rate companion are held over the macro step (they only change at communication
points). Rate inputs are evaluated *along* the step: the master's polynomial p(s) = sum_k c_k s^k
(the same one the coupling method fitted for the macro step, through extrapolated or, for
Gauss-Seidel, interpolated samples) is re-expanded about each sub-step start s_j and passed as the
linear function with the same zeroth and first moments over [s_j, s_j + d]
(:func:`cosim.coupling.extrapolation.moment_matched`; quadratic p: value_j = p(s_j) - c2 d^2 / 6,
rate_j = p'(s_j) + c2 d),

so a double integrator driven through N sub-steps gets exactly what one step with p would give, and a
unit whose own integration depends on the input's curvature sees it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..coupling.extrapolation import moment_matched, shift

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
            ext.entries[entry][1].set(np.concatenate(moment_matched(shift(coeffs, s), d)))
        unit.do_step(t + s, d if j < n - 1 else h - s)
