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
    n = len(b)
    m = [[float(v) for v in row] for row in a]
    x = [float(v) for v in b]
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
            x[k], x[p] = x[p], x[k]
        rk, piv = m[k], m[k][k]
        for i in range(k + 1, n):
            ri = m[i]
            f = ri[k] / piv
            for j in range(k + 1, n):
                ri[j] = ri[j] - f * rk[j]
            x[i] = x[i] - f * x[k]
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
    rows = a.tolist()
    na = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s = s + abs(rows[i][j])
        na = max(na, s)
    ni = 0.0
    e = np.zeros(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        try:
            col = solve(a, e)
        except np.linalg.LinAlgError:
            return math.inf
        s = 0.0
        for v in col.tolist():
            s = s + abs(v)
        ni = max(ni, s)
    return na * ni
