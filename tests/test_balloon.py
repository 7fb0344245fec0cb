"""Balloon system (issue 10): chapter II force terms against hand calculations of the report's formulas,
the US 1976 atmosphere against the data file, the co-simulated modes against the monolithic linear model
(Lagrangian), the held case (triple pendulum from a fixed point), the gust runs with the report's first and
second approximations, and the two runtimes.

Tolerances are stated per test. Hand calculations use math only (not cosim_units.balloon).
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from cosim_units import balloon as bl
from cosim_units import primitives
from cosim_units.form import Values
from cosim_units.mathns import m as MATH

import cosim
from cosim.systems.balloon import chain_start, identify, modes, report_matrices
from cosim.systems.balloon.reference import BalloonParams, bounce_frequency, tilt_estimates

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data" / "balloon.json"  # ../shared beside the checkout


def unit_class(module: str, name: str):
    path = ROOT / "models" / "balloon" / f"{module}.py"
    spec = importlib.util.spec_from_file_location(f"_test_{module}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return getattr(mod, name)


def evaluate(cls, values: dict | None = None, time: float = 0.0) -> dict:
    """The unit's outputs (Python runtime arithmetic) at the default parameters with ``values`` set."""
    spec = cls.spec()
    vals = Values()
    d = vals.__dict__
    for v in spec.reals:
        if v.kind in ("parameter", "input"):
            d[v.name] = v.start
    for v in spec.strings:
        d[v.name] = v.start
    for s in spec.states:
        d[s.name] = d[s.start] if isinstance(s.start, str) else s.start
    d.update(values or {})
    for t in spec.tables:
        d[t.name] = primitives.BUILDERS[t.builder](*[d[a] for a in t.args])
    for k in [k for k in d if "." in k]:
        d[k.replace(".", "_")] = d[k]
    d["time"] = time
    return cls.blank().outputs(vals, MATH)


# ----------------------------------------------------------------------------- atmosphere (US 1976)
@pytest.mark.parametrize("z, t_ref, p_ref, rho_ref", [(36000.0, 239.28, 498.5, 7.258e-3),
                                                        (40880.0, 252.79, 255.06, 3.515e-3)])
def test_us1976_against_data_file(z, t_ref, p_ref, rho_ref):
    """Layer formulas of US 1976 vs ../shared/data/balloon.json: T within 0.01 K, p and rho within 1e-3
    relative (the file's 40.88 km values are 4.8e-4 below the standard's formula; 36 km agrees to 4e-5)."""
    t, p, rho, mu = bl.us1976(z, bl.Constants(), MATH)
    assert abs(t - t_ref) < 0.01
    assert abs(p / p_ref - 1.0) < 1e-3
    assert abs(rho / rho_ref - 1.0) < 1e-3
    assert mu == pytest.approx(1.458e-6 * t ** 1.5 / (t + 110.4), rel=1e-14)  # Sutherland (data file)


def test_us1976_layer_bases():
    """The standard's tabulated base pressures are reproduced by its own formulas within 2e-6."""
    c = bl.Constants()
    r0 = 6356766.0
    for hb, tb, _lb, pb in bl.US1976_LAYERS[1:]:
        z = r0 * hb / (r0 - hb)  # geometric altitude of the geopotential base
        t, p, _rho, _mu = bl.us1976(z, c, MATH)
        assert abs(t - tb) < 1e-6
        assert abs(p / pb - 1.0) < 2e-6


def test_float_volume_full_at_ceiling():
    """At 40.88 km the float volume is the full balloon's (data file) within 1e-3; at 36 km partly filled."""
    full = bl.data("balloon_volume_full_m3")
    assert abs(bl.default_float(40880.0)["volume"] / full - 1.0) < 1e-3
    assert bl.default_float(36000.0)["volume"] / full == pytest.approx(0.484, abs=1e-3)


# ----------------------------------------------------------------------------- chapter II terms
AERO = unit_class("bl_aero", "BalloonAero")
FS = bl.default_float()


def aero_inputs(**over):
    base = {"float_altitude": 36000.0, "volume": FS["volume"], "radius": FS["radius"],
            "helium_mass": FS["helium_mass"], "z": 36000.0}
    base.update(over)
    return base


def test_static_lift_2_13_and_spring_a_5():
    """(2-13) at z = 50 m and (A-5), hand-computed from the float values; rel 1e-12. K0 is the slope of the
    lift (central difference, rel 1e-6); the lift at float equals the solid weight (rel 1e-12)."""
    t0, p0, rho_oa, _ = bl.us1976(36000.0, bl.Constants(), MATH)
    rho_oh = p0 * 0.0040026 / (8.31432 * t0)
    m_he, g, n = FS["helium_mass"], 9.80665, 1.667
    out = evaluate(AERO, aero_inputs(z=36050.0))
    hand = m_he * g * (rho_oa / rho_oh * math.exp(-rho_oa * g * 50.0 / p0 * (1.0 - 1.0 / n)) - 1.0)
    assert out["lift"] == pytest.approx(hand, rel=1e-12)
    k0 = m_he * g ** 2 * rho_oa ** 2 / (rho_oh * p0) * (1.0 - 1.0 / n)
    assert out["K0"] == pytest.approx(k0, rel=1e-12)
    up, dn = (evaluate(AERO, aero_inputs(z=36000.0 + s))["lift"] for s in (0.01, -0.01))
    assert -(up - dn) / 0.02 == pytest.approx(k0, rel=1e-6)
    assert evaluate(AERO, aero_inputs())["lift"] == pytest.approx(bl.solid_mass() * g, rel=1e-12)


def test_buoyancy_added_mass_drag_2_15_to_2_18():
    """(2-15), the wind part of (2-16), the added mass of (2-16)+(2-17), (2-18) with C_D(Re); rel 1e-12."""
    vb, vw, aw = (1.0, -0.5, 0.2), (0.3, 0.1, 0.0), (0.01, -0.02, 0.005)
    ins = aero_inputs(z=36020.0, **{f"v{a}": vb[i] for i, a in enumerate("xyz")},
                      **{f"wind_v{a}": vw[i] for i, a in enumerate("xyz")},
                      **{f"wind_a{a}": aw[i] for i, a in enumerate("xyz")})
    out = evaluate(AERO, ins)
    t, p, rho_a, mu_a = bl.us1976(36020.0, bl.Constants(), MATH)
    vol, r0 = FS["volume"], FS["radius"]
    u = [vb[i] - vw[i] for i in range(3)]
    speed = math.sqrt(sum(x * x for x in u))
    re = rho_a * speed * 2 * r0 / mu_a
    cd = max(24.0 / re * (1 + 0.15 * re ** 0.687), 0.47)
    assert out["Re"] == pytest.approx(re, rel=1e-12)
    assert out["Cd"] == pytest.approx(cd, rel=1e-12)
    for i, a in enumerate("xyz"):
        assert out[f"buoyancy_{a}"] == pytest.approx(vol * rho_a * aw[i], rel=1e-12)  # (2-15)
        assert out[f"wind_inertia_{a}"] == pytest.approx(0.5 * rho_a * vol * aw[i], rel=1e-12)  # (2-16)
        drag = -cd / 2 * rho_a * math.pi * r0 ** 2 * speed * u[i]  # (2-18)
        assert out[f"drag_{a}"] == pytest.approx(drag, rel=1e-12)
        total = (out["lift"] if a == "z" else 0.0) + vol * rho_a * aw[i] + 0.5 * rho_a * vol * aw[i] + drag
        assert out[f"f{a}"] == pytest.approx(total, rel=1e-12)
    assert out["added_mass"] == pytest.approx(0.5 * rho_a * vol + FS["helium_mass"], rel=1e-12)  # (2-16)+(2-17)
    # the same terms written as the report writes them, with a balloon acceleration ab:
    ab = 0.03
    f216 = -0.5 * rho_a * vol * (ab - aw[0])
    f217 = -FS["helium_mass"] * ab
    assert out["wind_inertia_x"] - out["added_mass"] * ab == pytest.approx(f216 + f217, rel=1e-12)
    # first approximation: static lift only (added mass kept)
    first = evaluate(AERO, {**ins, "reactions": 0.0})
    assert first["fx"] == 0.0 and first["fz"] == first["lift"] and first["torque_r"] == 0.0
    assert first["added_mass"] == out["added_mass"]


def test_drag_coefficient_regimes():
    """Stokes limit: F -> 6 pi mu r0 u at Re -> 0 (rel 1e-4 at u = 1e-9 m/s); C_D = 0.47 at high Re."""
    _t, _p, rho_a, mu_a = bl.us1976(36000.0, bl.Constants(), MATH)
    r0 = FS["radius"]
    slow = evaluate(AERO, aero_inputs(vx=1e-9))
    assert slow["drag_x"] == pytest.approx(-6 * math.pi * mu_a * r0 * 1e-9, rel=1e-4)
    fast = evaluate(AERO, aero_inputs(vx=2.0))
    assert fast["Cd"] == 0.47 and fast["Re"] > 1e4
    assert evaluate(AERO, aero_inputs())["drag_x"] == 0.0  # Re = 0 is regular


def test_spin_torques_high_re_2_19_2_23():
    """omega = 0.01 rad/s (Re ~ 1e4 > 1000): (2-19) with K1 = 16 pi / 13.5 and (2-23) with K2 = 2 pi,
    air + helium (Appendix G); rel 1e-12."""
    w = 0.01
    out = evaluate(AERO, aero_inputs(r=w))
    t, p, rho_a, mu_a = bl.us1976(36000.0, bl.Constants(), MATH)
    rho_h = p * 0.0040026 / (8.31432 * t)
    mu_h = 1.865e-5 * (t / 273.15) ** 0.7
    r0 = FS["radius"]
    assert out["Re_rot"] == pytest.approx(w * r0 ** 2 * rho_a / mu_a, rel=1e-12) and out["regime"] == 1.0
    k1 = 16 * math.pi / 3 / 4.5
    n_v = -k1 * (math.sqrt(rho_a * mu_a) + math.sqrt(rho_h * mu_h)) * w ** 0.5 * r0 ** 4 * w
    assert out["torque_viscous"] == pytest.approx(n_v, rel=1e-12)
    assert out["torque_r"] == pytest.approx(out["torque_viscous"], rel=1e-15)
    assert out["torque_p"] == 0.0 and out["torque_q"] == 0.0
    c_i = 6.283185307179586 * (math.sqrt(rho_a * mu_a) + math.sqrt(rho_h * mu_h)) * w ** -0.5 * r0 ** 4
    assert out["added_inertia"] == pytest.approx(c_i, rel=1e-12)
    neg = evaluate(AERO, aero_inputs(r=-w))
    assert neg["torque_r"] == pytest.approx(-n_v, rel=1e-12) and neg["added_inertia"] == pytest.approx(c_i, rel=1e-12)
    # isotropic (3-16)-(3-19): the same |omega| about a tilted axis gives the same torque along it
    tilt = evaluate(AERO, aero_inputs(p=0.6 * w, q=0.0, r=0.8 * w))
    assert tilt["torque_p"] == pytest.approx(0.6 * n_v, rel=1e-12) and tilt["torque_r"] == pytest.approx(0.8 * n_v,
                                                                                                         rel=1e-12)
    assert tilt["added_inertia"] == pytest.approx(c_i, rel=1e-12)


def test_spin_torques_low_re_2_21_2_22_2_24_2_25():
    """omega = 1e-4 rad/s (Re ~ 140 < 1000): (2-21)+(2-22) and (2-24)+(2-25) with beta = (Omega/2 nu)^1/2,
    Omega = 0.1 rad/s; rel 1e-12."""
    w, big = 1e-4, 0.1
    out = evaluate(AERO, aero_inputs(q=w))
    assert out["regime"] == 0.0
    assert out["torque_q"] == pytest.approx(out["torque_viscous"], rel=1e-15)
    t, p, rho_a, mu_a = bl.us1976(36000.0, bl.Constants(), MATH)
    rho_h = p * 0.0040026 / (8.31432 * t)
    mu_h = 1.865e-5 * (t / 273.15) ** 0.7
    r0 = FS["radius"]
    ba = math.sqrt(big / (2 * mu_a / rho_a)) * r0
    bh = math.sqrt(big / (2 * mu_h / rho_h)) * r0
    n221 = -8 / 3 * math.pi * mu_h * r0 ** 3 * bh * w
    n222 = -8 / 3 * math.pi * mu_a * r0 ** 3 * (3 + 6 * ba + 6 * ba ** 2 + 2 * ba ** 3) / (1 + 2 * ba + 2 * ba ** 2) * w
    assert out["torque_viscous"] == pytest.approx(n221 + n222, rel=1e-12)
    c224 = 4 / 3 * math.pi * rho_h * r0 ** 5 / bh
    c225 = 8 / 3 * math.pi * rho_a * r0 ** 5 * (1 + ba) / (1 + 2 * ba + 2 * ba ** 2)
    assert out["added_inertia"] == pytest.approx(c224 + c225, rel=1e-12)


def test_wind_profiles(tmp_path):
    """Gust: 1 - cos shape (peak at mid-gust, exact derivative); table: linear interpolation of a CSV."""
    wind = unit_class("bl_wind", "BalloonWind")
    mid = evaluate(wind, {"kind": "gust", "gust_x": 2.0, "gust_start": 10.0, "gust_duration": 20.0}, time=20.0)
    assert mid["vx"] == pytest.approx(2.0, rel=1e-15) and abs(mid["ax"]) < 1e-15
    q = evaluate(wind, {"kind": "gust", "gust_x": 2.0}, time=15.0)
    assert q["vx"] == pytest.approx(1.0, rel=1e-14) and q["ax"] == pytest.approx(2.0 * math.pi / 20.0, rel=1e-14)
    csv = tmp_path / "wind.csv"
    csv.write_text("t,v\n0,0\n10,2\n20,2\n")
    df = cosim.simulate("balloon", stop_time=6.0, step=0.01, progress=False, runtime="native",
                        parameters={"wind.kind": "table", "wind.table_file": str(csv), "aero.reactions": 1.0})
    assert df["wind.vx"].loc[5.0] == pytest.approx(1.0, rel=1e-12) and df["wind.ax"].loc[5.0] == pytest.approx(0.2)


# ----------------------------------------------------------------------------- bodies and modes
@pytest.mark.parametrize("module, name", [("bl_load_bar", "BalloonLoadBar"), ("bl_package", "BalloonPackage")])
def test_interface_inverse_mass_matches_finite_differences(module, name):
    """W.P.Q of the hanging body = d(acc of P)/d(force at Q) at a tilted, rotating state, for every pair of
    points (hinges and spin locks; the load bar with the balloon's inertia, the package with the shared bobs
    at both ends); abs 1e-12 (1/kg, 1/(kg m), 1/(kg m2))."""
    body = unit_class(module, name)
    base = {"pitch0": 0.3, "roll0": -0.2, "yaw0": 0.5, "p0": 0.1, "q0": -0.2, "r0": 0.3}
    out = evaluate(body, base)
    points = [(p, "xyz", "") for p in ("top", "bottom")] + [(p, "z", "") for p in body.spin_points]
    for p, pa, _ in points:
        for q, qa, _ in points:
            for b in qa:
                pert = evaluate(body, {**base, f"{q}.f{b}": 1.0})
                for a in pa:
                    fd = pert[f"{p}.a{a}"] - out[f"{p}.a{a}"]
                    assert abs(out[f"W.{p}.{q}.{a}{b}"] - fd) < 1e-12, (p, q, a, b)


def test_monolithic_bounce_closed_form():
    """The Lagrangian's bounce equals sqrt(K0 / (m0 + m_a + sum m_i)) (report a11^3); rel 1e-12."""
    got = [mm for mm in modes() if mm["label"] == "bounce"][0]
    assert 2 * math.pi * got["frequency_hz"] == pytest.approx(bounce_frequency(), rel=1e-12)
    p = BalloonParams.default()
    assert p.derived["K0"] == pytest.approx(2.509, rel=1e-3)


@pytest.mark.parametrize("altitude", [36000.0, 40880.0])
@pytest.mark.parametrize("second", [False, True])
@pytest.mark.parametrize("held", [False, True])
def test_report_matrices_agree_with_the_lagrangian(altitude, second, held):
    """The report's own matrices (4-1)-(4-9), Appendices H-M (report_matrices.py), and the Lagrangian
    (reference.py, sympy) give the same modes within 1e-9 (frequencies and time constants), free and held,
    both approximations, both altitudes; with a buoyancy offset too (w d of (3-12) in C1, C2)."""
    for over in ({}, {"buoyancy_offset": -20.0}):
        p = BalloonParams.default(altitude=altitude, **over)
        a, b = report_matrices.modes(held=held, second=second, p=p), modes(held=held, second=second, p=p)
        assert [m["label"] for m in a] == [m["label"] for m in b]
        for x, y in zip(a, b):
            assert x["frequency_hz"] == pytest.approx(y["frequency_hz"], rel=1e-9, abs=1e-15)
            if "time_constant_s" in y:
                assert x["time_constant_s"] == pytest.approx(y["time_constant_s"], rel=1e-9)


def test_report_printed_entries():
    """The entries of Appendices I, J and L that the transcription prints legibly equal the assembled
    matrices' (rel 1e-12): beta11^1, beta21^1, beta44^1, beta11^3, beta22^3, a11^3, a12^1, a22^1, gamma11^3,
    delta11^3, delta22^3."""
    checks = report_matrices.printed_checks()
    assert len(checks) == 11
    for name, printed, got in checks:
        assert printed == pytest.approx(got, rel=1e-12), name


def test_balloon_inertia_doubles_the_second_period():
    """Issue 19: with the balloon tied to cable 1 (I01 = 2.79e6 kg m2 at 36 km, against r1^2 sum m = 7.89e6) the
    second pendulation period is 6.136 s; without I01 (the old point balloon) 2.985 s (rel 1e-3)."""
    p = BalloonParams.default()
    r1 = p.cables[0]
    assert p.derived["shell_inertia"] == pytest.approx(2.79e6, rel=2e-3)
    assert r1 * r1 * sum(p.masses) == pytest.approx(7.89e6, rel=2e-3)
    free = [mm["period_s"] for mm in modes(p=p) if mm["label"].startswith("pendulation x-z ")]
    point = [mm["period_s"] for mm in modes(p=BalloonParams.default(shell_factor=0.0))
             if mm["label"].startswith("pendulation x-z ")]
    assert free == pytest.approx([17.7466, 6.1360, 2.1237], rel=1e-4)
    assert point[1] == pytest.approx(2.985, rel=1e-3)


def test_tilt_inertias_neglected_by_default_estimates_kept():
    """(3-6): the hanging bodies' tilt inertias are 0 by default in the units and in both references; the
    estimates (300, 40, 1300 kg m2) stay available as parameters: their ratios to m r^2 are 6e-4, 1.8e-4,
    2.9e-3, and they lengthen the second period by 0.07 % and the third by 1.2 % (measured, rel 0.1)."""
    from cosim.systems.balloon import params

    p = params()
    assert p.tilt == (0.0, 0.0, 0.0)
    est = tilt_estimates()
    ratios = [i / (m * r * r) for i, m, r in zip(est, p.masses, p.cables)]
    assert ratios == pytest.approx([6.0e-4, 1.78e-4, 2.95e-3], rel=0.03)
    base = [mm["period_s"] for mm in modes(p=p) if mm["label"].startswith("pendulation x-z ")]
    withi = [mm["period_s"] for mm in modes(p=BalloonParams.default(tilt=est))
             if mm["label"].startswith("pendulation x-z ")]
    shifts = [b / a - 1.0 for a, b in zip(base, withi)]
    assert shifts[1] == pytest.approx(7.0e-4, rel=0.1) and shifts[2] == pytest.approx(1.23e-2, rel=0.1)


def _compare(got, ref, tol):
    assert len(got) == len(ref) == 3
    for a, b in zip(got, ref):
        assert abs(a["frequency_hz"] / b["frequency_hz"] - 1.0) < tol, (a, b)
        assert abs(a["damping_ratio"]) < 1e-4


@pytest.mark.parametrize("held, settings", [(False, {}), (True, {}),
                                            pytest.param(False, {"balloon.altitude": 40880.0}, marks=pytest.mark.long),
                                            pytest.param(False, {"load_bar.buoyancy_offset": -20.0},
                                                         marks=pytest.mark.long)])
def test_cosim_pendulation_modes_match_both_monolithic(held, settings):
    """Free swing (1e-3 rad) of the co-simulated chain, 60 s at 0.01 s, fitted: the three x-z pendulation
    periods agree with the Lagrangian's and with the report matrices' within 0.5 % (the acceptance; measured
    <= 1e-4), at 36 km, at 40.88 km and with a buoyancy torque (3-12) (those two long); held: the balloon centre stays
    exactly at the float point and the chain swings as a triple pendulum from it."""
    from cosim.systems.balloon import linear_modes

    par = {**settings, "balloon.held": 1.0 if held else 0.0}
    got, df = identify.pendulation(held=held, parameters=settings)
    mono = [mm for mm in linear_modes(par) if mm["label"].startswith("pendulation x-z") and mm["frequency_hz"] > 0]
    _compare(got, mono, 0.005)
    for a, b in zip(got, mono):
        assert abs(a["period_s"] / b["report_period_s"] - 1.0) < 0.005
    assert df[[c for c in df.columns if c.endswith(".gap")]].abs().max().max() < 1e-9
    if held:
        assert (df[["balloon.x", "balloon.y"]].abs().max() == 0.0).all() and (df["balloon.z"] == 36000.0).all()
    else:
        assert df["balloon.x"].abs().max() > 1e-3  # the free balloon moves with the chain


@pytest.mark.parametrize("altitude", [36000.0, pytest.param(40880.0, marks=pytest.mark.long)])
def test_cosim_bounce_mode_matches_monolithic(altitude):
    """1 m vertical release, 200 s at 0.02 s: the bounce frequency agrees within 0.5 % (measured 3.3e-6), at
    36 km and at 40.88 km."""
    got, _df = identify.bounce(parameters={"balloon.altitude": altitude})
    ref = [mm for mm in modes(altitude=altitude) if mm["label"] == "bounce"][0]
    assert abs(got["frequency_hz"] / ref["frequency_hz"] - 1.0) < 0.005
    assert abs(got["damping_ratio"]) < 1e-3


def test_cosim_spin_decay_matches_monolithic():
    """Second approximation (aero reactions on), spins locked (the report's phi1 = phi2 = phi3): a free
    spin-down from 1e-5 rad/s (low rotation Reynolds number, the linear model's regime) decays with the
    monolithic spin mode's time constant within 1 % (measured 419.206 s against 419.211 s, 1.2e-5); the
    three spins stay equal (lock gaps <= 1e-12 rad)."""
    got, df = identify.spin_decay()
    ref = [mm for mm in modes(second=True) if mm["label"] == "spin: spin decay (aerodynamic torques)"][0]
    assert ref["time_constant_s"] == pytest.approx(419.21, rel=1e-4)
    assert got["time_constant_s"] == pytest.approx(ref["time_constant_s"], rel=0.01)
    assert got["frequency_hz"] == 0.0 and got["damping_ratio"] == 1.0
    assert df[["hinge.spin_upper.gap", "hinge.spin_lower.gap"]].abs().max().max() < 1e-12


def test_spin_lock_option():
    """The spin lock as an option: unlocked (package.spin_lock=0, gondola.spin_lock=0) the balloon and load bar
    spin alone (time constant (I03 + I13 + c) / C5), locked all four inertias; the Lagrangian's modes for
    "all", "12", "none" differ only in the spin block (rel 1e-12 elsewhere)."""
    from cosim.systems.balloon import spin_lock

    p = BalloonParams.default()
    out = {lock: modes(second=True, p=p, spin_lock=lock) for lock in ("all", "12", "none")}
    tau = {k: [mm["time_constant_s"] for mm in v if mm["label"] == "spin: spin decay (aerodynamic torques)"][0]
           for k, v in out.items()}
    d = p.derived
    c5, c6 = d["spin_damping"], d["spin_added_inertia"]
    assert tau["none"] == pytest.approx((d["shell_inertia"] + c6 + p.spin[0]) / c5, rel=1e-9)
    assert tau["all"] == pytest.approx((d["shell_inertia"] + c6 + sum(p.spin)) / c5, rel=1e-9)
    assert tau["none"] < tau["12"] < tau["all"]
    rest = {k: [mm["frequency_hz"] for mm in v if not mm["label"].startswith("spin")] for k, v in out.items()}
    assert rest["none"] == pytest.approx(rest["all"], rel=1e-12) == rest["12"]
    assert spin_lock({"package.spin_lock": 1.0, "gondola.spin_lock": 1.0}) == "all"
    assert spin_lock({"package.spin_lock": 1.0, "gondola.spin_lock": 0.0}) == "12"
    assert spin_lock({"package.spin_lock": 0.0, "gondola.spin_lock": 0.0}) == "none"


def test_euler_sets_section_2_3():
    """The report's set (2-8, 2-9) against ZYX: a round trip to 1e-15; A = (Rx Ry)^T is the printed (2-9); a
    steady tilt psi = 0.01 rad of a spinning body keeps theta = 0, psi = 0.01 in the report's set, while the
    ZYX roll and pitch trade places with the spin (each reaching 0.01 rad)."""
    from cosim.systems.balloon.euler_sets import report_angles, report_matrix, zyx_matrix

    th, ps = 0.03, -0.02
    a = report_matrix(th, ps).T
    printed = [[math.cos(ps), math.sin(ps) * math.sin(th), -math.sin(ps) * math.cos(th)],
               [0.0, math.cos(th), math.sin(th)],
               [math.sin(ps), -math.sin(th) * math.cos(ps), math.cos(ps) * math.cos(th)]]
    assert np.abs(a - np.array(printed)).max() < 1e-15
    spins = np.linspace(0.0, 2 * math.pi, 73)
    r = np.array([report_matrix(0.0, 0.01, f) for f in spins])
    roll, pitch, yaw = np.arctan2(r[:, 2, 1], r[:, 2, 2]), np.arcsin(-r[:, 2, 0]), np.arctan2(r[:, 1, 0], r[:, 0, 0])
    assert np.abs(zyx_matrix(roll, pitch, yaw) - r).max() < 1e-15
    theta, psi, phi = report_angles(roll, pitch, yaw)
    assert np.abs(theta).max() < 1e-15 and np.abs(psi - 0.01).max() < 1e-15 and np.abs(phi - spins).max() < 1e-12
    assert np.abs(roll).max() == pytest.approx(0.01, rel=1e-3) and np.abs(pitch).max() == pytest.approx(0.01, rel=1e-3)


def test_held_is_a_different_pendulum():
    """Holding the balloon (no balloon inertia) changes the first pendulation mode (17.75 s -> 20.04 s) and the
    second (6.14 s -> 3.00 s): the free balloon's motion and its inertia matter (monolithic, rel 1e-3)."""
    free = [mm["period_s"] for mm in modes() if mm["label"].startswith("pendulation x-z ")]
    held = [mm["period_s"] for mm in modes(held=True) if mm["label"].startswith("pendulation x-z ")]
    assert free[:2] == pytest.approx([17.747, 6.136], rel=1e-3)
    assert held[:2] == pytest.approx([20.04, 2.9956], rel=1e-3)


# ----------------------------------------------------------------------------- runs
GUST = {**chain_start(pitch=(0.0, 0.0, 0.0), roll=(0.0, 0.0, 0.002)), "load_bar.r0": 0.01, "package.r0": 0.01,
        "gondola.r0": 0.01, "wind.kind": "gust", "wind.gust_x": 1.0, "wind.gust_y": 0.5}


def test_runtimes_agree():
    """5 s of the gust case with all reactions, pythonfmu vs native: the same to 1e-12 (abs, rad and m)."""
    cols = ["gondola.roll", "gondola.pitch", "gondola.yaw", "gondola.p", "gondola.q", "gondola.r", "balloon.z",
            "load_bar.spin", "balloon.x", "load_bar.pitch", "package.roll"]
    a = cosim.simulate("balloon", stop_time=5.0, parameters=GUST, runtime="python", progress=False)
    b = cosim.simulate("balloon", stop_time=5.0, parameters=GUST, runtime="native", progress=False)
    assert np.abs(a[cols].to_numpy() - b[cols].to_numpy()).max() < 1e-12


def gust_runs(stop_time):
    out = {}
    for name, reactions in (("first", 0.0), ("second", 1.0)):
        out[name] = cosim.simulate("balloon", stop_time=stop_time, parameters={**GUST, "aero.reactions": reactions},
                                   runtime="native", progress=False)
    return out


def test_gust_first_and_second_approximation():
    """cosim's own gust example (the report has no gust case): the same gust with aero reactions off (first
    approximation) and on (second) both run at the scenario's step; the gust moves the balloon only in the
    second; the spin slows only in the second."""
    runs = gust_runs(40.0)
    first, second = runs["first"], runs["second"]
    for df in runs.values():
        assert np.isfinite(df[["gondola.roll", "gondola.p", "balloon.z"]].to_numpy()).all()
    assert first["load_bar.spin_rate"].iloc[-1] == pytest.approx(0.01, rel=1e-9)  # the balloon's spin (3-1)
    assert second["load_bar.spin_rate"].iloc[-1] < 0.01 * (1 - 1e-4)
    assert abs(second["balloon.x"].iloc[-1]) > 10 * abs(first["balloon.x"].iloc[-1]) + 1e-3


@pytest.mark.long
def test_gust_long_runs_both_runtimes(tmp_path):
    """120 s gust in both approximations in both runtimes (the figures of docs/models/balloon.md)."""
    for reactions in (0.0, 1.0):
        res = [cosim.simulate("balloon", parameters={**GUST, "aero.reactions": reactions}, runtime=rt,
                              progress=False)["gondola.roll"].to_numpy() for rt in ("python", "native")]
        assert np.abs(res[0] - res[1]).max() < 1e-12


def test_shared_data_values_copied():
    """The values taken from ../shared/data/balloon.json are those of the system's data file."""
    if not SHARED.exists():
        pytest.skip("shared data file not available")
    import json

    shared = json.loads(SHARED.read_text())
    for key in ("balloon_volume_full_m3", "mass_balloon_shell_kg", "mass_load_bar_kg", "mass_package_kg",
                "mass_gondola_kg", "cable_load_bar_to_package_m", "cable_package_to_gondola_m",
                "drag_coefficient_sphere", "helium_ratio_of_specific_heats"):
        assert bl.data(key) == shared[key]


@pytest.mark.long
@pytest.mark.parametrize("settings", [[], ["--set", "balloon.altitude=40880"]])
def test_cosim_modes_json_acceptance(settings):
    """Issue 19 acceptance: `cosim modes balloon --json` (and at 40880 m): the co-simulated column and both
    monolithic columns (Lagrangian, report matrices) agree within 0.5 % on the bounce and the three x-z
    pendulation periods (measured at 36 km: co-simulated <= 3.8e-5, report matrices 1e-15); ~60 s each."""
    import json
    import subprocess

    cli = str(Path(sys.executable).parent / "cosim")
    res = subprocess.run([cli, "modes", "balloon", "--json", *settings], capture_output=True, text=True, timeout=900)
    doc = json.loads(res.stdout)
    labels = ["bounce", "pendulation x-z 1", "pendulation x-z 2", "pendulation x-z 3"]
    for label in labels:
        mono = [m for m in doc["monolithic"] if m["label"] == label]
        co = [m for m in doc["cosim"] if m["label"] == label]
        assert len(mono) == len(co) == 1, label
        assert abs(co[0]["period_s"] / mono[0]["period_s"] - 1.0) < 0.005, (label, co, mono)
        assert abs(mono[0]["report_period_s"] / mono[0]["period_s"] - 1.0) < 1e-9, label
    second = [m for m in doc["monolithic"] if m["label"] == "pendulation x-z 2"][0]["period_s"]
    assert second == pytest.approx(6.136 if not settings else 6.393, rel=1e-3)  # ~twice the point balloon's 3.0 s


def test_body_without_tilt_inertia_refused(capsys):
    """The package with I1 = 0 (3-6) and no share of the load bar's bob at its top cannot be integrated: one
    line naming the settings to change, exit 2 (beside it: with its estimated I1 the same shares are fine)."""
    from cosim.cli import main

    assert main(["modes", "balloon", "--no-cosim", "--set", "load_bar.lower_share=1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "package.I1" in err[0] and "load_bar.lower_share below 1" in err[0], err
    assert main(["modes", "balloon", "--no-cosim", "--set", "load_bar.lower_share=1", "--set", "package.I1=40"]) == 0
