"""Nonlinear dynamics tools (cosim.analysis.nonlinear) and the quarter-car averaging (Zhu & Liang).

Acceptance (issue 13), tolerances stated in each test:
* averaged (eqs. (42)-(48)) and direct (co-simulated) first-harmonic amplitudes at 2 Hz, 0.01 m road,
  agree within 1 %;
* the largest Lyapunov exponent of the co-simulation is negative at 2 Hz and positive at 11 Hz, each
  beyond 3 standard errors (long runs, ``make test-long``);
* the JSON outputs of ``cosim averaging`` and ``cosim lyapunov`` parse with the documented keys.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import cosim
from cosim.analysis import nonlinear as nl
from cosim.errors import UserError
from cosim.systems.quarter_car import averaging, reference
from cosim.systems.quarter_car.reference import QuarterCarParams


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, timeout=600)


# ------------------------------------------------------------------------------------------ forcing period
def test_forcing_period_from_the_scenario_and_the_step_divides_it():
    system = cosim.load("quarter-car")
    assert nl.forcing_period(system) == pytest.approx(0.5)                   # 1 / 2 Hz
    assert nl.forcing_period(system, {"road.frequency": 11.0}) == pytest.approx(1 / 11)
    h, n = nl.stroboscopic_step(1 / 11, 5e-4)
    assert n == 182 and h * n == pytest.approx(1 / 11, rel=1e-15) and h <= 5e-4
    assert nl.stroboscopic_step(0.5, 1e-3) == (0.001, 500)                   # already divides: unchanged


def test_scenario_without_or_with_bad_forcing_period_is_refused(tmp_path):
    text = (cosim.describe.scenario.builtin_path("quarter-car").read_text()
            .replace('forcing_period = "1 / road.frequency"', 'forcing_period = "1 / road.nope"'))
    bad = tmp_path / "qc.toml"
    bad.write_text(text)
    with pytest.raises(UserError, match="unknown name 'road.nope'"):
        nl.forcing_period(cosim.load(bad))
    none = tmp_path / "none.toml"
    none.write_text(text.replace('forcing_period = "1 / road.nope"', ""))
    with pytest.raises(UserError, match="declares no forcing period"):
        nl.forcing_period(cosim.load(none))
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(text.replace('forcing_period = "1 / road.nope"', "forcing_period = true"))
    with pytest.raises(UserError, match="forcing_period: expected seconds"):
        cosim.load(wrong)


# ------------------------------------------------------------------------------------------ averaging
def test_derived_q_matches_the_printed_43_46_except_the_typo_in_q4():
    lines = averaging.paper_typos()
    assert lines[0].endswith("= 0") and lines[1].endswith("= 0") and lines[2].endswith("= 0")
    # printed (46): "(3/2 f u1 b^2 - e b) u1"; derived: (3/2 f b^2 - e b) u1
    assert "-3*delta1**2*eta_s3u2*u1*(u1 - 1)/2" in lines[3]


def test_averaged_steady_state_and_stability_at_2_and_11_hz():
    r2 = averaging.analyse(QuarterCarParams(f=2.0))
    assert r2.residual < 1e-12 and r2.stable
    assert max(z.real for z in r2.eigenvalues) == pytest.approx(-0.04089, abs=1e-4)
    r11 = averaging.analyse(QuarterCarParams(f=11.0))
    # the averaged equations call the 11 Hz periodic solution stable (largest real part -0.0070 per rad of
    # tau); the paper prints 0.0041 +- 0.4255i: the imaginary part agrees within 0.2 %, the sign does not
    top = max(r11.eigenvalues, key=lambda z: (z.real, z.imag))
    assert r11.stable and top.real == pytest.approx(-0.00697, abs=1e-4)
    assert abs(top.imag) == pytest.approx(0.4255, rel=2e-3)


def test_averaged_and_direct_first_harmonic_amplitudes_agree_within_1_percent_at_2_hz(native_fmus):
    res = averaging.report(2.0, 0.01, runtime="native")
    for name in ("sprung.x", "unsprung.x"):
        a, d = res.amplitude_averaged[name], res.amplitude_direct[name]
        assert abs(a - d) <= 0.01 * d, (name, a, d)       # measured: -0.56 % (sprung), -0.05 % (unsprung)
    assert res.tire_tension_fraction == 0.0                # at 2 Hz the tyre always pushes


def test_averaging_json_parses(native_fmus):
    out = cli("averaging", "quarter-car", "--set", "road.frequency=2", "--json", "--runtime", "native")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {"steady_state", "eigenvalues", "stable", "amplitude_averaged", "amplitude_direct"} <= set(data)
    assert all(len(z) == 2 for z in data["eigenvalues"]) and data["stable"] is True
    assert set(data["steady_state"]) == {"u1", "u2", "v1", "v2"}
    bad = cli("averaging", "hinge-pitch")
    assert bad.returncode == 2 and "quarter-car" in bad.stderr


# ------------------------------------------------------------------------------------------ modelling limit
def test_polynomial_tyre_tension_fraction_and_liftoff_tyre_in_both_runtimes(native_fmus):
    pars = {"road.frequency": 11.0}
    poly = cosim.simulate("quarter-car", stop_time=3.0, step=1 / 11 / 182, parameters=pars, progress=False,
                          outputs=["tire.force"], runtime="native")
    frac = averaging.tension_fraction(poly.iloc[len(poly) // 3:])
    assert 0.1 < frac < 0.3                                 # measured 0.21 over 10 s
    runs = [cosim.simulate("quarter-car", stop_time=1.0, step=1e-3, parameters={**pars, "tire.liftoff": 1},
                           progress=False, runtime=rt) for rt in ("python", "native")]
    assert runs[0]["tire.force"].max() <= 0.0              # lift-off tyre never pulls
    assert np.array_equal(runs[0].values, runs[1].values)  # both runtimes bit-identical


# ------------------------------------------------------------------------------------------ Poincare
def test_poincare_at_2_hz_is_one_point(built_fmus):
    df = nl.poincare("quarter-car", {"road.frequency": 2.0}, points=5, transient_periods=40, step=2e-3)
    assert list(df.index) == [40, 41, 42, 43, 44]
    assert df["time"].values == pytest.approx(np.arange(40, 45) * 0.5, abs=1e-9)
    assert df.attrs["steps_per_period"] == 250
    # period-1 response: the stroboscopic samples coincide (transient decays as exp(-0.52 t))
    assert np.ptp(df["sprung.x"].values) < 1e-5          # m, against a 0.017 m response (measured 6.4e-7)


def test_poincare_cli_writes_csv_and_png(built_fmus, tmp_path):
    out, png = tmp_path / "p.csv", tmp_path / "p.png"
    res = cli("poincare", "quarter-car", "--set", "road.frequency=11", "--points", "20", "--transient-periods", "5",
              "--step", "1e-3", "--out", str(out), "--plot", str(png))
    assert res.returncode == 0, res.stderr
    assert "91 per period" in res.stdout       # 1/11 s / 1e-3 s = 90.9 -> 91 steps of 9.99e-4 s (adjusted)
    import pandas as pd

    df = pd.read_csv(out)
    assert len(df) == 20 and "sprung.x" in df.columns and png.read_bytes()[:4] == b"\x89PNG"


# ------------------------------------------------------------------------------------------ Lyapunov
def test_lyapunov_json_parses(native_fmus):
    out = cli("lyapunov", "quarter-car", "--set", "road.frequency=2", "--periods", "30", "--transient-periods", "5",
              "--step", "2e-3", "--runtime", "native", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {"exponent_per_s", "uncertainty_per_s", "per_forcing_period", "history"} <= set(data)
    assert data["per_forcing_period"] == pytest.approx(data["exponent_per_s"] * 0.5)
    assert data["windows"] >= 3 and "independent" in data["uncertainty_method"]
    assert len(data["history"]) >= 10 and math.isfinite(data["exponent_per_s"])


def test_window_slope_does_not_see_where_the_oscillation_of_ln_d_ends():
    # ln d of a complex Floquet pair at the stroboscopic instants: lambda t + a sin(omega t + phi); windows
    # that end where d first drops below a level end in a trough. The end-point ratio (the old estimate) is
    # biased by O(a / L), always the same way; the least-squares slope errs by at most about
    # 12 a / (omega L^2) (analytic, both ends), with either sign.
    lam, a, omega, T = -0.52, 0.5, 1.37, 0.5                   # 1/s, -, rad/s, s (2 Hz quarter car)
    ratio, slope = [], []
    for phi in np.linspace(0.0, 2 * np.pi, 13)[:-1]:
        t = np.arange(0, 60) * T
        y = lam * t + a * np.sin(omega * t + phi)
        trough = 40 + int(np.argmin(y[40:] - lam * t[40:]))      # end in a trough, as a threshold would
        t, y = t[:trough + 1], y[:trough + 1]
        ratio.append((y[-1] - y[0]) / (t[-1] - t[0]) - lam)
        slope.append(nl.window_slope(t, y) - lam)
        assert abs(slope[-1]) <= 12 * a / (omega * (t[-1] - t[0]) ** 2), phi
    assert np.mean(ratio) < -0.015 and max(ratio) <= 1e-5     # measured mean -0.022 1/s, never above 0
    assert abs(np.mean(slope)) < 0.002                         # measured -0.0010 1/s


def test_combine_windows_is_the_standard_error_of_the_mean_for_equal_weights():
    x = [1.0, 2.0, 4.0, 5.0]
    mean, se = nl.combine_windows(x, [3, 3, 3, 3])
    assert mean == pytest.approx(3.0) and se == pytest.approx(np.std(x, ddof=1) / 2.0, rel=1e-12)
    mean, _ = nl.combine_windows([1.0, 4.0], [1, 2])           # duration-weighted
    assert mean == pytest.approx(3.0)


def test_lyapunov_compiled_loop_and_python_steps_give_the_same_result_bit_for_bit(native_fmus):
    pars = {"road.frequency": 2.0}
    runs = [nl.lyapunov("quarter-car", pars, periods=24, transient_periods=4, step=5e-3, align_time=1.0,
                        runtime="native", compiled=c) for c in (True, False)]
    assert runs[0].compiled and not runs[1].compiled
    assert runs[0].window_exponents == runs[1].window_exponents and runs[0].growth == runs[1].growth
    assert runs[0].exponent_per_s == runs[1].exponent_per_s and runs[0].windows >= 3


def test_lyapunov_at_2_hz_coarse_step_matches_the_averaged_and_floquet_rates(native_fmus):
    # beside the default-step acceptance (long test below): H = 2 ms, 250 steps per period, 5 s of wall time
    r = nl.lyapunov("quarter-car", {"road.frequency": 2.0, "road.amplitude": 0.01}, step=2e-3, runtime="native")
    slow = max(z.real for z in averaging.analyse(QuarterCarParams(f=2.0)).eigenvalues) * 4 * math.pi  # -0.514 1/s
    assert abs(r.exponent_per_s - slow) <= 0.05 * abs(slow), (r.exponent_per_s, slow)
    # the exact rate of the monolithic periodic orbit (Floquet, shooting at rtol 1e-12): -0.52125 1/s
    assert r.exponent_per_s == pytest.approx(-0.52125, rel=0.01)
    assert r.windows >= 8 and 0 < r.uncertainty_per_s < 0.01   # measured -0.5200 +- 0.0009, 10 windows


def test_floquet_exponent_of_the_monolithic_orbit_at_2_hz():
    lam = reference.floquet_exponents(QuarterCarParams(f=2.0), transient_periods=4, rtol=1e-10)
    # the slowest decay of the averaged equations (first order in the averaging) is -0.514 1/s
    assert lam[0] == pytest.approx(lam[1], abs=1e-9) and lam[0] == pytest.approx(-0.52125, abs=1e-4)
    assert lam[2] == pytest.approx(-4.913, abs=1e-2)           # the fast pair; sum = -trace(C M^-1) = -10.87 1/s
    assert 2 * (lam[0] + lam[2]) == pytest.approx(-(1.35 / 0.694 + 3.15 / 0.353), rel=1e-6)


def test_lyapunov_of_a_scenario_without_links_is_refused_in_one_line(built_fmus):
    out = cli("lyapunov", "ship", "--periods", "30")          # one unit: nothing to kick
    assert out.returncode == 2 and "no coupling link to kick" in out.stderr and "ship.toml" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def _lyapunov_cli(*extra: str) -> dict:
    out = cli("lyapunov", "quarter-car", "--set", "road.frequency=2", "--set", "road.amplitude=0.01", "--runtime",
              "native", "--json", *extra)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.mark.long
def test_lyapunov_at_2_hz_defaults_within_5_percent_of_the_averaged_slowest_decay(native_fmus):
    # issue 18: the command that printed -0.62 +- 0.015 1/s (H = 1e-4 s) and -0.59 (1 ms)
    slow = max(z.real for z in averaging.analyse(QuarterCarParams(f=2.0)).eigenvalues) * 4 * math.pi
    floquet = reference.floquet_exponents(QuarterCarParams(f=2.0))[0]        # -0.52125 1/s
    for extra in ((), ("--step", "1e-3")):                                   # default H = 1e-4 s, and beside it
        data = _lyapunov_cli(*extra)
        lam, unc = data["exponent_per_s"], data["uncertainty_per_s"]
        assert abs(lam - slow) <= 0.05 * abs(slow), (extra, lam, slow)
        # against the exact orbit: within 3 standard errors or 0.5 % (the estimator's bias: 0.24 %, at 1 ms 0.20 %)
        assert abs(lam - floquet) <= max(3 * unc, 0.005 * abs(floquet)), (extra, lam, unc, floquet)
        assert data["windows"] >= 8 and "independent" in data["uncertainty_method"]


@pytest.mark.long
def test_lyapunov_at_11_hz_agrees_with_the_monolithic_variational_reference(native_fmus):
    ref, ref_se, _ = reference.lyapunov_benettin(QuarterCarParams(f=11.0), periods=300, trajectories=64)
    data = json.loads(cli("lyapunov", "quarter-car", "--set", "road.frequency=11", "--runtime", "native",
                          "--json").stdout)
    lam, unc = data["exponent_per_s"], data["uncertainty_per_s"]
    assert lam - 3 * unc > 0                                   # chaos, beyond its uncertainty
    # the acceptance: within the reported uncertainty (measured +1.218 +- 0.052 against +1.196 +- 0.019 1/s)
    assert abs(lam - ref) <= unc, (lam, unc, ref, ref_se)
    # beside it: twice the step (455 steps per period), within the combined 2 standard errors (+1.207 +- 0.055)
    r = nl.lyapunov("quarter-car", {"road.frequency": 11.0}, step=2e-4, runtime="native")
    assert abs(r.exponent_per_s - ref) <= 2 * math.hypot(r.uncertainty_per_s, ref_se), (r.exponent_per_s, ref)


@pytest.mark.long
def test_bifurcation_diagram_over_frequency(built_fmus, tmp_path):
    df = nl.bifurcation("quarter-car", {"road.frequency": np.array([2.0, 11.0])}, points=10, transient_periods=30,
                        step=1e-3, runtime="native", processes=2)
    low = df[df["road.frequency"] == 2.0]["sprung.x"]
    high = df[df["road.frequency"] == 11.0]["sprung.x"]
    assert np.ptp(low) < 1e-4 and np.ptp(high) > 1e-2     # one point at 2 Hz, a cloud at 11 Hz
    nl.plot_bifurcation(df, tmp_path / "b.png")
    assert (tmp_path / "b.png").stat().st_size > 5000
