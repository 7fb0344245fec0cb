"""Fourier series of a periodic road and the report's Bode-peak check (Chapter IV item 6).

A road of period P (m) is expanded as h(s) = a0 + sum_n (a_n cos(n k s) + b_n sin(n k s)), k = 2 pi / P
(a0 is the mean height). At speed V term n enters the vehicle at the circular frequency
omega_n = n k V (rad/s). The report prints the first five terms, superposes a few, and lists every one of
the first fifty Fourier frequencies lying within 5 rad/s of a relative maximum of a Bode curve.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pandas as pd


@dataclasses.dataclass(frozen=True)
class FourierSeries:
    """Fourier coefficients of a periodic road: period (m), a0 (m, mean), a[n-1], b[n-1] (m), n = 1..N."""

    period: float
    a0: float
    a: np.ndarray
    b: np.ndarray

    @property
    def n_terms(self) -> int:
        return int(self.a.size)

    @property
    def wavenumbers(self) -> np.ndarray:
        """n k = 2 pi n / period (rad/m), n = 1..N."""
        return 2.0 * np.pi * np.arange(1, self.n_terms + 1) / self.period

    def frequencies(self, speed: float) -> np.ndarray:
        """Circular frequencies n k V (rad/s) of the terms at vehicle speed V (m/s)."""
        return self.wavenumbers * speed

    def amplitudes(self) -> np.ndarray:
        """sqrt(a_n^2 + b_n^2) (m)."""
        return np.hypot(self.a, self.b)

    def height(self, s: float | np.ndarray, n_terms: int | None = None) -> np.ndarray:
        """Partial sum with the first ``n_terms`` terms (default all) at distances s (m)."""
        n = self.n_terms if n_terms is None else n_terms
        if not 0 <= n <= self.n_terms:
            raise ValueError(f"n_terms must be in 0..{self.n_terms}, got {n!r}")
        arg = np.multiply.outer(np.asarray(s, float), self.wavenumbers[:n])
        return self.a0 + np.cos(arg) @ self.a[:n] + np.sin(arg) @ self.b[:n]

    def table(self, speed: float, n_terms: int = 5) -> pd.DataFrame:
        """The first terms (report prints five): n, omega (rad/s) at ``speed``, a_n, b_n, amplitude (m)."""
        n = min(n_terms, self.n_terms)
        return pd.DataFrame(
            {
                "n": np.arange(1, n + 1),
                "omega": self.frequencies(speed)[:n],
                "a": self.a[:n],
                "b": self.b[:n],
                "amplitude": self.amplitudes()[:n],
            }
        )


def fourier_series(
    height: Callable[[np.ndarray], np.ndarray], period: float, n_terms: int, n_samples: int = 2**16
) -> FourierSeries:
    """First ``n_terms`` Fourier coefficients of a periodic height(s) (m) with ``period`` (m).

    Computed by the FFT of n_samples equally spaced samples over one period (trapezoidal rule, exact up to
    aliasing; the error decays like n_samples^-2 for a continuous road with slope jumps).
    """
    if not period > 0.0:
        raise ValueError(f"period must be > 0 m, got {period!r}")
    if not 0 < n_terms < n_samples // 2:
        raise ValueError(f"need 0 < n_terms < n_samples / 2, got {n_terms!r} and {n_samples!r}")
    s = np.arange(n_samples) * (period / n_samples)
    c = np.fft.rfft(np.asarray(height(s), float)) / n_samples
    return FourierSeries(
        period=float(period), a0=float(c[0].real), a=2.0 * c[1 : n_terms + 1].real, b=-2.0 * c[1 : n_terms + 1].imag
    )


def fourier_near_maxima(
    maxima: pd.DataFrame, series: FourierSeries, n_terms: int = 50, tolerance: float = 5.0
) -> pd.DataFrame:
    """Fourier frequencies (first ``n_terms``) within ``tolerance`` rad/s of a Bode relative maximum.

    ``maxima``: a frame with columns speed (m/s), output, omega (rad/s), e.g. from
    ``frequency.bode_maxima``. Returns one row per match: speed, output, omega_max (rad/s), n, omega_n
    (rad/s), amplitude (m) of term n, distance (rad/s).
    """
    n = min(n_terms, series.n_terms)
    amp = series.amplitudes()[:n]
    rows = []
    for rec in maxima.itertuples(index=False):
        wn = series.frequencies(rec.speed)[:n]
        for j in np.flatnonzero(np.abs(wn - rec.omega) <= tolerance):
            rows.append(
                {
                    "speed": rec.speed,
                    "output": rec.output,
                    "omega_max": rec.omega,
                    "n": int(j + 1),
                    "omega_n": wn[j],
                    "amplitude": amp[j],
                    "distance": abs(wn[j] - rec.omega),
                }
            )
    return pd.DataFrame(rows, columns=["speed", "output", "omega_max", "n", "omega_n", "amplitude", "distance"])
