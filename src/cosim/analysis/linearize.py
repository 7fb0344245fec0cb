"""Linear modes of a *co-simulated* system, identified from its free responses (FMU units, real master).

The co-simulation with macro step H is a discrete-time map of the unit states. Each free response starts
from the static equilibrium with one initial-condition parameter perturbed (``z0``, ``v0``, ``theta0``
... of a unit: the parameter named after a state output plus ``0``), is run for a short time, and its
state outputs are sampled every ``stride`` macro steps (interval D = stride H). Stacking all responses,
the transition matrix is fitted by least squares, Y = A X (dynamic mode decomposition; with a rank
truncation when the recorded states are linearly dependent, e.g. bodies joined by a hinge), and the
continuous eigenvalues are beta = log(mu) / D (1/s) for the eigenvalues mu of A. For a linear system
the identification is exact up to the coupling error of the co-simulation itself, which is what the
comparison with a monolithic model then measures.

``identify(system, ...)`` is generic over scenarios: the states default to every output ``q`` of a unit
that has a parameter ``q0``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..describe.system import System
from ..fmi.unit import ModelInfo
from ..run.coupling.wiring import split
from ..run.execution import Execution


@dataclasses.dataclass(frozen=True)
class IdentifiedModes:
    """Modes identified from co-simulated free responses.

    eigenvalues beta = -decay + i omega_d (1/s), one per conjugate pair (Im >= 0) or real root, sorted by
    |beta|; decay (1/s), omega_d (rad/s), hz, damping_ratio = -Re beta / |beta|; shapes (states x modes,
    complex, largest position component 1); ``states`` the recorded state names; ``transition`` the
    fitted discrete map over ``interval`` (s); ``residual`` the relative least-squares residual.
    """

    eigenvalues: np.ndarray
    decay: np.ndarray
    omega_d: np.ndarray
    hz: np.ndarray
    damping_ratio: np.ndarray
    shapes: np.ndarray
    states: tuple[str, ...]
    transition: np.ndarray
    interval: float
    residual: float


def state_pairs(infos: dict[str, ModelInfo]) -> list[tuple[str, str]]:
    """(state output, initial-condition parameter) pairs: outputs q with a parameter q0 in the same unit."""
    pairs = []
    for comp, info in infos.items():
        for q in info.outputs():
            v = info.variables.get(f"{q}0")
            if v is not None and v.causality == "parameter" and v.type == "Real":
                pairs.append((f"{comp}.{q}", f"{comp}.{q}0"))
    return pairs


def free_responses(
    system: System,
    states: Sequence[str] | None = None,
    perturbations: Sequence[dict[str, float]] | None = None,
    *,
    step: float | None = None,
    duration: float = 1.0,
    amplitude: float = 1e-3,
    parameters: dict | None = None,
    method=None,
    runtime: str = "auto",
) -> tuple[list[pd.DataFrame], list[str]]:
    """One free response per perturbation (a dict of initial-condition parameter increments, SI units).

    Defaults: the states and parameters of :func:`state_pairs`, each parameter perturbed by ``amplitude``
    alone. Constrained systems (hinges) need consistent perturbations, given explicitly. ``parameters``,
    ``step``, ``method`` and ``runtime`` reach every run.
    """
    probe = Execution(system, stop_time=duration, step=step, parameters=parameters, method=method, runtime=runtime)
    if states is None or perturbations is None:
        pairs = state_pairs(probe.infos)
        states = [s for s, _ in pairs] if states is None else states
        perturbations = [{p: amplitude} for _, p in pairs] if perturbations is None else perturbations
    runs = []
    for pert in perturbations:
        par = dict(parameters or {})
        for name, dv in pert.items():
            par[name] = float(par.get(name, probe.parameters.get(name, 0.0))) + float(dv)
        ex = Execution(system, stop_time=duration, step=step, parameters=par, outputs=list(states), method=method,
                       runtime=runtime)
        with ex:
            ex.initialize()
            ex.run()
            runs.append(ex.result())
    return runs, list(states)


def fit_transition(
    runs: Sequence[pd.DataFrame], states: Sequence[str], stride: int = 1, skip: int = 3, rank: int | None = None,
    rtol: float = 1e-9,
) -> tuple[np.ndarray, float, float]:
    """Least-squares transition matrix over ``stride`` samples; returns (A, interval, relative residual).

    The first ``skip`` samples of each run (start-up of the rate extrapolation) are left out. Singular
    values below ``rtol`` times the largest (or beyond ``rank``) are truncated.
    """
    xs, ys = [], []
    interval = None
    for df in runs:
        data = df[list(states)].to_numpy(float)[skip:]
        t = df.index.to_numpy(float)[skip:]
        if interval is None:
            interval = float(t[stride] - t[0])
        xs.append(data[:-stride:stride][: len(data[stride::stride])])
        ys.append(data[stride::stride])
    X, Y = np.vstack(xs).T, np.vstack(ys).T
    scale = np.maximum(np.max(np.abs(X), axis=1), 1e-300)
    Xs, Ys = X / scale[:, None], Y / scale[:, None]
    U, s, Vt = np.linalg.svd(Xs, full_matrices=False)
    r = int(np.sum(s > rtol * s[0])) if rank is None else int(rank)
    U, s, Vt = U[:, :r], s[:r], Vt[:r]
    Ar = U.T @ Ys @ Vt.T / s  # reduced map in the leading subspace
    A = U @ Ar @ U.T
    res = float(np.linalg.norm(Ys - A @ Xs) / np.linalg.norm(Ys))
    return scale[:, None] * A / scale[None, :], float(interval), res


def modes_from_transition(A: np.ndarray, interval: float, states: Sequence[str], positions: Sequence[int],
                          min_modulus: float = 1e-6) -> IdentifiedModes:
    """Continuous modes beta = log(mu) / interval of the discrete map A (zero eigenvalues mu dropped)."""
    mu, vec = np.linalg.eig(A)
    keep = np.abs(mu) > min_modulus
    mu, vec = mu[keep], vec[:, keep]
    beta = np.log(mu.astype(complex)) / interval
    sel = beta.imag >= -1e-9 * np.maximum(1.0, np.abs(beta))
    beta, vec = beta[sel], vec[:, sel]
    beta = np.where(np.abs(beta.imag) < 1e-9 * np.maximum(1.0, np.abs(beta)), beta.real + 0j, beta)
    order = np.argsort(np.abs(beta))
    beta, vec = beta[order], vec[:, order]
    pos = list(positions)
    for j in range(vec.shape[1]):
        part = vec[pos, j] if pos else vec[:, j]
        k = int(np.argmax(np.abs(part)))
        if abs(part[k]) > 0:
            vec[:, j] = vec[:, j] / part[k]
    mod = np.abs(beta)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(mod > 0, -beta.real / mod, np.nan)
    return IdentifiedModes(beta, -beta.real, beta.imag, beta.imag / (2 * np.pi), zeta, vec, tuple(states), A,
                           interval, 0.0)


def identify(
    system: System,
    states: Sequence[str] | None = None,
    perturbations: Sequence[dict[str, float]] | None = None,
    *,
    step: float | None = None,
    duration: float = 1.0,
    amplitude: float = 1e-3,
    stride: int = 1,
    rank: int | None = None,
    parameters: dict | None = None,
    method=None,
    velocity_suffixes: tuple[str, ...] = ("v", "vx", "vz", "omega", "pitch_rate"),
    runtime: str = "auto",
) -> IdentifiedModes:
    """Identify the linear modes of a co-simulated system from free responses (see the module docstring).

    Velocity-like states (variable names in ``velocity_suffixes``) are excluded from the shape normalization.
    """
    runs, states = free_responses(system, states, perturbations, step=step, duration=duration, amplitude=amplitude,
                                  parameters=parameters, method=method, runtime=runtime)
    A, interval, res = fit_transition(runs, states, stride=stride, rank=rank)
    positions = [i for i, s in enumerate(states) if split(s)[1] not in velocity_suffixes]
    modes = modes_from_transition(A, interval, states, positions)
    return dataclasses.replace(modes, residual=res)


def compare_eigenvalues(identified: np.ndarray, reference: np.ndarray) -> pd.DataFrame:
    """Pair each reference eigenvalue (Im >= 0) with the closest identified one; relative differences."""
    rows = []
    ident = np.asarray(identified, complex)
    for b in np.asarray(reference, complex):
        j = int(np.argmin(np.abs(ident - b)))
        rows.append({"reference": b, "cosim": ident[j], "rel_diff": abs(ident[j] - b) / abs(b)})
    return pd.DataFrame(rows)
