"""The report's own linear model of the balloon system, assembled from its matrices (report ch. IV,
Appendices H to M): the second monolithic reference, beside the Lagrangian of :mod:`.reference`.

First approximation (4.2): per plane the generalized momenta P = B q' (4-1), P' = C q + D q'' (4-2), so
q' = beta P (4-3), beta = B^-1, P' = A q (4-4) with A = (I - D beta)^-1 C (4-5), and q'' = alpha q (4-6),
alpha = beta A (4-7). Coordinates: q1 = (x, psi1, psi2, psi3) (the x-z plane; psi is the report's
rotation about x2', our pitch), q2 = (y, theta1, theta2, theta3) (y-z; theta about X1, our roll),
q3 = (z, phi1) (bounce and the locked spin phi1 = phi2 = phi3 of 4.2(c)).

Appendix H as printed (with the squares the transcription drops restored, see :data:`TYPOS`):

    B1 = [[S0, -r1 S1, -r2 S2, -m3 r3], [-r1 S1, I01 + r1^2 S1, r1 r2 S2, m3 r1 r3],
          [-r2 S2, r1 r2 S2, r2^2 S2, m3 r2 r3], [-m3 r3, m3 r1 r3, m3 r2 r3, m3 r3^2]]
    B2 = B1 with the signs of its first row and column (but B2[0,0]) reversed
    B3 = diag(S0, sum_{i=0}^{3} I_i3)
    C1 = C2 = diag(0, w d - S1 g r1, -S2 g r2, -m3 g r3),   C3 = diag(-K0, 0)
    D3 = diag(-(K rho_a + rho_H) V_H, 0)

with S_k = sum_{i=k}^{3} m_i. D1 and D2 are not printed; the inertia drag force (3-14) puts the same
-(K rho_a + rho_H) V_H in their (1, 1) entry, which is what Appendix J's a12^1, a13^1 carry (the factor
(K rho_a + rho_H) V_H in their numerators).

Second approximation (4.3): P' = gamma q + delta P + F (4-8), q' = beta P (4-9). The reactions of
(3-14)-(3-19), linear at rest, are P' = C q + D q'' - E q' + F: D gains -C6 on theta1, psi1, phi1 (the
inertia drag torque (3-19), low Re: (2-24) + (2-25)), E holds C_x = C_y = C_z (the translational drag; its
linear part at rest is Stokes's 6 pi mu_a r0, the Re -> 0 limit of (2-18): the report leaves C_x open) and
C5 on theta1, psi1, phi1 (the viscous drag torque (3-17)). With q'' = beta P':
gamma = (I - D beta)^-1 C, delta = -(I - D beta)^-1 E beta, which are Appendix L's closed forms (e.g.
delta22^3 = -C5 / sum I_i3 + C5 C6 / ((sum I_i3 + C6) sum I_i3) = -C5 / (sum I_i3 + C6): checked in
:func:`printed_checks`). The wind terms F (Appendix M) do not enter the modes.

``held``: the balloon centre held (the triple-pendulum check, not a case of the report): the x, y, z rows
and columns dropped, I01 = I03 = 0, w d = 0.
"""

from __future__ import annotations

import numpy as np

from .reference import BalloonParams, _classify, balloon_terms

#: Entries of the report's appendices that differ from what the derivation gives, or that our transcription
#: garbles (the copy is an OCR transcription): entry -> what we use and why.
TYPOS = {
    "B1[3,3], B2[3,3] (Appendix H)": "printed r2 sum_{i=2}^3 m_i; the kinetic energy (E-3) and the momentum P_psi2 "
                                     "(F-8) give r2^2 sum_{i=2}^3 m_i (the square is lost)",
    "B2[2,2] (Appendix H)": "printed I01 + r1 sum_{i=1}^3 m_i; B1[2,2] and (F-4) give I01 + r1^2 sum_{i=1}^3 m_i",
    "D1, D2 (Appendix H)": "not printed; the inertia drag force (3-14) and the numerators of a12^1, a13^1 "
                           "(Appendix J) give D1[1,1] = D2[1,1] = -(K rho_a + rho_H) V_H",
    "a33^1 (Appendix J)": "printed -sum_{i=2}^3 m_i gamma_i: g r2 read as gamma (= C1[3,3], as (4-5) gives)",
}

PLANES = {"pendulation x-z": ("x", "pitch1", "pitch2", "pitch3"), "pendulation y-z": ("y", "roll1", "roll2", "roll3")}


def _sums(p: BalloonParams) -> tuple[float, float, float, float]:
    m1, m2, m3 = p.masses
    return p.m0 + m1 + m2 + m3, m1 + m2 + m3, m2 + m3, m3


def b_plane(p: BalloonParams, plane: str, i01: float) -> np.ndarray:
    """B1 (x-z, ``plane`` = "x-z") or B2 (y-z) of Appendix H (kg, kg m, kg m2)."""
    s0, s1, s2, _s3 = _sums(p)
    r1, r2, r3 = p.cables
    m3 = p.masses[2]
    sign = -1.0 if plane == "x-z" else 1.0
    return np.array([[s0, sign * r1 * s1, sign * r2 * s2, sign * m3 * r3],
                     [sign * r1 * s1, i01 + r1 * r1 * s1, r1 * r2 * s2, m3 * r1 * r3],
                     [sign * r2 * s2, r1 * r2 * s2, r2 * r2 * s2, m3 * r2 * r3],
                     [sign * m3 * r3, m3 * r1 * r3, m3 * r2 * r3, m3 * r3 * r3]])


def c_plane(p: BalloonParams, wd: float) -> np.ndarray:
    """C1 = C2 of Appendix H (N m per rad on the angles)."""
    _s0, s1, s2, _s3 = _sums(p)
    r1, r2, r3 = p.cables
    return np.diag([0.0, wd - s1 * p.g * r1, -s2 * p.g * r2, -p.masses[2] * p.g * r3])


def matrices(p: BalloonParams | None = None, second: bool = False, held: bool = False) -> dict[str, dict]:
    """B, C, D, E of every block ("pendulation x-z", "pendulation y-z", "bounce", "spin"), in the report's
    coordinates; ``second``: the second approximation; ``held``: see the module docstring."""
    p = p or BalloonParams.default()
    d = p.derived
    b = balloon_terms(p, second, held)
    added = d["added_mass"]  # (K rho_a + rho_H) V_H, (2-16, 2-17), (3-14)
    c6 = d["spin_added_inertia"] if second and not held else 0.0  # (3-19)
    c5 = b["viscous"]  # (3-17)
    cx = d["stokes"] if second else 0.0  # C_x = C_y = C_z
    out = {}
    for block, plane in (("pendulation x-z", "x-z"), ("pendulation y-z", "y-z")):
        bb = b_plane(p, plane, b["I01"] - c6)  # B holds the shell's I01; C6 goes into D (3-19)
        cc = c_plane(p, b["wd"])
        dd = np.diag([-added, -c6, 0.0, 0.0])
        ee = np.diag([cx, c5, 0.0, 0.0])
        if held:
            bb, cc, dd, ee = (a[1:, 1:] for a in (bb, cc, dd, ee))
        out[block] = {"B": bb, "C": cc, "D": dd, "E": ee}
    s0 = _sums(p)[0]
    spin = (b["I03"] - c6) + sum(p.spin)  # sum_{i=0}^3 I_i3 (B3), the locked spin phi1 = phi2 = phi3
    if not held:
        out["bounce"] = {"B": np.array([[s0]]), "C": np.array([[-d["K0"]]]), "D": np.array([[-added]]),
                         "E": np.array([[cx]])}
    out["spin"] = {"B": np.array([[spin]]), "C": np.array([[0.0]]), "D": np.array([[-c6]]), "E": np.array([[c5]])}
    return out


def state_matrices(block: dict) -> dict[str, np.ndarray]:
    """beta (4-3), A (4-5), alpha (4-7) and gamma, delta (4-8) of one block."""
    beta = np.linalg.inv(block["B"])
    n = beta.shape[0]
    lhs = np.eye(n) - block["D"] @ beta
    a = np.linalg.solve(lhs, block["C"])
    return {"beta": beta, "A": a, "alpha": beta @ a, "gamma": a,
            "delta": -np.linalg.solve(lhs, block["E"] @ beta)}


def eigenvalues(block: dict) -> np.ndarray:
    """Eigenvalues (1/s) of (4-8, 4-9): d/dt (q, P) = [[0, beta], [gamma, delta]] (q, P) (with delta = 0 and
    gamma = A: (4-3, 4-4) of the first approximation)."""
    s = state_matrices(block)
    n = s["beta"].shape[0]
    full = np.block([[np.zeros((n, n)), s["beta"]], [s["gamma"], s["delta"]]])
    lam = np.linalg.eigvals(full)
    return lam[np.argsort(np.abs(lam))]


def modes(held: bool = False, second: bool = False, p: BalloonParams | None = None) -> list[dict]:
    """Modes of the report's matrices, labelled as :func:`.reference.modes` labels them."""
    out = []
    for block, mats in matrices(p, second, held).items():
        out += _classify(eigenvalues(mats), block, held)
    return sorted(out, key=lambda m: m["frequency_hz"])


def printed_checks(p: BalloonParams | None = None) -> list[tuple[str, float, float]]:
    """(entry, printed closed form, the assembled matrices' value) for entries the transcription prints
    legibly (a12^1 printed with a factor r2 in numerator and denominator, cancelled here): Appendix I's
    beta11^1, beta21^1, beta44^1, beta11^3, beta22^3, Appendix J's a11^3, a12^1, a22^1, Appendix L's
    gamma11^3, delta11^3, delta22^3 (second approximation)."""
    p = p or BalloonParams.default()
    d = p.derived
    m0, (m1, m2, m3), (r1, _r2, r3) = p.m0, p.masses, p.cables
    first = matrices(p)
    x1 = state_matrices(first["pendulation x-z"])
    i01 = balloon_terms(p)["I01"]
    ma, k0 = d["added_mass"], d["K0"]
    s0, s1, _s2, _s3 = _sums(p)
    det = m0 * i01 + m1 * i01 + m0 * m1 * r1 * r1
    wd = balloon_terms(p)["wd"]
    spin = first["spin"]["B"][0, 0]
    b3 = state_matrices(first["bounce"])
    second = matrices(p, second=True)
    sb, ss = state_matrices(second["bounce"]), state_matrices(second["spin"])
    c5, c6, cz = balloon_terms(p, True)["viscous"], d["spin_added_inertia"], d["stokes"]
    ispin = second["spin"]["B"][0, 0]
    return [
        ("beta11^1", (i01 + m1 * r1 * r1) / det, x1["beta"][0, 0]),
        ("beta21^1", r1 / i01 - m0 * r1 * (i01 + m1 * r1 * r1) / (i01 * det), x1["beta"][1, 0]),
        ("beta44^1", 1.0 / (m3 * r3 * r3) + 1.0 / (m2 * r3 * r3), x1["beta"][3, 3]),
        ("beta11^3", 1.0 / s0, b3["beta"][0, 0]),
        ("beta22^3", 1.0 / spin, 1.0 / first["spin"]["B"][0, 0]),
        ("a11^3", ma * k0 / (s0 + ma) - k0, b3["A"][0, 0]),
        ("a12^1", ma * m1 * r1 * (s1 * p.g * r1 - wd) / (det + ma * (i01 + m1 * r1 * r1)), x1["A"][0, 1]),
        ("a22^1", wd - s1 * p.g * r1, x1["A"][1, 1]),
        ("gamma11^3", ma * k0 / (s0 + ma) - k0, sb["gamma"][0, 0]),
        ("delta11^3", ma * cz / (s0 * (s0 + ma)) - cz / s0, sb["delta"][0, 0]),
        ("delta22^3", -c5 / ispin + c5 * c6 / ((ispin + c6) * ispin), ss["delta"][0, 0]),
    ]
