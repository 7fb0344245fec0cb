"""A numerical ship for the energy formulation (the paper gives none): a wall-sided box barge, with the
coefficients of (33a-c) and (35a-c) from hydrostatics, strip-theory added masses, rules of thumb and stated
ratios, and the checks that section IV requires (T and D positive definite for every motion, V increasing
with every displacement).

Where each value comes from (SI; body axes x forward, y starboard, z down, so heave z > 0 is sinkage):

* hull: L = 100 m, B = 20 m, draft d = 5 m, sea water rho = 1025 kg/m3, g = 9.81 m/s2; mass m = rho L B d
  (Archimedes), KB = d/2, BM_T = B^2/(12 d), BM_L = L^2/(12 d) (box waterplane); KG = 7.5 m (a deck-loaded
  barge: G 2.5 m above the waterline), so GM_T = 1.667 m, GM_L = 161.7 m;
* added masses at low frequency (2-D flat-plate values, integrated over the length): sway
  m4 = rho pi d^2 L / 2 (a plate of depth d at a rigid free surface), heave m7 = rho pi B^2 L / 8 (a plate of
  width B), surge m1 = 0.05 m (assumed); pitch and yaw by strip theory m13 = m7 L^2/12, m16 = m4 L^2/12;
  the sway added mass acts at d/2 above the keel, z_a = KG - d/2 below G, so m29 = -m4 z_a (v p) and the
  roll added inertia m10 = I1 = m4 z_a^2 (T of the fluid: 1/2 m4 (v - z_a p)^2);
* Iyy = Izz = m (0.25 L)^2 (the usual radius of gyration), Ixz = 0 (box); Ixx = m k_xx^2 with k_xx from
  the 2:1 tuning omega_pitch = 2.01 omega_roll (13) (the paper: omega1, omega2 "can be changed simply by
  changing the mass distribution"): k_xx = 0.42 B, inside the usual 0.35-0.45 B;
* stiffness: heave V1 = rho g L B, roll V4 = m g GM_T, pitch V7 = m g GM_L ((35b); in (33b) V1 and V3);
  V10 = 0 (centre of flotation above G); a sinkage z changes the volume by L B z and KB by z/2, so the
  hydrostatic moment per rad is rho g (L B^3/12 + L B (d + z)((d + z)/2 - KG)): V5 = V8 = rho g L B (d - KG)
  (heel and trim stiffness change with heave); V2 = V3 = 0 (wall-sided: the waterplane does not change
  with draft), V6 = V9 = 0 (fore-aft symmetric); (33b)'s quartic V6 = m g (3 BM_T - GM_T)/12, V7 =
  m g (3 BM_L - GM_L)/12 from the wall-sided formula GZ = sin(phi) (GM + BM tan^2(phi)/2) to phi^3;
* change of the added masses with sinkage (d grows by z): m5 = dm4/dz = rho pi d L, m17 = m5 L^2/12,
  m30 = d(m29)/dz = m4/2 - m5 z_a, m11 = d(m10)/dz = m5 z_a^2 - m4 z_a; the heave plate's m8 = 0, and
  m2 = m14 = 0; terms odd in theta or in phi (m3, m6, ... m45 except the above) are 0 for the box;
* the (33a) 2:1 couplings, odd in theta (zero for the box, so a real hull's bow-stern asymmetry), as ratios
  of the linear coefficients, those of scenario ``ship`` (J = Ixx + I1, K = Iyy + I3): V2 = -V1 (roll
  stiffness falling 10 % at 0.1 rad trim), V4 = 0.3 V3 / 4.0401, I2 = 0.1 J, I4 = 0.1 K, I7 = 0.05 sqrt(J K),
  I8 = 0.02 sqrt(J K); V5 = 0.5 V1; quartic kinetic terms I11 = I12 = 0.1 J, I13 = I14 = 0.1 K, I17 =
  0.02 sqrt(J K), I9 = I10 = 0; the r-terms (I5, I6, I15, I16, I18, I19, I20) do not enter (34) and are 0;
* damping as fractions zeta of critical: roll 0.02 (radiation damping of a barge), pitch and heave 0.1;
  surge, sway, yaw (no stiffness): D = inertia / (100 s); cross terms D7..D12 = 0; (33c): D3..D6 = 0.1 D
  (per rad^2), D7 = 0.05 s^2 D1, D8 = 0.05 s^2 D2, D9 = 0.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

RHO, G = 1025.0, 9.81          # kg/m3, m/s2
L, B, DRAFT, KG = 100.0, 20.0, 5.0, 7.5  # m
TUNING = 2.01                  # omega_pitch / omega_roll, (13) with sigma = 0.01 omega_roll


def barge() -> dict[str, float]:
    """The barge's mass, inertias, added masses, hydrostatic stiffnesses and damping (SI): the linear
    coefficients of (35a-c) and the quantities they come from."""
    m = RHO * L * B * DRAFT
    kb, bm_t, bm_l = DRAFT / 2, B * B / (12 * DRAFT), L * L / (12 * DRAFT)
    gm_t, gm_l = kb + bm_t - KG, kb + bm_l - KG
    m4, m7 = RHO * math.pi * DRAFT ** 2 * L / 2, RHO * math.pi * B ** 2 * L / 8
    za = KG - DRAFT / 2
    iyy = m * (0.25 * L) ** 2
    m13, m16 = m7 * L * L / 12, m4 * L * L / 12
    v4, v7 = m * G * gm_t, m * G * gm_l
    w_pitch = math.sqrt(v7 / (iyy + m13))
    w_roll = w_pitch / TUNING
    j = v4 / w_roll ** 2                       # Ixx + m10 from the tuning
    m10 = m4 * za * za
    ixx = j - m10
    return {"m": m, "GM_T": gm_t, "GM_L": gm_l, "BM_T": bm_t, "BM_L": bm_l, "z_a": za, "k_xx": math.sqrt(ixx / m),
            "Ixx": ixx, "Iyy": iyy, "Izz": iyy, "Ixz": 0.0, "m1": 0.05 * m, "m4": m4, "m7": m7, "m10": m10,
            "m13": m13, "m16": m16, "m29": -m4 * za, "V1": RHO * G * L * B, "V4": v4, "V7": v7,
            "omega_roll": w_roll, "omega_pitch": w_pitch}


def roll_pitch_coefficients() -> dict[str, float]:
    """The coefficients of (33a-c) of the box barge (SI, per rad where an angle multiplies)."""
    h = barge()
    j, k = h["Ixx"] + h["m10"], h["Iyy"] + h["m13"]
    v1, v3 = h["V4"], h["V7"]
    w1, w2 = h["omega_roll"], h["omega_pitch"]
    jk = math.sqrt(j * k)
    m = h["m"]
    d1, d2 = 2 * 0.02 * w1 * j, 2 * 0.1 * w2 * k
    c = {"Ixx": h["Ixx"], "Iyy": h["Iyy"], "Izz": h["Izz"], "Ixz": 0.0, "I1": h["m10"], "I3": h["m13"],
         "V1": v1, "V3": v3, "V6": m * G * (3 * h["BM_T"] - h["GM_T"]) / 12,
         "V7": m * G * (3 * h["BM_L"] - h["GM_L"]) / 12, "V2": -v1, "V4": 0.3 * v3 / 4.0401, "V5": 0.5 * v1,
         "I2": 0.1 * j, "I4": 0.1 * k, "I7": 0.05 * jk, "I8": 0.02 * jk,
         "I11": 0.1 * j, "I12": 0.1 * j, "I13": 0.1 * k, "I14": 0.1 * k, "I17": 0.02 * jk, "I9": 0.0, "I10": 0.0,
         "D1": d1, "D2": d2, "D3": 0.1 * d1, "D4": 0.1 * d1, "D5": 0.1 * d2, "D6": 0.1 * d2,
         "D7": 0.05 * d1, "D8": 0.05 * d2, "D9": 0.0}
    for n in ("I5", "I6", "I15", "I16", "I18", "I19", "I20"):
        c[n] = 0.0
    return c


def six_dof_coefficients() -> dict[str, float]:
    """The coefficients of (35a-c) of the box barge (SI)."""
    h = barge()
    c = {"m": h["m"], "Ixx": h["Ixx"], "Iyy": h["Iyy"], "Izz": h["Izz"], "Ixz": 0.0}
    c.update({f"m{k}": 0.0 for k in range(1, 46)})
    c.update({f"V{k}": 0.0 for k in range(1, 11)})
    c.update({f"D{k}": 0.0 for k in range(1, 13)})
    za, m4 = h["z_a"], h["m4"]
    m5 = RHO * math.pi * DRAFT * L
    c.update(m1=h["m1"], m4=m4, m7=h["m7"], m10=h["m10"], m13=h["m13"], m16=h["m16"], m29=h["m29"],
             m5=m5, m17=m5 * L * L / 12, m30=m4 / 2 - m5 * za, m11=m5 * za * za - m4 * za,
             V1=h["V1"], V4=h["V4"], V7=h["V7"], V5=RHO * G * L * B * (DRAFT - KG), V8=RHO * G * L * B * (DRAFT - KG))
    heave = h["m"] + h["m7"]
    c.update(D1=(h["m"] + h["m1"]) / 100.0, D2=(h["m"] + m4) / 100.0, D3=2 * 0.1 * math.sqrt(h["V1"] / heave) * heave,
             D4=2 * 0.02 * h["omega_roll"] * (h["Ixx"] + h["m10"]),
             D5=2 * 0.1 * h["omega_pitch"] * (h["Iyy"] + h["m13"]), D6=(h["Izz"] + h["m16"]) / 100.0)
    return c


# ---------------------------------------------------------------------------------------------- section IV
def _kinetic_affine(c: dict[str, float], t: float, t2: float, f2: float, f: float, ft: float) -> np.ndarray:
    """The matrix of (33a) as the affine function of (theta, theta^2, phi^2, phi, phi theta) it is."""
    mpp = c["Ixx"] + c["I1"] + c["I2"] * t + c["I11"] * t2 + c["I12"] * f2
    mqq = c["Iyy"] + c["I3"] + c["I4"] * t + c["I13"] * t2 + c["I14"] * f2
    mrr = c["Izz"] + c["I5"] + c["I6"] * t + c["I15"] * t2 + c["I16"] * f2
    mpq = c["I7"] * f + c["I17"] * ft
    mpr = -(c["Ixz"] + c["I8"] + c["I9"] * t + c["I18"] * t2 + c["I19"] * f2)
    mqr = c["I10"] * f + c["I20"] * ft
    return np.array([[mpp, mpq, mpr], [mpq, mqq, mqr], [mpr, mqr, mrr]])


def kinetic_matrix(c: dict[str, float], phi: float, theta: float) -> np.ndarray:
    """The 3x3 matrix of T = 1/2 (p, q, r) M (p, q, r)^T of (33a) at (phi, theta) (kg m2)."""
    return _kinetic_affine(c, theta, theta * theta, phi * phi, phi, phi * theta)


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
        least_t = min(least_t, float(np.linalg.eigvalsh(_kinetic_affine(c, t, t2, f2, f, ft))[0]))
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


def six_dof_kinetic_matrix(c: dict[str, float], z: float, theta: float, phi: float) -> np.ndarray:
    """The 6x6 matrix of T = 1/2 Pi^T M Pi of (35a) at (z, theta, phi) (kg, kg m, kg m2)."""
    lin = lambda a, b, d: c[a] + c[b] * z + c[d] * theta  # noqa: E731
    m = np.zeros((6, 6))
    diag = [c["m"] + lin("m1", "m2", "m3"), c["m"] + lin("m4", "m5", "m6"), c["m"] + lin("m7", "m8", "m9"),
            c["Ixx"] + lin("m10", "m11", "m12"), c["Iyy"] + lin("m13", "m14", "m15"),
            c["Izz"] + lin("m16", "m17", "m18")]
    m[np.diag_indices(6)] = diag
    off = {(0, 1): c["m19"] * phi, (0, 2): lin("m20", "m21", "m22"), (0, 3): c["m23"] * phi,
           (0, 4): lin("m24", "m25", "m26"), (0, 5): c["m27"] * phi, (1, 2): c["m28"] * phi,
           (1, 3): lin("m29", "m30", "m31"), (1, 4): c["m32"] * phi, (1, 5): lin("m33", "m34", "m35"),
           (2, 3): c["m36"] * phi, (2, 4): lin("m37", "m38", "m39"), (2, 5): c["m40"] * phi, (3, 4): c["m41"] * phi,
           (3, 5): -c["Ixz"] + lin("m42", "m43", "m44"), (4, 5): c["m45"] * phi}
    for (i, j), val in off.items():
        m[i, j] = m[j, i] = val
    return m


def six_dof_potential(c: dict[str, float], z, theta, phi):
    """V of (35b) (J)."""
    return (0.5 * (c["V1"] + c["V2"] * z + c["V3"] * theta) * z * z + 0.5 * (c["V4"] + c["V5"] * z + c["V6"] * theta)
            * phi * phi + 0.5 * (c["V7"] + c["V8"] * z + c["V9"] * theta) * theta * theta + c["V10"] * theta * z)


def six_dof_dissipation_matrix(c: dict[str, float]) -> np.ndarray:
    """The constant 6x6 matrix of D = 1/2 Pi^T C Pi of (35c)."""
    d = np.diag([c[f"D{k}"] for k in range(1, 7)])
    for (i, j), k in {(0, 2): 7, (0, 4): 8, (1, 3): 9, (1, 5): 10, (2, 4): 11, (3, 5): 12}.items():
        d[i, j] = d[j, i] = c[f"D{k}"]
    return d


def six_dof_definiteness(c: dict[str, float], heave_max: float = 1.0, roll_max: float = 0.3,
                         pitch_max: float = 0.1, n: int = 41) -> dict:
    """Section IV for (35a-c) on |z| <= heave_max (m), |phi| <= roll_max, |theta| <= pitch_max (rad):

    * T: M(z, theta, phi) is affine, so its least eigenvalue (concave) is least at one of the 8 vertices
      (a proof); scaled by diag(1, 1, 1, 1/l, 1/l, 1/l), l = 10 m, to compare kg with kg m2;
    * V: the radial derivative (x . grad V) / |x|^2 over an n^3 grid of the box (sampled), x = (z, phi, theta);
    * D: the least eigenvalue of its constant matrix (a proof), scaled alike.
    Returns the least values and ``ok``."""
    s = np.diag([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    least_t = min(float(np.linalg.eigvalsh(s @ six_dof_kinetic_matrix(c, z, t, f) @ s)[0])
                  for z in (-heave_max, heave_max) for t in (-pitch_max, pitch_max) for f in (-roll_max, roll_max))
    g = np.linspace(-1.0, 1.0, n)
    z, f, t = np.meshgrid(heave_max * g, roll_max * g, pitch_max * g, indexing="ij")
    keep = (z != 0) | (f != 0) | (t != 0)
    z, f, t = z[keep], f[keep], t[keep]
    h = 1e-7
    radial = (six_dof_potential(c, z * (1 + h), t * (1 + h), f * (1 + h))
              - six_dof_potential(c, z * (1 - h), t * (1 - h), f * (1 - h))) / (2 * h)
    least_v = float(np.min(radial / (z * z + f * f + t * t)))
    least_d = float(np.linalg.eigvalsh(s @ six_dof_dissipation_matrix(c) @ s)[0])
    return {"kinetic_least_eigenvalue": least_t, "potential_least_ratio": least_v,
            "dissipation_least_eigenvalue": least_d, "ok": least_t > 0 and least_v > 0 and least_d > 0}
