"""Aerodynamic reactions on the balloon (report chapter II), SI units, equation numbers beside each term.

Inputs: the balloon's altitude, velocity and body rates p, q, r (its rotation is the load-bar cable's,
omega0 = omega1 (3-1)), its float data (float altitude, helium volume,
radius, helium mass: outputs of the balloon body) and the wind (velocity and acceleration). Outputs: the
force and torque on the balloon, the added-mass and added-inertia coefficients (put into the balloon's mass
matrix, see bl_balloon), and every term separately.

* static lift, nonlinear in altitude (2-13), float values from the U.S. Standard Atmosphere 1976; its
  linear spring K0 (A-5) as an output;
* dynamic buoyancy (2-15) V_H rho_a dV_W/dt;
* inertia drag of the outside air (2-16) -1/2 rho_a V_H (dV_b/dt - dV_W/dt) and of the helium (2-17)
  -rho_H V_H dV_b/dt: the wind part +1/2 rho_a V_H dV_W/dt is a force here, the acceleration part the
  added mass (1/2 rho_a + rho_H) V_H;
* viscous drag (2-18) with C_D from the Reynolds number (Schiller-Naumann, floor C_D = 0.47);
* spin: viscous drag torque (2-19) at high Re, (2-21) + (2-22) at low Re, inertia drag torque (2-23) at
  high Re, (2-24) + (2-25) at low Re, the regime from Re = |omega| r0^2 rho_a / mu_a > re_critical.
  The inertia drag torques are -c domega/dt: c is the output ``added_inertia``. The sphere's torques are
  isotropic: the report applies them to theta1, psi1 and phi1, (3-16)-(3-19), as the projections of
  N = -k(|omega|) omega, with |omega| = (theta1'^2 + psi1'^2 + phi1'^2)^(1/2) in its linear order; here |omega|
  is the length of the body-rate vector, and the torque is output on the three body axes.

``reactions = 0`` is the report's first approximation (section 4.2: no viscous drag forces and torques, no
inertia drag torques, no wind acceleration; static lift and added mass kept); ``reactions = 1`` the second
(section 4.3: all of chapter II).
"""

from cosim_units import balloon as bl
from cosim_units.form import FormUnit, NoStates

AXES = ("x", "y", "z")


class BalloonAero(FormUnit):
    """Balloon aerodynamics (chapter II): lift, buoyancy, added mass, drag, spin torques."""

    def declare(self, d) -> None:
        d.parameter("reactions", 1.0, "1", "1: all reactions of chapter II (second approximation), 0: static lift "
                    "and added mass only (first approximation)", min=0.0, max=1.0)
        d.parameter("n_h", bl.data("helium_ratio_of_specific_heats"), "1", "ratio of specific heats of helium",
                    positive=True)
        d.parameter("cd_sphere", bl.data("drag_coefficient_sphere"), "1", "drag coefficient of a sphere at high Re",
                    positive=True)
        d.parameter("k_added", bl.data("added_mass_coefficient_sphere"), "1", "added-mass coefficient of (2-16)",
                    min=0.0)
        d.parameter("re_critical", bl.data("rotation_Re_critical"), "1", "rotation Reynolds number above which "
                    "the high-Re torques (2-19), (2-23) apply", positive=True)
        d.parameter("Omega", bl.data("rotation_oscillation_frequency_rad_s"), "rad/s", "frequency of the rotational "
                    "oscillation in (2-21, 2-22, 2-24, 2-25)", positive=True)
        d.parameter("g", bl.data("us1976_g0_m_s2"), "m/s2", "gravitational acceleration")
        bl.declare_atmosphere(d)
        d.input("z", bl.data("float_altitude_m"), "m", "altitude of the balloon centre")
        for a in AXES:
            d.input(f"v{a}", 0.0, "m/s", f"balloon velocity along {a}")
        for b in ("p", "q", "r"):
            d.input(b, 0.0, "rad/s", f"balloon body rate {b} (the load-bar cable's, (3-1))")
        d.input("float_altitude", bl.data("float_altitude_m"), "m", "float altitude")
        d.input("volume", 6.0e5, "m3", "helium volume V_H")
        d.input("radius", 50.0, "m", "equivalent-sphere radius r0")
        d.input("helium_mass", 600.0, "kg", "helium mass rho_H V_H")
        for a in AXES:
            d.input(f"wind_v{a}", 0.0, "m/s", f"wind velocity along {a}")
            d.input(f"wind_a{a}", 0.0, "m/s2", f"wind acceleration along {a}")
        for a in AXES:
            d.output(f"f{a}", "N", f"total force on the balloon along {a} (without the added-mass term)")
        for b in ("p", "q", "r"):
            d.output(f"torque_{b}", "N.m", f"viscous drag torque on the balloon about body axis {b} (3-16, 3-17)")
        d.output("added_mass", "kg", "(1/2 rho_a + rho_H) V_H of (2-16, 2-17)")
        d.output("added_inertia", "kg.m2", "inertia drag torque coefficient c of (2-23) or (2-24, 2-25)")
        d.output("lift", "N", "static lift (2-13)")
        d.output("K0", "N/m", "equivalent spring constant (A-5)")
        for a in AXES:
            d.output(f"buoyancy_{a}", "N", f"dynamic buoyancy (2-15) along {a}")
            d.output(f"wind_inertia_{a}", "N", f"wind part of the air inertia drag (2-16) along {a}")
            d.output(f"drag_{a}", "N", f"viscous drag (2-18) along {a}")
        d.output("Cd", "1", "drag coefficient from the Reynolds number")
        d.output("Re", "1", "Reynolds number of the translation, rho_a |u| 2 r0 / mu_a")
        d.output("Re_rot", "1", "rotation Reynolds number |omega| r0^2 rho_a / mu_a")
        d.output("regime", "1", "spin torque regime: 1 high Re (2-19, 2-23), 0 low Re (2-21, 2-22, 2-24, 2-25)")
        d.output("torque_viscous", "N.m", "magnitude-signed viscous drag torque (2-19) or (2-21) + (2-22) at |omega|")
        d.output("rho_air", "kg/m3", "air density at the balloon (US 1976)")
        d.output("T_air", "K", "air temperature at the balloon (US 1976)")
        d.output("p_air", "Pa", "air pressure at the balloon (US 1976)")
        d.output("mu_air", "Pa.s", "air viscosity at the balloon (Sutherland)")
        d.output("rho_helium", "kg/m3", "helium density at the balloon (air temperature and pressure)")
        d.output("mu_helium", "Pa.s", "helium viscosity")
        d.integrator = NoStates()

    def outputs(self, v, m):
        t_a, p_a, rho_a, mu_a = bl.us1976(v.z, v, m)
        rho_h, mu_h = bl.helium(t_a, p_a, v, m)
        t_o, p_o, rho_oa, _mu_o = bl.us1976(v.float_altitude, v, m)
        rho_oh, _mu_oh = bl.helium(t_o, p_o, v, m)
        on = v.reactions
        vol, r0 = v.volume, v.radius
        out = {}
        lift = bl.static_lift(v.z - v.float_altitude, v.helium_mass, v.g, rho_oa, rho_oh, p_o, v.n_h, m)  # (2-13)
        out["lift"] = lift
        out["K0"] = bl.lift_spring(v.helium_mass, v.g, rho_oa, rho_oh, p_o, v.n_h)
        rel = [v[f"v{a}"] - v[f"wind_v{a}"] for a in AXES]
        drag, cd, re = bl.viscous_drag(rel, r0, rho_a, mu_a, v.cd_sphere, m)  # (2-18)
        for i, a in enumerate(AXES):
            acc_w = v[f"wind_a{a}"]
            fb = bl.dynamic_buoyancy(vol, rho_a, acc_w)  # (2-15)
            fi = bl.inertia_drag_air(vol, rho_a, 0.0, acc_w, v.k_added)  # (2-16), wind part
            out[f"buoyancy_{a}"] = fb
            out[f"wind_inertia_{a}"] = fi
            out[f"drag_{a}"] = drag[i]
            out[f"f{a}"] = (lift if a == "z" else 0.0) + on * (fb + fi + drag[i])
        out["added_mass"] = bl.added_mass(vol, rho_a, v.helium_mass, v.k_added)  # (2-16) + (2-17)
        rate = m.sqrt(v.p * v.p + v.q * v.q + v.r * v.r)
        n_v, c_i, re_rot, high = bl.spin_torques(rate, r0, rho_a, mu_a, rho_h, mu_h, v.Omega,
                                                 v.re_critical, m)  # (2-19)/(2-21,2-22); (2-23)/(2-24,2-25)
        out["torque_viscous"] = n_v
        per_rate = n_v / m.clip(rate, 1e-300, 1e300)  # N = -k omega, isotropic (3-16, 3-17)
        for b in ("p", "q", "r"):
            out[f"torque_{b}"] = on * per_rate * v[b]
        out["added_inertia"] = on * c_i
        out["Cd"] = cd
        out["Re"] = re
        out["Re_rot"] = re_rot
        out["regime"] = high
        out["rho_air"], out["T_air"], out["p_air"], out["mu_air"] = rho_a, t_a, p_a, mu_a
        out["rho_helium"], out["mu_helium"] = rho_h, mu_h
        return out
