"""``cosim report ship``: free decay beside the modulation equations, the third-order and the six-DOF barge
beside their monolithic references, the Taylor model's self-sustained orbit beside the energy model; plots;
settings reach every part; a setting the report does not use is one clear line."""

from __future__ import annotations

import json

import pytest

from cosim.cli import main


def test_report_without_orbit_numbers_plots_and_settings(built_fmus, tmp_path, capsys):
    assert main(["report", "ship", "--no-orbit", "--json", "--stop-time", "150", "--set", "ship.V2=-1.1",
                 "--plot-dir", str(tmp_path)]) == 0
    doc = json.loads(capsys.readouterr().out)
    d, b = doc["free_decay"], doc["barge"]
    assert doc["settings"] == {"ship.V2": -1.1} and doc["stop_time"] == 150.0
    # V2 reached the co-simulation and the modulation equations alike: they agree (peak roll within 2 %)
    assert abs(d["peak_roll_direct"] - d["peak_roll_modulation"]) < 0.02 * d["peak_roll_direct"], d
    assert d["peak_roll_direct"] > 0.1 and d["energy_increase_max"] < 0
    assert b["roll_error_vs_derived"] < 2e-6 and b["pitch_error_vs_derived"] < 2e-6      # measured 5.1e-8, 1.3e-7
    assert b["energy_increase_max"] < 0 and doc["orbit"] is None
    x = doc["six_dof"]
    assert x["max_error_vs_derived"] < 2e-6 and 1e-3 < x["z_printed_vs_derived"] < 0.1   # measured 1.6e-7, 3.0e-2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ship-cubic.png", "ship-free-decay.png", "ship-six-dof.png"]


def test_report_setting_it_does_not_use_is_one_line(built_fmus, capsys):
    assert main(["report", "ship", "--no-orbit", "--no-plot", "--set", "ship.M0=0.001"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ship.M0" in err[0] and "not used by the report" in err[0], err


@pytest.mark.long
def test_full_report_has_the_taylor_orbit_and_the_energy_model_decays(native_fmus, tmp_path, capsys):
    assert main(["report", "ship", "--json", "--runtime", "native", "--plot-dir", str(tmp_path)]) == 0
    o = json.loads(capsys.readouterr().out)["orbit"]
    assert o["roll"] == pytest.approx(o["a1_modulation"], rel=0.02)                   # measured 0.8 %
    assert o["taylor_on_roll_at_1000s"] == pytest.approx(o["taylor_on_roll_start"], rel=0.02)
    assert o["taylor_above_roll_max"] > 100 * o["taylor_above_roll_start"]
    assert o["energy_above_roll_end"] < 0.1 * o["taylor_on_roll_start"] and o["energy_above_max_increase"] <= 1e-12
    assert (tmp_path / "ship-orbit.png").exists()
