"""Signal-coupled oscillators (scenario ``oscillator-chain``): the common part of its two units."""

from __future__ import annotations

from .form import RK4, FormUnit


class GroundOscillator(FormUnit):
    """Mass ``m`` (kg) on a spring ``k`` (N/m) and damper ``c`` (N.s/m) to ground, starting at ``x0``
    (m), ``v0`` (m/s); states and outputs x, v. Integration: the framework's classical RK4 in
    ``substeps`` sub-steps per communication step. Subclasses add their own declarations in
    :meth:`declare_more` and return the derivatives of x and v (and of their extra states)."""

    def declare(self, d) -> None:
        d.parameter("m", 1.0, "kg", "mass", positive=True)
        d.parameter("k", 100.0, "N/m", "stiffness of the spring to ground", min=0.0)
        d.parameter("c", 0.5, "N.s/m", "damping to ground", min=0.0)
        d.parameter("x0", 0.0, "m", "initial position")
        d.parameter("v0", 0.0, "m/s", "initial velocity")
        d.parameter("substeps", 8.0, "1", "RK4 sub-steps per communication step (truncated, at least 1)")
        d.state("x", "m", "position", start="x0")
        d.state("v", "m/s", "velocity", start="v0")
        self.declare_more(d)
        d.integrator = RK4(substeps="substeps")

    def declare_more(self, d) -> None:
        """The subclass's inputs, parameters, extra states and outputs."""
