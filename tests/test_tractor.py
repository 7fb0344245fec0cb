"""Tractor-semitrailer co-simulation: road delays, axle subsystem, full vehicle against the monolithic
reference (cosim.reference.tractor_semitrailer). Real FMUs through the real master; SI units."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from cosim.analysis.linearize import identify
from cosim.execution import Execution
from cosim.reference import tractor_semitrailer as ref
from cosim.scenario import from_dict, load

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


def test_road_axles_see_identical_profiles(built_fmus) -> None:
    # V = 20 m/s, step 1e-3 s: tau1 = 4.5 / 20 = 0.225 s, tau2 = 12.2 / 20 = 0.61 s are whole steps
    for kind, par in (("iso8608", {"road_class": "C", "seed": 3.0, "n_waves": 200.0}),
                      ("parabola", {"period": 6.096, "amplitude": 0.01})):
        d = {"name": "road", "experiment": {"stop_time": 1.5, "step": 1e-3},
             "components": {"road": {"fmu": "TsRoad.fmu", "parameters": {"kind": kind, "speed": 20.0, **par}}},
             "outputs": [f"road.{a}_{q}" for a in ("front", "rear", "trailer") for q in ("z", "v")]}
        ex = Execution(from_dict(d, HERE / "road.toml"))
        with ex:
            ex.initialize()
            ex.run()
            df = ex.result()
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


def test_full_vehicle_sine_road_matches_linear_reference(built_fmus) -> None:
    """First second of the acceptance drive (sine road, 20 m/s, default step 1e-3 s)."""
    ex = Execution(load("tractor-semitrailer"), stop_time=1.0)
    with ex:
        ex.initialize()
        ex.run()
        df = ex.result()
    p = ref.TractorParams.from_json()
    road = ref_road()
    r = ref.simulate_linear(p, road, 20.0, df.index.to_numpy(), x0=np.zeros(12))
    for c in ref.RESULT_NAMES:
        a, b = df[c].to_numpy(), r[c].to_numpy()
        # measured (1 s): 1e-5 .. 9e-4; the trailer axle/tyre carry the start-up jolt of G(-tau2) != 0
        tol = 2e-3 if c.startswith("trailer_") else 1e-3
        assert np.max(np.abs(a - b)) <= tol * np.max(np.abs(b)), c


def ref_road():
    import importlib.util

    path = HERE.parent / "models" / "cosim_units" / "roads.py"
    spec = importlib.util.spec_from_file_location("_ts_roads_test", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.Sine(0.01, 10.0)
