"""Road profiles for vehicle models: height h(s) and slope dh/ds along the road.

Pure numpy (no cosim, no scipy): this module is bundled inside FMUs.

Every profile is a small object with two vectorized methods, ``height(s)`` (m) and ``slope(s)``
(dh/ds, m/m), where ``s`` is the distance along the road in m (scalar or array). The time input of a
wheel moving at speed V is G(t) = height(s0 + V t) and dG/dt = V slope(s0 + V t).

Profiles (the road forms of the tractor-semitrailer report, Chapter IV, plus two common ones):

- ``Sine``: a sinusoid of given amplitude and wavelength.
- ``Parabola``: the report's periodic concave up / concave down parabolas between tar strips.
- ``Polynomial``: coefficients up to degree 49 over a length, evaluated in a scaled variable.
- ``Table``: tabulated heights, linear or monotone cubic interpolation, loadable from CSV.
- ``ISO8608``: random road of an ISO 8608 class, sum of sinusoids with random phases.
- ``Bump``: a single raised-cosine bump.
- ``FadeIn``: wraps any profile so that it starts flat and fades in smoothly over a given length.

``make_road(kind, **params)`` builds any of them by name.
"""

from __future__ import annotations

import csv
import inspect
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.polynomial import chebyshev, polynomial

ArrayLike = float | np.ndarray


class RoadProfile(Protocol):
    """Anything with a height h(s) in m and a slope dh/ds (s = distance along the road in m)."""

    def height(self, s: ArrayLike) -> ArrayLike: ...

    def slope(self, s: ArrayLike) -> ArrayLike: ...


def _out(s: ArrayLike, value: np.ndarray) -> ArrayLike:
    """Return a float for scalar input, an array otherwise."""
    return float(value) if np.ndim(s) == 0 else value


class Sine:
    """h(s) = amplitude * sin(2 pi s / wavelength + phase); amplitude and wavelength in m, phase in rad."""

    def __init__(self, amplitude: float, wavelength: float, phase: float = 0.0) -> None:
        if not wavelength > 0.0:
            raise ValueError(f"Sine: wavelength must be > 0 m, got {wavelength!r}")
        self.amplitude = float(amplitude)
        self.wavelength = float(wavelength)
        self.phase = float(phase)
        self.wavenumber = 2.0 * np.pi / self.wavelength  # rad/m

    def height(self, s: ArrayLike) -> ArrayLike:
        return _out(s, self.amplitude * np.sin(self.wavenumber * np.asarray(s, float) + self.phase))

    def slope(self, s: ArrayLike) -> ArrayLike:
        k = self.wavenumber
        return _out(s, self.amplitude * k * np.cos(k * np.asarray(s, float) + self.phase))


class Parabola:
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
        self.period = float(period)
        self.amplitude = float(amplitude)
        self.strip_width = float(strip_width)
        self.concave = concave
        self._sign = 1.0 if concave == "down" else -1.0
        self._slab = self.period - self.strip_width

    def _local(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Position on the slab scaled to [0, 1], and a mask of points on the slab."""
        u = np.mod(np.asarray(s, float), self.period) - self.strip_width
        return u / self._slab, u >= 0.0

    def height(self, s: ArrayLike) -> ArrayLike:
        x, on_slab = self._local(s)
        h = np.where(on_slab, 4.0 * x * (1.0 - x), 0.0)
        return _out(s, self._sign * self.amplitude * h)

    def slope(self, s: ArrayLike) -> ArrayLike:
        x, on_slab = self._local(s)
        dh = np.where(on_slab, 4.0 * (1.0 - 2.0 * x) / self._slab, 0.0)
        return _out(s, self._sign * self.amplitude * dh)


class Polynomial:
    """Polynomial road of degree <= 49 over ``length`` (m), periodic with that length (report, Ch. IV).

    The polynomial is written in a scaled variable so that high degrees stay well conditioned:
    ``basis='power'``: h = sum c_k x^k with x = (s mod length) / length in [0, 1) (Horner);
    ``basis='chebyshev'``: h = sum c_k T_k(t) with t = 2 x - 1 in [-1, 1) (Clenshaw).
    Coefficients are in m.
    """

    max_degree = 49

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
        self.coefficients = c
        self.length = float(length)
        self.basis = basis
        if basis == "power":
            self._val, self._scale = polynomial.polyval, 1.0 / self.length
            self._dcoef = polynomial.polyder(c)
        else:
            self._val, self._scale = chebyshev.chebval, 2.0 / self.length
            self._dcoef = chebyshev.chebder(c)

    def _var(self, s: ArrayLike) -> np.ndarray:
        x = np.mod(np.asarray(s, float), self.length) / self.length
        return x if self.basis == "power" else 2.0 * x - 1.0

    def height(self, s: ArrayLike) -> ArrayLike:
        return _out(s, np.asarray(self._val(self._var(s), self.coefficients)))

    def slope(self, s: ArrayLike) -> ArrayLike:
        return _out(s, self._scale * np.asarray(self._val(self._var(s), self._dcoef)))


class Table:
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
        self._dx = np.diff(d)
        self._secant = np.diff(h) / self._dx
        self._m = self._pchip_slopes() if interpolation == "pchip" else None

    def _pchip_slopes(self) -> np.ndarray:
        """Node slopes of the monotone cubic Hermite interpolant (Fritsch & Carlson 1980)."""
        dx, dl = self._dx, self._secant
        m = np.zeros(dl.size + 1)
        if dl.size == 1:
            m[:] = dl[0]
            return m
        w1, w2 = 2.0 * dx[1:] + dx[:-1], dx[1:] + 2.0 * dx[:-1]
        same = dl[:-1] * dl[1:] > 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            hm = (w1 + w2) / (w1 / dl[:-1] + w2 / dl[1:])
        m[1:-1] = np.where(same, hm, 0.0)
        for end, (h0, h1, d0, d1) in ((0, (dx[0], dx[1], dl[0], dl[1])), (-1, (dx[-1], dx[-2], dl[-1], dl[-2]))):
            v = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
            if np.sign(v) != np.sign(d0):
                v = 0.0
            elif np.sign(d0) != np.sign(d1) and abs(v) > abs(3.0 * d0):
                v = 3.0 * d0
            m[end] = v
        return m

    def _locate(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interval index, local coordinate in [0, 1] and a mask of points inside the table."""
        x = np.asarray(s, float)
        d = self.distances
        if self.periodic:
            x = d[0] + np.mod(x - d[0], d[-1] - d[0])
        inside = (x >= d[0]) & (x <= d[-1])
        xc = np.clip(x, d[0], d[-1])
        i = np.clip(np.searchsorted(d, xc, side="right") - 1, 0, d.size - 2)
        return i, (xc - d[i]) / self._dx[i], inside

    def height(self, s: ArrayLike) -> ArrayLike:
        i, t, _ = self._locate(s)
        h0, h1 = self.heights[i], self.heights[i + 1]
        if self._m is None:
            return _out(s, h0 + t * (h1 - h0))
        dx = self._dx[i]
        t2, t3 = t * t, t * t * t
        hv = (2 * t3 - 3 * t2 + 1) * h0 + (t3 - 2 * t2 + t) * dx * self._m[i]
        hv = hv + (-2 * t3 + 3 * t2) * h1 + (t3 - t2) * dx * self._m[i + 1]
        return _out(s, hv)

    def slope(self, s: ArrayLike) -> ArrayLike:
        i, t, inside = self._locate(s)
        if self._m is None:
            dh = self._secant[i]
        else:
            dx, t2 = self._dx[i], t * t
            dh = (6 * t2 - 6 * t) * (self.heights[i] - self.heights[i + 1]) / dx
            dh = dh + (3 * t2 - 4 * t + 1) * self._m[i] + (3 * t2 - 2 * t) * self._m[i + 1]
        return _out(s, np.where(inside, dh, 0.0))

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
ISO8608_GD0 = {c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")}


class ISO8608:
    """Random road of ISO 8608 class 'A'..'H' as a sum of sinusoids, deterministic from ``seed``.

    PSD Gd(n) = Gd(n0) (n / n0)^-2, n0 = 0.1 cycles/m, Gd(n0) = ISO8608_GD0[road_class] (m^3).
    The spatial frequencies are harmonics k / length (cycles/m) in [n_min, n_max], so the road is
    periodic with ``length`` (m). With ``n_waves=None`` all harmonics in the band are used; otherwise
    ``n_waves`` harmonics spaced geometrically, each standing for the band between its neighbours.
    Wave i has amplitude sqrt(2 Gd(n_i) dn_i) and a uniform random phase.
    """

    n0 = 0.1  # cycles/m

    def __init__(
        self,
        road_class: str = "A",
        seed: int = 0,
        length: float = 1000.0,
        n_waves: int | None = None,
        n_min: float = 0.011,
        n_max: float = 2.83,
    ) -> None:
        if road_class not in ISO8608_GD0:
            raise ValueError(f"ISO8608: road_class must be one of {''.join(ISO8608_GD0)}, got {road_class!r}")
        if not length > 0.0:
            raise ValueError(f"ISO8608: length must be > 0 m, got {length!r}")
        if not 0.0 < n_min < n_max:
            raise ValueError(f"ISO8608: need 0 < n_min < n_max (cycles/m), got {n_min!r}, {n_max!r}")
        k_lo, k_hi = max(1, int(np.ceil(n_min * length))), int(np.floor(n_max * length))
        if k_hi < k_lo:
            raise ValueError(f"ISO8608: no harmonic of 1/length = {1 / length:g} cycles/m in [{n_min}, {n_max}]")
        if n_waves is None:
            k = np.arange(k_lo, k_hi + 1, dtype=float)
        else:
            if n_waves < 1:
                raise ValueError(f"ISO8608: n_waves must be >= 1, got {n_waves!r}")
            k = np.unique(np.round(np.geomspace(k_lo, k_hi, n_waves)))
        edges = np.concatenate(([k[0] - 0.5], 0.5 * (k[1:] + k[:-1]), [k[-1] + 0.5]))
        self.road_class, self.seed, self.length = road_class, int(seed), float(length)
        self.gd0 = ISO8608_GD0[road_class]
        self.frequencies = k / self.length  # cycles/m
        dn = np.diff(edges) / self.length
        self.amplitudes = np.sqrt(2.0 * self.psd(self.frequencies) * dn)  # m
        self.phases = np.random.default_rng(self.seed).uniform(0.0, 2.0 * np.pi, k.size)
        self._w = 2.0 * np.pi * self.frequencies  # rad/m

    def psd(self, n: ArrayLike) -> ArrayLike:
        """Target displacement PSD Gd(n) in m^3 at spatial frequency n (cycles/m)."""
        return self.gd0 * (np.asarray(n, float) / self.n0) ** -2

    def _arg(self, s: ArrayLike) -> np.ndarray:
        return np.multiply.outer(np.asarray(s, float), self._w) + self.phases

    def height(self, s: ArrayLike) -> ArrayLike:
        return _out(s, np.sin(self._arg(s)) @ self.amplitudes)

    def slope(self, s: ArrayLike) -> ArrayLike:
        return _out(s, np.cos(self._arg(s)) @ (self.amplitudes * self._w))

    def height_and_slope(self, s: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
        """Both at once: one argument matrix for the sine and cosine sums."""
        arg = self._arg(s)
        return _out(s, np.sin(arg) @ self.amplitudes), _out(s, np.cos(arg) @ (self.amplitudes * self._w))


class Bump:
    """Single raised-cosine bump: h = amplitude (1 - cos(2 pi (s - start) / length)) / 2 for
    start <= s <= start + length, 0 elsewhere (m); height and slope continuous."""

    def __init__(self, amplitude: float, length: float, start: float = 0.0) -> None:
        if not length > 0.0:
            raise ValueError(f"Bump: length must be > 0 m, got {length!r}")
        self.amplitude, self.length, self.start = float(amplitude), float(length), float(start)

    def _x(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        x = (np.asarray(s, float) - self.start) / self.length
        return x, (x >= 0.0) & (x <= 1.0)

    def height(self, s: ArrayLike) -> ArrayLike:
        x, on = self._x(s)
        return _out(s, np.where(on, 0.5 * self.amplitude * (1.0 - np.cos(2.0 * np.pi * x)), 0.0))

    def slope(self, s: ArrayLike) -> ArrayLike:
        x, on = self._x(s)
        return _out(s, np.where(on, np.pi * self.amplitude / self.length * np.sin(2.0 * np.pi * x), 0.0))


class FadeIn:
    """A road that starts flat: h(s) = w(s) road.h(s) with the smooth step w = 0 for s <= start,
    w = 10 x^3 - 15 x^4 + 6 x^5 (x = (s - start) / length) over ``length`` m, 1 beyond (w, w', w'' continuous).

    A vehicle at rest in its static position on the flat part starts without a jolt (all axles on h = 0).
    """

    def __init__(self, road: RoadProfile, length: float, start: float = 0.0) -> None:
        if not length > 0.0:
            raise ValueError(f"FadeIn: length must be > 0 m, got {length!r}")
        self.road, self.length, self.start = road, float(length), float(start)

    def _w(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        x = np.clip((np.asarray(s, float) - self.start) / self.length, 0.0, 1.0)
        w = x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x)
        dw = 30.0 * x * x * (1.0 - x) ** 2 / self.length
        return w, dw

    def height(self, s: ArrayLike) -> ArrayLike:
        w, _ = self._w(s)
        return _out(s, w * np.asarray(self.road.height(s), float))

    def slope(self, s: ArrayLike) -> ArrayLike:
        return self.height_and_slope(s)[1]

    def height_and_slope(self, s: ArrayLike) -> tuple[ArrayLike, ArrayLike]:
        """Both at once, the wrapped road evaluated once."""
        w, dw = self._w(s)
        h, dh = (np.asarray(v, float) for v in height_and_slope(self.road, s))
        return _out(s, w * h), _out(s, w * dh + dw * h)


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
