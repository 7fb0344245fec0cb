"""Tables and the math-namespace functions that read them, in float Python (the Python runtime).

A :class:`Table` is a row-major matrix of floats built once at initialization by a *table builder*
(:data:`BUILDERS`) from parameters: e.g. ``csv`` reads a CSV file. Each function here has a C twin of
the same name with a ``cs_`` prefix in ``src/cosim/native/runtime.h``, written with the same operations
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


TABLE_FUNCTIONS = ["interp1", "interp1_slope"]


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
            raise TableError(f"table file {path!r}: x must increase (row {i + 1}: {rows[i - 1][0]!r} -> {rows[i][0]!r})")
    return Table(len(rows), 2, tuple(v for r in rows for v in r))


BUILDERS = {"csv": build_csv}
