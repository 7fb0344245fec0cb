"""Monolithic references of the third-order roll-pitch equations (34a, b): the equations derived with sympy
(:func:`cosim.systems.ship.derivation.roll_pitch_cubic`) and the printed ones
(:func:`~cosim.systems.ship.derivation.printed_34`), each solved with solve_ivp (DOP853, rtol 1e-11) in the
states of unit ShipPitchRollCubic: y = (roll phi, pitch theta, p, q) (rad, rad/s), with the angle rates of
(5b) at r = 0, phi' = p + tan(theta) sin(phi) q, theta' = cos(phi) q."""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.integrate import solve_ivp

from . import derivation as dv

ARGS = ("phi", "th", "p", "q", "phid", "thd", "pd", "qd")


@functools.cache
def _numeric(printed: bool):
    """(A(args, coefficients), b(...)) with residual = A (p', q') + b, lambdified."""
    import sympy as sp

    eqs = dv.roll_pitch_cubic()
    res = dv.printed_34(eqs) if printed else eqs.residual
    exprs = [r.as_expr() for r in res]
    kin = [sp.Symbol(n) for n in ARGS]
    coef = [sp.Symbol(n) for n in dv.COEFFICIENTS_33]
    pd, qd = kin[6], kin[7]
    a = sp.Matrix([[sp.diff(e, pd), sp.diff(e, qd)] for e in exprs])
    b = sp.Matrix([e.subs({pd: 0, qd: 0}) for e in exprs])
    args = kin[:6] + coef
    return sp.lambdify(args, a, "numpy"), sp.lambdify(args, b, "numpy")


def coefficient_vector(c: dict[str, float]) -> list[float]:
    """The coefficients of (33a-c) in derivation order (missing ones 0)."""
    return [float(c.get(n, 0.0)) for n in dv.COEFFICIENTS_33]


def rhs(c: dict[str, float], printed: bool = False, M0: float = 0.0, Omega: float = 1.0):
    """y' = f(t, y) of the derived (or printed) (34a, b) with the pitch moment M0 cos(Omega t) (N.m)."""
    fa, fb = _numeric(printed)
    cv = coefficient_vector(c)

    def f(t: float, y: np.ndarray) -> list[float]:
        phi, th, p, q = y
        phid, thd = p + math.tan(th) * math.sin(phi) * q, math.cos(phi) * q
        a = np.asarray(fa(phi, th, p, q, phid, thd, *cv), float)
        b = np.asarray(fb(phi, th, p, q, phid, thd, *cv), float).ravel()
        b[1] -= M0 * math.cos(Omega * t)
        pd, qd = np.linalg.solve(a, -b)
        return [phid, thd, pd, qd]

    return f


def reference(c: dict[str, float], times: np.ndarray, y0: tuple[float, float, float, float], printed: bool = False,
              M0: float = 0.0, Omega: float = 1.0) -> dict[str, np.ndarray]:
    """Monolithic solution (DOP853, rtol 1e-11, atol 1e-13) at ``times``; keys time, roll, pitch, p, q."""
    sol = solve_ivp(rhs(c, printed, M0, Omega), (float(times[0]), float(times[-1])), list(y0), t_eval=times,
                    method="DOP853", rtol=1e-11, atol=1e-13)
    if not sol.success:
        raise RuntimeError(f"(34) reference: solve_ivp failed: {sol.message}")
    return {"time": sol.t, "roll": sol.y[0], "pitch": sol.y[1], "p": sol.y[2], "q": sol.y[3]}


def unit_defaults() -> dict[str, float]:
    """The ShipPitchRollCubic defaults (the barge of :mod:`.hull`, 6 significant digits)."""
    from .hull import roll_pitch_coefficients

    return {k: float(f"{v:.6g}") for k, v in roll_pitch_coefficients().items() if k != "KG"}


NOT_IN_UNIT = ("Izz", "I5", "I6", "I15", "I16", "I18", "I19", "I20")   # r-terms of (33a): absent at r = 0


def second_order_parameters() -> dict[str, float]:
    """Scenario parameters of ``ship-cubic`` for the coefficients of scenario ``ship`` ((29a-c),
    :class:`.modulation.Energy`) with every third-order coefficient 0: (34) then is (30) up to degree-4 terms."""
    from dataclasses import asdict

    from .modulation import Energy

    c = {n: 0.0 for n in unit_defaults() if n not in NOT_IN_UNIT}
    c.update(asdict(Energy()))
    return {f"ship.{k}": v for k, v in c.items()}
