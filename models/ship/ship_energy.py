"""Ship roll and pitch near 2:1 internal resonance, energy formulation (Nayfeh, Mook & Marshall,
"Perturbation-energy approach for the development of the nonlinear equations of ship motion").

Kinetic energy, potential energy and dissipation of ship and sea together, eqs. (29a-c) evaluated at
r = 0 (free to roll and pitch only):

    T = 1/2 (Ixx + I1 + I2 theta) phi'^2 + 1/2 (Iyy + I3 + I4 theta) theta'^2 + I7 phi phi' theta'
    V = 1/2 (V1 + V2 theta) phi^2 + 1/2 (V3 + V4 theta) theta^2
    D = 1/2 (D1 phi'^2 + D2 theta'^2)

Lagrange's equations (6) give eqs. (30a, b) (re-derived: they agree with the printed ones):

    (Ixx + I1 + I2 theta) phi'' + I7 phi theta'' = -V1 phi - D1 phi' - V2 phi theta
                                                   + (Ixz + I8 - I2) theta' phi'                     (30a)
    (Iyy + I3 + I4 theta) theta'' + I7 phi phi'' = -V3 theta - D2 theta' - 1/2 V2 phi^2 - 3/2 V4 theta^2
                                                   + (1/2 I2 - I7 - I8 - Ixz) phi'^2 - 1/2 I4 theta'^2
                                                   + M0 cos(Omega t)                                 (30b)

The Ixz and I8 terms come from the quasi-coordinate term [Gamma] of (6) with r = 0; they do no work
(Ixz+I8) phi'^2 theta' - (Ixz+I8) phi'^2 theta' = 0, so dE/dt = -D1 phi'^2 - D2 theta'^2 + M0 cos(Omega t)
theta' with E = T + V: with M0 = 0 every motion decays, no self-sustained oscillation is possible.
Accelerations from the 2x2 inertia matrix (closed-form inverse); RK4 sub-steps of at most max_substep.
"""

from cosim_units.form import FormUnit
from cosim_units.ship import declare_roll_pitch


class ShipPitchRollEnergy(FormUnit):
    """Roll phi and pitch theta (rad) of eqs. (30a, b); defaults: omega_roll = 1 rad/s, omega_pitch = 2.01 rad/s."""

    def declare(self, d) -> None:
        p = d.parameter
        p("Ixx", 0.8, "kg.m2", "roll moment of inertia of the ship", positive=True)
        p("I1", 0.2, "kg.m2", "added roll inertia of the sea (29a)", min=0.0)
        p("Iyy", 0.7, "kg.m2", "pitch moment of inertia of the ship", positive=True)
        p("I3", 0.3, "kg.m2", "added pitch inertia of the sea (29a)", min=0.0)
        p("Ixz", 0.02, "kg.m2", "product of inertia of the ship")
        p("I2", 0.1, "kg.m2", "change of the roll inertia with pitch, per rad (29a)")
        p("I4", 0.1, "kg.m2", "change of the pitch inertia with pitch, per rad (29a)")
        p("I7", 0.05, "kg.m2", "roll-pitch inertia coupling, per rad of roll (29a)")
        p("I8", 0.02, "kg.m2", "added roll-yaw product of inertia (29a)")
        p("V1", 1.0, "N.m", "roll restoring stiffness, per rad (29b): omega_roll^2 = V1 / (Ixx + I1)")
        p("V2", -1.0, "N.m", "change of the roll stiffness with pitch, per rad^2 (29b)")
        p("V3", 4.0401, "N.m", "pitch restoring stiffness, per rad (29b): omega_pitch^2 = V3 / (Iyy + I3)")
        p("V4", 0.3, "N.m", "quadratic pitch stiffness, per rad^2 (29b)")
        p("D1", 0.002, "N.m.s", "roll damping, per rad (29c)", min=0.0)
        p("D2", 0.004, "N.m.s", "pitch damping, per rad (29c)", min=0.0)
        p("M0", 0.0, "N.m", "amplitude of the pitch moment of the waves")
        declare_roll_pitch(d)
        d.output("energy", "J", "E = T + V of eqs. (29a, b)")

    def accelerations(self, v, m):
        phi, th, dphi, dth = v.roll, v.pitch, v.roll_rate, v.pitch_rate
        a11 = v.Ixx + v.I1 + v.I2 * th                       # inertia matrix of (30a, b)
        a22 = v.Iyy + v.I3 + v.I4 * th
        a12 = v.I7 * phi
        r1 = (-v.V1 * phi - v.D1 * dphi - v.V2 * phi * th
              + (v.Ixz + v.I8 - v.I2) * dth * dphi)                                          # (30a)
        r2 = (-v.V3 * th - v.D2 * dth - 0.5 * v.V2 * phi * phi - 1.5 * v.V4 * th * th
              + (0.5 * v.I2 - v.I7 - v.I8 - v.Ixz) * dphi * dphi - 0.5 * v.I4 * dth * dth
              + v.M0 * m.cos(v.Omega * v.time))                                              # (30b)
        det = a11 * a22 - a12 * a12
        return (a22 * r1 - a12 * r2) / det, (a11 * r2 - a12 * r1) / det

    def derivatives(self, v, m):
        acc_roll, acc_pitch = self.accelerations(v, m)
        return {"roll": v.roll_rate, "pitch": v.pitch_rate, "roll_rate": acc_roll, "pitch_rate": acc_pitch}

    def outputs(self, v, m):
        phi, th, dphi, dth = v.roll, v.pitch, v.roll_rate, v.pitch_rate
        kinetic = (0.5 * (v.Ixx + v.I1 + v.I2 * th) * dphi * dphi + 0.5 * (v.Iyy + v.I3 + v.I4 * th) * dth * dth
                   + v.I7 * phi * dphi * dth)
        potential = 0.5 * (v.V1 + v.V2 * th) * phi * phi + 0.5 * (v.V3 + v.V4 * th) * th * th
        acc_roll, acc_pitch = self.accelerations(v, m)
        return {"energy": kinetic + potential, "roll_acc": acc_roll, "pitch_acc": acc_pitch}
