"""First-order averaging of the nonlinear quarter car (Zhu & Liang), derived in code with sympy.

Paper: Q. Zhu, S. Liang, "Analysis of Dynamics of a 2 DOF Non-linear Vehicle Model with First-order
Averaging Method". Dimensionless form: tau = omega t, y_i = x_i / A (eqs. (7)-(13)), parameters (14)-(20),
equations (21)-(22), matrix form (23) with M = I:

    y'' + C y' + K y = f(y, tau)

Ansatz (24)-(25): y = u cos tau + v sin tau, y' = -u sin tau + v cos tau, with u, v slow. Then
(27)-(33) give exactly (M = I)

    u' = -(F + y) sin tau,   v' = (F + y) cos tau,    F = f - C y' - K y,

and first-order averaging over one forcing period (36)-(38) replaces the right-hand sides by their mean
over tau in [0, 2 pi]. The mean of a trigonometric polynomial is taken exactly: cos tau = (z + 1/z)/2,
sin tau = (z - 1/z)/(2 i), expand, keep the z^0 coefficient. The result is written, as in the paper, as

    u' = -1/2 (M - K) v + [Q1, Q2]     (42)      v' = 1/2 (M - K) u + [Q3, Q4]     (45)

(the paper labels (42) "M v'" and writes (M + K) in the second line of (48); both are typos, see
:func:`paper_typos`). Steady states (47)-(48): u' = v' = 0; stability: eigenvalues of the Jacobian (53) of
the averaged right-hand side (per unit of slow time tau; times omega gives 1/s).

Units: A in m, omega in rad/s, u, v dimensionless (amplitude of x_i = A sqrt(u_i^2 + v_i^2), m).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from scipy.optimize import fsolve

from cosim.systems.quarter_car.reference import QuarterCarParams, deflections

TAU = sp.Symbol("tau", real=True)
U1, U2, V1, V2 = sp.symbols("u1 u2 v1 v2", real=True)
UV = (U1, U2, V1, V2)
# dimensionless parameters of eqs. (14)-(20)
XI_SS, XI_SU, XI_TU = sp.symbols("xi_ss xi_su xi_tu", positive=True)              # (15), (16)
ETA_S1S0, ETA_S1U0, ETA_T1U0 = sp.symbols("eta_s1s0 eta_s1u0 eta_t1u0", positive=True)  # (17), (18)
ETA_S2S1, ETA_S3S2, ETA_S2U1, ETA_S3U2, ETA_T2U1, ETA_T3U2 = sp.symbols(
    "eta_s2s1 eta_s3s2 eta_s2u1 eta_s3u2 eta_t2u1 eta_t3u2", real=True)                # (18), (19)
D1, D2, D3, D4 = sp.symbols("delta1 delta2 delta3 delta4", real=True)               # (20)
PARAMS = (XI_SS, XI_SU, XI_TU, ETA_S1S0, ETA_S1U0, ETA_T1U0, ETA_S2S1, ETA_S3S2, ETA_S2U1, ETA_S3U2,
          ETA_T2U1, ETA_T3U2, D1, D2, D3, D4)


def _mean_over_period(expr: sp.Expr) -> sp.Expr:
    """(1 / 2 pi) * integral over tau in [0, 2 pi] of a polynomial in cos tau, sin tau (exact)."""
    z = sp.Symbol("z")
    e = expr.subs({sp.cos(TAU): (z + 1 / z) / 2, sp.sin(TAU): (z - 1 / z) / (2 * sp.I)})
    e = sp.expand(e * z ** 8)  # degree <= 4 in z^{+-1}: a polynomial in z after the shift
    return sp.expand(sp.simplify(sp.Poly(e, z).coeff_monomial(z ** 8)))


def dimensionless_rhs() -> tuple[sp.Matrix, sp.Matrix, sp.Matrix, sp.Matrix]:
    """C, K and f of eq. (23) and F = f - C y' - K y at the ansatz (24)-(25)."""
    C = sp.Matrix([[XI_SS, -XI_SS], [-XI_SU, XI_SU + XI_TU]])                         # (23)
    K = sp.Matrix([[ETA_S1S0, -ETA_S1S0], [-ETA_S1U0, ETA_S1U0 + ETA_T1U0]])           # (23)
    c, s = sp.cos(TAU), sp.sin(TAU)
    y = sp.Matrix([U1 * c + V1 * s, U2 * c + V2 * s])                                  # (24), (34)
    yd = sp.Matrix([-U1 * s + V1 * c, -U2 * s + V2 * c])                               # (25)
    es = y[0] - y[1] - D1
    et = y[1] - s - D3
    f = sp.Matrix([
        -ETA_S2S1 * es ** 2 - ETA_S3S2 * es ** 3 + D2,                                  # (21) right side
        ETA_S2U1 * es ** 2 + ETA_S3U2 * es ** 3 + ETA_T1U0 * s - ETA_T2U1 * et ** 2 - ETA_T3U2 * et ** 3
        + XI_TU * c + D4,                                                               # (22) right side
    ])
    F = f - C * yd - K * y
    return C, K, f, F + y


@functools.lru_cache(maxsize=1)
def averaged_equations() -> tuple[sp.Matrix, sp.Matrix]:
    """(rhs, Q): the averaged right-hand side [u1', u2', v1', v2'] (eqs. (36)-(38), (40)) and
    Q = [Q1..Q4] of eqs. (42)-(46): u' = -1/2 (M - K) v + Q[0:2], v' = 1/2 (M - K) u + Q[2:4]."""
    _C, K, _f, G = dimensionless_rhs()
    s, c = sp.sin(TAU), sp.cos(TAU)
    du = [-_mean_over_period(G[i] * s) for i in range(2)]       # (32), (36)
    dv = [_mean_over_period(G[i] * c) for i in range(2)]        # (33)
    rhs = sp.Matrix(du + dv)
    M = sp.eye(2)
    u, v = sp.Matrix([U1, U2]), sp.Matrix([V1, V2])
    q12 = sp.Matrix(du) + (M - K) * v / 2                       # (42)-(43)
    q34 = sp.Matrix(dv) - (M - K) * u / 2                       # (45)-(46)
    Q = sp.Matrix([sp.expand(x) for x in list(q12) + list(q34)])
    return rhs, Q


def paper_q() -> sp.Matrix:
    """Q1..Q4 exactly as printed in eqs. (43) and (46), in the paper's letters a..L (defined after (40))."""
    a, b, c, e, f, h, i, j, k, L = (ETA_S2S1, D1, ETA_S3S2, ETA_S2U1, ETA_S3U2, ETA_T1U0, ETA_T2U1, D3,
                                    ETA_T3U2, XI_TU)
    r = sp.Rational
    q1 = (-r(1, 2) * XI_SS * U1 + r(1, 2) * XI_SS * U2
          - r(1, 8) * (V2 - V1) * (3 * c * ((V2 - V1) ** 2 + (U2 - U1) ** 2) + 4 * b * (3 * c * b - 2 * a)))
    q2 = (r(1, 2) * XI_SU * U1 - r(1, 2) * (XI_SU + XI_TU) * U2
          + r(3, 8) * f * (V2 - V1) * ((V2 - V1) ** 2 + (U2 - U1) ** 2)
          + r(3, 8) * k * (V2 ** 2 + U2 ** 2) * (V2 - 1) - r(6, 8) * k * V2 ** 2
          + (r(9, 8) * k + r(3, 2) * k * j ** 2 + r(3, 2) * f * b ** 2 - e * b - i * j) * V2
          + (e * b - r(3, 2) * f * b ** 2) * V1 + (i * j - r(3, 8) * k - r(3, 2) * k * j ** 2 - r(1, 2) * h))
    q3 = (-r(1, 2) * XI_SS * V1 + r(1, 2) * XI_SS * V2
          + r(1, 8) * (U2 - U1) * (3 * c * ((V2 - V1) ** 2 + (U2 - U1) ** 2) - 8 * a * b + 12 * c * b ** 2))
    q4 = (r(1, 2) * XI_SU * V1 - r(1, 2) * (XI_SU + XI_TU) * V2 + r(3, 8) * f * (U1 - U2) ** 3
          + r(3, 8) * f * (V1 - V2) ** 2 * (U1 - U2) - r(3, 8) * k * U2 ** 3
          + (r(3, 4) * k * V2 - r(3, 8) * k * V2 ** 2 + e * b - r(3, 2) * f * b ** 2 + i * j
             - r(3, 2) * k * j ** 2 - r(3, 8) * k) * U2
          + (r(3, 2) * f * U1 * b ** 2 - e * b) * U1 + r(1, 2) * L)
    return sp.Matrix([q1, q2, q3, q4])


def paper_typos() -> list[str]:
    """Differences between the derived Q (eqs. (42)-(46) recomputed) and the printed (43), (46):
    one line per Q_i, 'derived - printed = ...' (empty difference: the printed row is right)."""
    _rhs, Q = averaged_equations()
    printed = paper_q()
    out = []
    for n in range(4):
        diff = sp.factor(sp.expand(Q[n] - printed[n]))
        out.append(f"Q{n + 1}: derived - printed (43)/(46) = {diff}")
    return out


def dimensionless_values(p: QuarterCarParams) -> dict[sp.Symbol, float]:
    """Numbers for eqs. (14)-(20) (delta_s, delta_u from the cubic static equilibrium, m)."""
    w = 2.0 * math.pi * p.f
    ds, du = deflections(p)
    A = p.A
    return {
        XI_SS: p.cs / (p.Ms * w), XI_SU: p.cs / (p.Mu * w), XI_TU: p.ct / (p.Mu * w),          # (15), (16)
        ETA_S1S0: p.ks1 / (p.Ms * w * w), ETA_S1U0: p.ks1 / (p.Mu * w * w), ETA_T1U0: p.kt1 / (p.Mu * w * w),
        ETA_S2S1: A * p.ks2 / (p.Ms * w * w), ETA_S3S2: A * A * p.ks3 / (p.Ms * w * w),         # (18), (19)
        ETA_S2U1: A * p.ks2 / (p.Mu * w * w), ETA_S3U2: A * A * p.ks3 / (p.Mu * w * w),
        ETA_T2U1: A * p.kt2 / (p.Mu * w * w), ETA_T3U2: A * A * p.kt3 / (p.Mu * w * w),
        D1: ds / A, D3: du / A,                                                                  # (20)
        D2: (p.ks1 * ds - p.Ms * p.g) / (p.Ms * w * w * A),
        D4: (p.kt1 * du - (p.ks1 * ds + p.Mu * p.g)) / (p.Mu * w * w * A),
    }


@functools.lru_cache(maxsize=1)
def _numeric():
    rhs, _Q = averaged_equations()
    jac = rhs.jacobian(sp.Matrix(UV))                                   # (51)-(53)
    f = sp.lambdify((UV, PARAMS), list(rhs), "numpy")
    j = sp.lambdify((UV, PARAMS), jac.tolist(), "numpy")
    return f, j


@dataclass
class AveragingResult:
    """Steady state of the averaged equations and its stability, at one forcing frequency."""

    frequency: float                      # Hz
    amplitude: float                      # road amplitude A, m
    steady_state: dict[str, float]        # u1, u2, v1, v2 (dimensionless, eq. (48))
    eigenvalues: list[complex]            # of the Jacobian (53), per unit of slow time tau (1/rad)
    stable: bool
    amplitude_averaged: dict[str, float]  # first-harmonic amplitude A sqrt(u^2 + v^2), m
    amplitude_direct: dict[str, float] = field(default_factory=dict)  # from the co-simulation, m
    residual: float = 0.0                 # max |rhs| at the steady state
    tire_tension_fraction: float | None = None  # of the direct run: time share with the tyre pulling

    def to_json(self) -> dict:
        return {"steady_state": self.steady_state,
                "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
                "stable": bool(self.stable),
                "amplitude_averaged": self.amplitude_averaged,
                "amplitude_direct": self.amplitude_direct,
                "frequency_hz": self.frequency, "road_amplitude_m": self.amplitude,
                "tire_tension_fraction": self.tire_tension_fraction,
                "eigenvalues_per_s": [[float(z.real * 2 * math.pi * self.frequency),
                                       float(z.imag * 2 * math.pi * self.frequency)] for z in self.eigenvalues]}


def linear_guess(vals: dict[sp.Symbol, float]) -> np.ndarray:
    """u, v of the linear part (nonlinear coefficients zero): the start of the Newton solve of (48)."""
    zero = {ETA_S2S1: 0.0, ETA_S3S2: 0.0, ETA_S2U1: 0.0, ETA_S3U2: 0.0, ETA_T2U1: 0.0, ETA_T3U2: 0.0}
    p = tuple({**vals, **zero}[s] for s in PARAMS)
    f, j = _numeric()
    jac = np.array(j((0.0, 0.0, 0.0, 0.0), p), float)
    r0 = np.array(f((0.0, 0.0, 0.0, 0.0), p), float)
    return np.linalg.solve(jac, -r0)


def steady_state(p: QuarterCarParams, guess: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Solve u' = v' = 0 (eqs. (47)-(48)); returns (u1, u2, v1, v2) and the residual."""
    vals = dimensionless_values(p)
    par = tuple(vals[s] for s in PARAMS)
    f, j = _numeric()
    x0 = linear_guess(vals) if guess is None else np.asarray(guess, float)
    x, _info, ier, _msg = fsolve(lambda x: np.array(f(tuple(x), par), float), x0,
                                 fprime=lambda x: np.array(j(tuple(x), par), float), full_output=True, xtol=1e-13)
    res = float(np.max(np.abs(f(tuple(x), par))))
    return x, res


def analyse(p: QuarterCarParams, guess: np.ndarray | None = None) -> AveragingResult:
    """Steady state (48), eigenvalues of (53), verdict, averaged first-harmonic amplitudes."""
    x, res = steady_state(p, guess)
    vals = dimensionless_values(p)
    par = tuple(vals[s] for s in PARAMS)
    _f, j = _numeric()
    eig = np.linalg.eigvals(np.array(j(tuple(x), par), float))
    eig = sorted(eig, key=lambda z: (-z.real, -z.imag))
    u1, u2, v1, v2 = (float(t) for t in x)
    return AveragingResult(
        frequency=p.f, amplitude=p.A, steady_state={"u1": u1, "u2": u2, "v1": v1, "v2": v2},
        eigenvalues=[complex(z) for z in eig], stable=bool(all(z.real < 0 for z in eig)),
        amplitude_averaged={"sprung.x": p.A * math.hypot(u1, v1), "unsprung.x": p.A * math.hypot(u2, v2)},
        residual=res)


def first_harmonic(t: np.ndarray, x: np.ndarray, frequency: float) -> float:
    """Amplitude (same unit as x) of the component at ``frequency`` (Hz), over whole periods of t."""
    w = 2.0 * math.pi * frequency
    n = len(t)
    c = 2.0 / n * np.sum(x * np.cos(w * t))
    s = 2.0 / n * np.sum(x * np.sin(w * t))
    return float(math.hypot(c, s))


def direct_amplitudes(frequency: float, amplitude: float = 0.01, transient_periods: int = 40, periods: int = 20,
                      steps_per_period: int = 500, runtime: str = "auto",
                      parameters: dict | None = None, system=None) -> dict[str, float]:
    """First-harmonic amplitudes (m) of sprung.x and unsprung.x from the co-simulated quarter car
    (cosim.simulate on the scenario 'quarter-car'), over ``periods`` whole forcing periods after a transient."""
    import cosim

    T = 1.0 / frequency
    h = T / steps_per_period
    stop = (transient_periods + periods) * T
    pars = {"road.frequency": frequency, "road.amplitude": amplitude, **(parameters or {})}
    df = cosim.simulate("quarter-car" if system is None else system, stop_time=stop, step=h, parameters=pars,
                        outputs=["sprung.x", "unsprung.x", "tire.force"], progress=False, runtime=runtime)
    t = df.index.values
    k0 = transient_periods * steps_per_period
    sel = slice(k0, k0 + periods * steps_per_period)  # exactly `periods` periods (last sample excluded)
    out = {c: first_harmonic(t[sel], df[c].values[sel], frequency) for c in ("sprung.x", "unsprung.x")}
    out["tire_tension_fraction"] = tension_fraction(df.iloc[sel])
    return out


def tension_fraction(df) -> float:
    """Modelling limit: fraction of the samples in which the polynomial tyre pulls (``tire.force`` > 0 N,
    tension). A real tyre lifts off instead; ``tire.liftoff = 1`` models that (force clipped at 0 N)."""
    return float(np.mean(df["tire.force"].values > 0.0))


def report(frequency: float | None = None, amplitude: float | None = None, direct: bool = True,
           runtime: str = "auto", parameters: dict | None = None, system=None) -> AveragingResult:
    """The command ``cosim averaging quarter-car``: averaged analysis, and the direct co-simulated amplitudes,
    both of the quarter car with every setting in ``parameters`` (masses, springs, dampers, road: one source,
    :func:`.modes.params`; ``system``: the scenario as loaded, default the built-in one); ``frequency`` (Hz)
    and ``amplitude`` (m), when given, set the road's."""
    from .modes import params

    par = dict(parameters or {})
    if frequency is not None:
        par["road.frequency"] = float(frequency)
    if amplitude is not None:
        par["road.amplitude"] = float(amplitude)
    p = params(par, system)
    res = analyse(p)
    if direct:
        amps = direct_amplitudes(p.f, p.A, runtime=runtime, parameters=par, system=system)
        res.tire_tension_fraction = amps.pop("tire_tension_fraction")
        res.amplitude_direct = amps
    return res


def format_report(res: AveragingResult) -> str:
    lines = [f"quarter car, first-order averaging (Zhu & Liang eqs. (42)-(53)) at f = {res.frequency:g} Hz, "
             f"A = {res.amplitude:g} m",
             "steady state (48): " + ", ".join(f"{k} = {v:.6g}" for k, v in res.steady_state.items())
             + f"  (residual {res.residual:.1e})",
             "eigenvalues of (53) [per rad of tau]: "
             + ", ".join(f"{z.real:.4g}{z.imag:+.4g}i" for z in res.eigenvalues),
             f"stable: {'yes' if res.stable else 'no'}"]
    for name, a in res.amplitude_averaged.items():
        d = res.amplitude_direct.get(name)
        tail = f", direct {d:.6e} m ({(a - d) / d:+.2%})" if d else ""
        lines.append(f"{name}: first harmonic averaged {a:.6e} m{tail}")
    if res.tire_tension_fraction:  # the form of every result's checks (cosim.run.invariants)
        from ...run.invariants import Check

        lines.append("modelling limit: " + Check(
            "tire_tension", "tire", res.tire_tension_fraction, 0.0, "",
            "fraction of the analysed periods with the polynomial tyre in tension, pulling the wheel to the road; "
            "a real wheel would lift off: run with --set tire.liftoff=1").warning())
    return "\n".join(lines)
