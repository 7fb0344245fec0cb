"""Road profiles for vehicle models: height h(s) (m) and slope dh/ds (m/m) along the road.

One implementation of the road math, written once over a math namespace ``m`` (unit-form style: float
arithmetic, ``m.where``, table primitives) and evaluated three ways:

* with :data:`cosim_units.mathns.m` on floats: the Python runtime of the road unit (TsRoad);
* traced (the same ``m`` on :class:`cosim_units.trace.Sym` values): the native build of that unit;
* with :data:`NP`, a numpy namespace with the same functions on arrays: the profile classes below, used
  by cosim's monolithic references, reports and tests. Its table functions are vectorized twins of the
  primitives (:mod:`cosim_units.primitives`) with the same operations per element (tests check them equal).

The road functions (each returns ``(h, dh/ds)``) are :func:`sine`, :func:`parabola`, :func:`polynomial`,
:func:`table`, :func:`iso8608` (and its tabulated form :func:`iso8608_grid`, the road unit's), :func:`bump` and
the wrapper :func:`fade_in`. Loops over data (sum of sines, Horner, Clenshaw, cubic and quintic Hermite)
are table primitives; their tables come from the builders of
:mod:`cosim_units.primitives` (coefficient string, pchip node slopes, ISO 8608 waves with SplitMix64
phases and their FFT tabulation), so a seed gives the same ISO road in both runtimes and in the references.

Profiles (the road forms of the tractor-semitrailer report, Chapter IV, plus two common ones); the time
input of a wheel at speed V is G(t) = height(s0 + V t), dG/dt = V slope(s0 + V t):

- ``Sine``: a sinusoid of given amplitude and wavelength.
- ``Parabola``: the report's periodic concave up / concave down parabolas between tar strips.
- ``Polynomial``: coefficients up to degree 49 over a length, evaluated in a scaled variable.
- ``Table``: tabulated heights, linear or monotone cubic (pchip) interpolation, loadable from CSV.
- ``ISO8608``: random road of an ISO 8608 class, sum of sinusoids with random phases.
- ``Bump``: a single raised-cosine bump.
- ``FadeIn``: wraps any profile so that it starts flat and fades in smoothly over a given length.

``make_road(kind, **params)`` builds any of them by name.
"""

from __future__ import annotations

import csv
import inspect
import math
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from . import primitives
from .primitives import ISO8608_CLASSES, ISO8608_N0, TableError
from .trace import TableSym, table_call

ArrayLike = float | np.ndarray
_M = (0, 1, 0, 0, 0, 0, 0)
_ONE = (0, 0, 0, 0, 0, 0, 0)


def _tcall(m: Any, name: str, tab: Any, *args: Any, dim: tuple) -> Any:
    """Table primitive ``name`` through the namespace ``m``; traced with the result's dimension."""
    if isinstance(tab, TableSym):
        return table_call(f"cs_{name}", tab, *args, dim=dim)
    return getattr(m, name)(tab, *args)


def _mod(m: Any, a: Any, b: Any) -> Any:
    """a mod b for b > 0, in [0, b) (fmod, then one period added to a negative remainder)."""
    r = m.fmod(a, b)
    return m.where(r < 0.0, r + b, r)


# ----------------------------------------------------------------------------- the road functions


def sine(m: Any, s: Any, amplitude: Any, wavelength: Any, phase: Any) -> tuple[Any, Any]:
    """h = amplitude sin(2 pi s / wavelength + phase) (m; wavelength m, phase rad)."""
    k = 2.0 * m.pi / wavelength
    arg = k * s + phase
    return amplitude * m.sin(arg), amplitude * k * m.cos(arg)


def parabola(m: Any, s: Any, period: Any, amplitude: Any, strip_width: Any, sign: Any) -> tuple[Any, Any]:
    """Parabolic slabs between flat tar strips (report, Chapter IV): u = s mod period; flat for u < w, else
    sign amplitude 4 x (1 - x), x = (u - w) / (period - w) (sign +1: concave down, a hump)."""
    slab = period - strip_width
    u = _mod(m, s, period) - strip_width
    x = u / slab
    on = u >= 0.0
    h = m.where(on, 4.0 * x * (1.0 - x), 0.0)
    dh = m.where(on, 4.0 * (1.0 - 2.0 * x) / slab, 0.0)
    return sign * amplitude * h, sign * amplitude * dh


def polynomial(m: Any, tab: Any, s: Any, length: Any, chebyshev: Any) -> tuple[Any, Any]:
    """Polynomial road periodic with ``length`` (m), coefficients in m (table of
    primitives.build_road_polynomial): power basis in x = (s mod length) / length (Horner) or Chebyshev
    basis in 2 x - 1 (Clenshaw)."""
    x = _mod(m, s, length) / length
    t = 2.0 * x - 1.0
    h = m.where(chebyshev, _tcall(m, "clenshaw", tab, t, dim=_M), _tcall(m, "horner", tab, x, dim=_M))
    dh = m.where(chebyshev, 2.0 / length * _tcall(m, "clenshaw_slope", tab, t, dim=_M),
                 1.0 / length * _tcall(m, "horner_slope", tab, x, dim=_M))
    return h, dh


def table(m: Any, tab: Any, s: Any, pchip: Any, periodic: Any) -> tuple[Any, Any]:
    """Tabulated road (table of primitives.build_road_table): linear or pchip interpolation; end heights
    held outside (slope 0), or the table repeated with period x_last - x_first when ``periodic``."""
    x = m.where(periodic, _tcall(m, "wrap", tab, s, dim=_M), s)
    h = m.where(pchip, _tcall(m, "hermite", tab, x, dim=_M), _tcall(m, "linear", tab, x, dim=_M))
    dh = m.where(pchip, _tcall(m, "hermite_slope", tab, x, dim=_ONE), _tcall(m, "linear_slope", tab, x, dim=_ONE))
    return h, dh


def iso8608(m: Any, tab: Any, s: Any) -> tuple[Any, Any]:
    """ISO 8608 road as a sum of sines (table of primitives.build_road_iso8608)."""
    return _tcall(m, "sines", tab, s, dim=_M), _tcall(m, "sines_slope", tab, s, dim=_ONE)


def iso8608_grid(m: Any, tab: Any, s: Any) -> tuple[Any, Any]:
    """The same ISO 8608 road tabulated at initialization (table of primitives.build_road_iso8608_grid:
    heights, slopes and curvatures on a uniform periodic grid by inverse FFT) and interpolated by quintic
    Hermite: a few dozen flops per evaluation instead of a pass over every harmonic. Within 2e-10 (height)
    and 3e-8 (slope) of :func:`iso8608`, relative to the amplitudes, on the default 1000 m class C road
    (tests/test_tractor_reference.py)."""
    return _tcall(m, "quintic", tab, s, dim=_M), _tcall(m, "quintic_slope", tab, s, dim=_ONE)


def bump(m: Any, s: Any, amplitude: Any, length: Any, start: Any) -> tuple[Any, Any]:
    """Raised-cosine bump amplitude (1 - cos(2 pi x)) / 2, x = (s - start) / length in [0, 1], else 0."""
    x = (s - start) / length
    on = m.logical_and(x >= 0.0, x <= 1.0)
    h = m.where(on, 0.5 * amplitude * (1.0 - m.cos(2.0 * m.pi * x)), 0.0)
    dh = m.where(on, m.pi * amplitude / length * m.sin(2.0 * m.pi * x), 0.0)
    return h, dh


def fade_in(m: Any, s: Any, h: Any, dh: Any, length: Any, start: Any = 0.0) -> tuple[Any, Any]:
    """The road times the smooth step w = 10 x^3 - 15 x^4 + 6 x^5, x = clip((s - start) / length, 0, 1)
    (w, w', w'' continuous): flat before ``start``, the road itself beyond start + length."""
    x = m.clip((s - start) / length, 0.0, 1.0)
    w = x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x)
    dw = 30.0 * x * x * (1.0 - x) ** 2 / length
    return w * h, w * dh + dw * h


# ----------------------------------------------------------------------------- numpy namespace


def _rows(t: primitives.Table) -> np.ndarray:
    return np.asarray(t.data, float).reshape(t.rows, t.cols)


def _np_sines(t: primitives.Table, s: ArrayLike, col: int, func) -> np.ndarray:
    s = np.asarray(s, float)
    d = _rows(t)
    flat = s.reshape(-1)
    out = np.empty(flat.size)
    chunk = max(1, (1 << 20) // t.rows)
    for i0 in range(0, flat.size, chunk):
        arg = np.multiply.outer(flat[i0:i0 + chunk], d[:, 1]) + d[:, 2]
        out[i0:i0 + chunk] = np.cumsum(d[:, col] * func(arg), axis=1)[:, -1]  # sequential, row order
    return out.reshape(s.shape)


def _np_horner(t: primitives.Table, x: ArrayLike, col: int) -> np.ndarray:
    d = _rows(t)[:, col]
    x = np.asarray(x, float)
    acc = np.full(x.shape, d[-1])
    for i in range(t.rows - 2, -1, -1):
        acc = d[i] + acc * x
    return acc


def _np_clenshaw(t: primitives.Table, x: ArrayLike, col: int) -> np.ndarray:
    d = _rows(t)[:, col]
    x = np.asarray(x, float)
    n = t.rows
    if n == 1:
        return np.full(x.shape, d[0])
    if n == 2:
        return d[0] + d[1] * x
    x2 = 2.0 * x
    c0, c1 = np.full(x.shape, d[n - 2]), np.full(x.shape, d[n - 1])
    for i in range(n - 3, -1, -1):
        tmp = c0
        c0 = d[i] - c1
        c1 = tmp + c1 * x2
    return c0 + c1 * x


def _np_interval(t: primitives.Table, x: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    d = _rows(t)
    xs = d[:, 0]
    x = np.asarray(x, float)
    xc = np.where(x < xs[0], xs[0], x)
    xc = np.where(xc > xs[-1], xs[-1], xc)
    lo = np.clip(np.searchsorted(xs, xc, side="right") - 1, 0, t.rows - 2)
    return lo, (xc - xs[lo]) / (xs[lo + 1] - xs[lo]), d


def _np_inside(t: primitives.Table, x: ArrayLike) -> np.ndarray:
    x = np.asarray(x, float)
    return (x >= t.data[0]) & (x <= t.data[(t.rows - 1) * t.cols])


def _np_linear(t, x):
    lo, u, d = _np_interval(t, x)
    h0 = d[lo, 1]
    return h0 + u * (d[lo + 1, 1] - h0)


def _np_linear_slope(t, x):
    lo, _, d = _np_interval(t, x)
    return np.where(_np_inside(t, x), (d[lo + 1, 1] - d[lo, 1]) / (d[lo + 1, 0] - d[lo, 0]), 0.0)


def _np_hermite(t, x):
    lo, u, d = _np_interval(t, x)
    dx = d[lo + 1, 0] - d[lo, 0]
    u2 = u * u
    u3 = u * u * u
    hv = (2.0 * u3 - 3.0 * u2 + 1.0) * d[lo, 1] + (u3 - 2.0 * u2 + u) * dx * d[lo, 2]
    return hv + (-2.0 * u3 + 3.0 * u2) * d[lo + 1, 1] + (u3 - u2) * dx * d[lo + 1, 2]


def _np_hermite_slope(t, x):
    lo, u, d = _np_interval(t, x)
    dx = d[lo + 1, 0] - d[lo, 0]
    u2 = u * u
    dh = (6.0 * u2 - 6.0 * u) * (d[lo, 1] - d[lo + 1, 1]) / dx
    dh = dh + (3.0 * u2 - 4.0 * u + 1.0) * d[lo, 2] + (3.0 * u2 - 2.0 * u) * d[lo + 1, 2]
    return np.where(_np_inside(t, x), dh, 0.0)


def _np_wrap(t, x):
    x0 = t.data[0]
    p = t.data[(t.rows - 1) * t.cols] - x0
    r = np.fmod(np.asarray(x, float) - x0, p)
    return x0 + np.where(r < 0.0, r + p, r)


class NumpyMath:
    """The math namespace on numpy arrays (the profile classes): numpy ufuncs and vectorized twins of the
    table primitives (same operations per element as :mod:`cosim_units.primitives`)."""

    pi = math.pi
    sin, cos, fmod = staticmethod(np.sin), staticmethod(np.cos), staticmethod(np.fmod)
    where, logical_and, logical_or = staticmethod(np.where), staticmethod(np.logical_and), staticmethod(np.logical_or)

    @staticmethod
    def clip(x, lo, hi):
        """min(max(x, lo), hi), as cosim_units.mathns.m.clip."""
        return np.minimum(np.maximum(x, lo), hi)

    @staticmethod
    def sines(t, s):
        return _np_sines(t, s, 0, np.sin)

    @staticmethod
    def sines_slope(t, s):
        return _np_sines(t, s, 3, np.cos)

    horner = staticmethod(lambda t, x: _np_horner(t, x, 0))
    horner_slope = staticmethod(lambda t, x: _np_horner(t, x, 1))
    clenshaw = staticmethod(lambda t, x: _np_clenshaw(t, x, 0))
    clenshaw_slope = staticmethod(lambda t, x: _np_clenshaw(t, x, 1))
    linear = staticmethod(_np_linear)
    linear_slope = staticmethod(_np_linear_slope)
    hermite = staticmethod(_np_hermite)
    hermite_slope = staticmethod(_np_hermite_slope)
    wrap = staticmethod(_np_wrap)


NP = NumpyMath()


# ----------------------------------------------------------------------------- profile classes


class RoadProfile(Protocol):
    """Anything with a height h(s) in m and a slope dh/ds (s = distance along the road in m)."""

    def height(self, s: ArrayLike) -> ArrayLike: ...

    def slope(self, s: ArrayLike) -> ArrayLike: ...


def _out(s: ArrayLike, value: Any) -> ArrayLike:
    """Return a float for scalar input, an array otherwise."""
    value = np.asarray(value, float)
    return float(value) if np.ndim(s) == 0 else np.broadcast_to(value, np.shape(s)).copy()


class _Profile:
    """Height and slope from one road function evaluated with :data:`NP`."""

    def _eval(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def height_and_slope(self, s: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
        """Both at once, one evaluation."""
        h, dh = self._eval(np.asarray(s, float))
        return _out(s, h), _out(s, dh)

    def height(self, s: ArrayLike) -> ArrayLike:
        return self.height_and_slope(s)[0]

    def slope(self, s: ArrayLike) -> ArrayLike:
        return self.height_and_slope(s)[1]


class Sine(_Profile):
    """h(s) = amplitude * sin(2 pi s / wavelength + phase); amplitude and wavelength in m, phase in rad."""

    def __init__(self, amplitude: float, wavelength: float, phase: float = 0.0) -> None:
        if not wavelength > 0.0:
            raise ValueError(f"Sine: wavelength must be > 0 m, got {wavelength!r}")
        self.amplitude, self.wavelength, self.phase = float(amplitude), float(wavelength), float(phase)
        self.wavenumber = 2.0 * math.pi / self.wavelength  # rad/m

    def _eval(self, s):
        return sine(NP, s, self.amplitude, self.wavelength, self.phase)


class Parabola(_Profile):
    """Periodic parabolic slabs between tar strips (report, Chapter IV: period 15-50 ft).

    Within each period (m) the road is flat (h = 0) over the tar strip of width ``strip_width`` (m),
    from u = 0 to u = w (u = s mod period), and a parabola over the slab, u in [w, period], which is 0 at
    both ends and reaches ``amplitude`` (m) at mid-slab: concave 'down' raises the slab (a hump),
    concave 'up' sinks it (a dip). The height is continuous, the slope jumps at the strip edges.
    """

    def __init__(self, period: float, amplitude: float, strip_width: float = 0.0, concave: str = "down") -> None:
        if not period > 0.0:
            raise ValueError(f"Parabola: period must be > 0 m, got {period!r}")
        if not 0.0 <= strip_width < period:
            raise ValueError(
                f"Parabola: strip_width must be in [0, period), got {strip_width!r} with period {period!r}"
            )
        if concave not in ("up", "down"):
            raise ValueError(f"Parabola: concave must be 'up' or 'down', got {concave!r}")
        self.period, self.amplitude, self.strip_width = float(period), float(amplitude), float(strip_width)
        self.concave = concave
        self._sign = 1.0 if concave == "down" else -1.0

    def _eval(self, s):
        return parabola(NP, s, self.period, self.amplitude, self.strip_width, self._sign)


class Polynomial(_Profile):
    """Polynomial road of degree <= 49 over ``length`` (m), periodic with that length (report, Ch. IV).

    The polynomial is written in a scaled variable so that high degrees stay well conditioned:
    ``basis='power'``: h = sum c_k x^k with x = (s mod length) / length in [0, 1) (Horner);
    ``basis='chebyshev'``: h = sum c_k T_k(t) with t = 2 x - 1 in [-1, 1) (Clenshaw).
    Coefficients are in m.
    """

    max_degree = primitives.MAX_POLYNOMIAL_DEGREE

    def __init__(self, coefficients: list[float] | np.ndarray, length: float, basis: str = "power") -> None:
        c = np.asarray(coefficients, float)
        if c.ndim != 1 or c.size == 0:
            raise ValueError("Polynomial: coefficients must be a non-empty 1-D list")
        if c.size > self.max_degree + 1:
            raise ValueError(
                f"Polynomial: degree {c.size - 1} exceeds the maximum {self.max_degree} ({c.size} coefficients given)"
            )
        if not np.all(np.isfinite(c)):
            raise ValueError("Polynomial: coefficients must be finite")
        if not length > 0.0:
            raise ValueError(f"Polynomial: length must be > 0 m, got {length!r}")
        if basis not in ("power", "chebyshev"):
            raise ValueError(f"Polynomial: basis must be 'power' or 'chebyshev', got {basis!r}")
        self.coefficients, self.length, self.basis = c, float(length), basis
        self.table = primitives.polynomial_table([float(v) for v in c], basis == "chebyshev")

    def _eval(self, s):
        return polynomial(NP, self.table, s, self.length, self.basis == "chebyshev")


class Table(_Profile):
    """Tabulated road heights (m) at increasing distances (m), interpolated.

    ``interpolation='linear'`` (slope piecewise constant) or ``'pchip'`` (monotone cubic Hermite,
    Fritsch-Carlson, continuous slope, no overshoot). Outside the table the end heights are held
    (slope 0), unless ``periodic=True``: then the table is repeated with period distances[-1] - distances[0]
    (the first and last heights should then be equal).
    """

    def __init__(
        self,
        distances: list[float] | np.ndarray,
        heights: list[float] | np.ndarray,
        interpolation: str = "linear",
        periodic: bool = False,
    ) -> None:
        d = np.asarray(distances, float)
        h = np.asarray(heights, float)
        if d.ndim != 1 or d.shape != h.shape:
            raise ValueError(f"Table: distances and heights must be 1-D of equal length, got {d.shape} and {h.shape}")
        if d.size < 2:
            raise ValueError(f"Table: need at least 2 points, got {d.size}")
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(h))):
            raise ValueError("Table: distances and heights must be finite")
        if np.any(np.diff(d) <= 0.0):
            i = int(np.argmax(np.diff(d) <= 0.0))
            raise ValueError(f"Table: distances must be strictly increasing (row {i + 1}: {d[i]!r} -> {d[i + 1]!r})")
        if interpolation not in ("linear", "pchip"):
            raise ValueError(f"Table: interpolation must be 'linear' or 'pchip', got {interpolation!r}")
        self.distances, self.heights = d, h
        self.interpolation = interpolation
        self.periodic = bool(periodic)
        self.table = primitives.hermite_table(d.tolist(), h.tolist(), interpolation == "pchip")

    def _eval(self, s):
        return table(NP, self.table, s, self.interpolation == "pchip", self.periodic)

    @classmethod
    def from_csv(cls, path: str | Path, interpolation: str = "linear", periodic: bool = False) -> Table:
        """Load a two-column CSV file: distance (m), height (m); an optional header row is skipped.

        Errors name the file and the offending line.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ValueError(f"road table {path}: cannot read file ({exc.strerror or exc})") from exc
        rows: list[tuple[float, float]] = []
        for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
            cells = [c.strip() for c in row]
            if not cells or all(c == "" for c in cells) or cells[0].startswith("#"):
                continue
            if len(cells) < 2:
                raise ValueError(
                    f"road table {path}, line {lineno}: expected 2 columns (distance, height), got {row!r}"
                )
            try:
                rows.append((float(cells[0]), float(cells[1])))
            except ValueError:
                if not rows and lineno == 1:
                    continue  # header row
                raise ValueError(f"road table {path}, line {lineno}: not a number in {row!r}") from None
        if len(rows) < 2:
            raise ValueError(f"road table {path}: need at least 2 data rows, found {len(rows)}")
        data = np.array(rows)
        try:
            return cls(data[:, 0], data[:, 1], interpolation=interpolation, periodic=periodic)
        except ValueError as exc:
            raise ValueError(f"road table {path}: {exc}") from None


#: ISO 8608 displacement PSD Gd(n0) at n0 = 0.1 cycles/m, geometric mean of each class, m^3.
ISO8608_GD0 = {c: 16e-6 * 4.0**i for i, c in enumerate(ISO8608_CLASSES)}


class ISO8608(_Profile):
    """Random road of ISO 8608 class 'A'..'H' as a sum of sinusoids, deterministic from ``seed``.

    PSD Gd(n) = Gd(n0) (n / n0)^-2, n0 = 0.1 cycles/m, Gd(n0) = ISO8608_GD0[road_class] (m^3).
    The spatial frequencies are harmonics k / length (cycles/m) in [n_min, n_max], so the road is
    periodic with ``length`` (m). With ``n_waves=None`` all harmonics in the band are used; otherwise
    about ``n_waves`` harmonics spaced geometrically, each standing for the band between its neighbours.
    Wave i has amplitude sqrt(2 Gd(n_i) dn_i) and phase 2 pi u_i, u_i from SplitMix64 seeded with
    ``seed`` (primitives.iso8608_table, the same table as the road unit's in both runtimes).
    """

    n0 = ISO8608_N0  # cycles/m

    def __init__(
        self,
        road_class: str = "A",
        seed: int = 0,
        length: float = 1000.0,
        n_waves: int | None = None,
        n_min: float = 0.011,
        n_max: float = 2.83,
    ) -> None:
        if n_waves is not None and n_waves < 1:
            raise ValueError(f"ISO8608: n_waves must be >= 1, got {n_waves!r}")
        try:
            self.table = primitives.iso8608_table(road_class, float(seed), float(length),
                                                  0.0 if n_waves is None else float(n_waves), n_min, n_max)
        except TableError as exc:
            raise ValueError(str(exc)) from None
        self.road_class, self.seed, self.length = road_class, int(seed), float(length)
        self.gd0 = ISO8608_GD0[road_class]
        waves = _rows(self.table)
        self.amplitudes = waves[:, 0].copy()  # m
        self._w = waves[:, 1].copy()  # rad/m
        self.frequencies = self._w / (2.0 * math.pi)  # cycles/m
        self.phases = waves[:, 2].copy()  # rad

    def psd(self, n: ArrayLike) -> ArrayLike:
        """Target displacement PSD Gd(n) in m^3 at spatial frequency n (cycles/m)."""
        return self.gd0 * (np.asarray(n, float) / self.n0) ** -2

    def _eval(self, s):
        return iso8608(NP, self.table, s)


class Bump(_Profile):
    """Single raised-cosine bump: h = amplitude (1 - cos(2 pi (s - start) / length)) / 2 for
    start <= s <= start + length, 0 elsewhere (m); height and slope continuous."""

    def __init__(self, amplitude: float, length: float, start: float = 0.0) -> None:
        if not length > 0.0:
            raise ValueError(f"Bump: length must be > 0 m, got {length!r}")
        self.amplitude, self.length, self.start = float(amplitude), float(length), float(start)

    def _eval(self, s):
        return bump(NP, s, self.amplitude, self.length, self.start)


class FadeIn(_Profile):
    """A road that starts flat: h(s) = w(s) road.h(s) with the smooth step w = 0 for s <= start,
    w = 10 x^3 - 15 x^4 + 6 x^5 (x = (s - start) / length) over ``length`` m, 1 beyond (w, w', w'' continuous).

    A vehicle at rest in its static position on the flat part starts without a jolt (all axles on h = 0).
    """

    def __init__(self, road: RoadProfile, length: float, start: float = 0.0) -> None:
        if not length > 0.0:
            raise ValueError(f"FadeIn: length must be > 0 m, got {length!r}")
        self.road, self.length, self.start = road, float(length), float(start)

    def _eval(self, s):
        h, dh = (np.asarray(v, float) for v in height_and_slope(self.road, s))
        return fade_in(NP, s, h, dh, self.length, self.start)


def height_and_slope(road: RoadProfile, s: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
    """Height (m) and slope dh/ds of ``road`` at ``s`` (m), in one evaluation where the profile offers one."""
    both = getattr(road, "height_and_slope", None)
    return both(s) if both is not None else (road.height(s), road.slope(s))


ROAD_KINDS: dict[str, type] = {
    "sine": Sine,
    "parabola": Parabola,
    "polynomial": Polynomial,
    "table": Table,
    "iso8608": ISO8608,
    "bump": Bump,
}


def make_road(kind: str, **params: object) -> RoadProfile:
    """Build a road profile by kind name (sine, parabola, polynomial, table, iso8608, bump).

    For ``kind='table'`` a ``path`` parameter loads a CSV file (see ``Table.from_csv``).
    Raises ValueError for an unknown kind or unknown / missing parameters.
    """
    key = str(kind).lower()
    if key not in ROAD_KINDS:
        raise ValueError(f"unknown road kind {kind!r}; expected one of {', '.join(ROAD_KINDS)}")
    cls = ROAD_KINDS[key]
    factory = cls.from_csv if key == "table" and "path" in params else cls
    sig = inspect.signature(factory)
    unknown = sorted(set(params) - set(sig.parameters))
    if unknown:
        raise ValueError(
            f"road kind {key!r}: unknown parameter(s) {', '.join(unknown)}; accepted: {', '.join(sig.parameters)}"
        )
    try:
        sig.bind(**params)
    except TypeError as exc:
        raise ValueError(f"road kind {key!r}: {exc}; accepted: {', '.join(sig.parameters)}") from None
    return factory(**params)
