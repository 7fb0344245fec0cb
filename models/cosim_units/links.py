"""Links of a planar pendulum chain (point masses on massless rods) for hinge coupling, in the unit form.

* :class:`PendulumLink`: one rigid, massless rod of length ``l`` (m) carrying point masses at its two
  ends, a free planar rigid body (centre of mass x, z; angle theta from the downward vertical, positive
  counter-clockwise with x right and z up, so the lower end is at +l sin theta, -l cos theta from the
  upper end). Hinge points ``top`` and ``bottom`` (the rod ends) with the convention of
  docs/hinge-coupling.md: outputs ``P.x``, ``P.z``, ``P.vx``, ``P.vz``, ``P.ax``, ``P.az``, inputs
  ``P.fx``, ``P.fz`` (+ ``_rate``) and the interface inverse masses ``W.P.Q.ab``.
* :class:`FixedPivot`: a hinge point at rest at the origin (W = 0: infinite mass), the ground the top
  link hangs from.

Point masses at the joints. A chain of N point masses ("bobs") m_1..m_N on massless rods cannot be cut
at the joints into bodies with a regular mass matrix: a rod with one point mass has no rotational
inertia about its centre of mass. Each bob sits *at* a hinge point, so it can be shared between the two
links meeting there: the link above carries ``lower_share`` m_k at its lower end, the link below
``upper_share`` m_k at its upper end (the two shares of one bob add up to 1). Both parts move with the
joint, so the kinetic and potential energy, hence the Lagrangian of the chain, are exactly those of the
point-mass chain, and every link is a two-mass rigid body: M = m_t + m_b, centre of mass l m_b / M below
the top, J = m_t m_b l^2 / M. The top link's upper mass sits at the fixed pivot (no motion, no effect on
the chain; it only changes the pivot reaction). The last link carries its whole lower bob
(``lower_share`` = 1).

Initial conditions from the chain angles. The link of chain position ``index`` (1 = top, hanging from the
pivot at the origin) takes the initial angles, rates and lengths of the links above it as parameters
(``link<i>.theta0``, ``link<i>.omega0``, ``link<i>.l``), so that its hinge points start where the
links above put them; a scenario sets them all from one name with ``[aliases]``. The centre-of-mass
states are offsets from that initial position and velocity.

Integration: classical RK4 on equal sub-steps of at most ``max_substep`` (the angle is nonlinear); the
hinge forces are linear in time within the step (rate inputs). ``energy`` (J): kinetic + gravitational
potential energy of the link's two masses (z = 0 at the pivot).
"""

from __future__ import annotations

from .form import RK4, FormUnit, NoStates

AXES = ("x", "z")
POINTS = ("top", "bottom")


class PendulumLink(FormUnit):
    """Massless rod with point masses at both ends, hinge points top and bottom (see the module docstring)."""

    index = 1  # chain position from the pivot (1 = top link)
    lower_share_default = 0.5
    upper_share_default = 0.5
    gravity_default = 9.8

    def declare(self, d) -> None:
        d.parameter("m", 1.0, "kg", "mass of the bob at the lower end of the link", positive=True)
        d.parameter("m_upper", 1.0, "kg", "mass of the bob at the upper end (top link: mass lumped at the pivot)",
                    positive=True)
        d.parameter("lower_share", self.lower_share_default, "1",
                    "fraction of the lower bob carried by this link (the rest by the link below)", positive=True,
                    max=1.0)
        d.parameter("upper_share", self.upper_share_default, "1",
                    "fraction of the upper bob carried by this link (the rest by the link above)", positive=True,
                    max=1.0)
        d.parameter("l", 1.0, "m", "length of the link (upper to lower hinge)", positive=True)
        d.parameter("g", self.gravity_default, "m/s2", "gravitational acceleration along -z")
        d.parameter("max_substep", 1e-3, "s", "longest RK4 sub-step", positive=True)
        d.parameter("theta0", 0.0, "rad", "initial angle from the downward vertical (counter-clockwise)")
        d.parameter("omega0", 0.0, "rad/s", "initial angular velocity")
        for i in range(1, self.index):
            d.parameter(f"link{i}.theta0", 0.0, "rad", f"initial angle of link {i} (above this one)")
            d.parameter(f"link{i}.omega0", 0.0, "rad/s", f"initial angular velocity of link {i}")
            d.parameter(f"link{i}.l", 1.0, "m", f"length of link {i}", positive=True)
        for p in POINTS:
            for a in AXES:
                d.input(f"{p}.f{a}", 0.0, "N", f"force on the link at its {p} hinge along world {a}", rate=True)
        d.state("theta", "rad", "angle from the downward vertical (counter-clockwise)", start="theta0")
        d.state("omega", "rad/s", "angular velocity", start="omega0")
        for q, unit in (("ex", "m"), ("ez", "m"), ("evx", "m/s"), ("evz", "m/s")):
            d.state(q, unit, f"centre-of-mass {q[1:]} minus its initial value", start=0.0, output=False)
        for q, unit in (("x", "m"), ("z", "m"), ("vx", "m/s"), ("vz", "m/s")):
            d.output(q, unit, f"centre of mass: world {q}")
        for p in POINTS:
            for a in AXES:
                d.output(f"{p}.{a}", "m", f"world {a} position of the {p} hinge")
                d.output(f"{p}.v{a}", "m/s", f"world {a} velocity of the {p} hinge")
                d.output(f"{p}.a{a}", "m/s2", f"world {a} acceleration of the {p} hinge")
        for p in POINTS:
            for q in POINTS:
                for a in AXES:
                    for b in AXES:
                        d.output(f"W.{p}.{q}.{a}{b}", "1/kg",
                                 f"interface inverse mass d(acc of {p} along {a})/d(force at {q} along {b})")
        d.output("energy", "J", "kinetic + gravitational potential energy of the link's masses")
        d.integrator = RK4(max_substep="max_substep")

    # ---------------------------------------------------------------- equations
    def inertia(self, v):
        """(M, J, d_top, d_bottom): mass (kg), moment of inertia about the centre of mass (kg.m2) and the
        distances of the two hinges from it along the rod (m)."""
        mt = v.upper_share * v.m_upper
        mb = v.lower_share * v.m
        mass = mt + mb
        return mass, mt * mb * v.l * v.l / mass, v.l * mb / mass, v.l * mt / mass

    def initial_centre(self, v, m, d_top):
        """Initial centre-of-mass position and velocity (m, m/s) from the chain angles (pivot at the origin)."""
        x = z = vx = vz = 0.0
        for i in range(1, self.index):
            th, om, li = v[f"link{i}.theta0"], v[f"link{i}.omega0"], v[f"link{i}.l"]
            x = x + li * m.sin(th)
            z = z - li * m.cos(th)
            vx = vx + li * m.cos(th) * om
            vz = vz + li * m.sin(th) * om
        s, c = m.sin(v.theta0), m.cos(v.theta0)
        return x + d_top * s, z - d_top * c, vx + d_top * c * v.omega0, vz + d_top * s * v.omega0

    def kinematics(self, v, m):
        mass, inertia, d_top, d_bot = self.inertia(v)
        s, c = m.sin(v.theta), m.cos(v.theta)
        x0, z0, vx0, vz0 = self.initial_centre(v, m, d_top)
        centre = (x0 + v.ex, z0 + v.ez, vx0 + v.evx, vz0 + v.evz)
        arms = {"top": (-d_top * s, d_top * c), "bottom": (d_bot * s, -d_bot * c)}
        fx = fz = moment = 0.0
        for p in POINTS:
            armx, armz = arms[p]
            px, pz = v[f"{p}.fx"], v[f"{p}.fz"]
            fx = fx + px
            fz = fz + pz
            moment = moment + (armx * pz - armz * px)
        acc = (fx / mass, fz / mass - v.g, moment / inertia)
        return {"mass": mass, "J": inertia, "centre": centre, "arms": arms, "acc": acc}

    def derivatives(self, v, m):
        k = self.kinematics(v, m)
        _, _, vx, vz = k["centre"]
        ax, az, alpha = k["acc"]
        return {"theta": v.omega, "omega": alpha, "ex": vx, "ez": vz, "evx": ax, "evz": az}

    def outputs(self, v, m):
        k = self.kinematics(v, m)
        x, z, vx, vz = k["centre"]
        ax, az, alpha = k["acc"]
        mass, inertia = k["mass"], k["J"]
        w2 = v.omega * v.omega
        out = {"x": x, "z": z, "vx": vx, "vz": vz}
        for p in POINTS:
            armx, armz = k["arms"][p]
            out[f"{p}.x"] = x + armx
            out[f"{p}.z"] = z + armz
            out[f"{p}.vx"] = vx - v.omega * armz
            out[f"{p}.vz"] = vz + v.omega * armx
            out[f"{p}.ax"] = ax - alpha * armz - w2 * armx
            out[f"{p}.az"] = az + alpha * armx - w2 * armz
        for p in POINTS:
            ppx, ppz = -k["arms"][p][1], k["arms"][p][0]
            for q in POINTS:
                pqx, pqz = -k["arms"][q][1], k["arms"][q][0]
                w = f"W.{p}.{q}."
                out[w + "xx"] = 1.0 / mass + ppx * pqx / inertia
                out[w + "xz"] = ppx * pqz / inertia
                out[w + "zx"] = ppz * pqx / inertia
                out[w + "zz"] = 1.0 / mass + ppz * pqz / inertia
        out["energy"] = 0.5 * mass * (vx * vx + vz * vz) + 0.5 * inertia * w2 + mass * v.g * z
        return out


class FixedPivot(FormUnit):
    """A hinge point ``pivot`` at rest at the origin: infinite mass (W = 0); reports the force on it."""

    def declare(self, d) -> None:
        for a in AXES:
            d.input(f"pivot.f{a}", 0.0, "N", f"force on the pivot along world {a}", rate=True)
        for a in AXES:
            d.output(f"pivot.{a}", "m", f"world {a} position of the pivot (0)")
            d.output(f"pivot.v{a}", "m/s", f"world {a} velocity of the pivot (0)")
            d.output(f"pivot.a{a}", "m/s2", f"world {a} acceleration of the pivot (0)")
        for a in AXES:
            for b in AXES:
                d.output(f"W.pivot.pivot.{a}{b}", "1/kg", "interface inverse mass of the pivot (0: fixed)")
        for a in AXES:
            d.output(f"reaction_{a}", "N", f"force on the pivot along world {a}")
        d.integrator = NoStates()

    def outputs(self, v, m):
        out = {}
        for a in AXES:
            out[f"pivot.{a}"] = 0.0
            out[f"pivot.v{a}"] = 0.0
            out[f"pivot.a{a}"] = 0.0
            out[f"reaction_{a}"] = v[f"pivot.f{a}"]
            for b in AXES:
                out[f"W.pivot.pivot.{a}{b}"] = 0.0
        return out
