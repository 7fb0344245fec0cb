"""A rigid body hanging on an inflexible cable, for 3-D hinge (constraint) coupling between FMUs.

:class:`HangingBody`: the cable and the lumped mass form one rigid body (the report's idealization,
section 1.3: masses lumped at the cable ends, cables inflexible). Body frame: origin at the centre of mass
(the lumped mass), body z along the cable pointing up to the cable's top. Points:

* ``top``: the cable's top, at body (0, 0, r): a spherical hinge to the body above;
* ``bottom`` (if listed in ``points``): at the centre of mass, where the next cable hangs.

States: centre-of-mass displacement and velocity change from their initial values (m, m/s), the rotation
since the start as a quaternion Q (body-to-body; attitude R = R0 Q with R0 = Rz(yaw0) Ry(pitch0) Rx(roll0)),
body rates p, q, r (rad/s) and the spin angle (rad, the integral of r). Inertia diag(I1, I1, I3) about the
centre of mass. Euler's equations with the gyroscopic term; classical RK4.

Hinge variables at point P, axis a (world frame x, y, z, z up; positions relative to the balloon's float
point): ``P.a`` (m), ``P.va`` (m/s), ``P.aa`` (m/s2, depends on the force inputs), inputs ``P.fa`` (N) with
``P.fa_rate`` (N/s), and the interface inverse mass ``W.P.Q.ab`` (1/kg) = I/m + [r_P]x^T Jw^-1 [r_Q]x for
every pair of points (the cross terms top-bottom included). Spin lock (the report's phi_1 = phi_2 = phi_3
of its first approximation, as a 1-axis constraint on the spin angles): ``spin`` (rad), ``spin_rate``
(rad/s), ``spin_acc`` (rad/s2), input ``spin_torque`` (N.m, about the body z axis) with its rate, and
``W.spin`` = 1/I3 (the cross terms between the spin and the hinge points are 0: the cable arm lies on the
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
    """Rigid body on an inflexible cable: spherical hinge ``top`` at the cable's top, ``bottom`` at the
    mass (class attribute ``points``); attitude outputs roll, pitch, yaw (rad) and body rates p, q, r (rad/s)."""

    points: tuple[str, ...] = ("top", "bottom")
    what = "hanging body"
    mass_key = ""
    cable_key = ""
    tilt_key = ""
    spin_key = ""

    def cable_default(self) -> float:
        from .balloon import data

        return data(self.cable_key)

    def top_z_default(self) -> float:
        """Initial height of the top hinge below the balloon centre (m): the chain hanging at rest."""
        return 0.0

    def declare(self, d) -> None:
        from .balloon import data

        w = self.what
        d.parameter("m", data(self.mass_key), "kg", f"mass of the {w} (lumped at the cable's lower end)", positive=True)
        d.parameter("cable", self.cable_default(), "m", f"cable length from the top hinge to the {w}'s mass centre",
                    positive=True)
        d.parameter("I1", data(self.tilt_key), "kg.m2", f"moment of inertia of the {w} about a horizontal "
                    "body axis through its mass centre", positive=True)
        d.parameter("I3", data(self.spin_key), "kg.m2", f"moment of inertia of the {w} about its cable axis",
                    positive=True)
        d.parameter("g", data("us1976_g0_m_s2"), "m/s2", "gravitational acceleration along -z")
        for a in AXES:
            d.parameter(f"top_{a}0", self.top_z_default() if a == "z" else 0.0, "m",
                        f"initial position of the top hinge along {a} (from the float point)")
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
            d.output(a, "m", f"mass-centre position along {a} (from the float point)")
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
        d.integrator = RK4(substeps="substeps")

    # ------------------------------------------------------------------ kinematics
    def _frame(self, v, m):
        r0 = rot_zyx(m, v.roll0, v.pitch0, v.yaw0)
        rot = matmul(r0, quat_matrix(m, v.qw, v.qx, v.qy, v.qz))
        arm0 = column3(r0, v.cable)
        w0 = matvec(r0, [v.p0, v.q0, v.r0])
        top0 = [v.top_x0, v.top_y0, v.top_z0]
        vtop0 = [v.top_vx0, v.top_vy0, v.top_vz0]
        c0 = [top0[i] - arm0[i] for i in range(3)]
        wx = cross(w0, arm0)
        v0 = [vtop0[i] - wx[i] for i in range(3)]
        pos = [c0[i] + v[f"dpos_{a}"] for i, a in enumerate(AXES)]
        vel = [v0[i] + v[f"dvel_{a}"] for i, a in enumerate(AXES)]
        return rot, pos, vel

    def _dynamics(self, v, m, rot):
        """Mass-centre acceleration (world), body rates, their derivatives and the world arm of ``top``."""
        fsum = [0.0, 0.0, 0.0]
        for p in self.points:
            for i, a in enumerate(AXES):
                fsum[i] = fsum[i] + v[f"{p}.f{a}"]
        acc = [fsum[0] / v.m, fsum[1] / v.m, fsum[2] / v.m - v.g]
        arm = column3(rot, v.cable)
        ftop = [v[f"top.f{a}"] for a in AXES]
        tau_b = tmatvec(rot, cross(arm, ftop))
        w = [v.w_p, v.w_q, v.w_r]
        jw = [v.I1 * w[0], v.I1 * w[1], v.I3 * w[2]]
        gyro = cross(w, jw)
        dw = [(tau_b[0] - gyro[0]) / v.I1, (tau_b[1] - gyro[1]) / v.I1,
              (tau_b[2] + v.spin_torque - gyro[2]) / v.I3]
        return acc, w, dw, arm

    def derivatives(self, v, m):
        rot, _pos, vel = self._frame(v, m)
        acc, w, dw, _arm = self._dynamics(v, m, rot)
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
        acc, w, dw, arm = self._dynamics(v, m, rot)
        ww = matvec(rot, w)
        alpha = matvec(rot, dw)
        out = {}
        for i, a in enumerate(AXES):
            out[a] = pos[i]
        out["roll"] = m.atan2(rot[2][1], rot[2][2])
        out["pitch"] = m.asin(m.clip(-rot[2][0], -1.0, 1.0))
        out["yaw"] = m.atan2(rot[1][0], rot[0][0])
        out["p"], out["q"], out["r"] = w
        wxr = cross(ww, arm)
        top_v = [vel[i] + wxr[i] for i in range(3)]
        axr = cross(alpha, arm)
        wwr = cross(ww, wxr)
        top_a = [acc[i] + axr[i] + wwr[i] for i in range(3)]
        point = {"top": ([pos[i] + arm[i] for i in range(3)], top_v, top_a), "bottom": (pos, vel, acc)}
        for p in self.points:
            pp, pv, pa = point[p]
            for i, a in enumerate(AXES):
                out[f"{p}.{a}"] = pp[i]
                out[f"{p}.v{a}"] = pv[i]
                out[f"{p}.a{a}"] = pa[i]
        # Jw^-1 = R diag(1/I1, 1/I1, 1/I3) R^T; W_PQ = I/m - S_P Jw^-1 S_Q (S = [r]x; r_bottom = 0)
        inv = [1.0 / v.I1, 1.0 / v.I1, 1.0 / v.I3]
        jinv = [[rot[i][0] * inv[0] * rot[j][0] + rot[i][1] * inv[1] * rot[j][1] + rot[i][2] * inv[2] * rot[j][2]
                 for j in range(3)] for i in range(3)]
        sjs = skew_right(skew_left(arm, jinv), arm)
        for p in self.points:
            for q in self.points:
                for i, a in enumerate(AXES):
                    for j, b in enumerate(AXES):
                        diag = 1.0 / v.m if i == j else 0.0
                        out[f"W.{p}.{q}.{a}{b}"] = diag - sjs[i][j] if p == q == "top" else diag
        out["spin_rate"] = w[2]
        out["spin_acc"] = dw[2]
        out["W.spin"] = 1.0 / v.I3
        kin = 0.5 * v.m * (vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2])
        rotk = 0.5 * (v.I1 * (w[0] * w[0] + w[1] * w[1]) + v.I3 * w[2] * w[2])
        out["energy"] = kin + rotk + v.m * v.g * pos[2]
        return out
