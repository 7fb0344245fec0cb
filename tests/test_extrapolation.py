"""Rate-input extrapolation (cosim.run.coupling.extrapolation) against exact polynomials and integrals."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from cosim.run.coupling.extrapolation import MAX_ORDER, fit, moment_matched, shift


def cubic(x: float) -> float:
    return 1.0 + 2.0 * x - 3.0 * x**2 + 0.5 * x**3


def cubic_taylor(x: float) -> list[float]:
    """Coefficients of cubic(x + s) in powers of s."""
    return [cubic(x), 2.0 - 6.0 * x + 1.5 * x**2, -3.0 + 1.5 * x, 0.5]


@pytest.mark.parametrize("t", [0.3, 0.4])
def test_fit_recovers_a_cubic_on_uneven_samples(t):
    """Four uneven samples of a cubic, expanded about the newest sample (t = 0.3) or past it (0.4)."""
    ts = [0.0, 0.1, 0.25, 0.3]
    c = fit(ts, [np.array([cubic(x)]) for x in ts], t, 3)
    assert c.ravel() == pytest.approx(cubic_taylor(t), rel=1e-12, abs=1e-12)


def test_fit_order_is_capped_by_the_samples():
    ts = [0.0, 0.1]
    c = fit(ts, [np.array([1.0]), np.array([3.0])], 0.1, MAX_ORDER)
    assert c.shape == (2, 1)
    assert c.ravel() == pytest.approx([3.0, 20.0], rel=1e-14)


@pytest.mark.parametrize("order", [0, 1, 2, 3])
def test_moment_matched_line_has_the_polynomials_two_moments(order):
    """int p and int (h - s) p over [0, h] are those of value + rate s: a double integrator driven by
    either reaches the same position and velocity at h."""
    h = 0.2
    c = np.array([[1.3], [0.3], [-2.5], [0.5]])[: order + 1]
    value, rate = moment_matched(c, h)
    p = lambda s: float(sum(c[k, 0] * s**k for k in range(order + 1)))  # noqa: E731
    m0 = quad(p, 0.0, h, epsabs=1e-15)[0]
    m1 = quad(lambda s: (h - s) * p(s), 0.0, h, epsabs=1e-15)[0]
    assert float(value[0]) * h + float(rate[0]) * h**2 / 2 == pytest.approx(m0, rel=1e-13)
    assert float(value[0]) * h**2 / 2 + float(rate[0]) * h**3 / 6 == pytest.approx(m1, rel=1e-13)


def test_shift_reexpands_about_a_later_point():
    c = np.array(cubic_taylor(0.3))[:, None]
    assert shift(c, 0.05).ravel() == pytest.approx(cubic_taylor(0.35), rel=1e-12)
