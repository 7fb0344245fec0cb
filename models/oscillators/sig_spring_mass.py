"""Signal-coupled oscillator, second mass with the coupling spring: displacement in, force out.

m x'' = -k x - c x' - kc s with s = x - x_other the coupling spring's extension, integrated from the
velocity input (s' = v - v_in), so the force output f = kc s (the force the spring applies to the other
mass) depends on the state only: no direct feedthrough. RK4 with ``substeps`` sub-steps per step,
the velocity input held constant within the step.
"""

from __future__ import annotations

from typing import Any

from cosim_units.integrators import rk4
from cosim_units.oscillators import GroundOscillator


class SignalSpringMass(GroundOscillator):
    """Second mass of the ``oscillator-chain`` scenario; input v_in (m/s), outputs x, v, f (N)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("kc", 50.0, "N/m", "stiffness of the coupling spring to the other mass")
        self.parameter("s0", 0.0, "m", "initial coupling-spring extension x - x_other")
        self.input("v_in", 0.0, "m/s", "velocity of the other mass")
        self.s = 0.0
        self.output("f", "N", "coupling-spring force on the other mass, kc (x - x_other)",
                    getter=lambda: self.kc * self.s)

    def initialize(self) -> None:
        super().initialize()
        self.s = self.s0

    def _rhs(self, y: tuple[float, float, float], s: float) -> tuple[float, float, float]:
        x, v, ext = y
        return v, (-self.k * x - self.c * v - self.kc * ext) / self.m, v - self.v_in

    def step(self, t: float, h: float) -> None:
        self.x, self.v, self.s = rk4(self._rhs, (self.x, self.v, self.s), h, max(1, int(self.substeps)))
