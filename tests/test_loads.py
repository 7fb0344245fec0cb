"""Pavement loads and ride: ISO 2631-1 weightings against the standard's table, DLC on synthetic signals,
static tyre loads, and ``cosim report tractor-semitrailer`` (real FMUs through the real master); SI units."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.analysis import loads
from cosim.systems.tractor_semitrailer import reference as ref
from cosim.systems.tractor_semitrailer.report import AXLE_FORCES, loads_and_ride, static_tyre_loads

# ISO 2631-1:1997 Table 3 (principal weightings, values x 1000 there), at the nominal one-third-octave
# frequencies (Hz). Printed to three digits: tolerance 0.5 % covers the rounding (<= 0.12 %) and the
# nominal-vs-exact band frequency difference.
WK_TABLE = {0.5: 0.418, 1.0: 0.482, 2.0: 0.531, 4.0: 0.967, 8.0: 1.036, 16.0: 0.768, 31.5: 0.405}
WD_TABLE = {0.5: 0.853, 1.0: 1.011, 2.0: 0.890, 8.0: 0.253, 16.0: 0.125}


@pytest.mark.parametrize(("kind", "table"), [("Wk", WK_TABLE), ("Wd", WD_TABLE)])
def test_weighting_matches_iso2631_table(kind, table) -> None:
    f = np.array(list(table))
    w = np.abs(loads.weighting(f, kind))
    assert np.allclose(w, list(table.values()), rtol=5e-3, atol=0.0), dict(zip(f, w))  # measured <= 0.15 %


def test_weighting_limits() -> None:
    # band limiting: 0 at DC, and both weightings fall off above 100 Hz and below 0.4 Hz
    assert abs(loads.weighting(0.0, "Wk")) == 0.0
    assert abs(loads.weighting(0.05, "Wk")) < 0.02 and abs(loads.weighting(400.0, "Wd")) < 0.01
    # without band limiting, Wk tends to 0.5 = (f5/f6)^2 at low frequency (upward step), Wd to 1
    assert abs(loads.weighting(1e-4, "Wk", band_limiting=False)) == pytest.approx((2.37 / 3.35) ** 2, rel=1e-6)
    assert abs(loads.weighting(1e-4, "Wd", band_limiting=False)) == pytest.approx(1.0, rel=1e-6)
    with pytest.raises(ValueError, match="Wk"):
        loads.weighting(1.0, "Wx")


@pytest.mark.parametrize(("kind", "freq"), [("Wk", 4.0), ("Wk", 1.0), ("Wd", 2.0)])
def test_weighted_rms_of_a_sinusoid(kind, freq) -> None:
    dt, n = 1e-3, 8000  # 8 s: whole periods, frequency on an FFT line
    t = np.arange(n) * dt
    a = 0.7 + 1.5 * np.sin(2 * np.pi * freq * t + 0.3)
    expected = 1.5 / np.sqrt(2.0) * abs(loads.weighting(freq, kind))
    assert loads.weighted_rms(a, dt, kind) == pytest.approx(expected, rel=1e-9)
    f, amp = loads.spectrum(a, dt)
    k = int(np.argmax(amp))
    assert f[k] == pytest.approx(freq) and amp[k] == pytest.approx(1.5, rel=1e-9)


def test_dynamic_load_coefficient_synthetic() -> None:
    t = np.arange(0.0, 10.0, 1e-3)
    force = 2000.0 * np.sin(2 * np.pi * 3.0 * t) + 500.0 * np.cos(2 * np.pi * 11.0 * t)
    expected = np.sqrt(2000.0**2 / 2 + 500.0**2 / 2) / 40000.0
    assert loads.dynamic_load_coefficient(force, 40000.0) == pytest.approx(expected, rel=1e-9)
    assert loads.dynamic_load_coefficient(force + 40000.0, 40000.0) == pytest.approx(expected, rel=1e-9)
    with pytest.raises(ValueError, match="static"):
        loads.dynamic_load_coefficient(force, 0.0)


def test_static_tyre_loads_balance() -> None:
    p = ref.TractorParams.from_json()
    f = static_tyre_loads(p, g=9.81)
    total = (p.M1 + p.M2 + p.M3 + p.M4 + p.M5) * 9.81
    assert f.sum() == pytest.approx(total, rel=1e-12)
    # moments about the tractor CG of the tractor's axle loads, weight and kingpin load
    fa = p.M2 * 9.81 * p.Q / (p.P + p.Q)
    assert (f[0] - p.M3 * 9.81) * p.L - (f[1] - p.M4 * 9.81) * p.N + fa * p.R == pytest.approx(0.0, abs=1e-9)
    assert np.all(f > 0)


def test_loads_and_ride_match_reference(built_fmus) -> None:
    """DLC of the co-simulated tyre forces on the faded-in sine road equals the DLC of the monolithic
    reference forces over the same window (1e-4 relative; measured 1.3e-6 .. 2.7e-6)."""
    r = loads_and_ride({"vehicle.speed": 20.0}, stop_time=2.5, settle=1.0)
    roads = ref.roads_module()
    t = r.result.index.to_numpy()
    m = ref.simulate_linear(r.params, roads.FadeIn(roads.Sine(0.01, 10.0), 10.0), 20.0, t, x0=np.zeros(12))
    sel = t >= 1.0 - 1e-12
    for k, c in enumerate(AXLE_FORCES):
        dlc = loads.dynamic_load_coefficient(m[c].to_numpy()[sel], r.static[k])
        assert r.dlc[k] == pytest.approx(dlc, rel=1e-4), c
        assert 1e-3 < r.dlc[k] < 1.0
    assert r.weighted_rms["vertical"] > 0.0 and r.weighted_rms["fore-aft"] > 0.0
    # 2 Hz road: vertical Wk(2 Hz) = 0.53 and fore-aft Wd(2 Hz) = 0.89 dominate the weighted RMS
    assert 0.4 < r.weighted_rms["vertical"] / r.rms["vertical"] < 0.7


def test_cli_report(built_fmus, tmp_path, capsys) -> None:
    from cosim.cli import main

    code = main(["report", "tractor-semitrailer", "--stop-time", "1.5", "--set", "tractor.M1=3500",
                 "--set", "vehicle.speed=25", "--plot-dir", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0
    assert out.startswith("TRACTOR-SEMITRAILER PAVEMENT LOADS AND RIDE")
    assert "M1=3500" in out and "speed 25 m/s" in out and "DLC" in out and "Wk" in out and "Wd" in out
    for name in ("tyre_forces.png", "dlc.png", "ride_spectra.png"):
        assert (tmp_path / name).stat().st_size > 1000
