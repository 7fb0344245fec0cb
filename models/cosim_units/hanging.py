"""A rigid body hanging on an inflexible cable, for 3-D hinge (constraint) coupling between FMUs.

:class:`HangingBody`: an inflexible, massless cable with point masses ("bobs") at its two ends, plus
optional tilt and spin inertias, forms one rigid body (the report's idealization, section 1.3: masses
lumped at the cable ends, cables inflexible). Body z points along the cable up to its top; the body frame
origin is the centre of mass. Points:

* ``top``: the cable's top, a spherical hinge to the body above;
* ``bottom`` (if listed in ``points``): the cable's lower end, where this body's bob sits and the next
  cable hangs.

Point masses at the joints (as in cosim_units.links): with the report's choice (3-6), I_i1 = I_i2 = 0, a
cable with a single bob has no tilt inertia about its centre of mass, so it cannot be a body of its own.
Each bob sits *at* a hinge point, so it is shared by the two bodies meeting there: the body above carries
``lower_share`` m of its own bob at its lower end, the body below carries (1 - ``above_lower_share``)
``m_upper`` at its top (``above_lower_share`` is the body above's ``lower_share``: a scenario alias keeps
the two equal). Both parts move with the joint, so the chain's kinetic and potential energy are exactly
those of the point-mass chain. Tilt inertia about the centre of mass: I1 + m_t m_b r^2 / (m_t + m_b) (+ the
balloon's, below); spin inertia I3 (the bob's, (3-6)).

The balloon (``balloon_rotation``, the load bar's cable): the report ties the balloon to cable 1, omega^0 =
omega^1 (3-1), so the balloon's rotation is this body's rotation. Its kinetic energy (3-4) adds I01 (tilt)
and I03 (spin) of the shell, I0j = ``shell_inertia_factor`` m0 r0^2, to this body's inertia (the balloon's
translation, with its added mass, stays in the balloon unit at the hinge ``top`` = the balloon centre:
1/2 m0 |v0|^2 + 1/2 w^T J0 w is exact for a body whose centre is that point). Torques on it: the buoyancy
torque (2-14), generalized forces (3-12) Q = w d s(theta1), w d s(psi1), as d x F_L with the centre of
buoyancy d = ``buoyancy_offset`` below the centre along the balloon's axis (the report's sign: d > 0 tilts
the balloon further; a centre of buoyancy above the centre is d < 0) and F_L = w (the weight carried at
float, (2-10)); the viscous drag torque (3-16)/(3-17) and the inertia drag torque (3-18)/(3-19), isotropic
for the sphere: torque inputs ``aero_torque_p/q/r`` (body axes, from the aerodynamics unit) and the inertia
drag coefficient ``added_inertia`` added to all three inertias. ``held = 1``: the balloon centre is held
(the triple-pendulum check): no balloon inertia or torques; the shell mass m0 is lumped at the fixed top
instead (no effect on the motion: that point does not move).

States: centre-of-mass displacement and velocity change from their initial values (m, m/s), the rotation
since the start as a quaternion Q (body-to-body; attitude R = R0 Q with R0 = Rz(yaw0) Ry(pitch0) Rx(roll0)),
body rates p, q, r (rad/s) and the spin angle (rad, the integral of r). Euler's equations with the
gyroscopic term; classical RK4.

Hinge variables at point P, axis a (world frame x, y, z, z up; positions relative to the balloon's float
point): ``P.a`` (m), ``P.va`` (m/s), ``P.aa`` (m/s2, depends on the force inputs), inputs ``P.fa`` (N) with
``P.fa_rate`` (N/s), and the interface inverse mass ``W.P.Q.ab`` (1/kg) = I/m - [r_P]x Jw^-1 [r_Q]x for
every pair of points (the cross terms top-bottom included). Spin lock (the report's phi_1 = phi_2 = phi_3
of its first approximation, as a 1-axis constraint on the spin angles): ``spin`` (rad), ``spin_rate``
(rad/s), ``spin_acc`` (rad/s2), input ``spin_torque`` (N.m, about the body z axis) with its rate, and
``W.spin`` = 1/I3 (the cross terms between the spin and the hinge points are 0: the cable lies on the
spin axis).
"""

from __future__ import annotations

from .form import RK4, FormUnit

AXES = ("x", "y", "z")


def rot_zyx(m, roll, pitch, yaw):
    """R = Rz(yaw) Ry(pitch) Rx(roll) (body to world), rows."""
    cr, sr, cp, sp, cy, sy = m.cos(roll), m.sin(roll), m.cos(pitch), m.sin(pitch), m.cos(yaw), m.sin(yaw)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def quat_matrix(m, w, x, y, z):
    """Rotation matrix of the quaternion (w, x, y, z), normalized first."""
    n = m.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return [[1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)]]


def matmul(a, b):
    return [[a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] for j in range(3)] for i in range(3)]


def matvec(a, v):
    return [a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2] for i in range(3)]


def tmatvec(a, v):
    return [a[0][i] * v[0] + a[1][i] * v[1] + a[2][i] * v[2] for i in range(3)]


def column3(a, length):
    """The third column of ``a`` times ``length``: a (0, 0, length) without adding dimensioned zeros."""
    return [a[0][2] * length, a[1][2] * length, a[2][2] * length]


def skew_left(a, mat):
    """[a]x mat, written without multiplying by literal zeros (they would carry no dimension)."""
    return [[-a[2] * mat[1][j] + a[1] * mat[2][j] for j in range(3)],
            [a[2] * mat[0][j] - a[0] * mat[2][j] for j in range(3)],
            [-a[1] * mat[0][j] + a[0] * mat[1][j] for j in range(3)]]


def skew_right(mat, a):
    """mat [a]x."""
    return [[mat[i][1] * a[2] - mat[i][2] * a[1], -mat[i][0] * a[2] + mat[i][2] * a[0],
             mat[i][0] * a[1] - mat[i][1] * a[0]] for i in range(3)]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


class HangingBody(FormUnit):
    """Rigid body on an inflexible cable: spherical hinge ``top`` at the cable's top, ``bottom`` at its lower
    end (class attribute ``points``); attitude outputs roll, pitch, yaw (rad) and body rates p, q, r (rad/s)."""

    points: tuple[str, ...] = ("top", "bottom")
    what = "hanging body"
    mass_key = ""
    cable_key = ""
    tilt_key = ""
    spin_key = ""
    #: data key of the mass of the body above (its bob is shared at this body's top); "" for none
    upper_mass_key = ""
    lower_share_default = 0.5
    #: the balloon's rotation rides on this body (the load bar's cable, omega^0 = omega^1 (3-1))
    balloon_rotation = False
    #: spin-lock points: ``spin_up`` (this spin tied to the body above's, gated by ``spin_lock``) and/or
    #: ``spin_down`` (the body below's tie, gated by ``spin_lock_below``, its ``spin_lock``: an alias)
    spin_points: tuple[str, ...] = ()

    #: the balloon cable geometry follows the float altitude (see :class:`FloatGeometry`); False: fixed cable
    float_geometry = False
    #: this body's cable hangs from the balloon centre (its length is cable_extra + the balloon radius r0)
    from_balloon = False
    #: fixed cable lengths between the load bar's mass and this body's top hinge (data keys)
    cables_above: tuple[str, ...] = ()

    def cable_default(self) -> float:
        from .balloon import data

        return data(self.cable_key)

    def _declare_geometry(self, d) -> None:
        """Altitude-dependent geometry (balloon bodies): the balloon's equivalent-sphere radius r0 at the float
        altitude, by the same :func:`cosim_units.balloon.float_state` as the balloon unit, fixes the load-bar
        cable r1 = cable_extra + r0 and the rest positions of the hinges below it."""
        from .balloon import data, declare_atmosphere, solid_mass

        d.parameter("altitude", data("float_altitude_m"), "m", "float altitude of the balloon (geometric; fixes "
                    "its radius r0, hence the load-bar cable and the chain's rest position)", positive=True)
        d.parameter("solid_mass", solid_mass(), "kg", "mass of the solid system carried at float (fixes the helium "
                    "volume, as in the balloon unit)", positive=True)
        d.parameter("cable_extra", data("cable_balloon_to_load_bar_extra_m"), "m",
                    "load-bar cable below the balloon's surface: r1 = cable_extra + r0", positive=True)
        if not self.from_balloon:
            d.parameter("cable_above", sum(data(k) for k in self.cables_above), "m",
                        "fixed cable lengths from the load bar's mass down to this body's top hinge", min=0.0)
        declare_atmosphere(d)

    def _radius(self, v, m):
        from .balloon import float_state

        return float_state(v.altitude, v.solid_mass, v, m)["radius"]

    def _cable(self, v, m):
        """Cable length from the top hinge to the lower end (m)."""
        if self.float_geometry and self.from_balloon:
            return v.cable_extra + self._radius(v, m)
        return v.cable

    def _rest_top_z(self, v, m):
        """Height of the top hinge, chain hanging at rest, from the balloon centre (m); None: 0."""
        if self.float_geometry and not self.from_balloon:
            return -(v.cable_extra + self._radius(v, m) + v.cable_above)
        return None

    def _declare_balloon(self, d) -> None:
        from .balloon import data

        d.parameter("m0", data("mass_balloon_shell_kg"), "kg", "mass of the balloon shell (its tilt and spin "
                    "inertia ride on this body, omega0 = omega1 (3-1))", positive=True)
        d.parameter("shell_inertia_factor", 2.0 / 3.0, "1", "balloon inertias I01 = I03 = factor m0 r0^2 (thin "
                    "spherical shell, (3-4))", min=0.0)
        d.parameter("buoyancy_offset", 0.0, "m", "d of (2-14, 3-12): centre of buoyancy below the balloon centre "
                    "along its axis (report's sign: d > 0 destabilizes; the report gives no value)")
        d.parameter("held", 0.0, "1", "1: balloon centre held fixed (triple-pendulum check): no balloon inertia "
                    "or torques", min=0.0, max=1.0)
        for b in ("p", "q", "r"):
            d.input(f"aero_torque_{b}", 0.0, "N.m", f"aerodynamic torque on the balloon about body axis {b} "
                    "(viscous drag torque (3-16, 3-17))")
        d.input("added_inertia", 0.0, "kg.m2", "inertia drag torque coefficient of (3-18, 3-19), on all three axes")
        d.output("balloon_inertia", "kg.m2", "balloon tilt inertia I01 carried by this body (0 when held)")

    def _declare_spin_lock(self, d) -> None:
        """Spin-lock points (1-axis rotation hinges, axis name z): angle ``L.z`` (rad), rate ``L.vz``, acceleration
        ``L.az``, torque input ``L.fz`` (N.m, with its rate) and W, all times the lock's gate (0 or 1)."""
        w = self.what
        if "spin_up" in self.spin_points:
            d.parameter("spin_lock", 1.0, "1", f"1: the {w}'s spin tied to the body above's (phi1 = phi2 (3-1), "
                        "= phi3 in the report's approximations 4.2(c), 4.3), 0: free", min=0.0, max=1.0)
        if "spin_down" in self.spin_points:
            d.parameter("spin_lock_below", 1.0, "1", "spin_lock of the body below (1: its spin tied to this one's)",
                        min=0.0, max=1.0)
        for lp in self.spin_points:
            d.input(f"{lp}.fz", 0.0, "N.m", f"spin-lock torque on the {w} about its cable axis ({lp})", rate=True)
        for lp in self.spin_points:
            d.output(f"{lp}.z", "rad", f"spin angle at the lock {lp} (0 when that lock is off)")
            d.output(f"{lp}.vz", "rad/s", f"spin rate at the lock {lp}")
            d.output(f"{lp}.az", "rad/s2", f"spin acceleration at the lock {lp}")
        for lp in self.spin_points:
            for lq in self.spin_points:
                d.output(f"W.{lp}.{lq}.zz", "1/(kg.m2)", f"d(spin acc at {lp})/d(torque at {lq})")
            for p in self.points:
                for a in AXES:
                    d.output(f"W.{lp}.{p}.z{a}", "1/(kg.m)", f"d(spin acc)/d(force at {p} along {a}): 0, the cable "
                             "lies on the spin axis")
                    d.output(f"W.{p}.{lp}.{a}z", "1/(kg.m)", f"d(acc of {p} along {a})/d(spin-lock torque): 0")

    def _gate(self, v, lp):
        return v.spin_lock if lp == "spin_up" else v.spin_lock_below

    def declare(self, d) -> None:
        from .balloon import data

        w = self.what
        d.parameter("m", data(self.mass_key), "kg", f"mass of the {w} (its bob, at the cable's lower end)",
                    positive=True)
        d.parameter("lower_share", self.lower_share_default, "1", f"fraction of the {w}'s bob carried by this "
                    "body (the rest by the body below, at its top)", positive=True, max=1.0)
        if self.upper_mass_key:
            d.parameter("m_upper", data(self.upper_mass_key), "kg", "mass of the bob at this cable's top (the body "
                        "above's)", positive=True)
            d.parameter("above_lower_share", 0.5, "1", "lower_share of the body above: this body carries "
                        "(1 - above_lower_share) m_upper at its top", min=0.0, max=1.0)
        if self.float_geometry and self.from_balloon:
            self._declare_geometry(d)
        else:
            d.parameter("cable", self.cable_default(), "m", f"cable length from the top hinge to the {w}'s bob",
                        positive=True)
            if self.float_geometry:
                self._declare_geometry(d)
        d.parameter("I1", 0.0, "kg.m2", f"tilt moment of inertia of the {w} about a horizontal axis through its "
                    f"bob (the report neglects it, (3-6); our estimate: {data(self.tilt_key):g})", min=0.0)
        d.parameter("I3", data(self.spin_key), "kg.m2", f"moment of inertia of the {w} about its cable axis",
                    positive=True)
        d.parameter("g", data("us1976_g0_m_s2"), "m/s2", "gravitational acceleration along -z")
        if self.balloon_rotation:
            self._declare_balloon(d)
        for a in AXES:
            rest = " from its rest position (the chain hanging at the float altitude)" if self.float_geometry else ""
            d.parameter(f"top_{a}0", 0.0, "m", f"initial position of the top hinge along {a}{rest} (from the float "
                        "point)")
            d.parameter(f"top_v{a}0", 0.0, "m/s", f"initial velocity of the top hinge along {a}")
        d.parameter("roll0", 0.0, "rad", "initial roll (about x, ZYX Euler angles)")
        d.parameter("pitch0", 0.0, "rad", "initial pitch (about y)")
        d.parameter("yaw0", 0.0, "rad", "initial yaw (about z); also the initial spin angle")
        for b, desc in (("p", "roll"), ("q", "pitch"), ("r", "yaw")):
            d.parameter(f"{b}0", 0.0, "rad/s", f"initial body rate {b} ({desc} axis)")
        d.parameter("substeps", 1.0, "1", "RK4 sub-steps per macro step", min=1.0)
        for p in self.points:
            for a in AXES:
                d.input(f"{p}.f{a}", 0.0, "N", f"force on the {w} at point {p} along {a}", rate=True)
        d.input("spin_torque", 0.0, "N.m", f"torque on the {w} about its cable (body z) axis", rate=True)
        self._declare_spin_lock(d)
        for a in AXES:
            d.state(f"dpos_{a}", "m", f"mass-centre displacement along {a} from its initial position", output=False)
        for a in AXES:
            d.state(f"dvel_{a}", "m/s", f"mass-centre velocity change along {a} from its initial value", output=False)
        for k, q0 in zip("wxyz", (1.0, 0.0, 0.0, 0.0)):
            d.state(f"q{k}", "1", f"rotation since the start, quaternion component {k}", start=q0, output=False)
        for b in ("p", "q", "r"):
            d.state(f"w_{b}", "rad/s", f"body rate {b}", start=f"{b}0", output=False)
        d.state("spin", "rad", f"spin angle of the {w} (integral of the body rate r)", start="yaw0")
        for a in AXES:
            d.output(a, "m", f"position of the {w}'s bob (the cable's lower end) along {a} (from the float point)")
        for b, desc in (("roll", "x"), ("pitch", "y"), ("yaw", "z")):
            d.output(b, "rad", f"{b} of the {w}: ZYX Euler angle about {desc}")
        for b, desc in (("p", "roll"), ("q", "pitch"), ("r", "yaw")):
            d.output(b, "rad/s", f"body rate {b} about the body {desc} axis (a rate gyro)")
        for p in self.points:
            for a in AXES:
                d.output(f"{p}.{a}", "m", f"position of point {p} along {a}")
                d.output(f"{p}.v{a}", "m/s", f"velocity of point {p} along {a}")
                d.output(f"{p}.a{a}", "m/s2", f"acceleration of point {p} along {a}")
        for p in self.points:
            for q in self.points:
                for a in AXES:
                    for b in AXES:
                        d.output(f"W.{p}.{q}.{a}{b}", "1/kg",
                                 f"interface inverse mass d(acc of {p} along {a})/d(force at {q} along {b})")
        d.output("spin_rate", "rad/s", "spin rate (body rate r)")
        d.output("spin_acc", "rad/s2", "spin acceleration (depends on spin_torque)")
        d.output("W.spin", "1/(kg.m2)", "interface inverse inertia d(spin_acc)/d(spin_torque)")
        d.output("energy", "J", "kinetic + gravitational potential energy (datum z = 0)")
        d.output("cable_length", "m", "cable length from the top hinge to the lower end")
        d.integrator = RK4(substeps="substeps")

    # ------------------------------------------------------------------ mass distribution
    def _masses(self, v, m):
        """(m_top, m_bottom, total, arm of top above the centre of mass, arm of the bottom below it, tilt and
        spin inertia about the centre of mass): kg, kg, kg, m, m, kg.m2, kg.m2."""
        cable = self._cable(v, m)
        mb = v.lower_share * v.m
        mt = (1.0 - v.above_lower_share) * v.m_upper if self.upper_mass_key else 0.0
        i1, i3 = v.I1, v.I3
        if self.balloon_rotation:
            free = 1.0 - v.held
            mt = mt + v.held * v.m0  # held: the shell lumped at the fixed top (no effect on the motion)
            r0 = self._radius(v, m)
            ib = free * v.shell_inertia_factor * v.m0 * r0 * r0  # I01 = I03 (3-4)
            i1 = i1 + ib + free * v.added_inertia  # (3-18, 3-19) on theta1, psi1
            i3 = i3 + ib + free * v.added_inertia  # and on phi1
        total = mt + mb
        a_top = cable * mb / total
        a_bot = cable * mt / total
        return mt, mb, total, a_top, a_bot, i1 + mt * mb * cable * cable / total, i3

    # ------------------------------------------------------------------ kinematics
    def _frame(self, v, m):
        r0 = rot_zyx(m, v.roll0, v.pitch0, v.yaw0)
        rot = matmul(r0, quat_matrix(m, v.qw, v.qx, v.qy, v.qz))
        _mt, _mb, _total, a_top, _a_bot, _i1, _i3 = self._masses(v, m)
        arm0 = column3(r0, a_top)
        w0 = matvec(r0, [v.p0, v.q0, v.r0])
        rest = self._rest_top_z(v, m)
        top0 = [v.top_x0, v.top_y0, v.top_z0 if rest is None else v.top_z0 + rest]
        vtop0 = [v.top_vx0, v.top_vy0, v.top_vz0]
        c0 = [top0[i] - arm0[i] for i in range(3)]
        wx = cross(w0, arm0)
        v0 = [vtop0[i] - wx[i] for i in range(3)]
        pos = [c0[i] + v[f"dpos_{a}"] for i, a in enumerate(AXES)]
        vel = [v0[i] + v[f"dvel_{a}"] for i, a in enumerate(AXES)]
        return rot, pos, vel

    def _arms(self, v, m, rot):
        """World arms (m) of the points from the centre of mass: {point: arm}."""
        _mt, _mb, _total, a_top, a_bot, _i1, _i3 = self._masses(v, m)
        return {"top": column3(rot, a_top), "bottom": column3(rot, -a_bot)}

    def _dynamics(self, v, m, rot):
        """Mass-centre acceleration (world), body rates and their derivatives."""
        _mt, _mb, total, _a_top, _a_bot, i1, i3 = self._masses(v, m)
        arms = self._arms(v, m, rot)
        fsum = [0.0, 0.0, 0.0]
        tau = [0.0, 0.0, 0.0]
        for p in self.points:
            f = [v[f"{p}.f{a}"] for a in AXES]
            t = cross(arms[p], f)
            for i in range(3):
                fsum[i] = fsum[i] + f[i]
                tau[i] = tau[i] + t[i]
        acc = [fsum[0] / total, fsum[1] / total, fsum[2] / total - v.g]
        tau_b = tmatvec(rot, tau)
        if self.balloon_rotation:
            free = 1.0 - v.held
            # buoyancy torque (2-14), (3-12): d x F_L, d = -buoyancy_offset e3 (balloon axis), F_L = w k (2-10)
            lift = v.solid_mass * v.g
            # body frame: e3 = (0, 0, 1), k_body = R^T k = third row of R
            tau_b = [tau_b[0] + free * v.buoyancy_offset * lift * rot[2][1],
                     tau_b[1] - free * v.buoyancy_offset * lift * rot[2][0],
                     tau_b[2]]
            tau_b = [tau_b[0] + free * v.aero_torque_p, tau_b[1] + free * v.aero_torque_q,
                     tau_b[2] + free * v.aero_torque_r]  # (3-16, 3-17)
        w = [v.w_p, v.w_q, v.w_r]
        jw = [i1 * w[0], i1 * w[1], i3 * w[2]]
        gyro = cross(w, jw)
        spin_tau = v.spin_torque
        for lp in self.spin_points:
            spin_tau = spin_tau + self._gate(v, lp) * v[f"{lp}.fz"]
        dw = [(tau_b[0] - gyro[0]) / i1, (tau_b[1] - gyro[1]) / i1, (tau_b[2] + spin_tau - gyro[2]) / i3]
        return acc, w, dw

    def derivatives(self, v, m):
        rot, _pos, vel = self._frame(v, m)
        acc, w, dw = self._dynamics(v, m, rot)
        out = {}
        for i, a in enumerate(AXES):
            out[f"dpos_{a}"] = vel[i]
            out[f"dvel_{a}"] = acc[i]
        qw, qx, qy, qz = v.qw, v.qx, v.qy, v.qz
        p, q, r = w
        out["qw"] = -0.5 * (qx * p + qy * q + qz * r)
        out["qx"] = 0.5 * (qw * p + qy * r - qz * q)
        out["qy"] = 0.5 * (qw * q + qz * p - qx * r)
        out["qz"] = 0.5 * (qw * r + qx * q - qy * p)
        out["w_p"], out["w_q"], out["w_r"] = dw
        out["spin"] = r
        return out

    def outputs(self, v, m):
        rot, pos, vel = self._frame(v, m)
        acc, w, dw = self._dynamics(v, m, rot)
        mt, mb, total, _a_top, _a_bot, i1, i3 = self._masses(v, m)
        arms = self._arms(v, m, rot)
        ww = matvec(rot, w)
        alpha = matvec(rot, dw)
        out = {}
        point = {}
        for p, arm in arms.items():
            wxr = cross(ww, arm)
            axr = cross(alpha, arm)
            wwr = cross(ww, wxr)
            point[p] = ([pos[i] + arm[i] for i in range(3)], [vel[i] + wxr[i] for i in range(3)],
                        [acc[i] + axr[i] + wwr[i] for i in range(3)])
        for i, a in enumerate(AXES):
            out[a] = point["bottom"][0][i]
        out["roll"] = m.atan2(rot[2][1], rot[2][2])
        out["pitch"] = m.asin(m.clip(-rot[2][0], -1.0, 1.0))
        out["yaw"] = m.atan2(rot[1][0], rot[0][0])
        out["p"], out["q"], out["r"] = w
        for p in self.points:
            pp, pv, pa = point[p]
            for i, a in enumerate(AXES):
                out[f"{p}.{a}"] = pp[i]
                out[f"{p}.v{a}"] = pv[i]
                out[f"{p}.a{a}"] = pa[i]
        # Jw^-1 = R diag(1/I1, 1/I1, 1/I3) R^T; W_PQ = I/m - S_P Jw^-1 S_Q (S = [r]x)
        inv = [1.0 / i1, 1.0 / i1, 1.0 / i3]
        jinv = [[rot[i][0] * inv[0] * rot[j][0] + rot[i][1] * inv[1] * rot[j][1] + rot[i][2] * inv[2] * rot[j][2]
                 for j in range(3)] for i in range(3)]
        for p in self.points:
            for q in self.points:
                sjs = skew_right(skew_left(arms[p], jinv), arms[q])
                for i, a in enumerate(AXES):
                    for j, b in enumerate(AXES):
                        diag = 1.0 / total if i == j else 0.0
                        out[f"W.{p}.{q}.{a}{b}"] = diag - sjs[i][j]
        out["spin_rate"] = w[2]
        out["spin_acc"] = dw[2]
        out["W.spin"] = 1.0 / i3
        for lp in self.spin_points:
            gate = self._gate(v, lp)
            out[f"{lp}.z"] = gate * v.spin
            out[f"{lp}.vz"] = gate * w[2]
            out[f"{lp}.az"] = gate * dw[2]
            for lq in self.spin_points:
                # an open lock keeps 1/I3 on its diagonal (G stays regular, its residual is 0) and no cross term
                out[f"W.{lp}.{lq}.zz"] = 1.0 / i3 if lp == lq else gate * self._gate(v, lq) / i3
            for p in self.points:
                for a in AXES:
                    out[f"W.{lp}.{p}.z{a}"] = 0.0
                    out[f"W.{p}.{lp}.{a}z"] = 0.0
        kin = 0.5 * total * (vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2])
        rotk = 0.5 * (i1 * (w[0] * w[0] + w[1] * w[1]) + i3 * w[2] * w[2])
        out["energy"] = kin + rotk + total * v.g * pos[2]
        out["cable_length"] = self._cable(v, m)
        if self.balloon_rotation:
            r0 = self._radius(v, m)
            out["balloon_inertia"] = (1.0 - v.held) * v.shell_inertia_factor * v.m0 * r0 * r0
        return out
