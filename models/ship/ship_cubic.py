"""Ship roll and pitch to third order, energy formulation (Nayfeh, Mook & Marshall, eqs. (33)-(34)).

T, V, D of (33a-c) in Lagrange's equations in quasi-coordinates (6) at u = v = w = r = r' = 0, truncated at
degree 3 (derived with sympy in cosim.systems.ship.derivation, which the tests compare with this code):

  (Ixx + I1 + I2 th + I11 th^2 + I12 phi^2) p' + (I7 + I17 th) phi q' = r1                              (34a)
  (I7 + I17 th) phi p' + (Iyy + I3 + I4 th + I13 th^2 + I14 phi^2) q' = r2 + M0 cos(Omega t)            (34b)

  r1 = -V1 phi - V2 phi th - V5 phi th^2 - 2 V6 phi^3 - (D1 + D3 th^2 + D4 phi^2) p - D7 p^3 - D9 p q^2
       - (I2 + 2 I11 th) th' p - 2 I12 phi phi' p - (I7 + I17 th) phi' q - I17 phi th' q
       + (Ixz + I8 + I7 + (I9 + I17) th) p q + I12 phi p^2 + (I14 - I10) phi q^2
  r2 = -V3 th - 3/2 V4 th^2 - 2 V7 th^3 - 1/2 V2 phi^2 - (V1 + V5 - V3/2) th phi^2
       - (D2 + D5 th^2 + D6 phi^2) q - D8 q^3 - D9 p^2 q
       - (I4 + 2 I13 th) th' q - 2 I14 phi phi' q - (I7 + I17 th) phi' p - I17 phi th' p
       - (Ixz + I8 - I2/2 + (I9 - I11) th) p^2 + (I4/2 + I13 th) q^2 + (I10 + I17) phi p q

(the print's (34a) "(I17 - I9) th p q" and (34b) "(I9 + I11) th p^2", "- I17 phi' th' p" are typos:
docs/models/ship.md). States: roll phi, pitch theta (rad) and the body rates p, q (rad/s); the angle rates
from (5b) with r = 0: phi' = p + tan(th) sin(phi) q, th' = cos(phi) q. Defaults: the box barge of
cosim.systems.ship.hull (6 significant digits). RK4 sub-steps of at most max_substep.
"""

from cosim_units.form import RK4, FormUnit

HULL = {  # cosim.systems.ship.hull.roll_pitch_coefficients(), where each value comes from
    "Ixx": 725029000.0, "I1": 100629000.0, "Iyy": 6406250000.0, "I3": 13417200000.0, "Ixz": 0.0, "I2": 82565800.0,
    "I4": 1982350000.0, "I7": 202283000.0, "I8": 80913300.0, "I9": 0.0, "I10": 0.0, "I11": 82565800.0,
    "I12": 82565800.0, "I13": 1982350000.0, "I14": 1982350000.0, "I17": 80913300.0, "V1": 167588000.0,
    "V2": -167588000.0, "V3": 16256000000.0, "V4": 1207100000.0, "V5": 83793800.0, "V6": 153622000.0,
    "V7": 2835020000.0, "D1": 14879200.0, "D2": 3590260000.0, "D3": 1487920.0, "D4": 1487920.0, "D5": 359026000.0,
    "D6": 359026000.0, "D7": 743962.0, "D8": 179513000.0, "D9": 0.0,
}
POSITIVE = ("Ixx", "Iyy", "V1", "V3", "D1", "D2")
NONNEGATIVE = ("I1", "I3", "D3", "D4", "D5", "D6", "D7", "D8")  # the others are signed (couplings, changes)
UNITS = {"I": "kg.m2", "V": "N.m", "D": "N.m.s"}
WHAT = {
    "Ixx": "roll moment of inertia of the ship", "Iyy": "pitch moment of inertia of the ship",
    "Ixz": "product of inertia of the ship", "I1": "added roll inertia (33a)", "I3": "added pitch inertia (33a)",
    "I2": "roll inertia change with pitch, per rad (33a)", "I4": "pitch inertia change with pitch, per rad (33a)",
    "I7": "p q coupling per rad of roll (33a)", "I8": "added p r product of inertia (33a)",
    "I9": "p r product change with pitch, per rad (33a)", "I10": "q r coupling per rad of roll (33a)",
    "I11": "roll inertia change with pitch^2, per rad2 (33a)", "I12": "roll inertia change with roll^2, per rad2 (33a)",
    "I13": "pitch inertia change with pitch^2, per rad2 (33a)",
    "I14": "pitch inertia change with roll^2, per rad2 (33a)", "I17": "p q coupling per rad2 of roll x pitch (33a)",
    "V1": "roll stiffness, per rad (33b)", "V2": "roll stiffness change with pitch, per rad2 (33b)",
    "V3": "pitch stiffness, per rad (33b)", "V4": "quadratic pitch stiffness, per rad2 (33b)",
    "V5": "roll stiffness change with pitch^2, per rad3 (33b)", "V6": "quartic roll stiffness, per rad3 (33b)",
    "V7": "quartic pitch stiffness, per rad3 (33b)", "D1": "roll damping, per rad (33c)",
    "D2": "pitch damping, per rad (33c)", "D3": "roll damping change with pitch^2, per rad3 (33c)",
    "D4": "roll damping change with roll^2, per rad3 (33c)", "D5": "pitch damping change with pitch^2 (33c)",
    "D6": "pitch damping change with roll^2 (33c)", "D7": "cubic roll damping, per rad3 (33c)",
    "D8": "cubic pitch damping, per rad3 (33c)", "D9": "roll-pitch cross damping, per rad3 (33c)",
}


class ShipPitchRollCubic(FormUnit):
    """Roll phi and pitch theta (rad) of eqs. (34a, b), body rates p, q (rad/s)."""

    def declare(self, d) -> None:
        p = d.parameter
        for name, value in HULL.items():
            unit = "N.m.s3" if name in ("D7", "D8", "D9") else UNITS[name[0]]
            p(name, value, unit, WHAT[name], positive=name in POSITIVE, min=0.0 if name in NONNEGATIVE else None)
        p("M0", 0.0, "N.m", "amplitude of the pitch moment of the waves")
        p("Omega", 0.905559, "rad/s", "frequency of the pitch moment", positive=True)
        p("roll0", 0.01, "rad", "initial roll angle")
        p("pitch0", 0.05, "rad", "initial pitch angle")
        p("p0", 0.0, "rad/s", "initial roll rate p (body axes)")
        p("q0", 0.0, "rad/s", "initial pitch rate q (body axes)")
        p("max_substep", 0.05, "s", "largest RK4 sub-step", positive=True)
        d.state("roll", "rad", "roll angle phi", start="roll0")
        d.state("pitch", "rad", "pitch angle theta, bow up positive", start="pitch0")
        d.state("p", "rad/s", "roll rate p about the body x axis", start="p0")
        d.state("q", "rad/s", "pitch rate q about the body y axis", start="q0")
        d.output("roll_rate", "rad/s", "phi' = p + tan(theta) sin(phi) q, (5b) with r = 0")
        d.output("pitch_rate", "rad/s", "theta' = cos(phi) q, (5b) with r = 0")
        d.output("p_acc", "rad/s2", "roll acceleration p'")
        d.output("q_acc", "rad/s2", "pitch acceleration q'")
        d.output("energy", "J", "E = T + V of eqs. (33a, b) at r = 0")
        d.integrator = RK4(max_substep="max_substep")

    @staticmethod
    def rates(v, m):
        """(phi', theta') of (5b) with r = 0 (rad/s)."""
        return v.p + m.tan(v.pitch) * m.sin(v.roll) * v.q, m.cos(v.roll) * v.q

    def accelerations(self, v, m):
        f, t, p, q = v.roll, v.pitch, v.p, v.q
        fd, td = self.rates(v, m)
        a11 = v.Ixx + v.I1 + v.I2 * t + v.I11 * t * t + v.I12 * f * f
        a22 = v.Iyy + v.I3 + v.I4 * t + v.I13 * t * t + v.I14 * f * f
        a12 = (v.I7 + v.I17 * t) * f
        r1 = (-v.V1 * f - v.V2 * f * t - v.V5 * f * t * t - 2 * v.V6 * f * f * f
              - (v.D1 + v.D3 * t * t + v.D4 * f * f) * p - v.D7 * p * p * p - v.D9 * p * q * q
              - (v.I2 + 2 * v.I11 * t) * td * p - 2 * v.I12 * f * fd * p - (v.I7 + v.I17 * t) * fd * q
              - v.I17 * f * td * q + (v.Ixz + v.I8 + v.I7 + (v.I9 + v.I17) * t) * p * q
              + v.I12 * f * p * p + (v.I14 - v.I10) * f * q * q)                                        # (34a)
        r2 = (-v.V3 * t - 1.5 * v.V4 * t * t - 2 * v.V7 * t * t * t - 0.5 * v.V2 * f * f
              - (v.V1 + v.V5 - 0.5 * v.V3) * t * f * f
              - (v.D2 + v.D5 * t * t + v.D6 * f * f) * q - v.D8 * q * q * q - v.D9 * p * p * q
              - (v.I4 + 2 * v.I13 * t) * td * q - 2 * v.I14 * f * fd * q - (v.I7 + v.I17 * t) * fd * p
              - v.I17 * f * td * p - (v.Ixz + v.I8 - 0.5 * v.I2 + (v.I9 - v.I11) * t) * p * p
              + (0.5 * v.I4 + v.I13 * t) * q * q + (v.I10 + v.I17) * f * p * q
              + v.M0 * m.cos(v.Omega * v.time))                                                        # (34b)
        det = a11 * a22 - a12 * a12
        return (a22 * r1 - a12 * r2) / det, (a11 * r2 - a12 * r1) / det

    def derivatives(self, v, m):
        fd, td = self.rates(v, m)
        pd, qd = self.accelerations(v, m)
        return {"roll": fd, "pitch": td, "p": pd, "q": qd}

    def outputs(self, v, m):
        f, t, p, q = v.roll, v.pitch, v.p, v.q
        fd, td = self.rates(v, m)
        pd, qd = self.accelerations(v, m)
        kinetic = (0.5 * (v.Ixx + v.I1 + v.I2 * t + v.I11 * t * t + v.I12 * f * f) * p * p
                   + 0.5 * (v.Iyy + v.I3 + v.I4 * t + v.I13 * t * t + v.I14 * f * f) * q * q
                   + (v.I7 + v.I17 * t) * f * p * q)                                                   # (33a), r = 0
        potential = (0.5 * (v.V1 + v.V2 * t + v.V5 * t * t + v.V6 * f * f) * f * f
                     + 0.5 * (v.V3 + v.V4 * t + v.V7 * t * t) * t * t)                                # (33b)
        return {"roll_rate": fd, "pitch_rate": td, "p_acc": pd, "q_acc": qd, "energy": kinetic + potential}
