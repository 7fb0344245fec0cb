"""Balloon system physics (one implementation for the units, the monolithic reference and the tests).

Report: "Attitude determination of a high altitude balloon system, Part I: development of the mathematical
model" (LACATE, NASA 1974), chapter II; defaults in ``cosim_units/data/balloon.json``. Every function is
plain arithmetic over the math namespace ``m`` (floats or traced values), so the units call them inside
their traced equations and the tests call them with floats and :data:`cosim_units.mathns.m`.

Atmosphere: U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562, NASA-TM-X-74335), layers 0 to 86 km
geopotential: T = Tb + Lb (H - Hb); p = pb (Tb / T)^(g0 M0 / (R* Lb)) (Lb != 0) or pb exp(-g0 M0 (H - Hb) /
(R* Tb)) (Lb = 0); H = r0 z / (r0 + z); rho = p M0 / (R* T); viscosity by Sutherland's law
mu = beta T^1.5 / (T + S). Formulas implemented here (no library), checked against the standard's values
in the data file by tests/test_balloon.py.
"""

from __future__ import annotations

from .datafiles import load

#: (Hb geopotential m, Tb K, Lb K/m, pb Pa) of the U.S. Standard Atmosphere 1976, Table 4 (pb as tabulated).
US1976_LAYERS = (
    (0.0, 288.15, -0.0065, 101325.0),
    (11000.0, 216.65, 0.0, 22632.06),
    (20000.0, 216.65, 0.001, 5474.889),
    (32000.0, 228.65, 0.0028, 868.0187),
    (47000.0, 270.65, 0.0, 110.9063),
    (51000.0, 270.65, -0.0028, 66.93887),
    (71000.0, 214.65, -0.002, 3.956420),
)
_G0, _RSTAR, _M0, _R0 = 9.80665, 8.31432, 0.0289644, 6356766.0
_GMR = _G0 * _M0 / _RSTAR  # K/m, the hydrostatic constant of the standard
K1 = 16.0 * 3.141592653589793 / 13.5  # (2-19), Appendix B: (16 pi / 3) / 4.5 = 3.72
K2 = 2.0 * 3.141592653589793  # (2-23), Appendix C: 6.28


def data(key: str) -> float:
    """One value of the balloon data file (SI units)."""
    return float(load("balloon")[key])


ATMOSPHERE_PARAMETERS = (
    # name, data key, unit, description
    ("g0", "us1976_g0_m_s2", "m/s2", "standard gravity of US 1976"),
    ("R_star", "us1976_R_star_J_molK", "J/(mol.K)", "universal gas constant of US 1976"),
    ("M_air", "us1976_M_air_kg_mol", "kg/mol", "molar mass of air (US 1976 M0)"),
    ("r_earth", "us1976_r_earth_m", "m", "effective earth radius of US 1976 (geopotential altitude)"),
    ("T_sl", "us1976_T_sl_K", "K", "sea-level temperature of US 1976 (scales the layer temperatures)"),
    ("p_sl", "us1976_p_sl_Pa", "Pa", "sea-level pressure of US 1976 (scales the layer pressures)"),
    ("mu_beta", "sutherland_beta_air", "Pa.s", "Sutherland beta of air (Pa s K^-1/2, T in K)"),
    ("mu_S", "sutherland_S_air_K", "K", "Sutherland temperature of air"),
    ("M_he", "helium_molar_mass_kg_mol", "kg/mol", "molar mass of helium"),
    ("mu_he_ref", "helium_viscosity_ref_Pa_s", "Pa.s", "helium viscosity at mu_he_T (power law)"),
    ("mu_he_T", "helium_viscosity_T_ref_K", "K", "reference temperature of the helium viscosity"),
    ("mu_he_exp", "helium_viscosity_exponent", "1", "exponent of the helium viscosity power law"),
)


def declare_atmosphere(d) -> None:
    """Declare the atmosphere and gas constants (defaults from the data file) on a unit declaration."""
    for name, key, unit, desc in ATMOSPHERE_PARAMETERS:
        d.parameter(name, data(key), unit, desc, positive=True)


class Constants:
    """Atmosphere constants by attribute (the default values, for float use outside the units)."""

    def __init__(self, **over: float) -> None:
        for name, key, _unit, _desc in ATMOSPHERE_PARAMETERS:
            setattr(self, name, over.get(name, data(key)))


def us1976(z, c, m):
    """U.S. Standard Atmosphere 1976 at geometric altitude ``z`` (m): (T K, p Pa, rho kg/m3, mu Pa.s).

    ``c``: the constants (unit values ``v`` or :class:`Constants`). The layer table is in the standard's
    units; ``metre``, ``kelvin``, ``pascal`` carry the dimensions (1.0 each with the standard's values)."""
    metre = c.r_earth / _R0
    kelvin = c.T_sl / 288.15
    pascal = c.p_sl / 101325.0
    h = z / metre
    hg = _R0 * h / (_R0 + h)  # geopotential altitude (m, as a number)
    t = 0.0
    p = 0.0
    for i in range(len(US1976_LAYERS) - 1, -1, -1):  # structure loop: unrolled, the lowest layer last
        hb, tb, lb, pb = US1976_LAYERS[i]
        ti = tb + lb * (hg - hb)
        if lb == 0.0:
            pi = pb * m.exp(-_GMR * (hg - hb) / tb)
        else:
            pi = pb * (tb / ti) ** (_GMR / lb)
        if i == len(US1976_LAYERS) - 1:
            t, p = ti, pi
        else:
            above = hg >= US1976_LAYERS[i + 1][0]
            t = m.where(above, t, ti)
            p = m.where(above, p, pi)
    temperature = t * kelvin
    pressure = p * pascal
    rho = pressure * c.M_air / (c.R_star * temperature)
    mu = c.mu_beta * t ** 1.5 / (t + c.mu_S / kelvin)
    return temperature, pressure, rho, mu


def helium(temperature, pressure, c, m):
    """Helium at the air's temperature and pressure (zero superpressure): (rho kg/m3, mu Pa.s)."""
    rho = pressure * c.M_he / (c.R_star * temperature)
    mu = c.mu_he_ref * (temperature / c.mu_he_T) ** c.mu_he_exp
    return rho, mu


def float_state(altitude, solid_mass, c, m):
    """Balloon at float (weight = net lift, (2-10) with F_L = w): helium volume V_H (m3), equivalent-sphere
    radius r0 (m), helium mass rho_H V_H (kg), air density, helium density, pressure, temperature."""
    temperature, pressure, rho_a, _mu = us1976(altitude, c, m)
    rho_h, _mu_h = helium(temperature, pressure, c, m)
    volume = solid_mass / (rho_a - rho_h)
    metre = c.r_earth / _R0
    radius = metre * (3.0 * (volume / metre ** 3) / (4.0 * m.pi)) ** (1.0 / 3.0)
    return {"volume": volume, "radius": radius, "helium_mass": rho_h * volume, "rho_a": rho_a, "rho_h": rho_h,
            "pressure": pressure, "temperature": temperature}


# ----------------------------------------------------------------------------- chapter II reactions


def static_lift(z, helium_mass, g, rho_oa, rho_oh, p_o, n_h, m):
    """(2-13) = (A-4): F_L = rho_H V_H g [(rho_oa / rho_oH) exp(-(rho_oa g z / p_o)(1 - 1/n_H)) - 1] (N);
    z from the float altitude (m), rho_H V_H the helium mass (constant)."""
    return helium_mass * g * (rho_oa / rho_oh * m.exp(-(rho_oa * g * z / p_o) * (1.0 - 1.0 / n_h)) - 1.0)


def lift_spring(helium_mass, g, rho_oa, rho_oh, p_o, n_h):
    """(A-5): K_0 = -dF_L/dz at z = 0 = rho_H V_H g^2 rho_oa^2 / (rho_oH p_o) (1 - 1/n_H) (N/m)."""
    return helium_mass * g * g * rho_oa * rho_oa / (rho_oh * p_o) * (1.0 - 1.0 / n_h)


def dynamic_buoyancy(volume, rho_a, wind_acc):
    """(2-15): F_B = V_H rho_a dV_W/dt (N), one axis."""
    return volume * rho_a * wind_acc


def added_mass(volume, rho_a, helium_mass, k_air=0.5):
    """(2-16) + (2-17): the coefficient of the balloon acceleration, k rho_a V_H + rho_H V_H (kg)."""
    return k_air * rho_a * volume + helium_mass


def inertia_drag_air(volume, rho_a, body_acc, wind_acc, k_air=0.5):
    """(2-16): F_I = -1/2 rho_a V_H (dV_b/dt - dV_W/dt) (N), one axis (k_air = 1/2 for a sphere)."""
    return -k_air * rho_a * volume * (body_acc - wind_acc)


def inertia_drag_helium(helium_mass, body_acc):
    """(2-17): F_I = -rho_H V_H dV_b/dt (N), one axis."""
    return -helium_mass * body_acc


def drag_coefficient_times_re(re, cd_newton, m):
    """C_D Re of a sphere: max(24 (1 + 0.15 Re^0.687), C_D,Newton Re) (Schiller-Naumann below about
    Re = 800, the data file's constant C_D = 0.47 above). Written as C_D Re so that Re = 0 is regular."""
    return m.max(24.0 * (1.0 + 0.15 * re ** 0.687), cd_newton * re)


def viscous_drag(u, radius, rho_a, mu_a, cd_newton, m):
    """(2-18): F_D = -(C_D / 2) rho_a A |u| u with u = V_b - V_W (3 components, m/s), A = pi r0^2 and
    C_D from Re = rho_a |u| 2 r0 / mu_a. Returns (F (3, N), C_D, Re)."""
    speed = m.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    re = rho_a * speed * 2.0 * radius / mu_a
    cdre = drag_coefficient_times_re(re, cd_newton, m)
    area = m.pi * radius * radius
    # C_D |u| = C_D Re mu_a / (rho_a 2 r0): F = -(1/2) rho_a A (C_D Re) mu_a / (rho_a 2 r0) u
    factor = 0.5 * area * cdre * mu_a / (2.0 * radius)
    cd = cdre / m.max(re, 1e-300)
    return [-factor * ui for ui in u], cd, re


def rotation_reynolds(omega, radius, rho_a, mu_a, m):
    """Re = |omega| r0^2 rho_a / mu_a (section 2.9)."""
    return m.abs(omega) * radius * radius * rho_a / mu_a


def torque_viscous_high(omega, radius, rho_a, mu_a, rho_h, mu_h, m):
    """(2-19), outer air + inner helium (Appendix G): N_V = -K1 [(rho_a mu_a)^1/2 + (rho_H mu_H)^1/2]
    |omega|^1/2 r0^4 omega (N.m), K1 = 16 pi / 13.5 = 3.72 (Appendix B with delta of (2-20))."""
    w = m.abs(omega)
    return -K1 * (m.sqrt(rho_a * mu_a * w) + m.sqrt(rho_h * mu_h * w)) * radius ** 4 * omega


def beta(big_omega, rho, mu, m):
    """beta = (Omega / (2 nu))^1/2 (1/m), nu = mu / rho."""
    return m.sqrt(big_omega * rho / (2.0 * mu))


def torque_viscous_low_coefficient(radius, rho_a, mu_a, rho_h, mu_h, big_omega, m):
    """(2-21) helium + (2-22) air: c in N_V = -c omega (N.m.s):
    c = 8/3 pi mu_a r0^3 (3 + 6 b + 6 b^2 + 2 b^3) / (1 + 2 b + 2 b^2) + 8/3 pi mu_H r0^3 (beta_H r0),
    b = beta_a r0."""
    ba = beta(big_omega, rho_a, mu_a, m) * radius
    bh = beta(big_omega, rho_h, mu_h, m) * radius
    outer = 8.0 / 3.0 * m.pi * mu_a * radius ** 3 * (3.0 + 6.0 * ba + 6.0 * ba * ba + 2.0 * ba * ba * ba) / (
        1.0 + 2.0 * ba + 2.0 * ba * ba)
    inner = 8.0 / 3.0 * m.pi * mu_h * radius ** 3 * bh
    return outer + inner


def inertia_torque_high_coefficient(omega, radius, rho_a, mu_a, rho_h, mu_h, m):
    """(2-23), air + helium: c in N_I = -c domega/dt (kg.m2): c = K2 [(rho_a mu_a)^1/2 + (rho_H mu_H)^1/2]
    |omega|^-1/2 r0^4, K2 = 2 pi = 6.28 (Appendix C). |omega| is kept above 1e-12 rad/s (used only at high Re)."""
    w = m.max(m.abs(omega), 1e-12)
    return K2 * (m.sqrt(rho_a * mu_a / w) + m.sqrt(rho_h * mu_h / w)) * radius ** 4


def inertia_torque_low_coefficient(radius, rho_a, mu_a, rho_h, mu_h, big_omega, m):
    """(2-24) helium + (2-25) air: c in N_I = -c domega/dt (kg.m2):
    c = 8/3 pi rho_a r0^5 (1 + b) / (1 + 2 b + 2 b^2) + 4/3 pi rho_H r0^5 (beta_H r0)^-1."""
    ba = beta(big_omega, rho_a, mu_a, m) * radius
    bh = beta(big_omega, rho_h, mu_h, m) * radius
    outer = 8.0 / 3.0 * m.pi * rho_a * radius ** 5 * (1.0 + ba) / (1.0 + 2.0 * ba + 2.0 * ba * ba)
    inner = 4.0 / 3.0 * m.pi * rho_h * radius ** 5 / bh
    return outer + inner


def spin_torques(omega, radius, rho_a, mu_a, rho_h, mu_h, big_omega, re_critical, m):
    """Spin reactions with the regime from Re (section 2.9/2.10): high Re (Re > re_critical): (2-19),
    (2-23); low Re: (2-21)+(2-22), (2-24)+(2-25). Returns (viscous torque N.m, inertia coefficient kg.m2,
    Re, high: 1 or 0)."""
    re = rotation_reynolds(omega, radius, rho_a, mu_a, m)
    high = re > re_critical
    n_high = torque_viscous_high(omega, radius, rho_a, mu_a, rho_h, mu_h, m)
    n_low = -torque_viscous_low_coefficient(radius, rho_a, mu_a, rho_h, mu_h, big_omega, m) * omega
    c_high = inertia_torque_high_coefficient(omega, radius, rho_a, mu_a, rho_h, mu_h, m)
    c_low = inertia_torque_low_coefficient(radius, rho_a, mu_a, rho_h, mu_h, big_omega, m)
    return m.where(high, n_high, n_low), m.where(high, c_high, c_low), re, m.where(high, 1.0, 0.0)


def solid_mass() -> float:
    """Mass of the solid balloon system (shell + load bar + package + gondola), kg: w / g of (2-13)."""
    return sum(data(k) for k in ("mass_balloon_shell_kg", "mass_load_bar_kg", "mass_package_kg", "mass_gondola_kg"))


def default_float(altitude: float | None = None) -> dict[str, float]:
    """:func:`float_state` of the data file's system at ``altitude`` (default: the float altitude), floats."""
    from .mathns import m

    alt = data("float_altitude_m") if altitude is None else altitude
    return float_state(alt, solid_mass(), Constants(), m)


def load_bar_cable(altitude: float | None = None) -> float:
    """r1 (m): balloon centre to load bar = 5 m plus the equivalent-sphere radius at float (data file)."""
    return data("cable_balloon_to_load_bar_extra_m") + default_float(altitude)["radius"]
