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

from ...units_support import units_data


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
