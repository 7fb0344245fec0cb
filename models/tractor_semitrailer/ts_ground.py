"""Fixed ground point (x = v = a = 0): holds a port at rest, e.g. a body in subsystem tests."""

from typing import Any

from cosim_units.base import Unit


class TsGround(Unit):
    """A body port at rest: position, velocity, acceleration 0 (m, m/s, m/s2); records the force on it (N)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.input("f", 0.0, "N", "force on the ground point, positive up")
        self.output("x", "m", "position (0)", getter=lambda: 0.0)
        self.output("v", "m/s", "velocity (0)", getter=lambda: 0.0)
        self.output("a", "m/s2", "acceleration (0)", getter=lambda: 0.0)
        self.output("reaction", "N", "force on the ground point, positive up", getter=lambda: self.f, depends=["f"])
        self.port("point", "body", x="x", v="v", a="a", f="f")

    def step(self, t: float, h: float) -> None:
        """Nothing moves."""
