"""Multirate stepping: a component takes N equal sub-steps per macro step.

Set per component (scenario ``[components.X] substeps = N`` or ``simulate(..., substeps={"X": N})``).
Inputs without a rate companion are held over the macro step (they only change at communication
points). Rate inputs are evaluated *along* the step: the master's polynomial p(s) = sum_k c_k s^k
(the same one the coupling method fitted for the macro step, through extrapolated or, for
Gauss-Seidel, interpolated samples) is re-expanded about each sub-step start s_j and passed as the
linear function with the same zeroth and first moments over [s_j, s_j + d]
(:func:`cosim.run.coupling.extrapolation.moment_matched`; quadratic p: value_j = p(s_j) - c2 d^2 / 6,
rate_j = p'(s_j) + c2 d),
so a double integrator driven through N sub-steps gets exactly what one step with p would give, and a
unit whose own integration depends on the input's curvature sees it.

The implementation is :meth:`cosim.run.coupling.signals.SignalCoupling.substep`, shared by every
fixed-step method; hinge-joined units sub-step too, their hinge forces (linear in time within the
step) set for each sub-step.
"""

from __future__ import annotations

from ..coupling.signals import SignalCoupling

__all__ = ["SignalCoupling"]
