"""Ship with six degrees of freedom to second order, energy formulation (Nayfeh, Mook & Marshall, (35)-(36)).

T, V, D of (35a-c) (kinetic energy of ship and sea with 45 added-mass derivatives m1..m45, potential energy
V1..V10, dissipation D1..D12) in Lagrange's equations in quasi-coordinates (6), truncated at degree 2: the
surge, sway, heave, roll, pitch and yaw equations (36a-f) as A(z, phi, theta) Pi' + b = 0. The block marked
"generated" is written by cosim.systems.ship.derivation.unit_code_36 from the sympy derivation (the tests
check it is the derivation's, and docs/models/ship.md lists where the printed (36) differs).

States: x, y, z (m, space-fixed position of the mass centre, z = heave, down), roll phi, pitch theta,
yaw psi (rad, Euler angles of (1)), u, v, w (m/s) and p, q, r (rad/s) in body axes (3). The coordinate rates
are (5b), exact: q' = [beta] Pi. Defaults: the box barge of cosim.systems.ship.hull (6 significant digits).
One FMU: the equations couple all six accelerations through A (m20, m24, m29, m33, m37, m42 ...), so
ports between a translation unit and a rotation unit would carry an algebraic loop in the accelerations.
"""

from cosim_units.form import RK4, FormUnit

BARGE = {  # cosim.systems.ship.hull.six_dof_coefficients(), where each value comes from
    "m": 10250000.0, "Ixx": 725029000.0, "Iyy": 6406250000.0, "Izz": 6406250000.0, "Ixz": 0.0, "m1": 512500.0,
    "m2": 0.0, "m3": 0.0, "m4": 4025170.0, "m5": 1610070.0, "m6": 0.0, "m7": 16100700.0, "m8": 0.0, "m9": 0.0,
    "m10": 100629000.0, "m11": 20125800.0, "m12": 0.0, "m13": 13417200000.0, "m14": 0.0, "m15": 0.0,
    "m16": 3354300000.0, "m17": 1341720000.0, "m18": 0.0, "m19": 0.0, "m20": 0.0, "m21": 0.0, "m22": 0.0,
    "m23": 0.0, "m24": 0.0, "m25": 0.0, "m26": 0.0, "m27": 0.0, "m28": 0.0, "m29": -20125800.0, "m30": -6037750.0,
    "m31": 0.0, "m32": 0.0, "m33": 0.0, "m34": 0.0, "m35": 0.0, "m36": 0.0, "m37": 0.0, "m38": 0.0, "m39": 0.0,
    "m40": 0.0, "m41": 0.0, "m42": 0.0, "m43": 0.0, "m44": 0.0, "m45": 0.0, "V1": 20110500.0, "V2": 0.0, "V3": 0.0,
    "V4": 167588000.0, "V5": -50276200.0, "V6": 0.0, "V7": 16256000000.0, "V8": -50276200.0, "V9": 0.0, "V10": 0.0,
    "D1": 107625.0, "D2": 142752.0, "D3": 4604020.0, "D4": 14879200.0, "D5": 3590260000.0, "D6": 97605500.0,
    "D7": 0.0, "D8": 0.0, "D9": 0.0, "D10": 0.0, "D11": 0.0, "D12": 0.0,
}
# (pair of velocities, dependence) of each m_k of (35a): base coefficient, per m of heave z, per rad
PAIRS = ["uu"] * 3 + ["vv"] * 3 + ["ww"] * 3 + ["pp"] * 3 + ["qq"] * 3 + ["rr"] * 3 + [
    "uv", "uw", "uw", "uw", "up", "uq", "uq", "uq", "ur", "vw", "vp", "vp", "vp", "vq", "vr", "vr", "vr", "wp",
    "wq", "wq", "wq", "wr", "pq", "pr", "pr", "pr", "qr"]
BY_Z = {2, 5, 8, 11, 14, 17, 21, 25, 30, 34, 38, 43}
V_UNITS = ["N/m", "N/m2", "N/m", "N.m", "N", "N.m", "N.m", "N", "N.m", "N"]
V_WHAT = ["heave stiffness (z^2)", "z^3", "theta z^2", "roll stiffness (phi^2)", "z phi^2", "theta phi^2",
          "pitch stiffness (theta^2)", "z theta^2", "theta^3", "heave-pitch coupling (theta z)"]
D_UNITS = ["N.s/m"] * 3 + ["N.m.s"] * 3 + ["N.s/m", "N.s", "N.s", "N.s", "N.s", "N.m.s"]
D_WHAT = ["u^2", "v^2", "w^2", "p^2", "q^2", "r^2", "u w", "u q", "v p", "v r", "w q", "p r"]
NONNEGATIVE = {"m1", "m4", "m7", "m10", "m13", "m16", "D1", "D2", "D3", "D4", "D5", "D6"}


def _m_unit(k: int) -> str:
    rot = sum(ch in "pqr" for ch in PAIRS[k - 1])
    base = ("kg", "kg.m", "kg.m2")[rot]
    return {"kg": "kg/m", "kg.m": "kg", "kg.m2": "kg.m"}[base] if k in BY_Z else base


def solve6(a: list, b: list) -> list:
    """x with a x = b, Gaussian elimination without pivoting (a is the positive definite matrix of T)."""
    a = [row[:] for row in a]
    b = b[:]
    for k in range(6):
        for i in range(k + 1, 6):
            f = a[i][k] / a[k][k]
            for j in range(k, 6):
                a[i][j] = a[i][j] - f * a[k][j]
            b[i] = b[i] - f * b[k]
    x = [0.0] * 6
    for i in range(5, -1, -1):
        s = b[i]
        for j in range(i + 1, 6):
            s = s - a[i][j] * x[j]
        x[i] = s / a[i][i]
    return x


class ShipSixDof(FormUnit):
    """Six-DOF ship motion (36a-f) in calm water; positions in m, angles in rad."""

    def declare(self, d) -> None:
        p = d.parameter
        p("m", BARGE["m"], "kg", "mass of the ship", positive=True)
        for n, what in (("Ixx", "roll"), ("Iyy", "pitch"), ("Izz", "yaw")):
            p(n, BARGE[n], "kg.m2", f"{what} moment of inertia of the ship", positive=True)
        p("Ixz", BARGE["Ixz"], "kg.m2", "product of inertia of the ship")
        for k in range(1, 46):
            dep = " per m of heave" if k in BY_Z else ""
            p(f"m{k}", BARGE[f"m{k}"], _m_unit(k), f"added-mass derivative of the {PAIRS[k - 1]} term{dep} (35a)",
              min=0.0 if f"m{k}" in NONNEGATIVE else None)
        for k in range(1, 11):
            p(f"V{k}", BARGE[f"V{k}"], V_UNITS[k - 1], f"potential energy: {V_WHAT[k - 1]} (35b)",
              min=0.0 if k == 1 else None)
        for k in range(1, 13):
            p(f"D{k}", BARGE[f"D{k}"], D_UNITS[k - 1], f"dissipation: {D_WHAT[k - 1]} (35c)",
              min=0.0 if f"D{k}" in NONNEGATIVE else None)
        starts = (("x", "m", "surge position x-bar"), ("y", "m", "sway position y-bar"),
                  ("z", "m", "heave z-bar, down"), ("roll", "rad", "roll angle phi"),
                  ("pitch", "rad", "pitch angle theta"), ("yaw", "rad", "yaw angle psi"),
                  ("u", "m/s", "surge velocity u (body axes)"), ("v", "m/s", "sway velocity v (body axes)"),
                  ("w", "m/s", "heave velocity w (body axes)"), ("p", "rad/s", "roll rate p (body axes)"),
                  ("q", "rad/s", "pitch rate q (body axes)"), ("r", "rad/s", "yaw rate r (body axes)"))
        for name, unit, what in starts:
            p(f"{name}0", 0.0, unit, f"initial {what}")
        p("max_substep", 0.05, "s", "largest RK4 sub-step", positive=True)
        for name, unit, what in starts:
            d.state(name, unit, what, start=f"{name}0")
        for name, unit, what in (("x_rate", "m/s", "x-bar'"), ("y_rate", "m/s", "y-bar'"),
                                 ("z_rate", "m/s", "z-bar'"), ("roll_rate", "rad/s", "phi'"),
                                 ("pitch_rate", "rad/s", "theta'"), ("yaw_rate", "rad/s", "psi'")):
            d.output(name, unit, f"{what} = [beta] Pi, (5b)")
        d.output("energy", "J", "E = T + V of eqs. (35a, b)")
        d.integrator = RK4(max_substep="max_substep")

    @staticmethod
    def rates(c, m) -> list:
        """q' = [beta] Pi of (5b) (m/s, rad/s)."""
        f, t, s = c.roll, c.pitch, c.yaw
        cf, sf, ct, st, cs, ss = m.cos(f), m.sin(f), m.cos(t), m.sin(t), m.cos(s), m.sin(s)
        u, v, w, p, q, r = c.u, c.v, c.w, c.p, c.q, c.r
        return [cs * ct * u + (-ss * cf + cs * st * sf) * v + (ss * sf + cs * st * cf) * w,
                ss * ct * u + (cs * cf + ss * st * sf) * v + (-cs * sf + ss * st * cf) * w,
                -st * u + ct * sf * v + ct * cf * w,
                p + st / ct * (sf * q + cf * r), cf * q - sf * r, (sf * q + cf * r) / ct]

    @staticmethod
    def residual(c, z, phi, th, u, v_, w, p, q, r, zd, phid, thd):
        """(36a-f) as A Pi' + b: returns (A, b)."""
        # --- generated by cosim.systems.ship.derivation.unit_code_36: do not edit ---
        a00 = c.m1 + c.m + th * c.m3 + z * c.m2
        a01 = phi * c.m19
        a02 = c.m20 + th * c.m22 + z * c.m21
        a03 = phi * c.m23
        a04 = c.m24 + th * c.m26 + z * c.m25
        a05 = phi * c.m27
        b0 = (q * c.D8 + w * c.D7 + u * c.D1 + r * phid * c.m27 - r * r * c.m33 + q * thd * c.m26 + q * zd * c.m25
            + q * q * c.m37 + p * phid * c.m23 - p * r * c.m29 + w * thd * c.m22 + w * zd * c.m21 + w * q * c.m7
            + w * q * c.m + v_ * phid * c.m19 - v_ * r * c.m4 - v_ * r * c.m + u * thd * c.m3 + u * zd * c.m2
            + u * q * c.m20 - th * th * c.V10 - z * th * c.V1)
        a10 = phi * c.m19
        a11 = c.m4 + c.m + th * c.m6 + z * c.m5
        a12 = phi * c.m28
        a13 = c.m29 + th * c.m31 + z * c.m30
        a14 = phi * c.m32
        a15 = c.m33 + th * c.m35 + z * c.m34
        b1 = (r * c.D10 + p * c.D9 + v_ * c.D2 + r * thd * c.m35 + r * zd * c.m34 + q * phid * c.m32
            + q * r * c.m24 + p * thd * c.m31 + p * zd * c.m30 - p * q * c.m37 + w * phid * c.m28 + w * r * c.m20
            - w * p * c.m7 - w * p * c.m + v_ * thd * c.m6 + v_ * zd * c.m5 + u * phid * c.m19 + u * r * c.m1
            + u * r * c.m - u * p * c.m20 + phi * th * c.V10 + z * phi * c.V1)
        a20 = c.m20 + th * c.m22 + z * c.m21
        a21 = phi * c.m28
        a22 = c.m7 + c.m + th * c.m9 + z * c.m8
        a23 = phi * c.m36
        a24 = c.m37 + th * c.m39 + z * c.m38
        a25 = phi * c.m40
        b2 = (q * c.D11 + w * c.D3 + u * c.D7 + th * c.V10 + z * c.V1 + r * phid * c.m40
            - (1.0 / 2.0) * r * r * c.m17 + q * thd * c.m39 + q * zd * c.m38 - q * q * c.m24
            - (1.0 / 2.0) * q * q * c.m14 + p * phid * c.m36 - p * r * c.m43 + p * r * c.m33 + p * p * c.m29
            - (1.0 / 2.0) * p * p * c.m11 + w * thd * c.m9 + w * zd * c.m8 - w * q * c.m38 - w * q * c.m20
            - (1.0 / 2.0) * w * w * c.m8 + v_ * phid * c.m28 - v_ * r * c.m34 - v_ * p * c.m30 + v_ * p * c.m4
            + v_ * p * c.m - (1.0 / 2.0) * v_ * v_ * c.m5 + u * thd * c.m22 + u * zd * c.m21 - u * q * c.m25
            - u * q * c.m1 - u * q * c.m - u * w * c.m21 - (1.0 / 2.0) * u * u * c.m2
            + (1.0 / 2.0) * th * th * c.V8 + (1.0 / 2.0) * phi * phi * c.V5 + z * th * c.V3
            + (3.0 / 2.0) * z * z * c.V2)
        a30 = phi * c.m23
        a31 = c.m29 + th * c.m31 + z * c.m30
        a32 = phi * c.m36
        a33 = c.m10 + c.Ixx + th * c.m12 + z * c.m11
        a34 = phi * c.m41
        a35 = c.m42 - c.Ixz + th * c.m44 + z * c.m43
        b3 = (r * c.D12 + p * c.D4 + v_ * c.D9 + phi * c.V4 + r * thd * c.m44 + r * zd * c.m43 + q * phid * c.m41
            - q * r * c.m45 + q * r * c.m16 - q * r * c.m13 + q * r * c.Izz - q * r * c.Iyy + p * thd * c.m12
            + p * zd * c.m11 + p * q * c.m42 - p * q * c.m41 - p * q * c.Ixz + w * phid * c.m36 - w * r * c.m40
            - w * r * c.m37 - w * r * c.m33 - w * p * c.m36 - w * p * c.m29 + v_ * thd * c.m31 + v_ * zd * c.m30
            + v_ * q * c.m37 + v_ * q * c.m33 - v_ * q * c.m32 - v_ * w * c.m28 + v_ * w * c.m7 - v_ * w * c.m4
            + u * phid * c.m23 - u * r * c.m27 - u * r * c.m24 - u * p * c.m23 + u * v_ * c.m20 - u * v_ * c.m19
            + phi * th * c.V6 + z * phi * c.V5)
        a40 = c.m24 + th * c.m26 + z * c.m25
        a41 = phi * c.m32
        a42 = c.m37 + th * c.m39 + z * c.m38
        a43 = phi * c.m41
        a44 = c.m13 + c.Iyy + th * c.m15 + z * c.m14
        a45 = phi * c.m45
        b4 = (q * c.D5 + w * c.D11 + u * c.D8 + th * c.V7 + z * c.V10 + r * phid * c.m45 + r * r * c.m42
            - (1.0 / 2.0) * r * r * c.m18 - r * r * c.Ixz + q * thd * c.m15 + q * zd * c.m14
            - (1.0 / 2.0) * q * q * c.m15 + p * phid * c.m41 - p * r * c.m44 - p * r * c.m16 + p * r * c.m10
            - p * r * c.Izz + p * r * c.Ixx - p * p * c.m42 - (1.0 / 2.0) * p * p * c.m12 + p * p * c.Ixz
            + w * thd * c.m39 + w * zd * c.m38 - w * q * c.m39 + w * q * c.m24 + w * w * c.m20
            - (1.0 / 2.0) * w * w * c.m9 + v_ * phid * c.m32 - v_ * r * c.m35 + v_ * r * c.m29 - v_ * p * c.m33
            - v_ * p * c.m31 - (1.0 / 2.0) * v_ * v_ * c.m6 + u * thd * c.m26 + u * zd * c.m25 - u * q * c.m37
            - u * q * c.m26 - u * w * c.m22 - u * w * c.m7 + u * w * c.m1 - u * u * c.m20
            - (1.0 / 2.0) * u * u * c.m3 + (3.0 / 2.0) * th * th * c.V9 + (1.0 / 2.0) * phi * phi * c.V6
            + z * th * c.V8 + (1.0 / 2.0) * z * z * c.V3)
        a50 = phi * c.m27
        a51 = c.m33 + th * c.m35 + z * c.m34
        a52 = phi * c.m40
        a53 = c.m42 - c.Ixz + th * c.m44 + z * c.m43
        a54 = phi * c.m45
        a55 = c.m16 + c.Izz + th * c.m18 + z * c.m17
        b5 = (r * c.D6 + p * c.D12 + v_ * c.D10 + r * thd * c.m18 + r * zd * c.m17 + q * phid * c.m45
            - q * r * c.m42 + q * r * c.Ixz + p * thd * c.m44 + p * zd * c.m43 + p * q * c.m13 - p * q * c.m10
            + p * q * c.Iyy - p * q * c.Ixx + w * phid * c.m40 + w * p * c.m37 + v_ * thd * c.m35 + v_ * zd * c.m34
            - v_ * q * c.m29 - v_ * q * c.m24 - v_ * w * c.m20 + u * phid * c.m27 + u * r * c.m33 + u * p * c.m29
            + u * p * c.m24 + u * v_ * c.m4 - u * v_ * c.m1 - phi * th * c.V7 + phi * th * c.V4 - z * phi * c.V10)
        # --- end generated ---
        return ([[a00, a01, a02, a03, a04, a05], [a10, a11, a12, a13, a14, a15], [a20, a21, a22, a23, a24, a25],
                 [a30, a31, a32, a33, a34, a35], [a40, a41, a42, a43, a44, a45], [a50, a51, a52, a53, a54, a55]],
                [b0, b1, b2, b3, b4, b5])

    def accelerations(self, c, m) -> list:
        qd = self.rates(c, m)
        a, b = self.residual(c, c.z, c.roll, c.pitch, c.u, c.v, c.w, c.p, c.q, c.r, qd[2], qd[3], qd[4])
        return solve6(a, [-x for x in b])

    def derivatives(self, c, m):
        qd = self.rates(c, m)
        acc = self.accelerations(c, m)
        names = ("x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r")
        return dict(zip(names, qd + acc))

    def outputs(self, c, m):
        qd = self.rates(c, m)
        z, f, t = c.z, c.roll, c.pitch
        u, v, w, p, q, r = c.u, c.v, c.w, c.p, c.q, c.r
        kinetic = (0.5 * (c.m + c.m1 + c.m2 * z + c.m3 * t) * u * u + 0.5 * (c.m + c.m4 + c.m5 * z + c.m6 * t) * v * v
                   + 0.5 * (c.m + c.m7 + c.m8 * z + c.m9 * t) * w * w
                   + 0.5 * (c.Ixx + c.m10 + c.m11 * z + c.m12 * t) * p * p
                   + 0.5 * (c.Iyy + c.m13 + c.m14 * z + c.m15 * t) * q * q
                   + 0.5 * (c.Izz + c.m16 + c.m17 * z + c.m18 * t) * r * r
                   + c.m19 * f * u * v + (c.m20 + c.m21 * z + c.m22 * t) * u * w + c.m23 * f * u * p
                   + (c.m24 + c.m25 * z + c.m26 * t) * u * q + c.m27 * f * u * r + c.m28 * f * v * w
                   + (c.m29 + c.m30 * z + c.m31 * t) * v * p + c.m32 * f * v * q
                   + (c.m33 + c.m34 * z + c.m35 * t) * v * r
                   + c.m36 * f * w * p + (c.m37 + c.m38 * z + c.m39 * t) * w * q + c.m40 * f * w * r
                   + c.m41 * f * p * q + (-c.Ixz + c.m42 + c.m43 * z + c.m44 * t) * p * r + c.m45 * f * q * r)  # (35a)
        potential = (0.5 * (c.V1 + c.V2 * z + c.V3 * t) * z * z + 0.5 * (c.V4 + c.V5 * z + c.V6 * t) * f * f
                     + 0.5 * (c.V7 + c.V8 * z + c.V9 * t) * t * t + c.V10 * t * z)                           # (35b)
        names = ("x_rate", "y_rate", "z_rate", "roll_rate", "pitch_rate", "yaw_rate")
        return {**dict(zip(names, qd)), "energy": kinetic + potential}


