"""Modal analysis of linear second-order systems M q'' + C q' + K q = f (numpy only, any consistent units).

``undamped_modes`` solves K phi = omega^2 M phi (report (III-5)); ``damped_modes`` finds the roots beta of
|beta^2 M + beta C + K| = 0 (report (III-3), (III-4)) from the first-order companion form; ``modes_table``
puts both side by side (report, Chapter IV items 2-4).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pandas as pd


@dataclasses.dataclass(frozen=True)
class UndampedModes:
    """Undamped modes, sorted by frequency: omega (rad/s), hz (Hz), shapes (columns, phi^T M phi = I)."""

    omega: np.ndarray
    hz: np.ndarray
    shapes: np.ndarray


@dataclasses.dataclass(frozen=True)
class DampedModes:
    """Damped modes, one per conjugate pair (or real root), sorted by |beta|.

    eigenvalues beta = -decay + i omega_d (1/s, Im >= 0); decay (1/s); omega_d (rad/s); hz = omega_d / 2 pi;
    damping_ratio = -Re beta / |beta|; shapes: columns q of (beta^2 M + beta C + K) q = 0, scaled so that
    the component of largest modulus is 1 (real), i.e. amplitude ratios and phases as in (III-7).
    """

    eigenvalues: np.ndarray
    decay: np.ndarray
    omega_d: np.ndarray
    hz: np.ndarray
    damping_ratio: np.ndarray
    shapes: np.ndarray


def _check_square(*mats: np.ndarray) -> int:
    n = mats[0].shape[0]
    for m in mats:
        if m.shape != (n, n):
            raise ValueError(f"matrices must all be square of the same size, got shapes {[x.shape for x in mats]}")
    return n


def undamped_modes(M: np.ndarray, K: np.ndarray) -> UndampedModes:
    """Natural frequencies and mass-normalized mode shapes of K phi = omega^2 M phi (M SPD, K symmetric)."""
    M, K = np.asarray(M, float), np.asarray(K, float)
    _check_square(M, K)
    Lc = np.linalg.cholesky(M)  # raises LinAlgError if M is not positive definite
    Linv = np.linalg.inv(Lc)
    lam, u = np.linalg.eigh(Linv @ (0.5 * (K + K.T)) @ Linv.T)
    shapes = Linv.T @ u
    omega = np.sqrt(np.clip(lam, 0.0, None))
    return UndampedModes(omega=omega, hz=omega / (2.0 * np.pi), shapes=shapes)


def damped_modes(M: np.ndarray, C: np.ndarray, K: np.ndarray, tol: float = 1e-9) -> DampedModes:
    """Roots of |beta^2 M + beta C + K| = 0 and their mode shapes (report (III-3)..(III-7)).

    Complex roots come in conjugate pairs; one member (Im > 0) is kept. Real (overdamped) roots are kept
    individually with omega_d = 0. ``tol`` is the relative size of Im beta below which a root is real.
    """
    M, C, K = (np.asarray(x, float) for x in (M, C, K))
    n = _check_square(M, C, K)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    beta, vec = np.linalg.eig(A)
    scale = np.maximum(np.abs(beta), np.finfo(float).tiny)
    real = np.abs(beta.imag) <= tol * scale
    keep = real | (beta.imag > 0.0)
    beta, q = np.where(real, beta.real, beta)[keep], vec[:n, keep]
    order = np.lexsort((beta.real, np.abs(beta)))
    beta, q = beta[order], q[:, order]
    big = q[np.argmax(np.abs(q), axis=0), np.arange(q.shape[1])]
    q = q / big
    absb = np.abs(beta)
    return DampedModes(
        eigenvalues=beta,
        decay=-beta.real,
        omega_d=np.abs(beta.imag),
        hz=np.abs(beta.imag) / (2.0 * np.pi),
        damping_ratio=np.divide(-beta.real, absb, out=np.zeros_like(absb), where=absb > 0.0),
        shapes=q,
    )


def _pair_by_shape(M: np.ndarray, phi: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Greedy pairing of undamped shapes (columns of phi) with damped ones (columns of q) by the
    mass-weighted modal assurance criterion MAC = |phi^T M q|^2 / ((phi^T M phi)(q^H M q)).

    Returns the index of the partner in q for each column of phi (-1 if none) and its MAC.
    """
    cross = np.abs(phi.T @ M @ q) ** 2
    norm = np.outer(np.einsum("ij,ij->j", phi, M @ phi), np.real(np.einsum("ij,ij->j", q.conj(), M @ q)))
    mac = cross / norm
    partner, value = np.full(phi.shape[1], -1), np.zeros(phi.shape[1])
    work = mac.copy()
    for _ in range(min(mac.shape)):
        i, j = np.unravel_index(np.argmax(work), work.shape)
        partner[i], value[i] = j, mac[i, j]
        work[i, :], work[:, j] = -1.0, -1.0
    return partner, value


def modes_table(M: np.ndarray, C: np.ndarray, K: np.ndarray, names: Sequence[str] | None = None) -> pd.DataFrame:
    """Undamped and damped modes side by side, one row per undamped mode (sorted by frequency).

    Columns: undamped_hz, undamped_rad_s, damped_hz, damped_rad_s, decay_1_s, damping_ratio, mac (shape
    correlation of the pair, 1 = identical) and the dominant coordinate of the undamped shape (largest
    kinetic energy share). Each undamped mode is paired with the oscillatory damped mode of most similar
    shape (MAC), which stays right for close frequencies; damped columns are NaN for a mode left without
    an oscillatory partner (overdamped).
    """
    M = np.asarray(M, float)
    und = undamped_modes(M, K)
    dam = damped_modes(M, C, K)
    n = len(und.omega)
    names = list(names) if names is not None else [f"q{i}" for i in range(n)]
    energy = und.shapes * (M @ und.shapes)  # kinetic energy shares per coordinate
    osc = np.flatnonzero(dam.omega_d > 0.0)
    partner, mac = _pair_by_shape(M, und.shapes, dam.shapes[:, osc])
    rows = []
    for i in range(n):
        j = osc[partner[i]] if partner[i] >= 0 else None
        rows.append(
            {
                "undamped_hz": und.hz[i],
                "undamped_rad_s": und.omega[i],
                "damped_hz": dam.hz[j] if j is not None else np.nan,
                "damped_rad_s": dam.omega_d[j] if j is not None else np.nan,
                "decay_1_s": dam.decay[j] if j is not None else np.nan,
                "damping_ratio": dam.damping_ratio[j] if j is not None else np.nan,
                "mac": mac[i] if j is not None else np.nan,
                "dominant": names[int(np.argmax(np.abs(energy[:, i])))],
            }
        )
    table = pd.DataFrame(rows, index=pd.RangeIndex(1, n + 1, name="mode"))
    table.attrs["units"] = {
        "undamped_hz": "Hz",
        "undamped_rad_s": "rad/s",
        "damped_hz": "Hz",
        "damped_rad_s": "rad/s",
        "decay_1_s": "1/s",
        "damping_ratio": "1",
        "mac": "1",
    }
    return table
