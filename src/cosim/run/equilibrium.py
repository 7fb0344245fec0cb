"""The static equilibrium solve of an execution's initialization (scenario ``[equilibrium]``).

Newton's method with a finite-difference Jacobian on the unknowns, run in FMI initialization mode; every
residual evaluation sets the unknowns and exchanges the couplings once. How the solve ended (iterations, largest
residual, tolerance, whether it met it) is returned with the values, never hidden.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import SimulationError, UserError
from ..fmi.values import start_value
from .coupling.wiring import split

if TYPE_CHECKING:
    from .execution import Execution


def solve(ex: Execution) -> tuple[dict[str, float], dict]:
    """Solve ``ex.system.equilibrium`` on the initialized units of ``ex``: the unknowns' values and how the solve
    ended. The ``hold`` values are set during the solve and the parameters' (else the start) values after it."""
    eq = ex.system.equilibrium
    units, infos = ex.units, ex.infos
    unknowns = [split(u) for u in eq.unknowns]
    residuals = [split(r) for r in eq.residuals]
    for comp, var in unknowns + residuals:
        if comp not in units or var not in infos[comp].variables:
            raise UserError(f"{ex.system.source}: equilibrium: no variable {comp}.{var}")
    for name, value in eq.hold.items():
        comp, var = split(name)
        units[comp].set_value(var, value)
    x = np.array(eq.guess if eq.guess is not None else [units[c].get_value(v) for c, v in unknowns], float)

    def residual(x: np.ndarray) -> np.ndarray:
        for (c, v), xi in zip(unknowns, x):
            units[c].set_value(v, float(xi))
        ex.wiring.exchange(ex.start_time)
        return np.array([units[c].get_value(v) for c, v in residuals])

    r = residual(x)
    iterations = 0
    for _ in range(60):
        iterations += 1
        jac = np.empty((len(r), len(x)))
        for j in range(len(x)):
            dx = 1e-7 * max(1e-3, abs(x[j]))
            xp = x.copy()
            xp[j] += dx
            jac[:, j] = (residual(xp) - r) / dx
        step = newton_step(jac, r, eq, ex.system.source)
        x = x + step
        r = residual(x)
        if np.all(np.abs(step) <= 1e-15 * (1.0 + np.abs(x))) or np.max(np.abs(r)) <= eq.tolerance:
            break
    else:
        raise SimulationError(f"equilibrium solve did not converge: residuals {dict(zip(eq.residuals, r))}")
    values = {name: float(v) for name, v in zip(eq.unknowns, x)}
    worst = float(np.max(np.abs(r))) if len(r) else 0.0
    # how the solve ended: a step below round-off may stop it above its tolerance (said, not hidden)
    report = {"method": "Newton, finite-difference Jacobian", "iterations": iterations,
              "max_residual": worst, "tolerance": eq.tolerance, "met": worst <= eq.tolerance,
              "residuals": {n: float(v) for n, v in zip(eq.residuals, r)}}
    for name in eq.hold:
        comp, var = split(name)
        if name in ex.parameters:
            units[comp].set_value(var, ex.parameters[name])
        else:
            units[comp].set_value(var, start_value(infos[comp].variables[var]))
    return values, report


def newton_step(jac: np.ndarray, r: np.ndarray, eq, source: object) -> np.ndarray:
    """The Newton step -J^-1 r of the equilibrium solve. A singular J (condition above 1e14 once its rows and
    columns are scaled to unit maximum), a non-square or non-finite one is a one-line UserError naming the
    unknowns that move no residual and the residuals no unknown moves (with their components), e.g. a free
    body without a spring to ground."""
    finite = bool(jac.size) and bool(np.all(np.isfinite(jac)))
    if finite:  # singularity judged on J with rows and columns scaled to unit max (scale-free)
        scaled = jac / np.maximum(np.max(np.abs(jac), axis=1, keepdims=True), 1e-300)
        scaled = scaled / np.maximum(np.max(np.abs(scaled), axis=0, keepdims=True), 1e-300)
    u, sv, vt = np.linalg.svd(scaled) if finite else (None, None, None)
    if sv is not None and jac.shape[0] == jac.shape[1] and sv[-1] > 1e-14 * sv[0]:
        return np.linalg.solve(jac, -r)
    where = f"{source}: [equilibrium]"
    if sv is None:
        raise UserError(f"{where}: the residuals are not finite at the guess "
                        f"{dict(zip(eq.unknowns, np.round(r, 12).tolist()))}; give a 'guess' where they are")
    if jac.shape[0] != jac.shape[1]:
        raise UserError(f"{where}: {len(eq.unknowns)} unknown(s) but {len(eq.residuals)} residual(s); give as many "
                        "of each")
    free = np.abs(vt[-1]) > 0.1 * np.max(np.abs(vt[-1]))
    stuck = np.abs(u[:, -1]) > 0.1 * np.max(np.abs(u[:, -1]))

    def named(names: list[str], mask: np.ndarray) -> str:
        picked = [n for n, m in zip(names, mask) if m]
        comps = sorted({split(n)[0] for n in picked})
        return f"{', '.join(picked)} (component{'s' if len(comps) > 1 else ''} {', '.join(comps)})"

    cond = f"{sv[0] / sv[-1]:.3g}" if sv[-1] > 0 else "infinite"
    raise UserError(f"{where}: the equilibrium is singular (Jacobian condition {cond}): "
                    f"a change of the unknowns {named(eq.unknowns, free)} moves no residual, and no unknown moves "
                    f"the residuals {named(eq.residuals, stuck)} (a free body without a spring to ground, or an "
                    "unknown that acts on nothing); choose unknowns that set those residuals")
