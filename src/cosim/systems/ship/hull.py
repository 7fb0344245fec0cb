"""A numerical ship for the energy formulation (the paper gives none): a wall-sided box barge, with the
coefficients of (33a-c) from hydrostatics, rules of thumb and stated ratios, and the positive-definiteness
checks that section IV requires (T and D positive definite for every motion, V increasing with every
displacement).

Where each value comes from (SI; ``roll_pitch_coefficients``):

* hull: L = 100 m, B = 20 m, draft d = 5 m, sea water rho = 1025 kg/m3, g = 9.81 m/s2; mass
  m = rho L B d (Archimedes), KB = d/2, BM_T = B^2/(12 d), BM_L = L^2/(12 d) (box waterplane);
* KG from the 2:1 tuning, as the paper notes one can by "changing the mass distribution for any given hull
  form" (after (22)): omega_pitch = 2 omega_roll + sigma with sigma = 0.01 omega_roll;
* Ixx = m (0.35 B)^2, Iyy = Izz = m (0.25 L)^2 (the usual radii of gyration), Ixz = 0 (box);
* added inertias: I1 = 0.2 Ixx (roll), I3 = 0.8 Iyy (pitch), assumed fractions of the usual size;
* V1 = m g GM_T, V3 = m g GM_L (metacentric stiffness); V6 = m g (3 BM_T - GM_T)/12 and
  V7 = m g (3 BM_L - GM_L)/12 from the wall-sided formula GZ = sin(phi) (GM + BM tan^2(phi)/2) expanded to
  phi^3, since (33b) gives the moment V1 phi + 2 V6 phi^3;
* the 2:1 couplings (odd in theta: zero for a fore-aft symmetric box, so a real hull's bow-stern asymmetry)
  as ratios of the linear coefficients, the ratios of scenario ``ship`` (J = Ixx + I1, K = Iyy + I3):
  V2 = -V1 (roll stiffness falling 10 % at 0.1 rad trim), V4 = 0.3 V3 / 4.0401, I2 = 0.1 J, I4 = 0.1 K,
  I7 = 0.05 sqrt(J K), I8 = 0.02 sqrt(J K); V5 = 0.5 V1 (stiffness change with trim^2);
* quartic kinetic terms: I11 = I12 = 0.1 J, I13 = I14 = 0.1 K (added inertia growing 10 % per rad^2),
  I17 = 0.02 sqrt(J K), I9 = I10 = 0 (box: no roll-yaw product), the r^2 and r-terms (I5, I6, I15, I16,
  I18, I19, I20) do not enter the r = 0 equations and are 0;
* damping: D1 = 2 zeta1 omega_roll J with zeta1 = 0.02 (roll radiation damping of a barge), D2 = 2 zeta2
  omega_pitch K with zeta2 = 0.1; quadratic-in-amplitude terms D3..D6 = 0.1 D (per rad^2), D7 = 0.05 D1,
  D8 = 0.05 D2 (s^2/rad^2, quadratic roll damping), D9 = 0.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

RHO, G = 1025.0, 9.81          # kg/m3, m/s2
L, B, DRAFT = 100.0, 20.0, 5.0  # m
SIGMA_OVER_OMEGA = 0.01        # detuning sigma / omega_roll of (13)


def roll_pitch_coefficients() -> dict[str, float]:
    """The coefficients of (33a-c) of the box barge (SI, per rad where an angle multiplies), with KG (m)."""
    m = RHO * L * B * DRAFT
    kb, bm_t, bm_l = DRAFT / 2, B * B / (12 * DRAFT), L * L / (12 * DRAFT)
    ixx, iyy = m * (0.35 * B) ** 2, m * (0.25 * L) ** 2
    j, k = 1.2 * ixx, 1.8 * iyy
    # KG from omega_pitch = (2 + s) omega_roll: m g GM_L / K = (2 + s)^2 m g GM_T / J, GM = KB + BM - KG
    ratio = (2 + SIGMA_OVER_OMEGA) ** 2 * k / j
    kg = (kb + bm_l - ratio * (kb + bm_t)) / (1 - ratio)
    gm_t, gm_l = kb + bm_t - kg, kb + bm_l - kg
    v1, v3 = m * G * gm_t, m * G * gm_l
    w1, w2 = math.sqrt(v1 / j), math.sqrt(v3 / k)
    jk = math.sqrt(j * k)
    d1, d2 = 2 * 0.02 * w1 * j, 2 * 0.1 * w2 * k
    c = {"Ixx": ixx, "Iyy": iyy, "Izz": iyy, "Ixz": 0.0, "I1": 0.2 * ixx, "I3": 0.8 * iyy,
         "V1": v1, "V3": v3, "V6": m * G * (3 * bm_t - gm_t) / 12, "V7": m * G * (3 * bm_l - gm_l) / 12,
         "V2": -v1, "V4": 0.3 * v3 / 4.0401, "V5": 0.5 * v1,
         "I2": 0.1 * j, "I4": 0.1 * k, "I7": 0.05 * jk, "I8": 0.02 * jk,
         "I11": 0.1 * j, "I12": 0.1 * j, "I13": 0.1 * k, "I14": 0.1 * k, "I17": 0.02 * jk, "I9": 0.0, "I10": 0.0,
         "D1": d1, "D2": d2, "D3": 0.1 * d1, "D4": 0.1 * d1, "D5": 0.1 * d2, "D6": 0.1 * d2,
         "D7": 0.05 * d1, "D8": 0.05 * d2, "D9": 0.0}
    for n in ("I5", "I6", "I15", "I16", "I18", "I19", "I20"):
        c[n] = 0.0
    c["KG"] = kg
    return c


# ---------------------------------------------------------------------------------------------- section IV
def kinetic_matrix(c: dict[str, float], phi: float, theta: float) -> np.ndarray:
    """The 3x3 matrix of T = 1/2 (p, q, r) M (p, q, r)^T of (33a) at (phi, theta) (kg m2)."""
    f, t = phi, theta
    mpp = c["Ixx"] + c["I1"] + c["I2"] * t + c["I11"] * t * t + c["I12"] * f * f
    mqq = c["Iyy"] + c["I3"] + c["I4"] * t + c["I13"] * t * t + c["I14"] * f * f
    mrr = c["Izz"] + c["I5"] + c["I6"] * t + c["I15"] * t * t + c["I16"] * f * f
    mpq = (c["I7"] + c["I17"] * t) * f
    mpr = -(c["Ixz"] + c["I8"] + c["I9"] * t + c["I18"] * t * t + c["I19"] * f * f)
    mqr = (c["I10"] + c["I20"] * t) * f
    return np.array([[mpp, mpq, mpr], [mpq, mqq, mqr], [mpr, mqr, mrr]])


def potential(c: dict[str, float], phi, theta):
    """V of (33b) (J)."""
    f, t = phi, theta
    return (0.5 * (c["V1"] + c["V2"] * t + c["V5"] * t * t + c["V6"] * f * f) * f * f
            + 0.5 * (c["V3"] + c["V4"] * t + c["V7"] * t * t) * t * t)


def dissipation(c: dict[str, float], phi, theta, p, q):
    """D of (33c) (W)."""
    f, t = phi, theta
    return (0.5 * (c["D1"] + c["D3"] * t * t + c["D4"] * f * f) * p * p
            + 0.5 * (c["D2"] + c["D5"] * t * t + c["D6"] * f * f) * q * q
            + 0.25 * (c["D7"] * p ** 4 + c["D8"] * q ** 4) + 0.5 * c["D9"] * p * p * q * q)


def definiteness(c: dict[str, float], roll_max: float = 0.5, pitch_max: float = 0.1, n: int = 201) -> dict:
    """Section IV on |phi| <= roll_max, |theta| <= pitch_max (rad):

    * T: M(phi, theta) of (33a) is affine in (theta, theta^2, phi^2, phi, phi theta), so its least eigenvalue,
      concave there, is least at a vertex of the box these five span: the 32 vertices are checked (a proof);
    * V: "increases with every displacement": the radial derivative (phi dV/dphi + theta dV/dtheta) /
      (phi^2 + theta^2) on an n x n polar grid of the box (a sampled check), least value;
    * D: D / (p^2 + q^2) >= (least coefficient of p^2, q^2 over the box) when D7, D8 >= 0 and
      D9 >= -sqrt(D7 D8): those bounds (a proof).
    Returns the least values (kg m2, J/rad2, W s2/rad2) and ``ok``."""
    a, b = pitch_max, roll_max
    least_t = math.inf
    for t, t2, f2, f, ft in itertools.product((-a, a), (0, a * a), (0, b * b), (-b, b), (-a * b, a * b)):
        cc = dict(c)
        m = kinetic_matrix({**cc, "I11": 0, "I12": 0, "I13": 0, "I14": 0, "I15": 0, "I16": 0, "I18": 0,
                            "I19": 0, "I17": 0, "I20": 0, "I7": 0, "I10": 0}, 0.0, t)
        m[0, 0] += c["I11"] * t2 + c["I12"] * f2
        m[1, 1] += c["I13"] * t2 + c["I14"] * f2
        m[2, 2] += c["I15"] * t2 + c["I16"] * f2
        m[0, 1] = m[1, 0] = c["I7"] * f + c["I17"] * ft
        m[0, 2] = m[2, 0] = m[0, 2] - c["I18"] * t2 - c["I19"] * f2
        m[1, 2] = m[2, 1] = c["I10"] * f + c["I20"] * ft
        least_t = min(least_t, float(np.linalg.eigvalsh(m)[0]))
    rr, aa = np.meshgrid(np.linspace(1e-3, 1.0, n), np.linspace(0.0, 2 * math.pi, n))
    f, t = b * rr * np.cos(aa), a * rr * np.sin(aa)
    h = 1e-7
    radial = (potential(c, f * (1 + h), t * (1 + h)) - potential(c, f * (1 - h), t * (1 - h))) / (2 * h)
    least_v = float(np.min(radial / (f * f + t * t)))
    d_p = min(c["D1"] + c["D3"] * tt + c["D4"] * ff for tt in (0, a * a) for ff in (0, b * b))
    d_q = min(c["D2"] + c["D5"] * tt + c["D6"] * ff for tt in (0, a * a) for ff in (0, b * b))
    quartic_ok = c["D7"] >= 0 and c["D8"] >= 0 and c["D9"] >= -math.sqrt(c["D7"] * c["D8"])
    least_d = 0.5 * min(d_p, d_q)
    return {"kinetic_least_eigenvalue": least_t, "potential_least_ratio": least_v,
            "dissipation_least_ratio": least_d, "dissipation_quartic_ok": quartic_ok,
            "ok": least_t > 0 and least_v > 0 and least_d > 0 and quartic_ok}
