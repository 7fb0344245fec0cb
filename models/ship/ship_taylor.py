"""Ship roll and pitch with Taylor-series moments, eqs. (9a, b) (Nayfeh, Mook & Marshall), normalized by the
roll and pitch inertias:

    (1 - b5 theta) phi'' - b3 phi theta'' = -omega1^2 phi - mu1 phi' + b1 phi theta + b2 phi theta'
                                            + b4 theta phi' + b6 theta' phi'                          (9a)
    (1 - c6 theta) theta'' - c3 phi phi'' = -omega2^2 theta - mu2 theta' + c1 phi^2 + c2 phi phi'
                                            + c4 theta^2 + c5 theta theta' + c7 phi'^2 + c8 theta'^2
                                            + F0 cos(Omega t)                                         (9b)

b2, b4, c2, c5 stand for K_phi.theta', K_theta.phi', M_phi.phi', M_theta.theta', which conditions
(25a-c), (27) require to vanish. With all four zero and the remaining coefficients taken from the energy
formulation (eqs. (31a-e)), (9) is the same system as eqs. (30a, b) divided by the inertias.
"""

from cosim_units.form import FormUnit
from cosim_units.ship import declare_roll_pitch


class ShipPitchRollTaylor(FormUnit):
    """Roll phi and pitch theta (rad) of eqs. (9a, b); defaults: the energy unit's coefficients plus c2 != 0."""

    def declare(self, d) -> None:
        p = d.parameter
        p("omega1", 1.0, "rad/s", "linear roll frequency", positive=True)
        p("omega2", 2.01, "rad/s", "linear pitch frequency", positive=True)
        p("mu1", 0.002, "1/s", "roll damping mu1_hat = D1 / (Ixx + I1)", min=0.0)
        p("mu2", 0.004, "1/s", "pitch damping mu2_hat = D2 / (Iyy + I3)", min=0.0)
        # energy-equivalent values of ShipPitchRollEnergy's defaults (J1 = J2 = 1 kg.m2): b1 = -V2 / J1, ...
        p("b1", 1.0, "1/s2", "roll: phi theta coefficient (K_phi.theta)")
        p("b2", 0.0, "1/s", "roll: phi theta' coefficient (K_phi.theta'; (25a) requires 0)")
        p("b3", -0.05, "1", "roll: phi theta'' coefficient (K_phi.theta'')")
        p("b4", 0.0, "1/s", "roll: theta phi' coefficient (K_theta.phi'; (25b) requires 0)")
        p("b5", -0.1, "1", "roll: theta phi'' coefficient (K_theta.phi'')")
        p("b6", -0.06, "1", "roll: theta' phi' coefficient (K_theta'.phi')")
        p("c1", 0.5, "1/s2", "pitch: phi^2 coefficient (1/2 M_phi.phi)")
        p("c2", 0.5, "1/s", "pitch: phi phi' coefficient (M_phi.phi'; (25c) requires 0)")
        p("c3", -0.05, "1", "pitch: phi phi'' coefficient (M_phi.phi'')")
        p("c4", -0.45, "1/s2", "pitch: theta^2 coefficient (1/2 M_theta.theta)")
        p("c5", 0.0, "1/s", "pitch: theta theta' coefficient (M_theta.theta'; (27) requires 0)")
        p("c6", -0.1, "1", "pitch: theta theta'' coefficient (M_theta.theta'')")
        p("c7", -0.04, "1", "pitch: phi'^2 coefficient (1/2 M_phi'.phi')")
        p("c8", -0.05, "1", "pitch: theta'^2 coefficient (1/2 M_theta'.theta')")
        p("F0", 0.0, "1/s2", "amplitude of the pitch moment of the waves over the pitch inertia")
        declare_roll_pitch(d)

    def accelerations(self, v, m):
        phi, th, dphi, dth = v.roll, v.pitch, v.roll_rate, v.pitch_rate
        a11, a12 = 1.0 - v.b5 * th, -v.b3 * phi
        a21, a22 = -v.c3 * phi, 1.0 - v.c6 * th
        r1 = (-v.omega1 * v.omega1 * phi - v.mu1 * dphi + v.b1 * phi * th + v.b2 * phi * dth
              + v.b4 * th * dphi + v.b6 * dth * dphi)                                         # (9a)
        r2 = (-v.omega2 * v.omega2 * th - v.mu2 * dth + v.c1 * phi * phi + v.c2 * phi * dphi
              + v.c4 * th * th + v.c5 * th * dth + v.c7 * dphi * dphi + v.c8 * dth * dth
              + v.F0 * m.cos(v.Omega * v.time))                                               # (9b)
        det = a11 * a22 - a12 * a21
        return (a22 * r1 - a12 * r2) / det, (a11 * r2 - a21 * r1) / det

    def derivatives(self, v, m):
        acc_roll, acc_pitch = self.accelerations(v, m)
        return {"roll": v.roll_rate, "pitch": v.pitch_rate, "roll_rate": acc_roll, "pitch_rate": acc_pitch}

    def outputs(self, v, m):
        acc_roll, acc_pitch = self.accelerations(v, m)
        return {"roll_acc": acc_roll, "pitch_acc": acc_pitch}
