"""Fixed ground point (x = v = a = 0): holds a port at rest, e.g. a body in subsystem tests."""

from cosim_units.form import FormUnit, NoStates


class TsGround(FormUnit):
    """A body port at rest: position, velocity, acceleration 0 (m, m/s, m/s2); records the force on it (N)."""

    def declare(self, d) -> None:
        d.input("f", 0.0, "N", "force on the ground point, positive up")
        d.output("x", "m", "position (0)")
        d.output("v", "m/s", "velocity (0)")
        d.output("a", "m/s2", "acceleration (0)")
        d.output("reaction", "N", "force on the ground point, positive up")
        d.port("point", "body", x="x", v="v", a="a", f="f")
        d.integrator = NoStates()

    def outputs(self, v, m):
        """Nothing moves; the reaction is the force input."""
        return {"x": 0.0, "v": 0.0, "a": 0.0, "reaction": v.f}
