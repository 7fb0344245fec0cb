"""Tables and the math-namespace functions that read them, in float Python (the Python runtime).

A :class:`Table` is a row-major matrix of floats built once at initialization by a *table builder*
(:data:`BUILDERS`) from parameters: e.g. ``csv`` reads a CSV file. Each function here has a C twin of
the same name with a ``cs_`` prefix in ``src/cosim/build/native/runtime.h``, written with the same operations
in the same order, so both runtimes agree to the last bit.

Adding a table function: write it here, list it in :data:`TABLE_FUNCTIONS`, write ``cs_<name>`` in
runtime.h. Adding a builder: write ``build_<name>(*args, resources="") -> Table`` here (args: the
declared parameter values, floats or strings, in declaration order; ``resources``: the FMU's resources
folder), list it in :data:`BUILDERS`, and write ``cs_build_<name>`` in runtime.h::

    int cs_build_<name>(cs_table *out, const cs_arg *args, int nargs, const char *resources,
                        char *err, size_t errlen);   /* 0: ok; else a message in err */

where ``cs_arg`` is ``{double num; const char *str;}`` (``str`` is NULL for real parameters). Errors
raise :class:`TableError` here and return non-zero there, with the same message.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass


@dataclass(frozen=True)
class Table:
    """``rows`` x ``cols`` floats, row-major in ``data``."""

    rows: int
    cols: int
    data: tuple[float, ...]


def _locate(t: Table, x: float) -> int:
    """Index lo of the interval [x_lo, x_lo+1] of column 0 holding x (binary search; x inside)."""
    d, c = t.data, t.cols
    lo, hi = 0, t.rows - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if d[mid * c] <= x:
            lo = mid
        else:
            hi = mid
    return lo


def interp1(t: Table, x: float) -> float:
    """Linear interpolation of column 1 over column 0 (increasing); the end values are held outside."""
    d, c, n = t.data, t.cols, t.rows
    if x <= d[0]:
        return d[1]
    if x >= d[(n - 1) * c]:
        return d[(n - 1) * c + 1]
    lo = _locate(t, x)
    x0, x1 = d[lo * c], d[(lo + 1) * c]
    y0, y1 = d[lo * c + 1], d[(lo + 1) * c + 1]
    return y0 + (x - x0) * (y1 - y0) / (x1 - x0)


def interp1_slope(t: Table, x: float) -> float:
    """Slope d(column 1)/d(column 0) of :func:`interp1` (0 outside the table)."""
    d, c, n = t.data, t.cols, t.rows
    if x <= d[0] or x >= d[(n - 1) * c]:
        return 0.0
    lo = _locate(t, x)
    return (d[(lo + 1) * c + 1] - d[lo * c + 1]) / (d[(lo + 1) * c] - d[lo * c])


# ----------------------------------------------------------------------------- road primitives
# (cosim_units.roads: ISO 8608 sum of sines, polynomial roads, interpolated road tables)


def sines(t: Table, s: float) -> float:
    """Sum of sines: sum_i a_i sin(w_i s + phi_i), in row order (rows: a, w, phi, a w)."""
    d, acc = t.data, 0.0
    for i in range(t.rows):
        acc = acc + d[4 * i] * math.sin(d[4 * i + 1] * s + d[4 * i + 2])
    return acc


def sines_slope(t: Table, s: float) -> float:
    """Derivative of :func:`sines` with respect to s: sum_i (a_i w_i) cos(w_i s + phi_i)."""
    d, acc = t.data, 0.0
    for i in range(t.rows):
        acc = acc + d[4 * i + 3] * math.cos(d[4 * i + 1] * s + d[4 * i + 2])
    return acc


# Tabulated periodic road (the ISO 8608 road, periodic with its length L): heights h, scaled slopes
# m = dx h' and scaled curvatures a = dx^2 h'' on N uniform nodes x_j = j dx, dx = L / N (built by
# build_road_iso8608_grid with two inverse FFTs, _fft), evaluated by quintic Hermite interpolation over
# the segment holding s. Table data: header (N, N / L, L), then the planes h, m, a of N + 1 values each
# (nodes 0 .. N - 1 and node 0 again).

_GRID_LIMIT = 2.0 ** 62  # |s| N / L beyond which the node index would not fit a 64-bit integer in C


_LAST_SEGMENT: list[tuple] = [(None, None, ())]  # (table, s, _segment(table, s)) of the last call


def _segment(t: Table, s: float) -> tuple[float, ...]:
    """(u, p0, m0, a0, c3, c4, c5, N / L): local coordinate u in [0, 1) of s in its segment (node index
    floor(s N / L) mod N by a mask, N a power of two) and the coefficients of p(u) = p0 + m0 u + a0 u^2 / 2
    + c3 u^3 + c4 u^4 + c5 u^5 (h, m, a matched at both ends). The last result is kept for the same table and
    the same float object s (a height and its slope at one point: the compiled equations pass one local to
    both; the kept reference keeps that object alive, so identity means the same bits), stored as one tuple."""
    last = _LAST_SEGMENT[0]
    if last[1] is s and last[0] is t:
        return last[2]
    d = t.data
    inv = d[1]
    x = s * inv
    f = math.floor(x)
    u = x - float(f)
    n = int(d[0])
    b = 3 + (f & (n - 1))
    p0, p1, m0, m1, a0, a1 = d[b], d[b + 1], d[b + n + 1], d[b + n + 2], d[b + 2 * n + 2], d[b + 2 * n + 3]
    dp = p1 - p0
    c3 = 10.0 * dp - 6.0 * m0 - 4.0 * m1 - 1.5 * a0 + 0.5 * a1
    c4 = -15.0 * dp + 8.0 * m0 + 7.0 * m1 + 1.5 * a0 - a1
    c5 = 6.0 * dp - 3.0 * m0 - 3.0 * m1 - 0.5 * a0 + 0.5 * a1
    got = (u, p0, m0, a0, c3, c4, c5, inv)
    _LAST_SEGMENT[0] = (t, s, got)
    return got


def quintic(t: Table, s: float) -> float:
    """Height at s of a periodic node table (quintic Hermite; 0 if not built, NaN for a non-finite s or
    |s| N / L >= 2^62)."""
    if t.rows < 3:
        return 0.0
    if not abs(s * t.data[1]) < _GRID_LIMIT:
        return math.nan
    u, p0, m0, a0, c3, c4, c5, _ = _segment(t, s)
    return p0 + u * (m0 + u * (0.5 * a0 + u * (c3 + u * (c4 + u * c5))))


def quintic_slope(t: Table, s: float) -> float:
    """d/ds of :func:`quintic` (0 if not built, NaN where :func:`quintic` is)."""
    if t.rows < 3:
        return 0.0
    if not abs(s * t.data[1]) < _GRID_LIMIT:
        return math.nan
    u, _, m0, a0, c3, c4, c5, inv = _segment(t, s)
    return inv * (m0 + u * (a0 + u * (3.0 * c3 + u * (4.0 * c4 + u * (5.0 * c5)))))


def _horner(t: Table, x: float, col: int) -> float:
    d, n = t.data, t.rows
    acc = d[2 * (n - 1) + col]
    for i in range(n - 2, -1, -1):
        acc = d[2 * i + col] + acc * x
    return acc


def horner(t: Table, x: float) -> float:
    """Power series sum_k c_k x^k of column 0 (Horner, numpy.polynomial.polyval's order)."""
    return _horner(t, x, 0)


def horner_slope(t: Table, x: float) -> float:
    """Power series of column 1 (the derivative coefficients (k + 1) c_(k+1) of column 0)."""
    return _horner(t, x, 1)


def _clenshaw(t: Table, x: float, col: int) -> float:
    d, n = t.data, t.rows
    if n == 1:
        return d[col]
    if n == 2:
        return d[col] + d[2 + col] * x
    x2 = 2.0 * x
    c0, c1 = d[2 * (n - 2) + col], d[2 * (n - 1) + col]
    for i in range(n - 3, -1, -1):
        tmp = c0
        c0 = d[2 * i + col] - c1
        c1 = tmp + c1 * x2
    return c0 + c1 * x


def clenshaw(t: Table, x: float) -> float:
    """Chebyshev series sum_k c_k T_k(x) of column 0 (Clenshaw, numpy.polynomial.chebval's order)."""
    return _clenshaw(t, x, 0)


def clenshaw_slope(t: Table, x: float) -> float:
    """Chebyshev series of column 1 (the chebder coefficients of column 0)."""
    return _clenshaw(t, x, 1)


def _interval(t: Table, x: float) -> tuple[int, float]:
    """Interval lo of column 0 holding x (x clipped into the table) and the local coordinate in [0, 1]."""
    d, c, n = t.data, t.cols, t.rows
    if x < d[0]:
        x = d[0]
    if x > d[(n - 1) * c]:
        x = d[(n - 1) * c]
    lo = _locate(t, x)
    return lo, (x - d[lo * c]) / (d[(lo + 1) * c] - d[lo * c])


def _inside(t: Table, x: float) -> bool:
    return x >= t.data[0] and x <= t.data[(t.rows - 1) * t.cols]


def linear(t: Table, x: float) -> float:
    """Linear interpolation of column 1 over column 0 (rows x, h, slope): h0 + u (h1 - h0), u in [0, 1];
    the end values are held outside."""
    d, c = t.data, t.cols
    lo, u = _interval(t, x)
    h0 = d[lo * c + 1]
    return h0 + u * (d[(lo + 1) * c + 1] - h0)


def linear_slope(t: Table, x: float) -> float:
    """Slope of :func:`linear` (the interval's secant; 0 outside the table, ends included inside)."""
    if not _inside(t, x):
        return 0.0
    d, c = t.data, t.cols
    lo, _ = _interval(t, x)
    return (d[(lo + 1) * c + 1] - d[lo * c + 1]) / (d[(lo + 1) * c] - d[lo * c])


def hermite(t: Table, x: float) -> float:
    """Cubic Hermite interpolation (rows x, h, node slope m: pchip when the slopes come from
    :func:`pchip_slopes`); the end values are held outside."""
    d, c = t.data, t.cols
    lo, u = _interval(t, x)
    dx = d[(lo + 1) * c] - d[lo * c]
    u2 = u * u
    u3 = u * u * u
    hv = (2.0 * u3 - 3.0 * u2 + 1.0) * d[lo * c + 1] + (u3 - 2.0 * u2 + u) * dx * d[lo * c + 2]
    return hv + (-2.0 * u3 + 3.0 * u2) * d[(lo + 1) * c + 1] + (u3 - u2) * dx * d[(lo + 1) * c + 2]


def hermite_slope(t: Table, x: float) -> float:
    """Slope of :func:`hermite` (0 outside the table, ends included inside)."""
    if not _inside(t, x):
        return 0.0
    d, c = t.data, t.cols
    lo, u = _interval(t, x)
    dx = d[(lo + 1) * c] - d[lo * c]
    u2 = u * u
    dh = (6.0 * u2 - 6.0 * u) * (d[lo * c + 1] - d[(lo + 1) * c + 1]) / dx
    return dh + (3.0 * u2 - 4.0 * u + 1.0) * d[lo * c + 2] + (3.0 * u2 - 2.0 * u) * d[(lo + 1) * c + 2]


def outside(t: Table, x: float) -> float:
    """1.0 where x lies outside column 0's range [x_first, x_last] (there :func:`linear` and :func:`hermite`
    hold the end value), else 0.0."""
    return 0.0 if _inside(t, x) else 1.0


def wrap(t: Table, x: float) -> float:
    """x moved into [x_first, x_last] of column 0 by whole periods x_last - x_first (periodic tables)."""
    d = t.data
    x0 = d[0]
    p = d[(t.rows - 1) * t.cols] - x0
    r = math.fmod(x - x0, p)
    if r < 0.0:
        r = r + p
    return x0 + r


TABLE_FUNCTIONS = ["interp1", "interp1_slope", "sines", "sines_slope", "quintic", "quintic_slope", "horner",
                   "horner_slope", "clenshaw", "clenshaw_slope", "linear", "linear_slope", "hermite", "hermite_slope",
                   "outside", "wrap"]


class TableError(ValueError):
    """A table that cannot be built (names the file or the argument)."""


def build_csv(path: str, resources: str = "") -> Table:
    """Two-column CSV (x, y) with increasing x; lines that do not parse as two numbers are skipped
    (a header). A relative path is taken relative to the FMU's resources folder."""
    if resources and not os.path.isabs(path):
        path = os.path.join(resources, path)
    rows: list[tuple[float, float]] = []
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                parts = line.replace(";", ",").split(",")
                if len(parts) < 2:
                    continue
                try:
                    rows.append((float(parts[0]), float(parts[1])))
                except ValueError:
                    continue
    except OSError as exc:
        raise TableError(f"cannot read table file {path!r}: {exc.strerror}") from None
    if len(rows) < 2:
        raise TableError(f"table file {path!r}: needs at least 2 rows of 'x, y' numbers, found {len(rows)}")
    for i in range(1, len(rows)):
        if not rows[i][0] > rows[i - 1][0]:
            raise TableError(f"table file {path!r}: x must increase "
                             f"(row {i + 1}: {rows[i - 1][0]!r} -> {rows[i][0]!r})")
    return Table(len(rows), 2, tuple(v for r in rows for v in r))


# ----------------------------------------------------------------------------- road table builders


def splitmix64(state: int) -> tuple[int, int]:
    """One step of SplitMix64 (Steele, Lea, Flood 2014): (new state, 64-bit output). C twin: cs_splitmix64."""
    state = (state + 0x9E3779B97F4A7C15) & _MASK64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
    return state, z ^ (z >> 31)


_MASK64 = (1 << 64) - 1


def uniforms(seed: float, n: int) -> list[float]:
    """n doubles in [0, 1) from SplitMix64 seeded with floor(seed + 0.5): (x >> 11) * 2^-53."""
    state = int(math.floor(seed + 0.5)) & _MASK64
    out = []
    for _ in range(n):
        state, x = splitmix64(state)
        out.append((x >> 11) * 1.1102230246251565e-16)
    return out


MAX_POLYNOMIAL_DEGREE = 49


def parse_coefficients(text: str) -> list[float]:
    """Comma (or semicolon) separated numbers; empty entries are skipped; at most 50 (degree 49)."""
    out = []
    for part in text.replace(";", ",").split(","):
        item = part.strip()
        if not item:
            continue
        try:
            value = float(item)
        except ValueError:
            raise TableError(f"coefficients: {item!r} is not a number") from None
        if not math.isfinite(value):
            raise TableError(f"coefficients: {item!r} is not finite")
        out.append(value)
    if not out:
        raise TableError("coefficients: no number given")
    if len(out) > MAX_POLYNOMIAL_DEGREE + 1:
        raise TableError(f"coefficients: degree {len(out) - 1} exceeds the maximum {MAX_POLYNOMIAL_DEGREE} "
                         f"({len(out)} coefficients given)")
    return out


def polynomial_table(c: list[float], chebyshev: bool) -> Table:
    """Rows (c_k, d_k): coefficients and those of the derivative in the same basis (numpy's polyder /
    chebder operations), the last d_k 0."""
    n = len(c)
    der = [0.0] * n
    if chebyshev:
        w = [float(v) for v in c]
        for j in range(n - 1, 2, -1):
            der[j - 1] = (2.0 * j) * w[j]
            w[j - 2] = w[j - 2] + (j * w[j]) / (j - 2)
        if n - 1 > 1:
            der[1] = 4.0 * w[2]
        if n > 1:
            der[0] = w[1]
    else:
        for j in range(n - 1, 0, -1):
            der[j - 1] = j * c[j]
    return Table(n, 2, tuple(v for k in range(n) for v in (float(c[k]), der[k])))


def build_road_polynomial(kind: str, coefficients: str, basis: str, resources: str = "") -> Table:
    """Polynomial road table from the coefficient string (kind 'polynomial'; otherwise the zero polynomial)."""
    if kind != "polynomial":
        return Table(1, 2, (0.0, 0.0))
    return polynomial_table(parse_coefficients(coefficients), basis == "chebyshev")


def pchip_slopes(x: list[float], h: list[float]) -> list[float]:
    """Node slopes of the monotone cubic Hermite interpolant (Fritsch & Carlson 1980; scipy's pchip ends)."""
    n = len(x)
    dx = [x[i + 1] - x[i] for i in range(n - 1)]
    dl = [(h[i + 1] - h[i]) / dx[i] for i in range(n - 1)]
    m = [0.0] * n
    if n == 2:
        return [dl[0], dl[0]]
    for i in range(1, n - 1):
        if dl[i - 1] * dl[i] > 0.0:
            w1 = 2.0 * dx[i] + dx[i - 1]
            w2 = dx[i] + 2.0 * dx[i - 1]
            m[i] = (w1 + w2) / (w1 / dl[i - 1] + w2 / dl[i])
    for end, h0, h1, d0, d1 in ((0, dx[0], dx[1], dl[0], dl[1]), (n - 1, dx[n - 2], dx[n - 3], dl[n - 2], dl[n - 3])):
        v = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
        if _sign(v) != _sign(d0):
            v = 0.0
        elif _sign(d0) != _sign(d1) and abs(v) > abs(3.0 * d0):
            v = 3.0 * d0
        m[end] = v
    return m


def _sign(v: float) -> int:
    return 1 if v > 0.0 else (-1 if v < 0.0 else 0)


def hermite_table(x: list[float], h: list[float], pchip: bool) -> Table:
    """Rows (x, h, node slope): pchip slopes, or 0 (linear interpolation ignores them)."""
    m = pchip_slopes(x, h) if pchip else [0.0] * len(x)
    return Table(len(x), 3, tuple(v for k in range(len(x)) for v in (float(x[k]), float(h[k]), m[k])))


def build_road_table(kind: str, table_file: str, interpolation: str, resources: str = "") -> Table:
    """Road table (distance, height, node slope) from a CSV file (see :func:`build_csv`) for kind 'table'
    (otherwise a flat two-node table)."""
    if kind != "table":
        return Table(2, 3, (0.0, 0.0, 0.0, 1.0, 0.0, 0.0))
    if not table_file:
        raise TableError("choice 'table' needs its CSV file: table_file of a road (distance, height in m), "
                         "spring_table or damper_table of a tyre or suspension (compression m or rate m/s, force N)")
    t = build_csv(table_file, resources)
    x = [t.data[2 * i] for i in range(t.rows)]
    h = [t.data[2 * i + 1] for i in range(t.rows)]
    return hermite_table(x, h, interpolation == "pchip")


#: ISO 8608 displacement PSD Gd(n0) at n0 = 0.1 cycles/m, geometric mean of the classes A..H, m^3.
ISO8608_CLASSES = "ABCDEFGH"
ISO8608_N0 = 0.1
ISO8608_N_MAX = 2.83  # cycles/m, the default upper end of the band


def iso8608_table(road_class: str, seed: float, length: float, n_waves: float,
                  n_min: float = 0.011, n_max: float = ISO8608_N_MAX) -> Table:
    """ISO 8608 road as waves (a, w, phi, a w): harmonics k / length (cycles/m) in [n_min, n_max], all of
    them (n_waves < 1) or about n_waves spaced geometrically (k = floor(k_lo (k_hi/k_lo)^(i/(n-1)) + 0.5),
    repeats dropped), each standing for the band between its neighbours' midpoints; amplitude
    sqrt(2 Gd(n) dn) with Gd(n) = Gd(n0) (n / n0)^-2, phase 2 pi u with u from :func:`uniforms`."""
    if road_class not in ISO8608_CLASSES or len(road_class) != 1:
        raise TableError(f"ISO8608: road_class must be one of {ISO8608_CLASSES}, got {road_class!r}")
    if not length > 0.0:
        raise TableError(f"ISO8608: length must be > 0 m, got {length!r}")
    if not 0.0 < n_min < n_max:
        raise TableError(f"ISO8608: need 0 < n_min < n_max (cycles/m), got {n_min!r}, {n_max!r}")
    k_lo = math.ceil(n_min * length)
    if k_lo < 1.0:
        k_lo = 1.0
    k_hi = math.floor(n_max * length)
    if k_hi < k_lo:
        raise TableError(f"ISO8608: no harmonic of 1/length = {1.0 / length:g} cycles/m in [{n_min}, {n_max}]")
    ks: list[float] = []
    count = int(math.floor(n_waves + 0.5))
    if count < 1:
        k = float(k_lo)
        while k <= k_hi:
            ks.append(k)
            k = k + 1.0
    else:
        for i in range(count):
            k = float(k_lo) if count == 1 else math.floor(
                k_lo * math.exp(math.log(k_hi / k_lo) * (i / (count - 1.0))) + 0.5)
            if not ks or k > ks[-1]:
                ks.append(k)
    gd0 = 16e-6 * 4.0 ** ISO8608_CLASSES.index(road_class)
    u = uniforms(seed, len(ks))
    rows = []
    for i, k in enumerate(ks):
        lo = k - 0.5 if i == 0 else 0.5 * (ks[i - 1] + k)
        hi = k + 0.5 if i == len(ks) - 1 else 0.5 * (k + ks[i + 1])
        n = k / length
        a = math.sqrt(2.0 * (gd0 * (n / ISO8608_N0) ** -2.0) * ((hi - lo) / length))
        w = 2.0 * math.pi * n
        rows.extend((a, w, 2.0 * math.pi * u[i], a * w))
    return Table(len(ks), 4, tuple(rows))


def build_road_iso8608(kind: str, road_class: str, seed: float, length: float, n_waves: float,
                       resources: str = "") -> Table:
    """ISO 8608 wave table (kind 'iso8608'; otherwise one wave of amplitude 0)."""
    if kind != "iso8608":
        return Table(1, 4, (0.0, 0.0, 0.0, 0.0))
    return iso8608_table(road_class, seed, length, n_waves)


def _twiddles(n: int) -> tuple:
    """exp(2 pi i j / n), j < n / 2, as arrays (re, im) of libm cos / sin (C twin: cs_twiddles)."""
    import numpy as np

    return (np.array([math.cos(2.0 * math.pi * j / n) for j in range(n // 2)]),
            np.array([math.sin(2.0 * math.pi * j / n) for j in range(n // 2)]))


def _fft(re: list[float], im: list[float], twiddles: tuple) -> tuple:
    """y_j = sum_k x_k exp(+2 pi i j k / n), n a power of two: iterative radix-2 (bit-reversal permutation,
    then log2 n butterfly stages over :func:`_twiddles` (n)). Each stage is elementwise numpy arithmetic in
    the order of the C twin's loop (cs_fft), so both give the same bits. Arrays re, im."""
    import numpy as np

    n = len(re)
    bits = n.bit_length() - 1
    idx = np.arange(n)
    rev = np.zeros(n, dtype=np.int64)
    for b in range(bits):
        rev |= ((idx >> b) & 1) << (bits - 1 - b)
    xr, xi = np.asarray(re, float)[rev], np.asarray(im, float)[rev]
    wr, wi = twiddles
    m = 2
    while m <= n:
        h = m // 2
        cr, ci = wr[::n // m], wi[::n // m]
        br, bi = xr.reshape(n // m, m), xi.reshape(n // m, m)
        vr, vi = br[:, h:], bi[:, h:]
        tr = vr * cr - vi * ci
        ti = vr * ci + vi * cr
        ur, ui = br[:, :h], bi[:, :h]
        sr, si, dr, di = ur + tr, ui + ti, ur - tr, ui - ti
        br[:, :h], bi[:, :h], br[:, h:], bi[:, h:] = sr, si, dr, di
        m = 2 * m
    return xr, xi


#: Default node density of the tabulated ISO road: N >= GRID_NODES_PER_WAVE k_max (the shortest wave
#: L / k_max sampled at 16 nodes or more; N = 65536 for L = 1000 m, node spacing 1.5 cm).
GRID_NODES_PER_WAVE = 16
GRID_MAX_NODES = 1 << 24


def grid_table(waves: Table, length: float, nodes: int = 0) -> Table:
    """The waves (a, w, phi, a w) of harmonics k / length tabulated on N nodes over [0, length) for
    :func:`quintic`: N = ``nodes`` (a power of two > 2 k_max) or, for 0, the least power of two >=
    max(64, GRID_NODES_PER_WAVE k_max). One inverse FFT of the Hermitian spectrum of h + i dx h' (both real)
    gives the heights and scaled slopes, a second one of -dx^2 w_k^2 a_k exp(i phi_k) the scaled curvatures."""
    d = waves.data
    ks = [math.floor(d[4 * i + 1] * length / (2.0 * math.pi) + 0.5) for i in range(waves.rows)]
    kmax = max(ks)
    n = nodes
    if n < 1:
        n = 64
        while n < GRID_NODES_PER_WAVE * kmax and n <= GRID_MAX_NODES:
            n = 2 * n
    if n & (n - 1) or n <= 2 * kmax or n > GRID_MAX_NODES:
        raise TableError(f"ISO8608: grid nodes must be a power of two > 2 k_max = {2 * kmax} and <= "
                         f"{GRID_MAX_NODES}, got {n}")
    delta = length / n
    yr, yi, er, ei = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
    for i, k in enumerate(ks):
        if k < 1:
            continue
        a, w, phi, aw = d[4 * i], d[4 * i + 1], d[4 * i + 2], d[4 * i + 3]
        cp, sp = math.cos(phi), math.sin(phi)
        cr, ci = a * cp, a * sp
        g = aw * delta
        dr, di = g * cp, g * sp
        g2 = -(aw * w) * (delta * delta)
        yr[k] = yr[k] + (0.5 * ci - 0.5 * di)
        yi[k] = yi[k] + (0.5 * dr - 0.5 * cr)
        yr[n - k] = yr[n - k] + (0.5 * ci + 0.5 * di)
        yi[n - k] = yi[n - k] + (0.5 * cr + 0.5 * dr)
        er[k] = er[k] + g2 * cp
        ei[k] = ei[k] + g2 * sp
    import numpy as np

    tw = _twiddles(n)
    h, m = _fft(yr, yi, tw)
    _, c = _fft(er, ei, tw)
    planes = np.empty((3, n + 1))
    planes[0, :n], planes[1, :n], planes[2, :n] = h, m, c
    planes[:, n] = planes[:, 0]
    return Table(n + 2, 3, (float(n), n / length, length, *planes.reshape(-1).tolist()))


def build_road_iso8608_grid(kind: str, road_class: str, seed: float, length: float, n_waves: float,
                            nodes: float = 0.0, resources: str = "") -> Table:
    """The ISO 8608 waves of :func:`build_road_iso8608` tabulated for :func:`quintic` (:func:`grid_table`;
    ``nodes`` 0: automatic); kind other than 'iso8608': a one-row table (the road is 0)."""
    if kind != "iso8608":
        return Table(1, 3, (0.0, 0.0, 0.0))
    kb = ISO8608_N_MAX * length  # the highest harmonic is floor(kb): too many nodes fail before the waves are built
    if nodes < 1.0 and length > 0.0 and (kb >= 2.0 ** 53 or GRID_NODES_PER_WAVE * math.floor(kb) > GRID_MAX_NODES):
        raise TableError(f"ISO8608: length {length:g} m needs more than {GRID_MAX_NODES} grid nodes "
                         f"({GRID_NODES_PER_WAVE} per shortest wave); use a length of at most "
                         f"{math.floor(GRID_MAX_NODES // GRID_NODES_PER_WAVE / ISO8608_N_MAX)} m")
    return grid_table(iso8608_table(road_class, seed, length, n_waves), length, int(nodes))


BUILDERS = {"csv": build_csv, "road_polynomial": build_road_polynomial, "road_table": build_road_table,
            "road_iso8608": build_road_iso8608, "road_iso8608_grid": build_road_iso8608_grid}
