"""Frequency response of M q'' + C q' + K q = B0 g(t) + B1 g'(t) to a harmonic road with per-input delays.

The road input j is g_j(t) = G(t - tau_j) with G(t) = Re(exp(i omega t)) (unit amplitude); the steady state
(report (III-10)..(III-12), solved here in complex form) is q(t) = Re(X exp(i omega t)) with
X(omega) = (K - omega^2 M + i omega C)^-1 (B0 + i omega B1) e(omega), e_j = exp(-i omega tau_j).
Outputs r = Cq q + Cv q' + D0 g + D1 g' can be requested instead of q.

``bode_curves`` gives the report's Bode magnification curves (Chapter IV item 5): one curve per output per
vehicle speed over 0 .. 10 + highest damped natural frequency (rad/s), normalized by the static (omega = 0)
response, with ``relative_maxima`` / ``bode_maxima`` locating their relative maxima.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from .modal import damped_modes

Outputs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def magnification(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    B0: np.ndarray,
    B1: np.ndarray,
    delays: Sequence[float] | np.ndarray,
    omegas: Sequence[float] | np.ndarray,
    outputs: Outputs | None = None,
) -> np.ndarray:
    """Complex amplitudes (len(omegas), n) per unit road amplitude at circular frequencies omegas (rad/s).

    delays (s): one per road input (column of B0, B1). With ``outputs=(Cq, Cv, D0, D1)`` the amplitudes of
    r = Cq q + Cv q' + D0 g + D1 g' are returned instead (n = rows of Cq).
    """
    M, C, K, B0, B1 = (np.asarray(x, float) for x in (M, C, K, B0, B1))
    tau = np.asarray(delays, float)
    w = np.atleast_1d(np.asarray(omegas, float))
    if B0.shape != B1.shape or B0.shape[1] != tau.size:
        raise ValueError(f"B0 {B0.shape}, B1 {B1.shape} and delays ({tau.size}) do not match")
    e = np.exp(-1j * np.outer(w, tau))  # (nw, m): input phasors
    dyn = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None]
    rhs = np.einsum("ij,wj->wi", B0, e) + 1j * w[:, None] * np.einsum("ij,wj->wi", B1, e)
    X = np.linalg.solve(dyn, rhs[..., None])[..., 0]  # (III-12) in complex form
    if outputs is None:
        return X
    Cq, Cv, D0, D1 = (np.asarray(x, float) for x in outputs)
    return (X @ Cq.T + 1j * w[:, None] * (X @ Cv.T)) + (e @ D0.T + 1j * w[:, None] * (e @ D1.T))


def static_gain(K: np.ndarray, B0: np.ndarray, outputs: Outputs | None = None) -> np.ndarray:
    """Response to a constant unit road height at every input (omega = 0): K^-1 B0 1, or its outputs."""
    q = np.linalg.solve(np.asarray(K, float), np.asarray(B0, float).sum(axis=1))
    if outputs is None:
        return q
    Cq, _, D0, _ = (np.asarray(x, float) for x in outputs)
    return Cq @ q + D0.sum(axis=1)


def relative_maxima(omegas: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Circular frequencies of the interior relative maxima of a sampled curve, refined by a parabola
    through each peak sample and its neighbours (equal spacing not required)."""
    w, v = np.asarray(omegas, float), np.asarray(values, float)
    i = np.flatnonzero((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:])) + 1
    x0, x1, x2 = w[i - 1], w[i], w[i + 1]
    y0, y1, y2 = v[i - 1], v[i], v[i + 1]
    num = (x1 - x0) ** 2 * (y1 - y2) - (x1 - x2) ** 2 * (y1 - y0)
    den = (x1 - x0) * (y1 - y2) - (x1 - x2) * (y1 - y0)
    with np.errstate(divide="ignore", invalid="ignore"):
        peak = x1 - 0.5 * num / den
    return np.where((den != 0.0) & (peak > x0) & (peak < x2), peak, x1)


def bode_curves(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    B0: np.ndarray,
    B1: np.ndarray,
    input_distances: Sequence[float] | np.ndarray,
    speeds: Sequence[float],
    names: Sequence[str] | None = None,
    outputs: Outputs | None = None,
    n_points: int = 2001,
    omega_max: float | None = None,
) -> pd.DataFrame:
    """Bode magnification curves (report, Chapter IV item 5) for each speed (m/s) and output.

    input_distances (m): position of each road input behind the first one, so the delays at speed V are
    distance / V. Frequencies: n_points from 0 to ``omega_max`` (default 10 + highest damped natural
    frequency, rad/s). Value: |X(omega)| / |X(0)| (magnification factor) where the static response X(0)
    is non-zero; for outputs with zero static response (e.g. pitch under a uniform lift) |X(omega)| per
    unit road amplitude (recorded in ``attrs["normalization"]``). Index ``omega`` (rad/s), columns
    MultiIndex (speed, output).
    """
    if omega_max is None:
        omega_max = 10.0 + float(np.max(damped_modes(M, C, K).omega_d))
    w = np.linspace(0.0, omega_max, n_points)
    dist = np.asarray(input_distances, float)
    static = np.abs(static_gain(K, B0, outputs))
    names = list(names) if names is not None else [f"q{i}" for i in range(static.size)]
    if len(names) != static.size:
        raise ValueError(f"{len(names)} names for {static.size} outputs")
    normed = static > 1e-12 * static.max()
    ref = np.where(normed, static, 1.0)
    blocks = {}
    for v in speeds:
        if not v > 0.0:
            raise ValueError(f"speeds must be > 0 m/s, got {v!r}")
        amp = np.abs(magnification(M, C, K, B0, B1, dist / v, w, outputs))
        blocks[float(v)] = pd.DataFrame(amp / ref, index=pd.Index(w, name="omega"), columns=names)
    curves = pd.concat(blocks, axis=1, names=["speed", "output"])
    curves.attrs["normalization"] = {
        n: "static" if s else "per unit road amplitude" for n, s in zip(names, normed, strict=True)
    }
    curves.attrs["units"] = {"omega": "rad/s", "speed": "m/s"}
    return curves


def bode_maxima(curves: pd.DataFrame) -> pd.DataFrame:
    """Relative maxima of every curve of ``bode_curves``: columns speed, output, omega (rad/s), magnification."""
    w = curves.index.to_numpy(float)
    rows = []
    for (speed, name), col in curves.items():
        v = col.to_numpy(float)
        for wp in relative_maxima(w, v):
            rows.append({"speed": speed, "output": name, "omega": wp, "magnification": np.interp(wp, w, v)})
    return pd.DataFrame(rows, columns=["speed", "output", "omega", "magnification"])
