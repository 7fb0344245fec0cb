"""Ship roll-pitch 2:1 internal resonance (Nayfeh, Mook & Marshall): scenarios ``ship`` (energy
formulation, eqs. (29)-(30)) and ``ship-taylor`` (eqs. (9) with c2 violating (25c)); modulation equations
(16)/(19)-(22) against the co-simulation.

Acceptance: the modulation equations and the co-simulation agree on the peak roll amplitude of the free
decay within 2 % (measured 0.21 %) and on its time within 1 % (measured 0.30 s of 148 s).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cosim
from cosim.systems.ship import modulation as sm


def test_energy_coefficients_give_equal_phases_and_the_taylor_ones_do_not():
    tc = sm.taylor_from_energy()
    assert tc.omega1 == pytest.approx(1.0) and tc.omega2 == pytest.approx(2.01)    # omega2 = 2 omega1 + 0.01
    z1, z2 = sm.z_coefficients(tc)
    assert z1.imag == 0 and z2.imag == 0 and z1.real > 0 and z2.real > 0          # delta1 = delta2 = 0
    assert sm.free_steady_state(tc) is None                                       # (21) cannot hold
    ss = sm.free_steady_state(tc.with_(c2=0.5))                                   # violates (25c)
    assert ss is not None
    da1, da2, dg = sm.polar_rhs(tc.with_(c2=0.5), ss["a1"], ss["a2"], ss["gamma"])
    assert max(abs(da1), abs(da2), abs(dg)) < 1e-12                               # a steady state of (19)


def test_polar_19_and_complex_16_modulation_equations_agree():
    tc = sm.taylor_from_energy()
    times = np.linspace(0.0, 200.0, 401)
    mod = sm.modulation(tc, times, sm.complex_amplitudes(0.01, 0.0, 0.1, 0.0, tc))
    k = 100
    eps = 1e-3
    # (19) time derivatives against finite differences of the complex solution
    d = sm.polar_rhs(tc, mod["a1"][k], mod["a2"][k], mod["gamma"][k])
    fd1 = (mod["a1"][k + 1] - mod["a1"][k - 1]) / (times[k + 1] - times[k - 1])
    assert d[0] == pytest.approx(fd1, rel=eps, abs=1e-9)


def test_free_decay_peak_roll_modulation_vs_cosimulation_within_2_percent(built_fmus):
    r = sm.free_decay()
    assert abs(r["peak_roll_modulation"] - r["peak_roll_direct"]) <= 0.02 * r["peak_roll_direct"], r
    assert abs(r["peak_time_modulation"] - r["peak_time_direct"]) <= 0.01 * r["peak_time_direct"], r
    assert r["peak_roll_direct"] > 10 * 0.01                  # energy passed from pitch to roll (seed 0.01 rad)
    assert r["energy_increase_max"] <= 1e-12                  # E = T + V never grows (calm water, damped)


def test_ship_scenario_outputs_roll_and_pitch_in_rad(built_fmus):
    df = cosim.simulate("ship", stop_time=1.0, progress=False)
    assert df.attrs["units"]["ship.roll"] == "rad" and df.attrs["units"]["ship.pitch"] == "rad"
    assert df["ship.pitch"].iloc[0] == pytest.approx(0.1)


@pytest.mark.long
def test_forced_pitch_saturates(native_fmus):
    rows = sm.forced_pitch([0.0002, 0.002], runtime="native")
    sat = sm.saturation_amplitude()                           # 0.0173 rad
    for row in rows:
        assert row["pitch_direct"] == pytest.approx(sat, rel=0.1)      # measured 0.0177, 0.0186 rad
        assert row["pitch_modulation"] == pytest.approx(sat, rel=0.05)
    # ten times the moment: the pitch response stays, the roll takes the energy
    assert rows[1]["pitch_direct"] < 1.1 * rows[0]["pitch_direct"] and rows[1]["pitch_linear"] > 10 * sat
    assert rows[1]["roll_direct"] > 3 * rows[0]["roll_direct"]


@pytest.mark.long
def test_taylor_model_has_a_self_sustained_orbit_the_energy_model_does_not(native_fmus):
    tay = sm.taylor_from_energy().with_(c2=0.5)
    orbit = sm.find_periodic_orbit(tay)
    # the orbit of (9) is where (19) puts it: roll within 2 %, pitch within 3 %
    assert orbit["roll"] == pytest.approx(orbit["a1_modulation"], rel=0.02)
    assert orbit["pitch"] == pytest.approx(orbit["a2_modulation"], rel=0.03)
    r = sm.self_sustained(orbit=orbit, runtime="native")
    assert r["taylor_on_roll_at_1000s"] == pytest.approx(r["taylor_on_roll_start"], rel=0.02)  # persists, damped
    assert r["taylor_above_roll_max"] > 100 * r["taylor_above_roll_start"]                     # grows (to overflow)
    assert r["taylor_below_roll_end"] < 0.5 * r["taylor_below_roll_start"]                     # decays
    assert r["energy_above_roll_end"] < 0.1 * r["taylor_on_roll_start"]                        # energy model decays
    assert r["energy_above_max_increase"] <= 1e-12 and not r["energy_model_has_steady_state"]
    assert math.isfinite(r["gamma"])
