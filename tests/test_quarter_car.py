"""The quarter car of Zhu & Liang co-simulated from five FMUs, against independent references.

References: a hand derivation of the static deflections and linearized natural frequencies (below, by
bisection and the closed-form 2-DOF characteristic equation), and the monolithic scipy solution of
eqs. (1)-(6) in cosim.systems.quarter_car.reference (DOP853, rtol 1e-12).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cosim
from cosim.systems.quarter_car.reference import QuarterCarParams, simulate_reference

G = 9.81
MS, MU = 0.694, 0.353
KS = (517.8, 26028.0, 718349.0)
KT = (380.8, 19041.0, 563307.0)


def bisect_deflection(k1: float, k2: float, k3: float, load: float) -> float:
    """Static compression d with k1 d - k2 d^2 + k3 d^3 = load (the cubic spring carries the weight)."""
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if k1 * mid - k2 * mid**2 + k3 * mid**3 < load:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def hand_frequencies() -> tuple[float, float]:
    """Linearized natural frequencies (Hz): tangent stiffnesses at -delta, then
    Ms Mu w^4 - (ks Mu + (ks + kt) Ms) w^2 + ks kt = 0."""
    ds = bisect_deflection(*KS, MS * G)
    du = bisect_deflection(*KT, (MS + MU) * G)
    ks = KS[0] - 2 * KS[1] * ds + 3 * KS[2] * ds**2
    kt = KT[0] - 2 * KT[1] * du + 3 * KT[2] * du**2
    a, b, c = MS * MU, -(ks * MU + (ks + kt) * MS), ks * kt
    disc = math.sqrt(b * b - 4 * a * c)
    w2 = sorted(((-b - disc) / (2 * a), (-b + disc) / (2 * a)))
    return math.sqrt(w2[0]) / (2 * math.pi), math.sqrt(w2[1]) / (2 * math.pi)


def test_static_deflections_match_hand_derivation(built_fmus):
    df = cosim.simulate("quarter-car", stop_time=1e-3, step=1e-4, progress=False)
    eq = df.attrs["equilibrium"]
    ds = bisect_deflection(*KS, MS * G)
    du = bisect_deflection(*KT, (MS + MU) * G)
    assert eq["suspension.delta"] == pytest.approx(ds, rel=1e-10)
    assert eq["tire.delta"] == pytest.approx(du, rel=1e-10)
    # at rest at equilibrium with a flat road nothing moves: accelerations vanish
    rest = cosim.simulate("quarter-car", stop_time=0.01, step=1e-3, parameters={"road.amplitude": 0.0},
                          progress=False)
    assert np.max(np.abs(rest["sprung.a"])) < 1e-9
    assert np.max(np.abs(rest["unsprung.x"])) < 1e-12


def test_linearized_natural_frequencies_from_free_vibration(built_fmus):
    """Undamped free vibration at 1e-7 m (nonlinear terms ~1e-5 relative): fitted mode frequencies."""
    from scipy.optimize import least_squares

    f1, f2 = hand_frequencies()
    df = cosim.simulate("quarter-car", stop_time=4.0, step=2e-4, progress=False,
                        parameters={"road.amplitude": 0.0, "suspension.c": 0.0, "tire.c": 0.0,
                                    "sprung.x0": 1e-7}, outputs=["sprung.x"])
    t, x = df.index.values, df["sprung.x"].values / 1e-7

    def resid(p: np.ndarray) -> np.ndarray:
        w1, w2, a1, b1, a2, b2 = p
        return a1 * np.cos(w1 * t) + b1 * np.sin(w1 * t) + a2 * np.cos(w2 * t) + b2 * np.sin(w2 * t) - x

    guess = [2 * math.pi * f1 * 1.01, 2 * math.pi * f2 * 0.99, 0.5, 0.0, 0.5, 0.0]
    fit = least_squares(resid, guess, xtol=1e-14, ftol=1e-14)
    w = sorted(fit.x[:2])
    print(f"\nnatural frequencies: hand {f1:.6f} {f2:.6f} Hz, co-simulated {w[0] / 2 / math.pi:.6f} "
          f"{w[1] / 2 / math.pi:.6f} Hz")
    assert w[0] / (2 * math.pi) == pytest.approx(f1, rel=1e-4)
    assert w[1] / (2 * math.pi) == pytest.approx(f2, rel=1e-4)


def test_converges_to_monolithic_reference(built_fmus):
    """2 Hz, 0.01 m, 5 s: max error relative to the response amplitude for three steps."""
    p = QuarterCarParams(A=0.01, f=2.0)
    rows = []
    for h in (1e-3, 5e-4, 1e-4):
        df = cosim.simulate("quarter-car", stop_time=5.0, step=h, progress=False,
                            outputs=["sprung.x", "unsprung.x"])
        ref = simulate_reference(p, df.index.values)
        errs = [np.max(np.abs(df[c] - ref[c])) / np.max(np.abs(ref[c])) for c in ("sprung.x", "unsprung.x")]
        rows.append((h, *errs))
    print("\n   H [s]    sprung.x err   unsprung.x err   (max |x - x_ref| / max |x_ref|)")
    for h, es, eu in rows:
        print(f"{h:8.1e}   {es:12.3e}   {eu:12.3e}")
    orders = [math.log(rows[i][1] / rows[i + 1][1]) / math.log(rows[i][0] / rows[i + 1][0]) for i in range(2)]
    print("observed orders:", [f"{o:.2f}" for o in orders])
    assert rows[-1][1] < 1e-4 and rows[-1][2] < 1e-4
    assert rows[0][1] > rows[1][1] > rows[2][1]
    assert min(orders) > 2.5


def test_cubic_extrapolation_is_fourth_order(built_fmus):
    """extrapolation = 3: cubic fit, moment matched; error order 4 (vs 3 for the default quadratic)."""
    p = QuarterCarParams(A=0.01, f=2.0)
    rows = []
    for h in (2e-3, 1e-3, 5e-4):
        df = cosim.simulate("quarter-car", stop_time=5.0, step=h, extrapolation=3, progress=False,
                            outputs=["sprung.x", "unsprung.x"])
        ref = simulate_reference(p, df.index.values)
        rows.append((h, max(np.max(np.abs(df[c] - ref[c])) / np.max(np.abs(ref[c]))
                            for c in ("sprung.x", "unsprung.x"))))
    orders = [math.log(rows[i][1] / rows[i + 1][1]) / math.log(rows[i][0] / rows[i + 1][0]) for i in range(2)]
    print("\ncubic extrapolation:", [f"H={h:g}: {e:.3e}" for h, e in rows], "orders", [f"{o:.2f}" for o in orders])
    assert min(orders) > 3.5
    assert rows[1][1] < 1.5e-5  # below the quadratic's error at 1 ms (2.1e-5, test above)


def test_zero_order_hold_is_not_accurate_enough(built_fmus):
    """The reason for extrapolation: plain ZOH coupling at H = 1e-4 misses the 1e-4 target."""
    p = QuarterCarParams()
    df = cosim.simulate("quarter-car", stop_time=5.0, step=1e-4, extrapolation=0, progress=False,
                        outputs=["sprung.x"])
    ref = simulate_reference(p, df.index.values)
    err = np.max(np.abs(df["sprung.x"] - ref["sprung.x"])) / np.max(np.abs(ref["sprung.x"]))
    print(f"\nZOH error at H=1e-4: {err:.3e} of the amplitude")
    assert 1e-3 < err < 1e-2


def test_result_table_units_and_columns(built_fmus):
    df = cosim.simulate("quarter-car", stop_time=0.01, step=1e-3, progress=False)
    assert df.index.name == "time"
    assert df.attrs["units"]["time"] == "s"
    for col, unit in {"sprung.x": "m", "unsprung.v": "m/s", "sprung.a": "m/s2", "tire.force": "N"}.items():
        assert col in df.columns
        assert df.attrs["units"][col] == unit
    assert len(df) == 11 and df.index[-1] == pytest.approx(0.01)


@pytest.mark.long
def test_fig3_poincare_maps_with_the_papers_10000_points(native_fmus, tmp_path):
    """The paper's Fig. 3 (A = 0.01 m, f = 11 Hz) with its 10 000 sampling points per map, co-simulation beside
    the monolithic reference. The attractor is chaotic (trajectories part within a few periods), so the two
    point sets are compared by their statistics: every coordinate's mean within 10 % of its standard deviation
    and the standard deviations within 5 % (sampling noise of 10 000 correlated points: about 2 %)."""
    from cosim.systems.quarter_car.figures import poincare_figure

    stats = poincare_figure(tmp_path / "fig3.png")
    assert (tmp_path / "fig3.png").stat().st_size > 50_000
    for name, s in stats.items():
        (m_co, s_co), (m_mono, s_mono) = s["cosim"], s["monolithic"]
        assert abs(m_co - m_mono) <= 0.1 * s_mono, name
        assert abs(s_co / s_mono - 1.0) <= 0.05, name
