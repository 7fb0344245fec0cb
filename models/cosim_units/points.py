"""Point bodies for hinge (constraint) coupling between FMUs, in the unit form.

:class:`PointBody`: a point mass with 1, 2 or 3 translational axes (class attribute ``axes``), a linear
spring-damper to a ground anchor on every axis and gravity along ``-z`` (if ``z`` is an axis). Every
attachment point (class attribute ``points``) sits at the centre of mass. Integration is exact
(framework ``Exact``: matrix exponential of the linear ODE with forces linear in time), so the body adds
no integration error.

Variable names at attachment point ``P`` along axis ``a`` (a in x, y, z):
  outputs ``P.a`` (m, world position), ``P.va`` (m/s), ``P.aa`` (m/s2; depends on the force inputs along
  ``a``, derived from the equations), inputs ``P.fa`` (N, force on the body at P) and ``P.fa_rate`` (N/s,
  its slope in the step: F(t+s) = P.fa + P.fa_rate * s for s in [0, H]); ports ``P_a`` (body kind);
  if ``expose_inverse_mass``: ``W.P.Q.ab`` (1/kg) = d(acceleration of P along a) / d(force at Q along b)
  for every pair of points (1/m on the diagonal a = b, 0 across axes).
Accelerations are evaluated with the force input *values* (the force at the start of the step).
``energy`` (J): kinetic + spring + gravitational potential energy.
"""

from __future__ import annotations

from .form import Exact, FormUnit


class PointBody(FormUnit):
    """Point mass with axes ``axes`` and attachment points ``points`` (all at the centre of mass).

    Per axis a: ground spring ``k_a`` (N/m) and damper ``c_a`` (N.s/m) to ``anchor_a`` (m); initial
    ``a0`` (m), ``va0`` (m/s). All points share the interface inverse mass I/m (self and cross terms).
    """

    axes: tuple[str, ...] = ("x",)
    points: tuple[str, ...] = ("hinge",)
    mass_default = 1.0
    expose_inverse_mass = True

    def declare(self, d) -> None:
        axes, points = self.axes, self.points
        d.parameter("m", self.mass_default, "kg", "mass", positive=True)
        d.parameter("g", 9.81 if "z" in axes else 0.0, "m/s2", "gravitational acceleration along -z")
        for a in axes:
            d.parameter(f"k_{a}", 0.0, "N/m", f"stiffness of the ground spring along {a}", min=0.0)
            d.parameter(f"c_{a}", 0.0, "N.s/m", f"damping of the ground damper along {a}", min=0.0)
            d.parameter(f"anchor_{a}", 0.0, "m", f"ground anchor of the spring along {a} (spring free there)")
            d.parameter(f"{a}0", 0.0, "m", f"initial position along {a}")
            d.parameter(f"v{a}0", 0.0, "m/s", f"initial velocity along {a}")
        for p in points:
            for a in axes:
                d.input(f"{p}.f{a}", 0.0, "N", f"force on the body at point {p} along {a}", rate=True)
        for a in axes:
            d.state(f"pos_{a}", "m", f"position along {a}", start=f"{a}0", output=False)
            d.state(f"vel_{a}", "m/s", f"velocity along {a}", start=f"v{a}0", output=False)
        for p in points:
            for a in axes:
                d.output(f"{p}.{a}", "m", f"position of point {p} along {a}")
                d.output(f"{p}.v{a}", "m/s", f"velocity of point {p} along {a}")
                d.output(f"{p}.a{a}", "m/s2", f"acceleration of point {p} along {a}")
                d.port(f"{p}_{a}", "body", x=f"{p}.{a}", v=f"{p}.v{a}", a=f"{p}.a{a}", f=f"{p}.f{a}")
        if self.expose_inverse_mass:
            for p in points:
                for q in points:
                    for a in axes:
                        for b in axes:
                            d.output(f"W.{p}.{q}.{a}{b}", "1/kg",
                                     f"interface inverse mass d(acc of {p} along {a})/d(force at {q} along {b})")
        d.output("energy", "J", "kinetic + spring + gravitational potential energy")
        d.integrator = Exact()

    def acceleration(self, v, a: str):
        """(sum of the point forces - m g [z] - k (pos - anchor) - c vel) / m along axis ``a`` (m/s2)."""
        f = sum(v[f"{p}.f{a}"] for p in self.points)
        if a == "z":
            f = f - v.m * v.g
        return (f - v[f"k_{a}"] * (v[f"pos_{a}"] - v[f"anchor_{a}"]) - v[f"c_{a}"] * v[f"vel_{a}"]) / v.m

    def derivatives(self, v, m):
        out = {}
        for a in self.axes:
            out[f"pos_{a}"] = v[f"vel_{a}"]
            out[f"vel_{a}"] = self.acceleration(v, a)
        return out

    def outputs(self, v, m):
        out = {}
        acc = {a: self.acceleration(v, a) for a in self.axes}
        for p in self.points:
            for a in self.axes:
                out[f"{p}.{a}"] = v[f"pos_{a}"]
                out[f"{p}.v{a}"] = v[f"vel_{a}"]
                out[f"{p}.a{a}"] = acc[a]
        if self.expose_inverse_mass:
            w = 1.0 / v.m
            for p in self.points:
                for q in self.points:
                    for a in self.axes:
                        for b in self.axes:
                            out[f"W.{p}.{q}.{a}{b}"] = w if a == b else 0.0
        energy = 0.0
        for a in self.axes:
            stretch = v[f"pos_{a}"] - v[f"anchor_{a}"]
            energy = energy + 0.5 * v.m * v[f"vel_{a}"] ** 2 + 0.5 * v[f"k_{a}"] * stretch ** 2
        if "z" in self.axes:
            energy = energy + v.m * v.g * v.pos_z
        out["energy"] = energy
        return out
