"""The ship's equations of motion derived with sympy from the energy functions (Nayfeh, Mook & Marshall,
section IV): Lagrange's equations in quasi-coordinates, eq. (6),

    d/dt {dT/dPi} + [Gamma] {dT/dPi} - [beta]^T {dT/dq - dV/dq} + {dD/dPi} = {Q} = 0,

with q = (x, y, z, phi, theta, psi) (1), Pi = (u, v, w, p, q, r) (3), q' = [beta] Pi (5b) and [Gamma] of (6).
d/dt of a function of (q, Pi) is taken by the chain rule; the rates of the coordinates stay symbols
(``phid``, ``thd``, ``zd``, ...), as the paper writes them (phi', theta', z'), and the unit supplies them
from (5b). The trigonometric functions of [beta] are expanded for small arguments and every equation is
truncated at a total degree (every coordinate, rate and acceleration counts one):

* :func:`roll_pitch_cubic`: T, V, D of (33a-c), evaluated at r = r' = 0 (u = v = w = 0), degree 3: (34a, b);
* :func:`six_dof_quadratic`: T, V, D of (35a-c), degree 2: (36a-f).

:func:`printed_34` and :func:`printed_36` transcribe the printed equations (each term with its sign as
printed, the extraction's lost dots restored where the degree or the units fix them); :func:`differences`
lists term by term what the derivation and the print disagree on (docs/models/ship.md, tests/test_ship_derivation.py).
sympy is imported only inside the functions (cached).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

COORDS = ("x", "y", "z", "phi", "th", "psi")          # q of (1): m, m, m, rad, rad, rad
RATES = ("u", "v", "w", "p", "q", "r")                 # Pi of (3): m/s x3, rad/s x3
COORD_DOTS = tuple(c + "d" for c in COORDS)            # q'
RATE_DOTS = tuple(r + "d" for r in RATES)              # Pi'


@dataclass(frozen=True)
class Equations:
    """Derived (or printed) equations ``residual[i] = 0``, ``residual = LHS - RHS`` of eq. i: polynomials of a
    sympy ring (fast exact arithmetic) in the kinematic symbols ``sym`` and the coefficient symbols ``coef``
    (name -> ring generator)."""

    residual: tuple
    sym: dict
    coef: dict

    def expressions(self) -> list:
        """The residuals as sympy expressions."""
        return [e.as_expr() for e in self.residual]


def context(coefficients: list[str]) -> tuple[dict, dict]:
    """A polynomial ring over QQ in the kinematic variables (q, Pi, q', Pi') and ``coefficients``; returns the
    generators by name: (kinematic, coefficients)."""
    from sympy import QQ
    from sympy.polys.rings import ring

    kin = COORDS + RATES + COORD_DOTS + RATE_DOTS
    _, *gens = ring(",".join(kin + tuple(coefficients)), QQ)
    named = dict(zip(kin + tuple(coefficients), gens))
    return {n: named[n] for n in kin}, {n: named[n] for n in coefficients}


N_KINEMATIC = len(COORDS + RATES + COORD_DOTS + RATE_DOTS)


def truncate(expr, degree: int):
    """The terms of ``expr`` of total degree <= ``degree`` in the kinematic variables."""
    return expr.ring.from_dict({mon: c for mon, c in expr.terms() if sum(mon[:N_KINEMATIC]) <= degree})


def _series(degree: int):
    """sin, cos, tan, sec as their Maclaurin polynomials to ``degree`` <= 5 (small arguments, as the paper
    expands them)."""
    from sympy import QQ

    coeffs = {"sin": (0, 1, 0, QQ(-1, 6), 0, QQ(1, 120)), "cos": (1, 0, QQ(-1, 2), 0, QQ(1, 24), 0),
              "tan": (0, 1, 0, QQ(1, 3), 0, QQ(2, 15)), "sec": (1, 0, QQ(1, 2), 0, QQ(5, 24), 0)}
    return [lambda x, c=c: sum(c[k] * x ** k for k in range(degree + 1)) for c in coeffs.values()]


def beta(sym: dict, degree: int) -> list[list]:
    """[beta] of (5b) (rows q', columns Pi) with the trigonometric functions expanded, entries truncated at
    ``degree`` - 1 (they multiply terms of degree >= 1)."""
    sin, cos, tan, sec = _series(degree)
    f, t, s = sym["phi"], sym["th"], sym["psi"]
    cf, sf, ct, st, cs, ss = cos(f), sin(f), cos(t), sin(t), cos(s), sin(s)
    rot = [[cs * ct, -ss * cf + cs * st * sf, ss * sf + cs * st * cf],
           [ss * ct, cs * cf + ss * st * sf, -cs * sf + ss * st * cf],
           [-st, ct * sf, ct * cf]]
    ang = [[1 + 0 * f, tan(t) * sf, tan(t) * cf], [0 * f, cf, -sf], [0 * f, sf * sec(t), cf * sec(t)]]
    zero = 0 * f
    b = [[zero] * 6 for _ in range(6)]
    for i in range(3):
        for j in range(3):
            b[i][j] = truncate(rot[i][j], degree - 1)
            b[3 + i][3 + j] = truncate(ang[i][j], degree - 1)
    return b


def gamma(sym: dict) -> list[list]:
    """[Gamma] of (6)."""
    u, v, w, p, q, r = (sym[n] for n in RATES)
    o = 0 * u
    return [[o, -r, q, o, o, o], [r, o, -p, o, o, o], [-q, p, o, o, o, o],
            [o, -w, v, o, -r, q], [w, o, -u, r, o, -p], [-v, u, o, -q, p, o]]


def lagrange_quasi(T, V, D, sym: dict, degree: int, rows=range(6), zero: tuple[str, ...] = ()) -> list:
    """The left-hand sides of (6) (Q = 0) for T(q, Pi), V(q), D(q, Pi): the ``rows`` (0..5: u..r), with the
    variables ``zero`` set to 0 (after the differentiation), truncated at ``degree``."""
    q = [sym[n] for n in COORDS]
    pi = [sym[n] for n in RATES]
    qd = [sym[n] for n in COORD_DOTS]
    pid = [sym[n] for n in RATE_DOTS]
    dT = [T.diff(x) for x in pi]
    dq = [T.diff(x) - V.diff(x) for x in q]
    g, b = gamma(sym), beta(sym, degree)
    zeros = [sym[n] for n in zero]
    out = []
    for i in rows:
        ddt = sum(dT[i].diff(a) * ad for a, ad in zip(q + pi, qd + pid))
        e = ddt + sum(g[i][j] * dT[j] for j in range(6)) - sum(b[j][i] * dq[j] for j in range(6)) + D.diff(pi[i])
        e = truncate(e, degree)
        for x in zeros:
            e = e.subs(x, 0)
        out.append(e)
    return out


# ---------------------------------------------------------------------------------------------- (33)-(34)
COEFFICIENTS_33 = (["Ixx", "Iyy", "Izz", "Ixz"] + [f"I{k}" for k in range(1, 21)] + [f"V{k}" for k in range(1, 8)]
                   + [f"D{k}" for k in range(1, 10)])


def energy_33(sym: dict, c: dict):
    """T, V, D of (33a-c); the r^2 term's phi^2 coefficient is I16 (the print's second I18: a typo)."""
    f, t = sym["phi"], sym["th"]
    p, q, r = sym["p"], sym["q"], sym["r"]
    T = ((c["Ixx"] + c["I1"] + c["I2"] * t + c["I11"] * t ** 2 + c["I12"] * f ** 2) * p ** 2 / 2
         + (c["Iyy"] + c["I3"] + c["I4"] * t + c["I13"] * t ** 2 + c["I14"] * f ** 2) * q ** 2 / 2
         + (c["Izz"] + c["I5"] + c["I6"] * t + c["I15"] * t ** 2 + c["I16"] * f ** 2) * r ** 2 / 2
         + (c["I7"] + c["I17"] * t) * f * p * q
         - (c["Ixz"] + c["I8"] + c["I9"] * t + c["I18"] * t ** 2 + c["I19"] * f ** 2) * p * r
         + (c["I10"] + c["I20"] * t) * f * q * r)                                                    # (33a)
    V = ((c["V1"] + c["V2"] * t + c["V5"] * t ** 2 + c["V6"] * f ** 2) * f ** 2 / 2
         + (c["V3"] + c["V4"] * t + c["V7"] * t ** 2) * t ** 2 / 2)                                   # (33b)
    D = ((c["D1"] + c["D3"] * t ** 2 + c["D4"] * f ** 2) * p ** 2 / 2
         + (c["D2"] + c["D5"] * t ** 2 + c["D6"] * f ** 2) * q ** 2 / 2
         + (c["D7"] * p ** 4 + c["D8"] * q ** 4) / 4 + c["D9"] * p ** 2 * q ** 2 / 2)                # (33c)
    return T, V, D


@functools.cache
def roll_pitch_cubic() -> Equations:
    """(33a-c) -> (6) at u = v = w = r = r' = 0, degree 3: the roll and pitch equations (34a, b) as
    residuals LHS - RHS (linear in the accelerations p', q')."""
    sym, c = context(COEFFICIENTS_33)
    T, V, D = energy_33(sym, c)
    lhs = lagrange_quasi(T, V, D, sym, 3, rows=(3, 4), zero=("u", "v", "w", "r", "ud", "vd", "wd", "rd"))
    return Equations(tuple(lhs), sym, c)


def printed_34(e: Equations) -> tuple:
    """(34a, b) as printed, LHS - RHS. Dots the extraction lost or misplaced are read as the degree and the
    units fix them: (34b) "- I7 phi p" is - I7 phi p' (a moment of degree 2 with an inertia coefficient
    must carry an acceleration); "(I9 + I11) theta p'^2", "I13 theta q'^2", "(I10 + I17) phi p' q" are read
    with the rates p, q ((6) is linear in the accelerations). Kept as printed: "- I17 phi' theta' p" of
    (34b) (the derivation gives - I17 phi theta' p), and the signs."""
    s, I = e.sym, e.coef  # noqa: E741
    f, t, fd, td = s["phi"], s["th"], s["phid"], s["thd"]
    p, q, pd, qd = s["p"], s["q"], s["pd"], s["qd"]
    a = (I["Ixx"] * pd - I["Ixz"] * p * q
         - (-I["V1"] * f - I["D1"] * p - I["I1"] * pd - I["V2"] * f * t - I["I7"] * f * qd
            - I["I2"] * t * pd - I["I7"] * fd * q - I["I2"] * td * p + (I["I7"] + I["I8"]) * p * q
            - I["V5"] * f * t ** 2 - 2 * I["V6"] * f ** 3
            - I["D3"] * t ** 2 * p - I["D4"] * f ** 2 * p - I["D7"] * p ** 3 - I["D9"] * p * q ** 2
            - 2 * I["I11"] * t * td * p - I["I11"] * t ** 2 * pd
            - 2 * I["I12"] * f * fd * p - I["I12"] * f ** 2 * pd - I["I17"] * t * fd * q - I["I17"] * t * f * qd
            - I["I17"] * f * td * q
            + I["I12"] * f * p ** 2 + (I["I17"] - I["I9"]) * t * p * q + (I["I14"] - I["I10"]) * f * q ** 2))  # (34a)
    b = (I["Iyy"] * qd + I["Ixz"] * p ** 2
         - (-I["V3"] * t - I["D2"] * q - I["I3"] * qd - I["V2"] * f ** 2 / 2
            - I["I7"] * f * pd - 3 * I["V4"] * t ** 2 / 2 - I["I4"] * t * qd - I["I7"] * fd * p
            + (I["I2"] / 2 - I["I8"]) * p ** 2
            - I["I4"] * td * q + I["I4"] * q ** 2 / 2 - (I["V1"] + I["V5"] - I["V3"] / 2) * t * f ** 2
            - 2 * I["V7"] * t ** 3 - I["D5"] * t ** 2 * q - I["D6"] * f ** 2 * q - I["D8"] * q ** 3
            - I["D9"] * q * p ** 2 - 2 * I["I13"] * t * td * q
            - I["I13"] * t ** 2 * qd - 2 * I["I14"] * f * fd * q - I["I14"] * f ** 2 * qd
            - I["I17"] * t * f * pd - I["I17"] * t * fd * p
            - I["I17"] * fd * td * p + (I["I9"] + I["I11"]) * t * p ** 2 + I["I13"] * t * q ** 2
            + (I["I10"] + I["I17"]) * f * p * q))                                                     # (34b)
    return a, b


def differences(derived, printed) -> dict[str, tuple[str, str]]:
    """Kinematic monomial -> (derived coefficient, printed coefficient), both of LHS - RHS, where they differ."""
    names = COORDS + RATES + COORD_DOTS + RATE_DOTS

    def split(poly) -> dict:
        out: dict = {}
        for mon, c in poly.terms():
            key = mon[:N_KINEMATIC]
            out[key] = out.get(key, 0) + poly.ring.from_dict({(0,) * N_KINEMATIC + mon[N_KINEMATIC:]: c})
        return out

    d, p = split(derived), split(printed)
    out = {}
    for mon in set(d) | set(p):
        cd, cp = d.get(mon, 0), p.get(mon, 0)
        if cd != cp:
            key = "*".join(f"{v}^{k}" if k > 1 else v for v, k in zip(names, mon) if k) or "1"
            out[key] = (str(cd.as_expr() if cd else 0), str(cp.as_expr() if cp else 0))
    return out


# ---------------------------------------------------------------------------------------------- (35)-(36)
COEFFICIENTS_35 = (["m", "Ixx", "Iyy", "Izz", "Ixz"] + [f"m{k}" for k in range(1, 46)]
                   + [f"V{k}" for k in range(1, 11)] + [f"D{k}" for k in range(1, 13)])


def energy_35(sym: dict, c: dict):
    """T, V, D of (35a-c) (z: the heave coordinate z-bar of (1))."""
    z, f, t = sym["z"], sym["phi"], sym["th"]
    u, v, w, p, q, r = (sym[n] for n in RATES)
    m = c["m"]

    def lin(a: str, b: str, d: str):
        return c[a] + c[b] * z + c[d] * t

    T = ((m + lin("m1", "m2", "m3")) * u ** 2 + (m + lin("m4", "m5", "m6")) * v ** 2
         + (m + lin("m7", "m8", "m9")) * w ** 2 + (c["Ixx"] + lin("m10", "m11", "m12")) * p ** 2
         + (c["Iyy"] + lin("m13", "m14", "m15")) * q ** 2 + (c["Izz"] + lin("m16", "m17", "m18")) * r ** 2) / 2 \
        + c["m19"] * f * u * v + lin("m20", "m21", "m22") * u * w + c["m23"] * f * u * p \
        + lin("m24", "m25", "m26") * u * q + c["m27"] * f * u * r + c["m28"] * f * v * w \
        + lin("m29", "m30", "m31") * v * p + c["m32"] * f * v * q + lin("m33", "m34", "m35") * v * r \
        + c["m36"] * f * w * p + lin("m37", "m38", "m39") * w * q + c["m40"] * f * w * r + c["m41"] * f * p * q \
        + (-c["Ixz"] + lin("m42", "m43", "m44")) * p * r + c["m45"] * f * q * r                       # (35a)
    V = ((c["V1"] + c["V2"] * z + c["V3"] * t) * z ** 2 + (c["V4"] + c["V5"] * z + c["V6"] * t) * f ** 2
         + (c["V7"] + c["V8"] * z + c["V9"] * t) * t ** 2) / 2 + c["V10"] * t * z                      # (35b)
    D = (c["D1"] * u ** 2 + c["D2"] * v ** 2 + c["D3"] * w ** 2 + c["D4"] * p ** 2 + c["D5"] * q ** 2
         + c["D6"] * r ** 2) / 2 + c["D7"] * u * w + c["D8"] * u * q + c["D9"] * v * p + c["D10"] * v * r \
        + c["D11"] * w * q + c["D12"] * p * r                                                         # (35c)
    return T, V, D


@functools.cache
def six_dof_quadratic() -> Equations:
    """(35a-c) -> (6), degree 2: the six equations (36a-f) (surge, sway, heave, roll, pitch, yaw) as residuals
    LHS - RHS, linear in the accelerations Pi'."""
    sym, c = context(COEFFICIENTS_35)
    T, V, D = energy_35(sym, c)
    return Equations(tuple(lagrange_quasi(T, V, D, sym, 2)), sym, c)


LOCAL = {"v": "v_"}  # kinematic names in the unit's code (its parameter namespace is ``c``)


def _code(poly) -> str:
    """Python source of a ring polynomial: products of locals and ``c.<coefficient>``, no powers."""
    from fractions import Fraction

    names = [str(g) for g in poly.ring.gens]
    terms = []
    for mon, coef in sorted(poly.terms(), key=lambda t: (sum(t[0][:N_KINEMATIC]), t[0]), reverse=False):
        factors = []
        for name, k in zip(names, mon):
            ident = LOCAL.get(name, name) if names.index(name) < N_KINEMATIC else f"c.{name}"
            factors += [ident] * k
        fr = Fraction(int(coef.numerator), int(coef.denominator))
        body = " * ".join(factors) or "1.0"
        if fr == 1:
            terms.append(f"+ {body}")
        elif fr == -1:
            terms.append(f"- {body}")
        else:
            mag = abs(fr)
            num = f"{mag.numerator}.0" if mag.denominator == 1 else f"({mag.numerator}.0 / {mag.denominator}.0)"
            terms.append(f"{'-' if fr < 0 else '+'} {num} * {body}")
    if not terms:
        return "0.0"
    src = " ".join(terms)
    return src[2:] if src.startswith("+ ") else "-" + src[2:]


def _wrap(name: str, src: str, indent: str = " " * 8, width: int = 116) -> list[str]:
    """``name = src`` as source lines of at most ``width`` characters (parenthesized continuation)."""
    first = f"{indent}{name} = {src}"
    if len(first) <= width:
        return [first]
    import re

    lines, line = [], f"{indent}{name} = ("
    for k, term in enumerate(re.split(r" (?=[+-] )", src)):
        if k and len(line) + 1 + len(term) > width - 1:
            lines.append(line)
            line = indent + "    " + term
        else:
            line += (" " if k else "") + term
    lines.append(line + ")")
    return lines


def unit_code_36() -> list[str]:
    """The source lines of ShipSixDof.residual between its markers: ``aIJ``, the coefficient of Pi'_J in
    equation I of (36a-f), and ``bI``, the rest, of the derived equations (LHS - RHS = a Pi' + b)."""
    e = six_dof_quadratic()
    pid = [e.sym[n] for n in RATE_DOTS]
    lines = []
    for i, res in enumerate(e.residual):
        rest = res
        for j, x in enumerate(pid):
            coef = res.diff(x)
            rest = rest - coef * x
            lines += _wrap(f"a{i}{j}", _code(coef))
        lines += _wrap(f"b{i}", _code(rest))
    return lines


BEGIN_36 = "        # --- generated by cosim.systems.ship.derivation.unit_code_36: do not edit ---"
END_36 = "        # --- end generated ---"


def generated_block(path) -> list[str]:
    """The lines between the markers of the ShipSixDof source at ``path``."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    return lines[lines.index(BEGIN_36) + 1:lines.index(END_36)]


def write_unit_36(path) -> None:
    """Rewrite the generated block of models/ship/ship_six_dof.py (``python -c 'from cosim.systems.ship import
    derivation; derivation.write_unit_36("models/ship/ship_six_dof.py")'``)."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    i, j = lines.index(BEGIN_36), lines.index(END_36)
    lines[i + 1:j] = unit_code_36()
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def printed_36(e: Equations) -> dict[str, object]:
    """(36a-f) as printed, LHS - RHS (keys "a".."f"). The extraction repeats or drops dots of each product
    pair ("- m19 phi' v' - m19 phi' v"): every pair is read as the derivative of a product, c (x y' + x' y),
    which is what d/dt in (6) gives and what the pairs' other members show; "V12" of (36b, c) is read V1 z
    (the subscript and the z merged) and (36c)'s "V10" on the left V10 theta. Kept as printed: the subscripts
    and signs ((36c) "m30 w'" pair, "(1/2) m2 v^2", (36d) q r and (36e) p r without Izz, (36f) "D12 p'"),
    and the terms the print lacks ((36c) m28 phi' v, m36, m38, m39 theta q'; (36d) m36 phi' w, m41, m43,
    m44 theta r')."""
    s, c = e.sym, e.coef
    z, f, t, zd, fd, td = (s[n] for n in ("z", "phi", "th", "zd", "phid", "thd"))
    u, v, w, p, q, r = (s[n] for n in RATES)
    ud, vd, wd, pd, qd, rd = (s[n] for n in RATE_DOTS)
    m = c["m"]

    def pair(k: int, x, xd, y, yd):
        return c[f"m{k}"] * (x * yd + xd * y)

    a_lhs = (m + c["m1"]) * ud + c["m20"] * wd + c["m24"] * qd + c["D1"] * u + c["D7"] * w + c["D8"] * q
    a_rhs = (c["V10"] * t ** 2 + c["V1"] * z * t - pair(2, z, zd, u, ud) - pair(3, t, td, u, ud)
             - pair(19, f, fd, v, vd) - pair(21, z, zd, w, wd) - pair(22, t, td, w, wd) - pair(23, f, fd, p, pd)
             - pair(25, z, zd, q, qd) - pair(26, t, td, q, qd) - pair(27, f, fd, r, rd) + (m + c["m4"]) * v * r
             + c["m29"] * p * r - (m + c["m7"]) * w * q - c["m20"] * u * q - c["m37"] * q ** 2
             + c["m33"] * r ** 2)                                                                        # (36a)
    b_lhs = (m + c["m4"]) * vd + c["m29"] * pd + c["m33"] * rd + c["D2"] * v + c["D9"] * p + c["D10"] * r
    b_rhs = (-c["V1"] * z * f - c["V10"] * f * t - pair(5, z, zd, v, vd) - pair(6, t, td, v, vd)
             - pair(19, f, fd, u, ud) - pair(28, f, fd, w, wd) - pair(30, z, zd, p, pd) - pair(31, t, td, p, pd)
             - pair(32, f, fd, q, qd) - pair(34, z, zd, r, rd) - pair(35, t, td, r, rd) - (m + c["m1"]) * u * r
             - c["m20"] * w * r - c["m24"] * q * r + (m + c["m7"]) * w * p + c["m20"] * u * p
             + c["m37"] * p * q)                                                                         # (36b)
    f_lhs = ((c["Izz"] + c["m16"]) * rd + c["m33"] * vd + (c["m42"] - c["Ixz"]) * pd + c["D6"] * r + c["D10"] * v
             + c["D12"] * pd)
    f_rhs = (c["V10"] * z * f - (c["V4"] - c["V7"]) * f * t - pair(17, z, zd, r, rd) - pair(18, t, td, r, rd)
             - pair(27, f, fd, u, ud) - pair(34, z, zd, v, vd) - pair(35, t, td, v, vd) - pair(40, f, fd, w, wd)
             - pair(43, z, zd, p, pd) - pair(44, t, td, p, pd) - pair(45, f, fd, q, qd) + c["m20"] * v * w
             + (c["m24"] + c["m29"]) * v * q - (c["m24"] + c["m29"]) * u * p - c["m33"] * u * r
             - c["m37"] * w * p + (c["m42"] - c["Ixz"]) * q * r + (c["m10"] - c["m13"] + c["Ixx"] - c["Iyy"]) * p * q
             + (c["m1"] - c["m4"]) * u * v)                                                              # (36f)
    c_lhs = ((m + c["m7"]) * wd + c["m20"] * ud + c["m37"] * qd + c["D3"] * w + c["D7"] * u + c["D11"] * q
             + c["V1"] * z + c["V10"] * t)
    c_rhs = (-3 * c["V2"] * z ** 2 / 2 - c["V5"] * f ** 2 / 2 - c["V8"] * t ** 2 / 2 - c["V3"] * z * t
             - pair(8, z, zd, w, wd) - pair(30, t, td, w, wd) - pair(21, z, zd, u, ud) - pair(22, t, td, u, ud)
             - c["m28"] * f * vd - c["m39"] * td * q - pair(40, f, fd, r, rd) + (m + c["m1"] + c["m25"]) * u * q
             - (m + c["m4"] - c["m30"]) * v * p - (c["m33"] - c["m43"]) * p * r + c["m21"] * u * w
             + (c["m20"] + c["m38"]) * w * q + c["m34"] * v * r + c["m2"] * u ** 2 / 2 + c["m2"] * v ** 2 / 2
             + c["m8"] * w ** 2 / 2 + (c["m11"] / 2 - c["m29"]) * p ** 2 + (c["m14"] / 2 + c["m24"]) * q ** 2
             + c["m17"] * r ** 2 / 2)                                                                    # (36c)
    d_lhs = ((c["Ixx"] + c["m10"]) * pd + c["m29"] * vd + (c["m42"] - c["Ixz"]) * rd + c["D4"] * p + c["D9"] * v
             + c["D12"] * r + c["V4"] * f)
    d_rhs = (-c["V5"] * z * f - c["V6"] * f * t - pair(11, z, zd, p, pd) - pair(12, t, td, p, pd)
             - pair(23, f, fd, u, ud) - pair(30, z, zd, v, vd) - pair(31, t, td, v, vd) - c["m36"] * f * wd
             - c["m44"] * td * r + (c["m4"] - c["m7"] + c["m28"]) * v * w + (c["m29"] + c["m36"]) * w * p
             + (c["m33"] + c["m37"] + c["m40"]) * w * r + (c["m24"] + c["m27"]) * u * r
             + (c["m41"] - c["m42"] + c["Ixz"]) * p * q + (c["m19"] - c["m20"]) * u * v + c["m23"] * u * p
             + (c["m32"] - c["m33"] - c["m37"]) * v * q + (c["m13"] - c["m16"] + c["m45"] + c["Iyy"]) * q * r)  # (36d)
    e_lhs = ((c["Iyy"] + c["m13"]) * qd + c["m24"] * ud + c["m37"] * wd + c["D5"] * q + c["D8"] * u + c["D11"] * w
             + c["V7"] * t + c["V10"] * z)
    e_rhs = (-c["V8"] * z * t - c["V3"] * z ** 2 / 2 - c["V6"] * f ** 2 / 2 - 3 * c["V9"] * t ** 2 / 2
             - pair(14, z, zd, q, qd) - pair(15, t, td, q, qd) - pair(25, z, zd, u, ud) - pair(26, t, td, u, ud)
             - pair(32, f, fd, v, vd) - pair(38, z, zd, w, wd) - pair(39, t, td, w, wd) - pair(41, f, fd, p, pd)
             - pair(45, f, fd, r, rd) - (c["m1"] - c["m7"] - c["m22"]) * u * w - (c["m24"] - c["m39"]) * w * q
             + (c["m26"] + c["m37"]) * u * q - (c["m10"] - c["m16"] - c["m44"] + c["Ixx"]) * p * r
             - (c["m29"] - c["m35"]) * v * r + (c["m31"] + c["m33"]) * v * p + (c["m3"] / 2 + c["m20"]) * u ** 2
             + c["m6"] * v ** 2 / 2 + (c["m9"] / 2 - c["m20"]) * w ** 2 + (c["m12"] / 2 + c["m42"] - c["Ixz"]) * p ** 2
             + c["m15"] * q ** 2 / 2 + (c["m18"] / 2 - c["m42"] + c["Ixz"]) * r ** 2)                   # (36e)
    return {"a": a_lhs - a_rhs, "b": b_lhs - b_rhs, "c": c_lhs - c_rhs, "d": d_lhs - d_rhs, "e": e_lhs - e_rhs,
            "f": f_lhs - f_rhs}
