"""Monolithic reference of the six-DOF equations (36a-f): the equations derived with sympy
(:func:`cosim.systems.ship.derivation.six_dof_quadratic`), or the printed ones, lambdified and solved with
solve_ivp (DOP853, rtol 1e-11) in the states of unit ShipSixDof, y = (x, y, z, phi, theta, psi, u, v, w, p,
q, r), with the exact kinematics (5b) (numpy, independent of the unit's generated code and its elimination)."""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.integrate import solve_ivp

from . import derivation as dv

STATES = ("x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r")


@functools.cache
def _numeric(printed: bool = False):
    import sympy as sp

    eqs = dv.six_dof_quadratic()
    exprs = [r.as_expr() for r in dv.printed_36(eqs).values()] if printed else eqs.expressions()
    kin = {n: sp.Symbol(n) for n in dv.COORDS + dv.RATES + dv.COORD_DOTS + dv.RATE_DOTS}
    coef = [sp.Symbol(n) for n in dv.COEFFICIENTS_35]
    pid = [kin[n] for n in dv.RATE_DOTS]
    a = sp.Matrix([[sp.diff(e, x) for x in pid] for e in exprs])
    b = sp.Matrix([e.subs({x: 0 for x in pid}) for e in exprs])
    args = [kin[n] for n in ("z", "phi", "th", "u", "v", "w", "p", "q", "r", "zd", "phid", "thd")] + coef
    return sp.lambdify(args, a, "numpy"), sp.lambdify(args, b, "numpy")


def beta(phi: float, th: float, psi: float) -> np.ndarray:
    """[beta] of (5b)."""
    cf, sf, ct, st, cs, ss = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th), math.cos(psi), math.sin(psi)
    b = np.zeros((6, 6))
    b[:3, :3] = [[cs * ct, -ss * cf + cs * st * sf, ss * sf + cs * st * cf],
                 [ss * ct, cs * cf + ss * st * sf, -cs * sf + ss * st * cf],
                 [-st, ct * sf, ct * cf]]
    b[3:, 3:] = [[1.0, math.tan(th) * sf, math.tan(th) * cf], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]]
    return b


def rhs(c: dict[str, float], printed: bool = False):
    fa, fb = _numeric(printed)
    cv = [float(c.get(n, 0.0)) for n in dv.COEFFICIENTS_35]

    def f(t: float, y: np.ndarray) -> np.ndarray:
        qd = beta(y[3], y[4], y[5]) @ y[6:]
        args = (y[2], y[3], y[4], *y[6:], qd[2], qd[3], qd[4], *cv)
        a = np.asarray(fa(*args), float)
        b = np.asarray(fb(*args), float).ravel()
        return np.concatenate([qd, np.linalg.solve(a, -b)])

    return f


def reference(c: dict[str, float], times: np.ndarray, y0, printed: bool = False) -> dict[str, np.ndarray]:
    """Monolithic solution (DOP853, rtol 1e-11, atol 1e-13) at ``times`` of the derived (36), or of the
    printed ones (:func:`~cosim.systems.ship.derivation.printed_36`); keys: time and :data:`STATES`."""
    sol = solve_ivp(rhs(c, printed), (float(times[0]), float(times[-1])), list(map(float, y0)), t_eval=times,
                    method="DOP853", rtol=1e-11, atol=1e-13)
    if not sol.success:
        raise RuntimeError(f"(36) reference: solve_ivp failed: {sol.message}")
    return {"time": sol.t, **{k: sol.y[i] for i, k in enumerate(STATES)}}


def unit_defaults() -> dict[str, float]:
    """The ShipSixDof defaults (the barge of :mod:`.hull`, 6 significant digits)."""
    from .hull import six_dof_coefficients

    return {k: float(f"{v:.6g}") for k, v in six_dof_coefficients().items()}
