"""Signal-coupled oscillator, second mass with the coupling spring: displacement in, force out.

m x'' = -k x - c x' - kc s with s = x - x_other the coupling spring's extension, integrated from the
velocity input (s' = v - v_in), so the force output f = kc s (the force the spring applies to the other
mass) depends on the state only: no direct feedthrough. RK4 with ``substeps`` sub-steps per step,
the velocity input held constant within the step.
"""

from __future__ import annotations

from cosim_units.oscillators import GroundOscillator


class SignalSpringMass(GroundOscillator):
    """Second mass of the ``oscillator-chain`` scenario; input v_in (m/s), outputs x, v, f (N)."""

    def declare_more(self, d) -> None:
        d.parameter("kc", 50.0, "N/m", "stiffness of the coupling spring to the other mass",
                    min=0.0)
        d.parameter("s0", 0.0, "m", "initial coupling-spring extension x - x_other")
        d.input("v_in", 0.0, "m/s", "velocity of the other mass")
        d.state("s", "m", "coupling-spring extension x - x_other", start="s0", output=False)
        d.output("f", "N", "coupling-spring force on the other mass, kc (x - x_other)")

    def derivatives(self, v, m):
        return {"x": v.v, "v": (-v.k * v.x - v.c * v.v - v.kc * v.s) / v.m, "s": v.v - v.v_in}

    def outputs(self, v, m):
        return {"f": v.kc * v.s}
