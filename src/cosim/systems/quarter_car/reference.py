"""Monolithic reference of the nonlinear quarter car (Zhu & Liang), eqs. (1)-(6), Table I.

State y = [x_s, v_s, x_u, v_u], positions from static equilibrium, positive up (m, m/s). Road
x_r = A sin(omega t) as in eqs. (4), (6). The static deflections are the real roots of the cubic
static-equilibrium equations (independent of the co-simulation's Newton solve):

    k_s1 d - k_s2 d^2 + k_s3 d^3 = M_s g             (eq. (1) at rest, e = -delta_s)
    k_t1 d - k_t2 d^2 + k_t3 d^3 = (M_s + M_u) g     (eq. (2) at rest, e = -delta_u)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from ...build.units_support import units_data


def _table_i() -> dict[str, float]:
    """Table I from the units' data file (cosim_units/data/quarter-car.json)."""
    return {k: float(v) for k, v in units_data("quarter-car").items() if k != "about"}


_TABLE_I = _table_i()


@dataclass(frozen=True)
class QuarterCarParams:
    """Table I of the paper (SI): masses kg, stiffnesses N/m, N/m^2, N/m^3, damping N s/m, A m, f Hz.

    Defaults from ``cosim_units/data/quarter-car.json``, the file the units take their defaults from."""

    Ms: float = _TABLE_I["Ms"]
    Mu: float = _TABLE_I["Mu"]
    ks1: float = _TABLE_I["ks1"]
    ks2: float = _TABLE_I["ks2"]
    ks3: float = _TABLE_I["ks3"]
    kt1: float = _TABLE_I["kt1"]
    kt2: float = _TABLE_I["kt2"]
    kt3: float = _TABLE_I["kt3"]
    cs: float = _TABLE_I["cs"]
    ct: float = _TABLE_I["ct"]
    A: float = _TABLE_I["A"]
    f: float = _TABLE_I["f"]
    g: float = _TABLE_I["g"]

    def with_(self, **kw: float) -> QuarterCarParams:
        return replace(self, **kw)


def static_deflection(k1: float, k2: float, k3: float, load: float) -> float:
    """Smallest positive real root d of k1 d - k2 d^2 + k3 d^3 = load (m)."""
    roots = np.roots([k3, -k2, k1, -load])
    real = sorted(r.real for r in roots if abs(r.imag) < 1e-9 * max(1.0, abs(r)) and r.real > 0)
    if not real:
        raise ValueError("no positive static deflection")
    return float(real[0])


def deflections(p: QuarterCarParams) -> tuple[float, float]:
    """(delta_s, delta_u) in m."""
    ds = static_deflection(p.ks1, p.ks2, p.ks3, p.Ms * p.g)
    du = static_deflection(p.kt1, p.kt2, p.kt3, (p.Ms + p.Mu) * p.g)
    return ds, du


def linear_stiffness(k1: float, k2: float, k3: float, delta: float) -> float:
    """Tangent stiffness dF/de at e = -delta (N/m): k1 - 2 k2 delta + 3 k3 delta^2."""
    return k1 - 2.0 * k2 * delta + 3.0 * k3 * delta * delta


def rhs(p: QuarterCarParams, ds: float, du: float):
    """Right-hand side of eqs. (1)-(2) with (3)-(6)."""
    w = 2.0 * math.pi * p.f

    def f(t: float, y: np.ndarray) -> list[float]:
        xs, vs, xu, vu = y
        es = xs - xu - ds
        fks = p.ks1 * es + p.ks2 * es ** 2 + p.ks3 * es ** 3           # eq. (3)
        fcs = p.cs * (vs - vu)                                           # eq. (5)
        et = xu - p.A * math.sin(w * t) - du
        fkt = p.kt1 * et + p.kt2 * et ** 2 + p.kt3 * et ** 3            # eq. (4)
        fct = p.ct * (vu - p.A * w * math.cos(w * t))                    # eq. (6)
        return [vs, (-fks - fcs) / p.Ms - p.g,                          # eq. (1)
                vu, (fks + fcs - fkt - fct) / p.Mu - p.g]                # eq. (2)

    return f


def simulate_reference(p: QuarterCarParams, t_eval: np.ndarray, rtol: float = 1e-12) -> pd.DataFrame:
    """Integrate eqs. (1)-(6) from rest at equilibrium with DOP853 (columns sprung.x/.v, unsprung.x/.v)."""
    ds, du = deflections(p)
    sol = solve_ivp(rhs(p, ds, du), (float(t_eval[0]), float(t_eval[-1])), [0.0, 0.0, 0.0, 0.0],
                    method="DOP853", rtol=rtol, atol=1e-15, t_eval=t_eval)
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    df = pd.DataFrame({"sprung.x": sol.y[0], "sprung.v": sol.y[1], "unsprung.x": sol.y[2], "unsprung.v": sol.y[3]},
                      index=pd.Index(sol.t, name="time"))
    df.attrs["units"] = {"time": "s", "sprung.x": "m", "sprung.v": "m/s", "unsprung.x": "m", "unsprung.v": "m/s"}
    return df


def natural_frequencies(p: QuarterCarParams) -> np.ndarray:
    """Undamped natural frequencies (Hz) of the system linearized at static equilibrium."""
    ds, du = deflections(p)
    ks = linear_stiffness(p.ks1, p.ks2, p.ks3, ds)
    kt = linear_stiffness(p.kt1, p.kt2, p.kt3, du)
    M = np.diag([p.Ms, p.Mu])
    K = np.array([[ks, -ks], [-ks, ks + kt]])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    return np.sqrt(w2) / (2.0 * math.pi)


# ---------------------------------------------------------------------------------------------- Lyapunov
def _tangent_rhs(p: QuarterCarParams, ds: float, du: float):
    """Right-hand side of eqs. (1)-(6) and their variational equation, vectorized over columns:
    z = [x_s, v_s, x_u, v_u, dx_s, dv_s, dx_u, dv_u] (rows) x trajectories (columns), flattened."""
    w = 2.0 * math.pi * p.f

    def f(t: float, flat: np.ndarray) -> np.ndarray:
        z = flat.reshape(8, -1)
        xs, vs, xu, vu, dxs, dvs, dxu, dvu = z
        xr, vr = p.A * math.sin(w * t), p.A * w * math.cos(w * t)
        es = xs - xu - ds
        et = xu - xr - du
        fs = p.ks1 * es + p.ks2 * es ** 2 + p.ks3 * es ** 3 + p.cs * (vs - vu)          # eqs. (3), (5)
        ft = p.kt1 * et + p.kt2 * et ** 2 + p.kt3 * et ** 3 + p.ct * (vu - vr)          # eqs. (4), (6)
        ks = p.ks1 + 2.0 * p.ks2 * es + 3.0 * p.ks3 * es ** 2                            # d f_ks / d e_s, N/m
        kt = p.kt1 + 2.0 * p.kt2 * et + 3.0 * p.kt3 * et ** 2
        dfs = ks * (dxs - dxu) + p.cs * (dvs - dvu)
        dft = kt * dxu + p.ct * dvu
        return np.concatenate([vs, -fs / p.Ms - p.g, vu, (fs - ft) / p.Mu - p.g,        # eqs. (1), (2)
                               dvs, -dfs / p.Ms, dvu, (dfs - dft) / p.Mu])

    return f



def _flow(p: QuarterCarParams, t0: float, t1: float, z: np.ndarray, rtol: float) -> np.ndarray:
    """z (8 x trajectories) at t1 from t0: DOP853, relative tolerance ``rtol``, absolute rtol * 1e-3."""
    ds, du = deflections(p)
    sol = solve_ivp(_tangent_rhs(p, ds, du), (t0, t1), z.ravel(), method="DOP853", rtol=rtol, atol=rtol * 1e-3)
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    return sol.y[:, -1].reshape(z.shape)


def _periodic_orbit(p: QuarterCarParams, transient_periods: int, rtol: float) -> tuple[np.ndarray, np.ndarray]:
    """(x0, M): a state on the periodic orbit at t = 0 mod T, by Newton shooting on x(T) = x(0) from the
    state after ``transient_periods`` periods from rest, and the monodromy matrix M there (4 x 4)."""
    T = 1.0 / p.f
    z = _flow(p, 0.0, transient_periods * T, np.zeros((8, 1)), rtol)
    x = z[:4, 0]
    for _ in range(20):
        Z = np.zeros((8, 4))
        Z[:4] = x[:, None]
        Z[4:] = np.eye(4)
        Z1 = _flow(p, 0.0, T, Z, rtol)  # autonomous in t mod T: start at t = 0
        M = Z1[4:]
        r = Z1[:4, 0] - x
        if np.max(np.abs(r)) <= 1e-13:
            return x, M
        x = x - np.linalg.solve(M - np.eye(4), r)
    raise RuntimeError(f"periodic orbit not found: shooting residual {np.max(np.abs(r)):.3g}")


def floquet_exponents(p: QuarterCarParams, transient_periods: int = 20, rtol: float = 1e-12) -> np.ndarray:
    """Real parts ln|mu_i| / T (1/s) of the Floquet exponents of the periodic response (largest first):
    eigenvalues mu_i of the monodromy matrix of the variational equation of eqs. (1)-(6) on the orbit
    (Newton shooting, DOP853 at ``rtol``). For a stable periodic response the first is the largest Lyapunov
    exponent. Raises RuntimeError where the response is not periodic (no orbit found)."""
    _x, M = _periodic_orbit(p, transient_periods, rtol)
    return np.sort(np.log(np.abs(np.linalg.eigvals(M))) * p.f)[::-1]


def lyapunov_benettin(p: QuarterCarParams, periods: int = 200, transient_periods: int = 100, trajectories: int = 32,
                      skip: int = 10, rtol: float = 1e-10, seed: int = 1) -> tuple[float, float, np.ndarray]:
    """Largest Lyapunov exponent of eqs. (1)-(6) (1/s) by Benettin's method on the variational equation:
    ``trajectories`` independent trajectories (random starts near rest, ``transient_periods`` dropped),
    tangent vector renormalized every forcing period, the first ``skip`` periods not counted.
    Returns (mean, standard error of the mean over the trajectories, the per-trajectory exponents)."""
    T = 1.0 / p.f
    rng = np.random.default_rng(seed)
    z = np.zeros((8, trajectories))
    z[0] = 1e-3 * rng.standard_normal(trajectories)            # m
    z = _flow(p, 0.0, transient_periods * T, z, rtol)
    scale = np.array([1e-2, 1.0, 1e-2, 1.0])[:, None]          # m, m/s: the metric of the tangent norm
    z[4:] = rng.standard_normal((4, trajectories)) * scale
    z[4:] /= np.linalg.norm(z[4:] / scale, axis=0)
    total = np.zeros(trajectories)
    for k in range(periods):
        t0 = (transient_periods + k) * T
        z = _flow(p, t0, t0 + T, z, rtol)
        norm = np.linalg.norm(z[4:] / scale, axis=0)
        z[4:] /= norm
        if k >= skip:
            total += np.log(norm)
    lam = total / ((periods - skip) * T)
    return float(lam.mean()), float(lam.std(ddof=1) / math.sqrt(trajectories)), lam
