"""Checks of the tractor-semitrailer reference model, the modal / frequency / Fourier analyses and the roads.

Tolerances are stated at each assertion. Run time: about 20 s (three time integrations dominate).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import scipy.linalg
from cosim_units import roads

from cosim.analysis.fourier import fourier_near_maxima, fourier_series
from cosim.analysis.frequency import bode_curves, bode_maxima, magnification, relative_maxima, static_gain
from cosim.analysis.modal import damped_modes, modes_table, undamped_modes
from cosim.systems.tractor_semitrailer import reference as ts

P = ts.TractorParams.from_json()


@pytest.fixture(scope="module")
def mck():
    M, C, K, names = ts.matrices(P)
    B0, B1 = ts.road_input_matrices(P)
    return M, C, K, B0, B1, names


# ---------------------------------------------------------------- parameters and matrices


def test_params_from_json_and_replace(tmp_path):
    assert P.M1 == 3200.0 and P.T == 0.875 and P.M6 == P.M1 + P.M3 + P.M4 and P.M7 == P.M2 + P.M5
    q = P.replace(K1=2.0e6)
    assert q.K1 == 2.0e6 and P.K1 == 1.75e6
    bad = tmp_path / "bad.json"
    bad.write_text('{"M1": 1.0}')
    with pytest.raises(ValueError, match="bad.json.*M2"):
        ts.TractorParams.from_json(bad)


def test_mass_spd_stiffness_damping_symmetric(mck):
    M, C, K, *_ = mck
    np.testing.assert_array_equal(M, M.T)  # exact symmetry
    np.testing.assert_array_equal(K, K.T)
    np.testing.assert_array_equal(C, C.T)
    assert np.linalg.eigvalsh(M).min() > 0.0  # positive definite
    assert np.linalg.eigvalsh(K).min() > 0.0  # tyres ground every coordinate
    assert np.linalg.eigvalsh(C).min() > 0.0


def test_matrices_match_corrected_printed_equations(mck):
    """(II-12a-f) entry by entry, with the report's S*T terms sign-corrected (kingpin below trailer CG)."""
    M, C, K, *_ = mck
    p, mu = P, P.mu
    assert mu == pytest.approx(p.M7 - p.M7**2 / (p.M6 + p.M7), rel=1e-14)
    pq = p.P + p.Q
    M_exp = np.array(
        [
            [p.M1 + p.M2, 0, 0, 0, p.M2 * p.R, p.M2 * p.P],
            [0, p.M3, 0, 0, 0, 0],
            [0, 0, p.M4, 0, 0, 0],
            [0, 0, 0, p.M5, 0, 0],
            [p.M2 * p.R, 0, 0, 0, p.M2 * p.R**2 + mu * p.S**2 + p.J1, p.M2 * p.R * p.P + mu * p.S * p.T],
            [p.M2 * p.P, 0, 0, 0, p.M2 * p.R * p.P + mu * p.S * p.T, p.M2 * p.P**2 + mu * p.T**2 + p.J2],
        ]
    )

    def spring(k1, k2, k3, k4, k5, k6):
        return np.array(
            [
                [k2 + k4 + k6, -k2, -k4, -k6, -k2 * p.L + k4 * p.N + k6 * p.R, k6 * pq],
                [-k2, k1 + k2, 0, 0, k2 * p.L, 0],
                [-k4, 0, k3 + k4, 0, -k4 * p.N, 0],
                [-k6, 0, 0, k5 + k6, -k6 * p.R, -k6 * pq],
                [
                    -k2 * p.L + k4 * p.N + k6 * p.R,
                    k2 * p.L,
                    -k4 * p.N,
                    -k6 * p.R,
                    k2 * p.L**2 + k4 * p.N**2 + k6 * p.R**2,
                    k6 * p.R * pq,
                ],
                [k6 * pq, 0, 0, -k6 * pq, k6 * p.R * pq, k6 * pq**2],
            ]
        )

    np.testing.assert_allclose(M, M_exp, rtol=1e-13, atol=1e-9)
    np.testing.assert_allclose(K, spring(p.K1, p.K2, p.K3, p.K4, p.K5, p.K6), rtol=1e-13, atol=1e-6)
    np.testing.assert_allclose(C, spring(p.C1, p.C2, p.C3, p.C4, p.C5, p.C6), rtol=1e-13, atol=1e-9)


def _hessian(fun, x, h):
    """Central-difference Hessian of a scalar function."""
    n = x.size
    H = np.zeros((n, n))
    E = np.eye(n) * h
    for i in range(n):
        for j in range(n):
            H[i, j] = (fun(x + E[i] + E[j]) - fun(x + E[i] - E[j]) - fun(x - E[i] + E[j]) + fun(x - E[i] - E[j])) / (
                4 * h * h
            )
    return H


def test_matrices_equal_finite_difference_hessians_of_energies(mck):
    """M, C, K, B0, B1 against central-difference Hessians of the (nonlinear) energy functions at rest."""
    M, C, K, B0, B1, _ = mck
    z6, z3 = np.zeros(6), np.zeros(3)

    def kin(v):
        return ts.energies(P, z6, v, z3, z3)[0]

    def pot(u):  # u = (y, g)
        return ts.energies(P, u[:6], z6, u[6:], z3)[1]

    def dis(u):  # u = (y', g')
        return ts.energies(P, z6, u[:6], z3, u[6:])[2]

    HT = _hessian(kin, z6, 1e-2)  # T' is exactly quadratic in y'
    HV = _hessian(pot, np.zeros(9), 1e-5)
    HD = _hessian(dis, np.zeros(9), 1e-2)
    np.testing.assert_allclose(HT, M, rtol=1e-8, atol=1e-8 * np.abs(M).max())
    np.testing.assert_allclose(HV[:6, :6], K, rtol=1e-6, atol=1e-6 * np.abs(K).max())
    np.testing.assert_allclose(-HV[:6, 6:], B0, rtol=1e-6, atol=1e-6 * np.abs(K).max())
    np.testing.assert_allclose(HD[:6, :6], C, rtol=1e-8, atol=1e-8 * np.abs(C).max())
    np.testing.assert_allclose(-HD[:6, 6:], B1, rtol=1e-8, atol=1e-8 * np.abs(C).max())


def test_rigid_heave_gives_zero_spring_forces(mck):
    M, C, K, B0, B1, _ = mck
    d = 0.037
    y = d * np.array([1.0, 1, 1, 1, 0, 0])
    g = d * np.ones(3)
    np.testing.assert_allclose(K @ y - B0 @ g, 0.0, atol=1e-9)  # (II-13) static, N
    np.testing.assert_allclose(C @ y - B1 @ g, 0.0, atol=1e-12)
    np.testing.assert_allclose(ts.static_equilibrium_linear(P, g), y, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ts.static_equilibrium_nonlinear(P, g), y, rtol=1e-12, atol=1e-15)
    assert ts.energies(P, y, np.zeros(6), g, np.zeros(3))[1] == pytest.approx(0.0, abs=1e-20)
    Cq, Cv, D0, D1 = ts.output_matrices(P)
    out = Cq @ y + D0 @ g
    expected = dict.fromkeys(ts.RESULT_NAMES, 0.0) | {
        n: d for n in ("tractor.z", "trailer.z", "front_axle.z", "rear_axle.z", "trailer_axle.z")
    }
    np.testing.assert_allclose(out, [expected[n] for n in ts.RESULT_NAMES], atol=1e-12)


def test_dependent_coordinates_follow_constraint():
    Cq, *_ = ts.output_matrices(P)
    row = {n: Cq[i] for i, n in enumerate(ts.RESULT_NAMES)}
    th1, th2 = 4, 5
    assert row["trailer.z"][[0, th1, th2]] == pytest.approx([1.0, P.R, P.P])  # (II-6a)
    a = P.M7 / (P.M6 + P.M7)
    assert row["tractor.x"][[th1, th2]] == pytest.approx([-a * P.S, -a * P.T], rel=1e-14)  # (II-11c)
    assert row["trailer.x"][[th1, th2]] == pytest.approx([(1 - a) * P.S, (1 - a) * P.T], rel=1e-14)  # (II-6b)
    # fore-aft momentum of the ignorable X6 vanishes: M6 X6 + M7 X7 = 0 (II-11)
    np.testing.assert_allclose(P.M6 * row["tractor.x"] + P.M7 * row["trailer.x"], 0.0, atol=1e-12)


# ---------------------------------------------------------------- modes


def test_undamped_modes_match_scipy_eigh(mck):
    M, C, K, *_ = mck
    und = undamped_modes(M, K)
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    np.testing.assert_allclose(und.omega**2, lam, rtol=1e-10)
    np.testing.assert_allclose(und.hz, np.sqrt(lam) / (2 * np.pi), rtol=1e-10)
    np.testing.assert_allclose(und.shapes.T @ M @ und.shapes, np.eye(6), atol=1e-10)
    np.testing.assert_allclose(und.shapes.T @ K @ und.shapes, np.diag(lam), rtol=1e-9, atol=1e-6)


def test_damped_modes_are_roots_of_characteristic_equation(mck):
    M, C, K, *_ = mck
    dm = damped_modes(M, C, K)
    assert dm.eigenvalues.size == 6 and np.all(dm.omega_d > 0) and np.all(dm.decay > 0)  # 6 conjugate pairs
    for beta, q in zip(dm.eigenvalues, dm.shapes.T, strict=True):
        res = (beta**2 * M + beta * C + K) @ q  # (III-3a)
        assert np.linalg.norm(res) <= 1e-9 * np.linalg.norm(K) * np.linalg.norm(q)
    np.testing.assert_allclose(dm.damping_ratio, dm.decay / np.abs(dm.eigenvalues), rtol=1e-14)
    table = modes_table(M, C, K, ts.COORDINATES)
    assert list(table["undamped_hz"]) == pytest.approx(undamped_modes(M, K).hz, rel=1e-12)
    # light damping: each damped frequency within 10 % of its undamped partner (rad/s)
    np.testing.assert_allclose(table["damped_rad_s"], table["undamped_rad_s"], rtol=0.1)
    assert np.all(table["mac"] > 0.95)  # shapes paired by MAC barely change with damping


# ---------------------------------------------------------------- frequency response


def test_frequency_response_static_gain_and_real_form(mck):
    M, C, K, B0, B1, _ = mck
    tau = ts.axle_delays(P, 20.0)
    X0 = magnification(M, C, K, B0, B1, tau, [0.0])[0]
    np.testing.assert_allclose(X0, static_gain(K, B0), atol=1e-14)
    np.testing.assert_allclose(X0.real, [1, 1, 1, 1, 0, 0], atol=1e-12)  # rigid heave (m/m, rad/m)
    # complex form equals the report's real system (III-12a), corrected: [[K - w^2 M, -w C], [w C, K - w^2 M]]
    w = 9.3
    F1 = B0 @ np.cos(w * tau) + w * B1 @ np.sin(w * tau)  # sin(w t) coefficients for G = sin(w t)
    F2 = -B0 @ np.sin(w * tau) + w * B1 @ np.cos(w * tau)  # cos(w t) coefficients
    D = K - w**2 * M
    AB = np.linalg.solve(np.block([[D, -w * C], [w * C, D]]), np.concatenate((F1, F2)))
    X = magnification(M, C, K, B0, B1, tau, [w])[0]
    np.testing.assert_allclose(X.real, AB[:6], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(X.imag, AB[6:], rtol=1e-10, atol=1e-14)


def test_sine_road_steady_state_matches_frequency_response():
    """simulate_linear on a sine road vs magnification: amplitude and phase within 1e-4 relative."""
    V, amp, wavelength = 20.0, 0.01, 7.0
    w = 2 * np.pi * V / wavelength
    t = np.linspace(0.0, 30.0, 3001)  # slowest decay 0.86 1/s: transient < 1e-8 after 22 s
    df = ts.simulate_linear(P, roads.Sine(amp, wavelength), V, t)
    assert list(df.columns) == list(ts.RESULT_NAMES) and df.index.name == "time"
    assert df.attrs["units"]["front_tire.force"] == "N" and df.attrs["units"]["tractor.pitch"] == "rad"
    M, C, K, _ = ts.matrices(P)
    B0, B1 = ts.road_input_matrices(P)
    X = magnification(M, C, K, B0, B1, ts.axle_delays(P, V), [w], outputs=ts.output_matrices(P))[0] * amp
    tail = df.index.to_numpy() >= 22.0
    tt = df.index.to_numpy()[tail]
    basis = np.column_stack((np.sin(w * tt), np.cos(w * tt)))  # G = sin: x = Re X sin + Im X cos
    coef, *_ = np.linalg.lstsq(basis, df.to_numpy()[tail], rcond=None)
    fitted = coef[0] + 1j * coef[1]
    np.testing.assert_allclose(np.abs(fitted), np.abs(X), rtol=1e-4)
    np.testing.assert_allclose(np.angle(fitted / X), 0.0, atol=1e-4)  # phase, rad


def test_bode_curves_range_and_maxima(mck):
    M, C, K, B0, B1, names = mck
    curves = bode_curves(M, C, K, B0, B1, ts.axle_distances(P), [10.0, 20.0], names, n_points=1501)
    wmax = 10.0 + damped_modes(M, C, K).omega_d.max()
    assert curves.index[0] == 0.0 and curves.index[-1] == pytest.approx(wmax, rel=1e-14)
    assert curves.attrs["normalization"]["tractor.z"] == "static"
    assert curves.attrs["normalization"]["tractor.pitch"] == "per unit road amplitude"
    np.testing.assert_allclose(curves.iloc[0][(10.0, "tractor.z")], 1.0, rtol=1e-12)  # magnification 1 at 0
    mx = bode_maxima(curves)
    bounce = mx[(mx.speed == 20.0) & (mx.output == "tractor.z")]
    # a resonance peak of tractor bounce near the 2nd undamped mode (12.2 rad/s), within 1 rad/s
    assert np.min(np.abs(bounce.omega - 12.17)) < 1.0
    # refined peak of a sampled parabola-like curve is exact
    w = np.linspace(0.0, 10.0, 11)
    assert relative_maxima(w, -((w - 3.3) ** 2)) == pytest.approx([3.3], rel=1e-12)


# ---------------------------------------------------------------- nonlinear vs linear


@pytest.fixture(scope="module")
def lin_vs_nonlin():
    t = np.linspace(0.0, 6.0, 601)
    out = {}
    for amp in (1e-3, 0.2):
        road = roads.Parabola(period=12.0, amplitude=amp, strip_width=0.5, concave="down")
        dl = ts.simulate_linear(P, road, 20.0, t)
        dn = ts.simulate_nonlinear(P, road, 20.0, t)
        assert list(dn.columns) == list(dl.columns)
        out[amp] = ((dl - dn).abs().max() / dl.abs().max()).to_numpy()
    return out


def test_linear_and_nonlinear_agree_for_small_amplitude(lin_vs_nonlin):
    rel = dict(zip(ts.RESULT_NAMES, lin_vs_nonlin[1e-3], strict=True))
    fore_aft = ("tractor.x", "trailer.x")
    for name, r in rel.items():
        # 1 mm road: relative 1e-3, except fore-aft, where P (1 - cos theta2) competes with T theta2
        # at first order in the amplitude (measured 2.1e-3); 5e-3 there
        assert r < (5e-3 if name in fore_aft else 1e-3), (name, r)


def test_linear_and_nonlinear_differ_for_large_bump(lin_vs_nonlin):
    small, large = lin_vs_nonlin[1e-3], lin_vs_nonlin[0.2]
    assert np.all(large > 5e-3)  # measurable: > 0.5 % on every output at 0.2 m
    # the kinematic nonlinearity is of 2nd order (S, T (1 - cos), fore-aft P (1 - cos)) and 3rd order
    # (R, P (sin - theta)): for 200x the amplitude the relative difference grows between 200x and 200^2 x
    assert np.all(large / small > 150.0) and np.all(large / small < 200.0**2), large / small


# ---------------------------------------------------------------- Fourier


def test_fourier_series_of_parabola_road():
    a, period = 0.02, 6.0
    plain = roads.Parabola(period=period, amplitude=a, strip_width=0.0, concave="down")
    fs = fourier_series(plain.height, period, 20)
    n = np.arange(1, 21)
    assert fs.a0 == pytest.approx(2 * a / 3, rel=1e-9)  # exact series of 4 a x (1 - x)
    np.testing.assert_allclose(fs.a, -4 * a / (np.pi**2 * n**2), rtol=1e-6)
    np.testing.assert_allclose(fs.b, 0.0, atol=1e-12)

    road = roads.Parabola(period=period, amplitude=a, strip_width=0.4, concave="up")
    fs = fourier_series(road.height, period, 50)
    s = np.linspace(0.0, period, 4001)
    errs = [np.sqrt(np.mean((fs.height(s, k) - road.height(s)) ** 2)) for k in (1, 2, 5, 10, 20, 50)]
    assert np.all(np.diff(errs) < 0.0), errs  # L2 error decreases with N
    assert errs[-1] < 2e-3 * a
    np.testing.assert_allclose(fs.frequencies(20.0)[:3], 2 * np.pi * 20.0 * np.array([1, 2, 3]) / period)
    assert len(fs.table(20.0)) == 5


def test_fourier_frequencies_near_bode_maxima(mck):
    M, C, K, B0, B1, names = mck
    V = 20.0
    curves = bode_curves(M, C, K, B0, B1, ts.axle_distances(P), [V], names, n_points=1501)
    mx = bode_maxima(curves)
    road = roads.Parabola(period=15 * 0.3048, amplitude=0.01, strip_width=0.3, concave="up")
    fs = fourier_series(road.height, road.period, 50)
    near = fourier_near_maxima(mx, fs)
    assert len(near) > 0 and np.all(near.distance <= 5.0)
    np.testing.assert_allclose(near.omega_n, near.n * 2 * np.pi * V / road.period, rtol=1e-12)
    # brute-force count of (maximum, term) pairs within 5 rad/s
    wn = fs.frequencies(V)
    assert len(near) == int(sum(np.sum(np.abs(wn - w) <= 5.0) for w in mx.omega))


# ---------------------------------------------------------------- roads


@pytest.mark.parametrize(
    "road",
    [
        roads.Sine(0.01, 5.0, phase=0.3),
        roads.Parabola(8.0, 0.01, 0.5, "down"),
        roads.Polynomial(np.random.default_rng(1).normal(size=50) * 1e-3, 100.0),
        roads.Polynomial([0.0, 0.01, -0.02, 0.005], 30.0, basis="chebyshev"),
        roads.Table([0.0, 1.0, 2.5, 4.0, 6.0], [0.0, 0.02, 0.01, 0.03, 0.0], interpolation="pchip"),
        roads.ISO8608("C", seed=3, length=200.0),
    ],
    ids=["sine", "parabola", "poly49", "chebyshev", "pchip", "iso"],
)
def test_road_slope_is_derivative_of_height(road):
    s = np.linspace(0.13, 5.87, 41)  # away from the kinks of parabola and table
    h = 1e-6
    fd = (road.height(s + h) - road.height(s - h)) / (2 * h)
    np.testing.assert_allclose(road.slope(s), fd, rtol=1e-5, atol=1e-7)
    assert isinstance(road.height(1.0), float) and road.height(s).shape == s.shape


def test_parabola_shape():
    up = roads.Parabola(10.0, 0.02, 1.0, "up")
    assert up.height(0.5) == 0.0 and up.height(5.5) == pytest.approx(-0.02)  # strip [0, 1), mid-slab 5.5
    assert up.height(15.5) == pytest.approx(-0.02) and up.height(1.0) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="concave"):
        roads.Parabola(10.0, 0.02, 1.0, "sideways")


def test_polynomial_bases_and_degree_limit():
    power = roads.Polynomial([1.0, -8.0, 8.0], 50.0)  # 2 (2x - 1)^2 - 1 = T2(2x - 1)
    cheb = roads.Polynomial([0.0, 0.0, 1.0], 50.0, basis="chebyshev")
    s = np.linspace(0.0, 49.0, 17)
    np.testing.assert_allclose(power.height(s), cheb.height(s), atol=1e-13)
    np.testing.assert_allclose(power.slope(s), cheb.slope(s), atol=1e-13)
    assert power.height(60.0) == pytest.approx(power.height(10.0))  # periodic with the length
    with pytest.raises(ValueError, match="degree 50"):
        roads.Polynomial(np.ones(51), 10.0)


def test_iso8608_psd_level_and_seed():
    length, ds = 400.0, 0.05
    s = np.arange(int(round(length / ds))) * ds
    for n_waves in (None, 300):
        road = roads.ISO8608("D", seed=7, length=length, n_waves=n_waves)
        c = np.fft.rfft(road.height(s)) / s.size
        n = np.arange(c.size) / length  # cycles/m
        power = 2.0 * np.abs(c) ** 2  # variance per harmonic, m^2
        edges = 0.02 * 2.0 ** np.arange(7)  # octave bands 0.02 .. 1.28 cycles/m
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            band = (n >= lo) & (n < hi)
            target = road.gd0 * road.n0**2 * (1 / lo - 1 / hi)  # integral of Gd(n) over the band
            assert 0.5 < power[band].sum() / target < 2.0, (n_waves, lo)  # factor 2
    a = roads.ISO8608("D", seed=7, length=length).height(s)
    b = roads.ISO8608("D", seed=7, length=length).height(s)
    c = roads.ISO8608("D", seed=8, length=length).height(s)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-3
    assert roads.ISO8608_GD0["A"] == 16e-6 and roads.ISO8608_GD0["H"] == pytest.approx(262144e-6)


def test_table_road_from_csv(tmp_path):
    path = tmp_path / "road.csv"
    path.write_text("distance,height\n0,0\n1.0,0.01\n3.0,0.03\n4.0,0.0\n")
    road = roads.Table.from_csv(path)
    assert road.height(0.5) == pytest.approx(0.005) and road.height(2.0) == pytest.approx(0.02)
    assert road.slope(3.5) == pytest.approx(-0.03) and road.height(10.0) == 0.0 and road.slope(10.0) == 0.0
    smooth = roads.make_road("table", path=str(path), interpolation="pchip")
    s = np.linspace(0.0, 4.0, 401)
    assert smooth.height(s).max() <= 0.03 + 1e-15  # monotone cubic: no overshoot
    periodic = roads.Table.from_csv(path, periodic=True)
    assert periodic.height(4.5) == pytest.approx(0.005)

    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n1,abc\n")
    with pytest.raises(ValueError, match=r"bad\.csv, line 2"):
        roads.Table.from_csv(bad)
    unordered = tmp_path / "unordered.csv"
    unordered.write_text("0,0\n2,0\n1,0\n")
    with pytest.raises(ValueError, match=r"unordered\.csv.*strictly increasing"):
        roads.Table.from_csv(unordered)
    with pytest.raises(ValueError, match=r"missing\.csv"):
        roads.Table.from_csv(tmp_path / "missing.csv")


def test_make_road_factory_and_errors():
    assert isinstance(roads.make_road("sine", amplitude=0.01, wavelength=3.0), roads.Sine)
    assert isinstance(roads.make_road("ISO8608", road_class="B", seed=1), roads.ISO8608)
    with pytest.raises(ValueError, match="unknown road kind 'bumpy'"):
        roads.make_road("bumpy")
    with pytest.raises(ValueError, match="unknown parameter.*wavelenght"):
        roads.make_road("sine", amplitude=0.01, wavelenght=3.0)
    with pytest.raises(ValueError, match="missing"):
        roads.make_road("sine", amplitude=0.01)
    with pytest.raises(ValueError, match="road_class"):
        roads.make_road("iso8608", road_class="Z")


# ---------------------------------------------------------------- road primitives: one implementation


def _scalar_profile(road):
    """The road function of ``road`` on floats through the unit's math namespace (the Python runtime)."""
    from cosim_units.mathns import m

    if isinstance(road, roads.Polynomial):
        return lambda s: roads.polynomial(m, road.table, s, road.length, road.basis == "chebyshev")
    if isinstance(road, roads.Table):
        return lambda s: roads.table(m, road.table, s, road.interpolation == "pchip", road.periodic)
    if isinstance(road, roads.ISO8608):
        return lambda s: roads.iso8608(m, road.table, s)
    if isinstance(road, roads.Sine):
        return lambda s: roads.sine(m, s, road.amplitude, road.wavelength, road.phase)
    if isinstance(road, roads.Parabola):
        return lambda s: roads.parabola(m, s, road.period, road.amplitude, road.strip_width, road._sign)
    return lambda s: roads.bump(m, s, road.amplitude, road.length, road.start)


@pytest.mark.parametrize(
    "road",
    [
        roads.Polynomial(np.random.default_rng(1).normal(size=50) * 1e-3, 100.0),
        roads.Polynomial([0.0, 0.01, -0.02, 0.005], 30.0, basis="chebyshev"),
        roads.Table([0.0, 1.0, 2.5, 4.0, 6.0], [0.0, 0.02, 0.01, 0.03, 0.0], interpolation="pchip"),
        roads.Table([0.0, 1.0, 2.5, 4.0, 6.0], [0.0, 0.02, 0.01, 0.03, 0.0], periodic=True),
        roads.ISO8608("C", seed=3, length=200.0),
        roads.Sine(0.01, 5.0, phase=0.3),
        roads.Parabola(8.0, 0.01, 0.5, "up"),
        roads.Bump(0.15, 3.0, 2.0),
    ],
    ids=["poly49", "chebyshev", "pchip", "periodic", "iso", "sine", "parabola", "bump"],
)
def test_vectorized_roads_equal_the_unit_primitives(road):
    """The numpy profiles (references, report) evaluate the same road functions as the road unit: the table
    primitives' vectorized twins bit-identical to the float primitives, the analytic kinds within 1 ulp."""
    s = np.linspace(-7.0, 260.0, 1201)
    h, dh = road.height_and_slope(s)
    scalar = np.array([_scalar_profile(road)(float(x)) for x in s])
    if isinstance(road, (roads.Polynomial, roads.Table, roads.ISO8608)):
        np.testing.assert_array_equal(scalar[:, 0], h)
        np.testing.assert_array_equal(scalar[:, 1], dh)
    else:
        np.testing.assert_allclose(scalar[:, 0], h, rtol=0, atol=4e-16 * np.max(np.abs(h)))
        np.testing.assert_allclose(scalar[:, 1], dh, rtol=0, atol=4e-16 * np.max(np.abs(dh)))


def test_splitmix64_and_road_tables_match_the_c_runtime(tmp_path):
    """SplitMix64 (first output of seed 0 is 0xE220A8397B1DCDAF) and the road table builders give the same
    doubles in C (src/cosim/build/native/runtime.h, compiled here) as in Python: same seed, same road."""
    import shutil
    import subprocess
    from pathlib import Path

    from cosim_units import primitives as pr

    assert pr.splitmix64(0)[1] == 0xE220A8397B1DCDAF
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    runtime = Path(__file__).resolve().parents[1] / "src" / "cosim" / "build" / "native" / "runtime.h"
    csv_file = tmp_path / "road.csv"
    csv_file.write_text("distance,height\n0,0\n1.5,0.02\n2.5,0.01\n4,0.03\n6,0\n")
    cases = [("road_iso8608", ["iso8608", "D"], [7.0, 400.0, 0.0]),  # kind, class; seed, length, n_waves
             ("road_iso8608_grid", ["iso8608", "D"], [7.0, 400.0, 0.0]),
             ("road_iso8608_grid", ["iso8608", "C"], [1.0, 100.0, 40.0, 1024.0]),  # + nodes
             ("road_iso8608", ["iso8608", "B"], [11.0, 1000.0, 200.0]),
             ("road_polynomial", ["polynomial", "0.1, -0.25; 3e-3, 0.5, 1, 2, -1.5", "chebyshev"], []),
             ("road_polynomial", ["polynomial", "0.1, -0.25, 3e-3, 0.5", "power"], []),
             ("road_table", ["table", str(csv_file), "pchip"], [])]
    prog = [f'#include "{runtime}"', "static void dump(const cs_table *t) { int i;",
            ' for (i = 0; i < t->rows * t->cols; i++) printf("%.17g\\n", t->data[i]); }', "int main(void) {",
            " cs_table t; char err[512]; cs_arg a[8];"]
    for name, strs, nums in cases:
        args = [("0.0", f'"{x}"') for x in strs] + [(repr(x), "NULL") for x in nums]
        for k, (num, text) in enumerate(args):
            prog.append(f" a[{k}].num = {num}; a[{k}].str = {text};")
        prog.append(f' if (cs_build_{name}(&t, a, {len(args)}, "", err, sizeof err)) {{ puts(err); return 1; }}')
        prog.append(" dump(&t); free(t.data);")
    prog.append(" return 0; }")
    src = tmp_path / "roads.c"
    src.write_text("\n".join(prog))
    exe = tmp_path / "roads"
    subprocess.run([cc, "-O2", "-std=c99", "-o", str(exe), str(src), "-lm"], check=True)
    got = [float(x) for x in subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()]
    want: list[float] = []
    for name, strs, nums in cases:
        want.extend(pr.BUILDERS[name](*strs, *nums).data)
    assert len(got) == len(want) and got == want


def test_fft_matches_numpy():
    """primitives._fft (radix 2, the C twin's algorithm) is numpy's inverse FFT times n within 2e-15."""
    from cosim_units import primitives as pr

    rng = np.random.default_rng(5)
    for n in (2, 8, 1024):
        x = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        yr, yi = pr._fft(x.real.tolist(), x.imag.tolist(), pr._twiddles(n))
        want = np.fft.ifft(x) * n
        assert np.max(np.abs(yr + 1j * yi - want)) <= 2e-15 * np.max(np.abs(want))


def _c_literal(x: float) -> str:
    return "INFINITY" if x == math.inf else "NAN" if math.isnan(x) else repr(x)


GRID_CASES = [("C", 1.0, 1000.0, 0.0), ("B", 11.0, 1000.0, 200.0), ("D", 7.0, 400.0, 0.0)]  # class, seed, L, n_waves


def test_tabulated_iso_road_matches_sum_of_sines_and_the_c_runtime(tmp_path):
    """The road unit's ISO 8608 road (tabulated by FFT on the automatic grid, 16 nodes per shortest wave,
    quintic Hermite: primitives.quintic) is the direct sum of sines within 5e-10 (height) and 1e-7 (slope)
    of the amplitudes (measured on the default road, 65536 nodes: 1.7e-10 and 2.3e-8), at arbitrary
    distances, nodes, negative distances and beyond the period; its C twin (runtime.h, compiled here) gives
    the same doubles (table built by the C FFT, evaluated in C), so the same errors in both runtimes."""
    import shutil
    import subprocess
    from pathlib import Path

    from cosim_units import primitives as pr

    rng = np.random.default_rng(3)
    s = np.concatenate([np.linspace(-50.0, 1700.0, 4001), rng.uniform(-1000.0, 3000.0, 2000),
                        np.arange(-3.0, 3.0, 1000.0 / 65536), [0.0, -0.0, 1e-9, 1000.0, -1000.0]]).tolist()
    finite = len(s)
    s += [1e20, -1e20, math.inf, math.nan]  # NaN in both runtimes
    want: list[float] = []
    for cls, seed, length, nw in GRID_CASES:
        waves = pr.build_road_iso8608("iso8608", cls, seed, length, nw)
        tab = pr.build_road_iso8608_grid("iso8608", cls, seed, length, nw)
        a = np.column_stack([roads.NP.sines(waves, s[:finite]), roads.NP.sines_slope(waves, s[:finite])])
        b = np.array([(pr.quintic(tab, x), pr.quintic_slope(tab, x)) for x in s])
        assert np.all(np.isnan(b[finite:]))
        err = np.max(np.abs(b[:finite] - a), axis=0) / np.max(np.abs(a), axis=0)
        assert err[0] <= 5e-10 and err[1] <= 1e-7, (cls, err)
        want.extend(b.reshape(-1))
    flat = pr.build_road_iso8608_grid("sine", "C", 1.0, 1000.0, 0.0)
    assert pr.quintic(flat, 3.0) == 0.0 and pr.quintic_slope(flat, 3.0) == 0.0
    with pytest.raises(pr.TableError, match="power of two > 2 k_max = 5660 and <= 16777216, got 4096"):
        pr.build_road_iso8608_grid("iso8608", "C", 1.0, 1000.0, 0.0, 4096.0)
    too_long = "ISO8608: length 1e+06 m needs more than 16777216 grid nodes (16 per shortest wave); use a length of " \
               "at most 370521 m"
    with pytest.raises(pr.TableError, match=re.escape(too_long)):
        pr.build_road_iso8608_grid("iso8608", "C", 1.0, 1e6, 0.0)
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    runtime = Path(__file__).resolve().parents[1] / "src" / "cosim" / "build" / "native" / "runtime.h"
    prog = [f'#include "{runtime}"', "int main(void) {", " cs_table t; char err[512]; cs_arg a[5]; int i;",
            f" static const double s[{len(s)}] = {{{', '.join(_c_literal(x) for x in s)}}};"]
    for cls, seed, length, nw in GRID_CASES:
        prog.append(f' a[0].str = "iso8608"; a[1].str = "{cls}"; a[2].num = {seed!r}; a[2].str = NULL;'
                    f" a[3].num = {length!r}; a[3].str = NULL; a[4].num = {nw!r}; a[4].str = NULL;")
        prog.append(' if (cs_build_road_iso8608_grid(&t, a, 5, "", err, sizeof err)) { puts(err); return 1; }')
        prog.append(f" for (i = 0; i < {len(s)}; i++)"
                    ' printf("%a %a\\n", cs_quintic(&t, s[i]), cs_quintic_slope(&t, s[i]));')
        prog.append(" free(t.data);")
    prog.append(' a[3].num = 1e6; if (!cs_build_road_iso8608_grid(&t, a, 5, "", err, sizeof err)) return 1;')
    prog.append(' puts(err); return 0; }')
    src = tmp_path / "grid.c"
    src.write_text("\n".join(prog))
    exe = tmp_path / "grid"
    subprocess.run([cc, "-O2", "-std=c99", "-ffp-contract=off", "-o", str(exe), str(src), "-lm"], check=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.splitlines()
    assert out[-1] == too_long
    got = [float.fromhex(x) for line in out[:-1] for x in line.split()]
    assert len(got) == len(want) and all((x == y and math.copysign(1, x) == math.copysign(1, y))
                                         or (math.isnan(x) and math.isnan(y)) for x, y in zip(got, want))
