"""Signal-coupled oscillators (scenario ``oscillator-chain``): the common part of its two units."""

from __future__ import annotations

from typing import Any

from .base import Unit


class GroundOscillator(Unit):
    """Mass ``m`` (kg) on a spring ``k`` (N/m) and damper ``c`` (N.s/m) to ground, starting at ``x0``
    (m), ``v0`` (m/s); outputs x, v. Subclasses add their inputs and integrate with
    :func:`cosim_units.integrators.rk4` in ``substeps`` sub-steps per communication step."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("m", 1.0, "kg", "mass")
        self.parameter("k", 100.0, "N/m", "stiffness of the spring to ground")
        self.parameter("c", 0.5, "N.s/m", "damping to ground")
        self.parameter("x0", 0.0, "m", "initial position")
        self.parameter("v0", 0.0, "m/s", "initial velocity")
        self.parameter("substeps", 8.0, "1", "RK4 sub-steps per communication step")
        self.x = 0.0
        self.v = 0.0
        self.output("x", "m", "position", getter=lambda: self.x)
        self.output("v", "m/s", "velocity", getter=lambda: self.v)

    def initialize(self) -> None:
        self.x, self.v = self.x0, self.v0
