"""Balloon of the balloon system: the 3 translations of its centre (report sections 1.3, 3.1).

The balloon is an equivalent rigid sphere (radius r0 of the helium volume at float). Its centre carries
the spherical hinge ``centre`` from which the load-bar cable hangs (r1 = 5 m + r0 from the centre, as in
the report's figure 4). Coordinates from the float point (the static equilibrium, report section 3.1):
x, y horizontal, z up; the output ``z`` is the altitude (m).

The balloon is tied to the load-bar cable, omega0 = omega1 (3-1): its tilt and spin (the inertias I01, I03
of (3-4), the buoyancy torque (3-12) and the drag torques (3-16)-(3-19)) ride on the load-bar unit, whose
rotation is the balloon's (cosim_units.hanging). This unit carries the translation of the centre, where the
load-bar cable's top is hinged: the two together are the report's rigid balloon + cable 1.

Added mass (2-16, 2-17) is in this body's mass matrix: the aerodynamics unit sends the coefficient of the
balloon acceleration, (1/2) rho_a V_H + rho_H V_H, as the input ``added_mass`` (kg); this body accelerates
as (m + added_mass) a = F_aero + F_hinge - m g. The coefficient depends only on the balloon's state (altitude),
never on its acceleration, so no algebraic loop crosses the FMUs, and the interface inverse
mass W = 1/(m + added_mass) includes the added mass, so the hinge solve sees the true inertia.

``held = 1`` holds the centre fixed (acceleration, velocity and W zero): the chain then swings as a triple
pendulum from a fixed point (the load bar then drops the balloon's inertia: its own ``held``, aliased).
"""

from cosim_units.balloon import data, declare_atmosphere, float_state, solid_mass
from cosim_units.form import RK4, FormUnit

AXES = ("x", "y", "z")


class BalloonBody(FormUnit):
    """Balloon centre (3 translations); hinge point ``centre``; altitude output ``z`` (m)."""

    def declare(self, d) -> None:
        d.parameter("altitude", data("float_altitude_m"), "m", "float altitude (static equilibrium), geometric",
                    positive=True)
        d.parameter("m", data("mass_balloon_shell_kg"), "kg", "mass of the balloon shell m0", positive=True)
        d.parameter("solid_mass", solid_mass(), "kg", "mass of the solid system (shell + load bar + package + "
                    "gondola): the weight w / g carried at float, fixes the helium volume", positive=True)
        d.parameter("held", 0.0, "1", "1 holds the balloon centre fixed (triple-pendulum check), 0 free", min=0.0,
                    max=1.0)
        d.parameter("g", data("us1976_g0_m_s2"), "m/s2", "gravitational acceleration along -z")
        declare_atmosphere(d)
        for a in AXES:
            d.parameter(f"{a}0", 0.0, "m", f"initial displacement of the centre along {a} from the float point")
            d.parameter(f"v{a}0", 0.0, "m/s", f"initial velocity of the centre along {a}")
        for a in AXES:
            d.input(f"f{a}", 0.0, "N", f"aerodynamic force along {a} (aerodynamics unit, without the added-mass "
                    "term in the balloon acceleration)")
        d.input("added_mass", 0.0, "kg", "added mass (1/2 rho_a + rho_H) V_H of (2-16, 2-17)")
        for a in AXES:
            d.input(f"centre.f{a}", 0.0, "N", f"hinge force on the balloon at its centre along {a}", rate=True)
        for a in AXES:
            d.state(f"pos_{a}", "m", f"displacement of the centre along {a} from the float point", start=f"{a}0",
                    output=False)
            d.state(f"vel_{a}", "m/s", f"velocity of the centre along {a}", start=f"v{a}0", output=False)
        d.output("z", "m", "altitude of the balloon centre (geometric)")
        d.output("x", "m", "centre along x from the float point")
        d.output("y", "m", "centre along y from the float point")
        for a in AXES:
            d.output(f"v{a}", "m/s", f"velocity of the centre along {a}")
            d.output(f"centre.{a}", "m", f"hinge point (centre) along {a} from the float point")
            d.output(f"centre.v{a}", "m/s", f"hinge point velocity along {a}")
            d.output(f"centre.a{a}", "m/s2", f"hinge point acceleration along {a}")
        for a in AXES:
            for b in AXES:
                d.output(f"W.centre.centre.{a}{b}", "1/kg",
                         f"interface inverse mass d(acc along {a})/d(force along {b})")
        d.output("float_altitude", "m", "float altitude (the parameter, for the aerodynamics unit)")
        d.output("volume", "m3", "helium volume V_H at float")
        d.output("radius", "m", "equivalent-sphere radius r0 of V_H")
        d.output("helium_mass", "kg", "helium mass rho_H V_H")
        d.output("energy", "J", "kinetic energy of the shell's translation")
        d.integrator = RK4(substeps=1)

    def _float(self, v, m):
        return float_state(v.altitude, v.solid_mass, v, m)

    def _acc(self, v, m):
        fs = self._float(v, m)
        mass = v.m + v.added_mass
        free = 1.0 - v.held
        acc = []
        for a in AXES:
            f = v[f"f{a}"] + v[f"centre.f{a}"] - (v.m * v.g if a == "z" else 0.0)
            acc.append(free * f / mass)
        return fs, mass, acc

    def derivatives(self, v, m):
        _fs, _mass, acc = self._acc(v, m)
        out = {}
        for i, a in enumerate(AXES):
            out[f"pos_{a}"] = (1.0 - v.held) * v[f"vel_{a}"]
            out[f"vel_{a}"] = acc[i]
        return out

    def outputs(self, v, m):
        fs, mass, acc = self._acc(v, m)
        free = 1.0 - v.held
        out = {"z": v.altitude + v.pos_z, "x": v.pos_x, "y": v.pos_y}
        for i, a in enumerate(AXES):
            out[f"v{a}"] = v[f"vel_{a}"]
            out[f"centre.{a}"] = v[f"pos_{a}"]
            out[f"centre.v{a}"] = v[f"vel_{a}"]
            out[f"centre.a{a}"] = acc[i]
            for b in AXES:
                out[f"W.centre.centre.{a}{b}"] = free / mass if a == b else 0.0
        out["float_altitude"] = v.altitude
        out["volume"] = fs["volume"]
        out["radius"] = fs["radius"]
        out["helium_mass"] = fs["helium_mass"]
        out["energy"] = 0.5 * v.m * (v.vel_x * v.vel_x + v.vel_y * v.vel_y + v.vel_z * v.vel_z)
        return out
