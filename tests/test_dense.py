"""cosim.run.coupling.dense: the fixed-order solves of the hinge corrector, against LAPACK (numpy.linalg)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.run.coupling import dense


def _matrices(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n = int(rng.integers(1, 7))
        yield rng.normal(size=(n, n)) + n * np.eye(n), rng.normal(size=n)


def test_solve_and_cond1_match_lapack():
    """x of a x = b to 1e-12 relative and the 1-norm condition number to 1e-10 of numpy's (well-conditioned
    random matrices, sizes 1-6: the hinge corrector's 2-12 unknowns)."""
    for a, b in _matrices(1, 200):
        x = dense.solve(a, b)
        ref = np.linalg.solve(a, b)
        assert np.max(np.abs(x - ref)) <= 1e-12 * max(1.0, float(np.max(np.abs(ref))))
        assert dense.cond1(a) == pytest.approx(np.linalg.cond(a, 1), rel=1e-10)


def test_cond1_columns_are_the_single_solves_bit_for_bit():
    """cond1 eliminates once for its n columns: each column of a^-1 is what solve(a, e_j) gives, to the bit, so
    the sum it takes is the one n separate solves give (the compiled loop's dense_cond1 eliminates once too)."""
    for a, _ in _matrices(2, 100):
        n = len(a)
        cols = [dense.solve(a, np.eye(n)[j]) for j in range(n)]
        norm_a = max(sum(abs(a[i][j]) for i in range(n)) for j in range(n))
        norm_inv = 0.0
        for col in cols:
            s = 0.0
            for v in col.tolist():
                s = s + abs(v)
            norm_inv = max(norm_inv, s)
        assert dense.cond1(a) == norm_a * norm_inv


def test_singular_matrix():
    """A zero pivot: solve raises LinAlgError, cond1 is infinite."""
    with pytest.raises(np.linalg.LinAlgError):
        dense.solve(np.zeros((3, 3)), np.ones(3))
    assert dense.cond1(np.zeros((2, 2))) == math.inf
    assert dense.cond1(np.array([[1.0, 0.0], [0.0, 0.0]])) == math.inf
