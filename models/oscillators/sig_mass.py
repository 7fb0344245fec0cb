"""Signal-coupled oscillator, first mass: m x'' = -k x - c x' + f, driven by a force input (N).

Used by the signal-only scenario ``oscillator-chain`` (no mechanical ports, no direct feedthrough), which
other masters (libcosim through SSP) can run as well. Integration: classical RK4 with ``substeps``
sub-steps per communication step; the force input follows f + f_rate * s within the step.
"""

from __future__ import annotations

from typing import Any

from cosim_units.integrators import rk4
from cosim_units.oscillators import GroundOscillator


class SignalMass(GroundOscillator):
    """Mass on a spring and damper to ground with an external force input; outputs x, v (no feedthrough)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.input("f", 0.0, "N", "external force on the mass")
        self.input("f_rate", 0.0, "N/s", "slope of f within the step", rate_of="f")

    def _rhs(self, y: tuple[float, float], s: float) -> tuple[float, float]:
        x, v = y
        return v, (-self.k * x - self.c * v + self.f + self.f_rate * s) / self.m

    def step(self, t: float, h: float) -> None:
        self.x, self.v = rk4(self._rhs, (self.x, self.v), h, max(1, int(self.substeps)))
