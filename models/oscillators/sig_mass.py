"""Signal-coupled oscillator, first mass: m x'' = -k x - c x' + f, driven by a force input (N).

Used by the signal-only scenario ``oscillator-chain`` (no mechanical ports, no direct feedthrough), which
other masters (libcosim through SSP) can run as well. Integration: classical RK4 with ``substeps``
sub-steps per communication step; the force input follows f + f_rate * s within the step.
"""

from __future__ import annotations

from cosim_units.oscillators import GroundOscillator


class SignalMass(GroundOscillator):
    """Mass on a spring and damper to ground with an external force input; outputs x, v (no feedthrough)."""

    def declare_more(self, d) -> None:
        d.input("f", 0.0, "N", "external force on the mass", rate=True)

    def derivatives(self, v, m):
        return {"x": v.v, "v": (-v.k * v.x - v.c * v.v + v.f) / v.m}
