"""Tractor-semitrailer co-simulation: road delays, axle subsystem, full vehicle against the monolithic
reference (cosim.systems.tractor_semitrailer.reference). Real FMUs through the real master; SI units."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.analysis.linearize import identify
from cosim.describe.scenario import from_dict, load
from cosim.errors import UserError
from cosim.run.execution import Execution
from cosim.systems.tractor_semitrailer import reference as ref

HERE = Path(__file__).resolve().parent


def _axle_system(stop: float = 2.0) -> object:
    """Road -> front tyre -> front axle -> front suspension -> ground (body held at rest)."""
    d = {
        "name": "front-axle", "experiment": {"stop_time": stop, "step": 1e-3},
        "components": {
            "road": {"fmu": "TsRoad.fmu", "parameters": {"kind": "sine", "amplitude": 0.01, "wavelength": 10.0}},
            "tire": {"fmu": "TsFrontTire.fmu"}, "axle": {"fmu": "TsFrontAxle.fmu"},
            "susp": {"fmu": "TsFrontSuspension.fmu"}, "ground": {"fmu": "TsGround.fmu"},
        },
        "ports": [{"connect": ["road.front", "tire.bottom"]}, {"connect": ["tire.top", "axle.bottom"]},
                  {"connect": ["axle.top", "susp.bottom"]}, {"connect": ["susp.top", "ground.point"]}],
        "outputs": ["axle.z", "axle.v", "tire.force"],
    }
    return from_dict(d, HERE / "front-axle.toml")


def _road_only(parameters: dict, stop: float, step: float):
    """The road unit alone with ``parameters``: heights and rates at the three axles."""
    d = {"name": "road", "experiment": {"stop_time": stop, "step": step},
         "components": {"road": {"fmu": "TsRoad.fmu", "parameters": parameters}},
         "outputs": [f"road.{a}_{q}" for a in ("front", "rear", "trailer") for q in ("z", "v")]}
    ex = Execution(from_dict(d, HERE / "road.toml"))
    with ex:
        ex.initialize()
        ex.run()
        return ex.result()


def test_road_axles_see_identical_profiles(built_fmus) -> None:
    # V = 20 m/s, step 1e-3 s: tau1 = 4.5 / 20 = 0.225 s, tau2 = 12.2 / 20 = 0.61 s are whole steps
    for kind, par in (("iso8608", {"road_class": "C", "seed": 3.0, "n_waves": 200.0}),
                      ("parabola", {"period": 6.096, "amplitude": 0.01})):
        df = _road_only({"kind": kind, "speed": 20.0, **par}, stop=1.5, step=1e-3)
        for axle, lag in (("rear", 225), ("trailer", 610)):
            for q in ("z", "v"):
                front = df[f"road.front_{q}"].to_numpy()[:-lag]
                later = df[f"road.{axle}_{q}"].to_numpy()[lag:]
                scale = np.max(np.abs(front))
                assert scale > 0
                assert np.max(np.abs(later - front)) <= 1e-12 * scale  # exact delay, no interpolation


def test_axle_subsystem_matches_ode(built_fmus) -> None:
    ex = Execution(_axle_system())
    with ex:
        ex.initialize()
        ex.run()
        df = ex.result()
    M, K1, C1, K2, C2, k, V = 550.0, 1.75e6, 5e3, 4e5, 1e4, 2 * np.pi / 10.0, 20.0

    def rhs(t, y):
        g, gd = 0.01 * np.sin(k * V * t), 0.01 * k * V * np.cos(k * V * t)
        return [y[1], (K1 * (g - y[0]) + C1 * (gd - y[1]) - K2 * y[0] - C2 * y[1]) / M]

    t = df.index.to_numpy()
    z = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-14, method="DOP853").y[0]
    assert np.max(np.abs(df["axle.z"].to_numpy() - z)) <= 5e-5 * np.max(np.abs(z))  # measured 1.4e-5


def test_axle_subsystem_eigenvalue(built_fmus) -> None:
    m = identify(_axle_system(0.3), parameters={"road.amplitude": 0.0})
    exact = np.roots([550.0, 1.5e4, 2.15e6])
    exact = exact[exact.imag > 0][0]
    assert abs(m.eigenvalues[0] - exact) / abs(exact) <= 1e-4  # measured 3e-5


def _roads():
    return ref.roads_module()


def _run(stop: float, step: float | None = None, **parameters) -> object:
    ex = Execution(load("tractor-semitrailer"), stop_time=stop, step=step, parameters=parameters)
    with ex:
        ex.initialize()
        ex.run()
        return ex.result()


def _relative_errors(df, r) -> dict[str, float]:
    return {c: float(np.max(np.abs(df[c].to_numpy() - r[c].to_numpy())) / np.max(np.abs(r[c].to_numpy())))
            for c in ref.RESULT_NAMES}


FADE = 10.0  # m: the sine road fades in from flat over the first 10 m (0.5 s at 20 m/s), see road.fade_in


def _sine_drive(stop: float, step: float | None = None) -> dict[str, float]:
    """Sine road 0.01 m, 10 m, 20 m/s, both models start at rest in the static position on the flat start."""
    df = _run(stop, step, **{"road.fade_in": FADE})
    road = _roads().FadeIn(_roads().Sine(0.01, 10.0), FADE)
    r = ref.simulate_linear(ref.TractorParams.from_json(), road, 20.0, df.index.to_numpy(), x0=np.zeros(12))
    return _relative_errors(df, r)


def test_full_vehicle_sine_road_matches_linear_reference(built_fmus) -> None:
    """First 3 s of the acceptance drive at the default step 1e-3 s: every coordinate within 1e-4 of its
    amplitude (cubic extrapolation, measured 2.0e-8 .. 7.6e-8; 2e-3 s: up to 1.2e-6; 5e-3 s: up to 4.8e-5)."""
    err = _sine_drive(3.0)
    assert max(err.values()) <= 1e-4, err


@pytest.mark.long
def test_full_vehicle_sine_road_30s(built_fmus) -> None:
    """The acceptance drive: 30 s, default step 1e-3 s, all 12 coordinates within 1e-4."""
    err = _sine_drive(30.0)
    assert max(err.values()) <= 1e-4, err


def test_paper_parameter_names(built_fmus) -> None:
    """--set vehicle.speed, tractor.M1, front_axle.M3, vehicle.L, ... (scenario [aliases]) change the
    co-simulation like the corresponding TractorParams change the monolithic reference."""
    changes = {"M1": 3500.0, "M3": 600.0, "J2": 1.3e5, "K5": 3.0e6, "C2": 1.2e4, "L": 1.1, "P": 5.2, "T": 0.8}
    aliases = {"M1": "tractor.M1", "M3": "front_axle.M3", "J2": "trailer.J2", "K5": "trailer_tire.K5",
               "C2": "front_suspension.C2", "L": "vehicle.L", "P": "vehicle.P", "T": "vehicle.T"}
    par = {aliases[k]: v for k, v in changes.items()}
    df = _run(1.2, **par, **{"vehicle.speed": 25.0, "road.fade_in": FADE})
    used = df.attrs["parameters"]
    assert used["road.speed"] == 25.0 and used["tractor.m"] == 3500.0 and used["tractor.M3"] == 600.0
    assert used["road.L"] == used["tractor.L"] == 1.1 and used["trailer.P"] == 5.2
    p = ref.TractorParams.from_json().replace(**changes)
    road = _roads().FadeIn(_roads().Sine(0.01, 10.0), FADE)
    r = ref.simulate_linear(p, road, 25.0, df.index.to_numpy(), x0=np.zeros(12))
    err = _relative_errors(df, r)
    print(f"\npaper names: worst relative error {max(err.values()):.2e}")
    assert max(err.values()) <= 1e-4, err  # measured 4.8e-8 (cubic extrapolation)
    default = ref.simulate_linear(ref.TractorParams.from_json(), road, 25.0, df.index.to_numpy(), x0=np.zeros(12))
    assert min(_relative_errors(df, default).values()) >= 1e-3  # every coordinate sees them (measured >= 5.6e-2)


def test_unknown_paper_parameter_is_a_user_error(built_fmus) -> None:
    with pytest.raises(UserError, match="tractor.M1"):
        Execution(load("tractor-semitrailer"), stop_time=0.1, parameters={"tractor.M11": 1.0})


def test_large_bump_nonlinear_kinematics(built_fmus) -> None:
    """0.15 m raised-cosine bump, 3 m long, at 10 m/s: the co-simulation with kinematics = "nonlinear"
    agrees with the nonlinear monolithic reference (measured 6.8e-7 .. 1.8e-5), which differs from the linear
    reference by 1.5e-3 (trailer axle) .. 0.17 (fore-aft) of the amplitudes."""
    par = {"road.kind": "bump", "road.amplitude": 0.15, "road.bump_start": 2.0, "road.bump_length": 3.0,
           "vehicle.speed": 10.0, "tractor.kinematics": "nonlinear", "trailer.kinematics": "nonlinear"}
    df = _run(2.5, **par)
    p, road, t = ref.TractorParams.from_json(), _roads().Bump(0.15, 3.0, 2.0), df.index.to_numpy()
    nonlinear = ref.simulate_nonlinear(p, road, 10.0, t, x0=np.zeros(12))
    linear = ref.simulate_linear(p, road, 10.0, t, x0=np.zeros(12))
    err = _relative_errors(df, nonlinear)
    print(f"\nbump vs nonlinear reference: {min(err.values()):.2e} .. {max(err.values()):.2e}")
    assert max(err.values()) <= 1e-4, err
    diff = _relative_errors(linear, nonlinear)
    assert min(diff.values()) >= 1e-3, diff
    assert diff["tractor.x"] >= 0.1 and diff["tractor.pitch"] >= 1e-2
    assert all(diff[c] >= 50.0 * err[c] for c in ref.RESULT_NAMES)


def test_polynomial_and_table_roads(built_fmus, tmp_path) -> None:
    """TsRoad with kind polynomial and table gives the profile of cosim_units.roads at every axle (1e-12)."""
    csv = tmp_path / "road.csv"
    xs = np.linspace(0.0, 80.0, 41)
    csv.write_text("distance,height\n" + "".join(f"{x},{0.02 * np.sin(x / 7.0) ** 3}\n" for x in xs))
    roads = _roads()
    cases = (({"kind": "polynomial", "coefficients": "0.0, 0.05, -0.02, 0.01", "length": 60.0},
              roads.Polynomial([0.0, 0.05, -0.02, 0.01], 60.0)),
             ({"kind": "table", "table_file": str(csv), "interpolation": "pchip", "s0": 20.0},
              roads.Table.from_csv(csv, interpolation="pchip")))
    for par, profile in cases:
        df = _road_only({"speed": 20.0, **par}, stop=1.0, step=1e-2)
        g, gd = ref.road_inputs(ref.TractorParams.from_json(), profile, 20.0, df.index.to_numpy(),
                                s0=par.get("s0", 0.0))
        for k, a in enumerate(("front", "rear", "trailer")):
            assert np.max(np.abs(df[f"road.{a}_z"].to_numpy() - g[:, k])) <= 1e-12 * np.max(np.abs(g)), (par, a)
            assert np.max(np.abs(df[f"road.{a}_v"].to_numpy() - gd[:, k])) <= 1e-12 * np.max(np.abs(gd)), (par, a)
        assert np.ptp(g) > 1e-3


def test_cosim_eigenvalues_match_monolithic(built_fmus) -> None:
    """Damped eigenvalues identified from 12 hinge-consistent free responses of the co-simulation (step
    1e-3 s) within 0.1 % of the monolithic ones (acceptance; measured 5.2e-7 .. 1.5e-5)."""
    from cosim.analysis import modal
    from cosim.systems.tractor_semitrailer.report import cosim_modes

    M, C, K, _ = ref.matrices(ref.TractorParams.from_json())
    exact = modal.damped_modes(M, C, K).eigenvalues
    cm = cosim_modes(step=1e-3)
    rel = [float(np.min(np.abs(cm.eigenvalues - b)) / abs(b)) for b in exact]
    print(f"\neigenvalues: {min(rel):.1e} .. {max(rel):.1e}")
    assert len(exact) == 6 and max(rel) <= 1e-3, rel


def test_fade_in_and_bump_profiles() -> None:
    """FadeIn: flat before s = 0, the wrapped road after ``length``, slope = dh/ds (central differences,
    1e-6 relative; the bump's curvature jumps at its ends); Bump: raised cosine of the given height, zero
    outside, slope = dh/ds."""
    roads = _roads()
    sine = roads.Sine(0.01, 10.0)
    fade = roads.FadeIn(sine, 10.0)
    s = np.linspace(-5.0, 30.0, 3501)
    assert np.all(fade.height(s[s <= 0.0]) == 0.0) and np.all(fade.slope(s[s <= 0.0]) == 0.0)
    after = s >= 10.0
    assert np.array_equal(fade.height(s[after]), sine.height(s[after]))
    assert np.allclose(fade.slope(s[after]), sine.slope(s[after]), rtol=0.0, atol=1e-15)
    bump = roads.Bump(0.15, 3.0, 2.0)
    assert bump.height(3.5) == pytest.approx(0.15, rel=1e-15) and bump.height(1.9) == 0.0 and bump.height(5.1) == 0.0
    for prof in (fade, bump):
        d = 1e-6
        num = (prof.height(s + d) - prof.height(s - d)) / (2 * d)
        assert np.max(np.abs(num - prof.slope(s))) <= 1e-6 * np.max(np.abs(prof.slope(s)))


def test_cli_run_with_paper_names(built_fmus, tmp_path, capsys) -> None:
    from cosim.cli import main

    out = tmp_path / "run.csv"
    code = main(["run", "tractor-semitrailer", "--stop-time", "0.05", "--set", "vehicle.speed=25",
                 "--set", "tractor.M1=3500", "--out", str(out)])
    assert code == 0 and out.stat().st_size > 0
    assert main(["run", "tractor-semitrailer", "--stop-time", "0.05", "--set", "tractor.M11=3500"]) == 2
    assert "did you mean tractor.M1" in capsys.readouterr().err


def test_cosim_undamped_modes_match_monolithic(built_fmus) -> None:
    """Undamped natural frequencies and mode shapes of the co-simulation (dampers C1..C6 = 0 through their
    paper names, 12 free responses, step 1e-3 s) against modal.undamped_modes of the monolithic M, K:
    frequencies within 0.1 % (acceptance; measured 5e-10 .. 5.6e-6), mass-weighted MAC >= 0.999 (measured
    > 1 - 1e-9); the numerical damping of the co-simulation stays below 1e-2 1/s (measured 1.5e-8 .. 5.7e-5)."""
    from cosim.analysis import modal
    from cosim.systems.tractor_semitrailer.report import cosim_undamped_modes, mac

    M, _, K, _ = ref.matrices(ref.TractorParams.from_json())
    exact = modal.undamped_modes(M, K)
    cu = cosim_undamped_modes(step=1e-3)
    assert cu.omega.size == 6
    rel = np.abs(cu.omega - exact.omega) / exact.omega
    print(f"\nundamped: {rel.min():.1e} .. {rel.max():.1e}, MAC min {mac(M, exact.shapes, cu.shapes).min():.12f}, "
          f"decay {np.min(np.abs(cu.decay)):.1e} .. {np.max(np.abs(cu.decay)):.1e}")
    assert rel.max() <= 1e-3, rel
    macs = mac(M, exact.shapes, cu.shapes)
    assert macs.min() >= 0.999, macs
    assert np.max(np.abs(cu.decay)) <= 1e-2, cu.decay


def test_cli_bode_steady_state_checks(built_fmus, capsys) -> None:
    """``cosim bode tractor-semitrailer --speed 20 --checks 2``: steady-state co-simulation on a sine road at
    omega = 27.5, 55.0 rad/s (a third and two thirds of 0 .. 10 + highest damped frequency); complex
    amplitudes of all 9 coordinates within 1e-3 relative of the monolithic magnification (acceptance;
    measured 3.9e-8 .. 7.2e-6)."""
    import re

    from cosim.cli import main

    assert main(["bode", "tractor-semitrailer", "--speed", "20", "--checks", "2"]) == 0
    text = capsys.readouterr().out
    omegas = [float(w) for w in re.findall(r"V=20 m/s omega=([0-9.]+) rad/s:", text)]
    assert len(omegas) == 2 and 20.0 < omegas[0] < omegas[1] < 70.0, omegas
    rows = re.findall(r"^\s+(\S+)\s+([0-9.e+-]+)\s+([0-9.e+-]+)\s+([0-9.e+-]+)$",
                      text.split("steady-state co-simulation checks")[1].split("periodic road")[0], re.M)
    assert len(rows) == 18, rows
    rel = [float(r[3]) for r in rows]
    print(f"\nbode checks: {min(rel):.1e} .. {max(rel):.1e}")
    assert max(rel) <= 1e-3, rows
    worst = float(re.search(r"largest relative difference of the complex amplitudes ([0-9.e+-]+)", text).group(1))
    assert worst == pytest.approx(max(rel), rel=0.05)
