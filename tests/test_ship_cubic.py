"""Ship roll-pitch to third order, (33)-(34): the sympy derivation against the print term by term, against
(30) at second order, the unit ShipPitchRollCubic (scenario ``ship-cubic``) against solve_ivp of the derived
equations, and the box barge's coefficients against section IV (T, D positive definite, V increasing).

Measured: co-simulation against the derived monolithic reference 5.1e-8 (roll) and 1.5e-7 (q) of the
amplitude over 100 s (test: 2e-6); the print differs from the derivation in exactly three terms.
"""

from __future__ import annotations

import numpy as np
import pytest

import cosim
from cosim.systems.ship import cubic, hull
from cosim.systems.ship import derivation as dv


@pytest.fixture(scope="module")
def eqs():
    return dv.roll_pitch_cubic()


def test_printed_34_differs_from_the_derivation_in_exactly_the_named_typos(eqs):
    a, b = dv.printed_34(eqs)
    da, db = dv.differences(eqs.residual[0], a), dv.differences(eqs.residual[1], b)
    # (34a) prints (I17 - I9) th p q: the derivation gives (I17 + I9) (Gamma of (6): q dT/dr, dT/dr = -(I8 + I9 th) p)
    assert da == {"th*p*q": ("-I17 - I9", "-I17 + I9")}
    # (34b) prints (I9 + I11) th p^2: (I11 - I9); and - I17 phi' th' p for - I17 phi th' p (d/dt of I17 th phi p)
    assert db == {"th*p^2": ("-I11 + I9", "-I11 - I9"), "phi*p*thd": ("I17", "0"), "p*phid*thd": ("0", "I17")}


def test_34_at_second_order_is_30(eqs):
    """Third-order coefficients 0, terms of degree 2 kept, phi' = p, theta' = q: the printed (30a, b)."""
    s, c = eqs.sym, eqs.coef
    cubic_terms = {"I11", "I12", "I13", "I14", "I15", "I16", "I17", "I18", "I19", "I20", "V5", "V6", "V7"}
    third = [n for n in dv.COEFFICIENTS_33 if n in cubic_terms or (n.startswith("D") and n not in ("D1", "D2"))]
    f, t, p, q, pd, qd = (s[n] for n in ("phi", "th", "p", "q", "pd", "qd"))
    reduced = []
    for r in eqs.residual:
        for n in third:
            r = r.subs(c[n], 0)
        r = dv.truncate(r.compose(s["phid"], p).compose(s["thd"], q), 2)
        reduced.append(r)
    I = c  # noqa: E741
    a30 = (I["Ixx"] * pd - I["Ixz"] * p * q - (-I["V1"] * f - I["D1"] * p - I["I1"] * pd - I["V2"] * f * t
                                               - I["I7"] * f * qd - I["I2"] * t * pd + (I["I8"] - I["I2"]) * q * p))
    b30 = (I["Iyy"] * qd + I["Ixz"] * p ** 2 - (-I["V3"] * t - I["D2"] * q - I["I3"] * qd - I["V2"] * f ** 2 / 2
                                                - 3 * I["V4"] * t ** 2 / 2 - I["I7"] * f * pd - I["I4"] * t * qd
                                                + (I["I2"] / 2 - I["I7"] - I["I8"]) * p ** 2 - I["I4"] * q ** 2 / 2))
    assert dv.differences(reduced[0], a30) == {}
    assert dv.differences(reduced[1], b30) == {}


def test_barge_coefficients_satisfy_section_iv():
    c = hull.roll_pitch_coefficients()
    r = hull.definiteness(c)
    assert r["ok"], r
    assert r["kinetic_least_eigenvalue"] > 0.5 * (c["Ixx"] + c["I1"])   # measured 8.16e8 kg m2 of J = 8.26e8
    j, k = c["Ixx"] + c["I1"], c["Iyy"] + c["I3"]
    assert np.sqrt(c["V3"] / k) == pytest.approx(2.01 * np.sqrt(c["V1"] / j), rel=1e-12)  # the 2:1 tuning (13)
    h = hull.barge()
    assert 0.35 * hull.B < h["k_xx"] < 0.45 * hull.B                    # the tuning's roll radius: 0.42 B
    assert h["GM_T"] > 0 and c["V1"] == pytest.approx(h["m"] * hull.G * h["GM_T"])
    # sets that section IV rejects: the roll stiffness V1 + V2 theta lost at 0.1 rad trim, V falling along a ray
    assert not hull.definiteness({**c, "V2": -50 * c["V1"]})["ok"]
    assert not hull.definiteness({**c, "I7": 60 * c["I7"]})["ok"]        # kinetic energy indefinite at 0.5 rad roll


def test_unit_defaults_are_the_barge(built_fmus):
    from cosim.fmi.unit import ModelInfo

    info = ModelInfo.read(built_fmus["ShipPitchRollCubic"])
    for name, value in cubic.unit_defaults().items():
        if name in info.variables:
            assert float(info.variables[name].start) == pytest.approx(value, rel=1e-12), name


@pytest.mark.parametrize("settings,tol", [({}, 2e-6),                      # measured 1.5e-7
                                          pytest.param({"ship.max_substep": 0.1, "ship.roll0": 0.1, "ship.pitch0": 0.1},
                                                       2e-5, marks=pytest.mark.long)])
def test_cosimulation_matches_monolithic_derived_34(built_fmus, settings, tol):
    """Defaults; twice the sub-step with ten times the roll and twice the pitch."""
    df = cosim.simulate("ship-cubic", stop_time=100.0, parameters=settings, progress=False)
    t = df.index.values
    y0 = (settings.get("ship.roll0", 0.01), settings.get("ship.pitch0", 0.05), 0.0, 0.0)
    ref = cubic.reference(cubic.unit_defaults(), t, y0)
    for k in ("roll", "pitch", "p", "q"):
        err = np.max(np.abs(df[f"ship.{k}"].values - ref[k])) / np.max(np.abs(ref[k]))
        assert err < tol, (k, err)
    assert np.max(np.diff(df["ship.energy"].values)) < 0                  # E = T + V falls (calm water, D > 0)
    assert df.attrs["units"]["ship.p"] == "rad/s" and df.attrs["units"]["ship.energy"] == "J"


def test_printed_34_against_the_derived_monolithic():
    """solve_ivp of the printed (34) beside the derived one, from roll 0.1 rad, pitch 0.05 rad, 100 s: for the
    barge (I9 = 0) only the I17 typo acts (measured roll 2.0e-6 of the amplitude); with I9 = 0.05 sqrt(J K) the
    two I9 sign typos of (34a, b) move the roll 60 times more (measured 1.2e-4)."""
    c = cubic.unit_defaults()
    t = np.linspace(0.0, 100.0, 1001)
    jk = np.sqrt((c["Ixx"] + c["I1"]) * (c["Iyy"] + c["I3"]))

    def roll_difference(cc):
        y0 = (0.1, 0.05, 0.0, 0.0)
        a, b = cubic.reference(cc, t, y0), cubic.reference(cc, t, y0, printed=True)
        return np.max(np.abs(a["roll"] - b["roll"])) / np.max(np.abs(a["roll"]))

    barge, with_i9 = roll_difference(c), roll_difference({**c, "I9": 0.05 * jk})
    assert 1e-7 < barge < 1e-5 and with_i9 > 20 * barge, (barge, with_i9)


def test_34_with_the_second_order_coefficients_shows_the_2_to_1_exchange_of_30(built_fmus):
    """ship-cubic with scenario ship's coefficients (third-order ones 0) beside scenario ship ((30)), 400 s from
    pitch 0.1 rad, roll 0.01 rad: the same exchange; the peaks differ by the degree-4 terms (phi' vs p and the
    exact kinematics): measured 0.15456 rad at 148.7 s against 0.15226 rad at 148.55 s (1.5 %)."""
    from cosim.systems.ship import modulation as sm

    par = {**cubic.second_order_parameters(), "ship.roll0": 0.01, "ship.pitch0": 0.1, "ship.max_substep": 0.01}
    a = cosim.simulate("ship-cubic", stop_time=400.0, step=0.05, parameters=par, progress=False)
    b = cosim.simulate("ship", stop_time=400.0, progress=False)
    w1 = sm.taylor_from_energy().omega1
    pa = sm.peak(a.index.values, sm.envelope(a.index.values, a["ship.roll"].values, a["ship.roll_rate"].values, w1))
    pb = sm.peak(b.index.values, sm.envelope(b.index.values, b["ship.roll"].values, b["ship.roll_rate"].values, w1))
    assert pa[0] == pytest.approx(pb[0], rel=0.03) and pa[1] == pytest.approx(pb[1], rel=0.01), (pa, pb)
    assert pa[0] > 10 * 0.01                                   # energy passed from pitch to roll
