"""Small dense linear algebra with a fixed order of operations (hinge solves, a few unknowns).

The hinge method's solves, matrix-vector products, dot products, norms and condition checks run here, in
plain IEEE double arithmetic one operation at a time, instead of through LAPACK/BLAS (whose blocking and
fused multiply-adds depend on the library build). ``_fastloop.c`` has the same functions
(``dense_solve``, ...), operation for operation, so the compiled loop's hinge steps are bit-identical to
the Python ones.
"""

from __future__ import annotations

import math

import numpy as np


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b: Gaussian elimination with partial pivoting (first largest |pivot|), then back
    substitution. Raises numpy.linalg.LinAlgError if a pivot is zero."""
    return _substitute(_eliminate(a), b)


def _eliminate(a: np.ndarray) -> tuple[list[list[float]], list[tuple[int, list[float]]]]:
    """The elimination of :func:`solve` on the matrix alone: the reduced rows and, per column k, the pivot
    row swapped in and the multipliers of rows k+1.. (what the right-hand side then undergoes, in order)."""
    n = len(a)
    m = np.asarray(a, dtype=float).tolist()
    steps = []
    for k in range(n):
        p, best = k, abs(m[k][k])
        for i in range(k + 1, n):
            v = abs(m[i][k])
            if v > best:
                p, best = i, v
        if not best > 0.0:
            raise np.linalg.LinAlgError("singular matrix")
        if p != k:
            m[k], m[p] = m[p], m[k]
        rk, piv = m[k], m[k][k]
        factors = []
        for i in range(k + 1, n):
            ri = m[i]
            f = ri[k] / piv
            for j in range(k + 1, n):
                ri[j] = ri[j] - f * rk[j]
            factors.append(f)
        steps.append((p, factors))
    return m, steps


def _substitute(reduced: tuple[list[list[float]], list[tuple[int, list[float]]]], b) -> np.ndarray:
    """x from the elimination of :func:`_eliminate` and the right-hand side ``b``: the row swaps and
    multipliers applied to ``b`` column by column, then back substitution (the operations of one solve)."""
    m, steps = reduced
    n = len(m)
    x = np.asarray(b, dtype=float).tolist()
    for k, (p, factors) in enumerate(steps):
        if p != k:
            x[k], x[p] = x[p], x[k]
        xk = x[k]
        for i, f in enumerate(factors, k + 1):
            x[i] = x[i] - f * xk
    for i in range(n - 1, -1, -1):
        s = x[i]
        ri = m[i]
        for j in range(i + 1, n):
            s = s - ri[j] * x[j]
        x[i] = s / ri[i]
    return np.array(x)


def dot(x: np.ndarray, y: np.ndarray) -> float:
    s = 0.0
    for a, b in zip(x.tolist(), y.tolist()):
        s = s + a * b
    return s


def norm(x: np.ndarray) -> float:
    return math.sqrt(dot(x, x))


def matvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    xs = x.tolist()
    return np.array([dot_list(row, xs) for row in a.tolist()])


def dot_list(x: list[float], y: list[float]) -> float:
    s = 0.0
    for a, b in zip(x, y):
        s = s + a * b
    return s


def total(x: np.ndarray) -> float:
    """Sum in index order."""
    s = 0.0
    for v in x.tolist():
        s = s + v
    return s


def cond1(a: np.ndarray) -> float:
    """1-norm condition number ||a||_1 ||a^-1||_1 (inf if singular)."""
    n = len(a)
    rows = np.asarray(a, dtype=float).tolist()
    na = 0.0
    for j in range(n):
        s = 0.0
        for row in rows:
            s = s + abs(row[j])
        na = max(na, s)
    try:
        reduced = _eliminate(a)  # one elimination for the n columns of a^-1
    except np.linalg.LinAlgError:
        return math.inf
    ni = 0.0
    for j in range(n):
        s = 0.0
        for v in _substitute(reduced, [1.0 if i == j else 0.0 for i in range(n)]).tolist():
            s = s + abs(v)
        ni = max(ni, s)
    return na * ni
