"""Pavement loads and ride comfort: dynamic load coefficient, ISO 2631-1 frequency weightings, RMS.

Generic over any vehicle (SI units):

* :func:`dynamic_load_coefficient`: DLC = std(dynamic tyre force) / static tyre load (dimensionless).
* :func:`weighting`: the complex frequency weighting H(j 2 pi f) of ISO 2631-1:1997 Annex A, built from
  the standard's filter definitions: band limiting high-pass (f1) and low-pass (f2), second order
  Butterworth (Q = 1/sqrt(2)); acceleration-velocity transition Ht = (1 + p/w3) / (1 + p/(Q4 w4) +
  (p/w4)^2); upward step Hs = (1 + p/(Q5 w5) + (p/w5)^2) / (1 + p/(Q6 w6) + (p/w6)^2) (w5/w6)^2
  (p = j 2 pi f, w_i = 2 pi f_i). ``Wk`` (vertical, z, seated) and ``Wd`` (horizontal, x and y) with the
  constants of Table A.1 (:data:`ISO2631_WEIGHTINGS`).
* :func:`weigh`: a sampled acceleration filtered by a weighting (exact frequency-domain filter of the
  record, taken as periodic after removing its mean), :func:`weighted_rms` (ISO 2631-1 eq. (1) of the
  weighted signal), :func:`spectrum` (one-sided amplitude spectrum, unweighted and weighted).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: ISO 2631-1:1997 Table A.1: f1, f2 (band limiting), f3, f4, Q4 (a-v transition), f5, Q5, f6, Q6 (upward
#: step; None: no step). Frequencies in Hz.
ISO2631_WEIGHTINGS: dict[str, dict[str, float | None]] = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63, "f5": 2.37, "Q5": 0.91, "f6": 3.35,
           "Q6": 0.91},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "Q4": 0.63, "f5": None, "Q5": None, "f6": None,
           "Q6": None},
}


def weighting(f: float | Sequence[float] | np.ndarray, kind: str = "Wk", band_limiting: bool = True) -> np.ndarray:
    """Complex ISO 2631-1 weighting H(j 2 pi f) at frequencies ``f`` (Hz); |H| is the weighting factor.

    ``band_limiting=False`` leaves out the 0.4 Hz high-pass and 100 Hz low-pass (the "frequency
    weighting" proper, Ht Hs). f = 0 gives 0 with band limiting (high-pass).
    """
    if kind not in ISO2631_WEIGHTINGS:
        raise ValueError(f"unknown ISO 2631 weighting {kind!r}; expected one of {', '.join(ISO2631_WEIGHTINGS)}")
    c = ISO2631_WEIGHTINGS[kind]
    p = 2j * np.pi * np.asarray(f, float)
    w = {k: 2.0 * np.pi * v for k, v in c.items() if k.startswith("f") and v is not None}
    q = 1.0 / np.sqrt(2.0)
    h = np.ones_like(p)
    if band_limiting:
        h = h * p**2 / (p**2 + p * w["f1"] / q + w["f1"] ** 2)  # high-pass Hh
        h = h * 1.0 / (1.0 + p / (q * w["f2"]) + (p / w["f2"]) ** 2)  # low-pass Hl
    h = h * (1.0 + p / w["f3"]) / (1.0 + p / (c["Q4"] * w["f4"]) + (p / w["f4"]) ** 2)  # transition Ht
    if c["f5"] is not None:
        num = 1.0 + p / (c["Q5"] * w["f5"]) + (p / w["f5"]) ** 2
        den = 1.0 + p / (c["Q6"] * w["f6"]) + (p / w["f6"]) ** 2
        h = h * num / den * (w["f5"] / w["f6"]) ** 2  # upward step Hs
    return h


def weigh(a: Sequence[float] | np.ndarray, dt: float, kind: str = "Wk") -> np.ndarray:
    """Acceleration samples ``a`` (m/s2, spacing ``dt`` s) filtered by the weighting ``kind`` (m/s2).

    Frequency-domain filtering of the record minus its mean (the high-pass removes the mean anyway),
    treated as one period; exact for periodic records, edge effects of order 1/(f1 T) otherwise.
    """
    a = np.asarray(a, float)
    if a.ndim != 1 or a.size < 2 or not dt > 0.0:
        raise ValueError("weigh: need a 1-D signal of >= 2 samples and dt > 0 s")
    f = np.fft.rfftfreq(a.size, dt)
    spec = np.fft.rfft(a - a.mean())
    return np.fft.irfft(spec * weighting(f, kind), n=a.size)


def rms(x: Sequence[float] | np.ndarray) -> float:
    """Root mean square."""
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(x * x)))


def weighted_rms(a: Sequence[float] | np.ndarray, dt: float, kind: str = "Wk") -> float:
    """ISO 2631-1 weighted RMS acceleration a_w (m/s2), eq. (1), of the samples ``a`` (spacing dt s)."""
    return rms(weigh(a, dt, kind))


def spectrum(a: Sequence[float] | np.ndarray, dt: float, kind: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum (m/s2 per line) of ``a`` minus its mean; weighted by ``kind`` if given.

    Returns frequencies (Hz) and amplitudes: a sinusoid of amplitude A on a line shows as A.
    """
    a = np.asarray(a, float)
    f = np.fft.rfftfreq(a.size, dt)
    amp = np.abs(np.fft.rfft(a - a.mean())) * 2.0 / a.size
    amp[0] /= 2.0
    if kind is not None:
        amp = amp * np.abs(weighting(f, kind))
    return f, amp


def dynamic_load_coefficient(force: Sequence[float] | np.ndarray, static_load: float) -> float:
    """DLC = std(dynamic tyre force) / static tyre load (1): ``force`` the dynamic part (N) or the total
    force (its mean does not change the standard deviation), ``static_load`` > 0 (N)."""
    if not static_load > 0.0:
        raise ValueError(f"static tyre load must be > 0 N, got {static_load!r}")
    return float(np.std(np.asarray(force, float)) / static_load)
