"""Ship with six degrees of freedom to second order, (35)-(36): the sympy derivation against the print term
by term, the unit ShipSixDof (its generated block is the derivation's) against solve_ivp of the derived
equations, and the box barge's (35a-c) against section IV.

Measured: co-simulation against the monolithic reference 1.6e-7 of the amplitude (q, r, w) over 100 s
(test: 2e-6); the printed (36a), (36b) agree with the derivation in every term, (36c-f) differ in the
named terms; for the barge the printed equations move the heave by 3e-2 of its amplitude and the roll by
4e-2 (m2 for m5, m30 for m9 of (36c)).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.systems.ship import derivation as dv
from cosim.systems.ship import hull, six_dof

UNIT = Path(__file__).resolve().parents[1] / "models" / "ship" / "ship_six_dof.py"


@pytest.fixture(scope="module")
def eqs():
    return dv.six_dof_quadratic()


def test_unit_code_is_the_derivation(eqs):
    assert dv.generated_block(UNIT) == dv.unit_code_36()


def test_printed_36_against_the_derivation_term_by_term(eqs):
    pr = dv.printed_36(eqs)
    diff = {k: dv.differences(eqs.residual[i], pr[k]) for i, k in enumerate("abcdef")}
    assert diff["a"] == {} and diff["b"] == {}
    assert diff["c"] == {"v^2": ("-m5/2", "-m2/2"),                                  # (1/2) m2 v^2: m5
                         "th*wd": ("m9", "m30"), "w*thd": ("m9", "m30"),             # "m30 w'" pair: m9
                         "v*phid": ("m28", "0"), "phi*pd": ("m36", "0"), "p*phid": ("m36", "0"),   # missing
                         "z*qd": ("m38", "0"), "q*zd": ("m38", "0"), "th*qd": ("m39", "0")}
    assert diff["d"] == {"q*r": ("-Iyy + Izz - m13 + m16 - m45", "-Iyy - m13 + m16 - m45"),  # Izz missing
                         "w*phid": ("m36", "0"), "phi*qd": ("m41", "0"), "q*phid": ("m41", "0"),
                         "z*rd": ("m43", "0"), "r*zd": ("m43", "0"), "th*rd": ("m44", "0")}   # missing
    assert diff["e"] == {"p*r": ("Ixx - Izz + m10 - m16 - m44", "Ixx + m10 - m16 - m44")}     # Izz missing
    # (36f) prints D12 p' on the left: the dissipation (35c) gives D12 p
    assert diff["f"] == {"pd": ("-Ixz + m42", "D12 - Ixz + m42"), "p": ("D12", "0")}


def test_barge_six_dof_coefficients_satisfy_section_iv():
    c = hull.six_dof_coefficients()
    r = hull.six_dof_definiteness(c)
    assert r["ok"], r
    assert not hull.six_dof_definiteness({**c, "m29": 10 * c["m29"]})["ok"]   # sway-roll coupling too strong
    assert not hull.six_dof_definiteness({**c, "V5": 10 * c["V5"]})["ok"]     # roll stiffness lost at 1 m sinkage
    assert not hull.six_dof_definiteness({**c, "D9": 1e8})["ok"]               # dissipation indefinite
    h = hull.barge()
    assert c["V1"] == pytest.approx(hull.RHO * hull.G * hull.L * hull.B)       # heave stiffness rho g A_wp
    assert c["m10"] == pytest.approx(c["m4"] * h["z_a"] ** 2) and c["m29"] == pytest.approx(-c["m4"] * h["z_a"])


def test_unit_defaults_are_the_barge(built_fmus):
    from cosim.fmi.unit import ModelInfo

    info = ModelInfo.read(built_fmus["ShipSixDof"])
    for name, value in six_dof.unit_defaults().items():
        assert float(info.variables[name].start) == pytest.approx(value, rel=1e-12), name


@pytest.mark.parametrize("settings,tol", [({}, 2e-6),                                   # measured 1.6e-7
                                          pytest.param({"ship.max_substep": 0.1, "ship.z0": 1.0, "ship.roll0": 0.3,
                                                        "ship.r0": 0.02}, 2e-5, marks=pytest.mark.long)])
def test_cosimulation_matches_monolithic_derived_36(built_fmus, settings, tol):
    """Defaults; twice the sub-step with twice the heave, three times the roll and a yaw rate."""
    df = cosim.simulate("ship-six-dof", stop_time=60.0, parameters=settings, progress=False)
    t = df.index.values
    y0 = [float(df[f"ship.{k}"].iloc[0]) for k in six_dof.STATES]
    ref = six_dof.reference(six_dof.unit_defaults(), t, y0)
    for k in six_dof.STATES:
        err = np.max(np.abs(df[f"ship.{k}"].values - ref[k])) / np.max(np.abs(ref[k]))
        assert err < tol, (k, err)
    assert np.max(np.diff(df["ship.energy"].values)) < 0                  # E = T + V falls (calm water, D > 0)
    assert df.attrs["units"]["ship.z"] == "m" and df.attrs["units"]["ship.r"] == "rad/s"
    if not settings:   # the printed (36): its heave typos (m2 for m5, m30 for m9) show for the barge
        printed = six_dof.reference(six_dof.unit_defaults(), t, y0, printed=True)
        err = np.max(np.abs(printed["z"] - ref["z"])) / np.max(np.abs(ref["z"]))
        assert 1e-3 < err < 0.1, err
