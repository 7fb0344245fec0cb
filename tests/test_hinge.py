"""Hinge constraints between FMUs: constraint-force coupling, Baumgarte and penalty fallbacks.

Real pythonfmu FMUs (models/hinge/hinge_*.py) through the real master. The hinge FMUs are built once into a
private folder (COSIM_FMUS) so that concurrent rebuilds of fmus/ cannot race with these runs.
Reference solutions: closed form (matrix exponential) for the linear cases, the monolithic index-reduced
DAE at rtol 1e-12 for the planar pitch case (cosim.systems.hinge.bench.reference_pitch).
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

import cosim
from cosim.build import build_units
from cosim.describe.scenario import from_dict, load
from cosim.errors import SimulationError, UserError
from cosim.run.algorithms.constraint import HingeCoupling
from cosim.run.execution import Execution
from cosim.systems.hinge import bench as bh

MODELS = Path(__file__).resolve().parents[1] / "models" / "hinge"


def _build(script: Path, out: Path, rollback: bool = True) -> Path:
    return build_units([script], out, rollback)[0]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """Hinge FMUs (with rollback) in a private COSIM_FMUS, plus no-rollback builds of two of them."""
    out = tmp_path_factory.mktemp("hinge_fmus")
    built = {p.stem: p for p in (_build(s, out) for s in sorted(MODELS.glob("hinge_*.py")))}
    built["norollback_b"] = _build(MODELS / "hinge_mass_b.py", tmp_path_factory.mktemp("norollback_b"), False)
    built["norollback_plain"] = _build(MODELS / "hinge_mass_plain.py", tmp_path_factory.mktemp("norollback_plain"),
                                       False)
    old = os.environ.get("COSIM_FMUS")
    os.environ["COSIM_FMUS"] = str(out)
    yield built
    if old is None:
        os.environ.pop("COSIM_FMUS", None)
    else:
        os.environ["COSIM_FMUS"] = old


def run(system, method, step, stop_time=2.0, parameters=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ex = Execution(system, step=step, stop_time=stop_time, method=method, parameters=parameters or {})
        with ex:
            ex.initialize()
            ex.run()
            df = ex.result()
            n = ex.algorithm.cost["macro_steps"]
            calls = {k: np.mean([u.fmi_calls[k] for u in ex.units.values()]) / n
                     for k in ("doStep", "getState", "setState")}
    return df, calls


def two_mass_error(df) -> float:
    xr, _ = bh.reference_two_mass(df.index.values)
    return float(np.max(np.abs(df["a.hinge.x"].values - xr)))


# ------------------------------------------------------------------------------------------ 1-D two-mass
def test_constraint_coupling_order_violation_cost(fmus):
    """Constraint coupling: 4th order (fit >= 3.5), hinge violation <= 1e-10 m, 2 doSteps per step."""
    errors, steps = [], (1e-2, 5e-3, 1e-3)
    for h in steps:
        df, calls = run(load("hinge-two-mass"), "constraint", h)
        errors.append(two_mass_error(df))
        assert df["hinge.joint.gap"].max() <= 1e-10
        assert calls["doStep"] <= 2.05  # predictor + one corrector (a probe at the first step)
        assert calls["getState"] == pytest.approx(1.0)
    order = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert order >= 3.5, errors
    assert errors[0] < 5e-7 and errors[2] < 1e-10, errors
    assert df.attrs["hinges"]["joint"]["mode"] == "constraint"
    assert df.attrs["units"]["hinge.joint.power_a"] == "W" and df.attrs["units"]["hinge.joint.work"] == "J"


def test_energy_drift_and_power_bonds_undamped(fmus):
    """10 s undamped at H = 5 ms: energy drift <= 1e-6 of E0; the hinge's net work tracks it (~0)."""
    df, _ = run(load("hinge-two-mass"), "constraint", 5e-3, stop_time=10.0,
                parameters={"a.c_x": 0.0, "b.c_x": 0.0})
    e = df["a.energy"] + df["b.energy"]
    e0 = e.iloc[0]
    assert e0 == pytest.approx(0.5 * 500.0 * 0.1 ** 2)
    assert float(np.max(np.abs(e - e0))) / e0 <= 1e-6
    assert float(np.max(np.abs(df["hinge.joint.work"]))) / e0 <= 1e-6
    # power bonds: equal and opposite on the two sides when the hinge velocities agree
    pa, pb = df["hinge.joint.power_a"].values, df["hinge.joint.power_b"].values
    assert np.max(np.abs(pa)) > 1.0
    assert np.max(np.abs(pa + pb)) <= 1e-6 * np.max(np.abs(pa))


def test_baumgarte_and_penalty_behave_as_the_notes_say(fmus):
    """Baumgarte (no rollback): ~3rd order, 1 doStep; penalty k = 1e5 explicit: unstable at 10 ms,
    stuck at its model error (~2.6e-4 m) at 1 ms."""
    eb = []
    for h in (1e-2, 1e-3):
        df, calls = run(load("hinge-two-mass"), "baumgarte", h)
        eb.append(two_mass_error(df))
        assert calls["doStep"] == pytest.approx(1.0) and calls["getState"] == 0.0
    assert 1e-4 < eb[0] < 1e-3 and 1e-7 < eb[1] < 1e-6, eb
    assert np.log10(eb[0] / eb[1]) > 2.7
    df, _ = run(load("hinge-two-mass"), "penalty", 1e-3)
    assert 1e-4 < two_mass_error(df) < 1e-3
    assert df["hinge.joint.gap"].max() > 1e-4  # the bushing deflects
    with pytest.raises(SimulationError):
        run(load("hinge-two-mass"), "penalty", 1e-2)


# ------------------------------------------------------------------------------------------ fallbacks
def _two_mass_with(fmu_b: Path, hinge_extra: dict | None = None) -> object:
    path = bh.load("hinge-two-mass").source
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10 (pyproject: tomli there)
        import tomli as tomllib

    data = tomllib.loads(Path(path).read_text())
    data["components"]["b"]["fmu"] = str(fmu_b)
    if hinge_extra is not None:
        data["hinges"][0] = {k: v for k, v in data["hinges"][0].items() if k not in ("stiffness", "damping")}
        data["hinges"][0].update(hinge_extra)
    return from_dict(data, Path(path))


def test_no_rollback_falls_back_to_baumgarte_with_warning(fmus):
    system = _two_mass_with(fmus["norollback_b"])
    ex = Execution(system, step=1e-3, stop_time=0.5)
    with ex, pytest.warns(UserWarning, match="baumgarte coupling"):
        ex.initialize()
    df, calls = run(_two_mass_with(fmus["norollback_b"]), None, 1e-3, stop_time=2.0)
    info = df.attrs["hinges"]["joint"]
    assert info["mode"] == "baumgarte" and "rollback no" in info["reason"]
    assert calls["getState"] == 0.0
    assert two_mass_error(df) < 1e-6


def test_neither_rollback_nor_w_falls_back_to_penalty(fmus):
    system = _two_mass_with(fmus["norollback_plain"])
    # HingeMassPlain has no W but exposes accelerations: W is estimated from them -> still Baumgarte
    df, _ = run(system, None, 1e-3, stop_time=0.5)
    assert df.attrs["hinges"]["joint"]["mode"] == "baumgarte"
    assert "estimated" in df.attrs["hinges"]["joint"]["reason"]
    # hide the accelerations too: nothing left but the penalty bushing, which needs a stiffness
    side = {"component": "b", "position": ["hinge.x"], "velocity": ["hinge.vx"], "force": ["hinge.fx"],
            "force_rate": ["hinge.fx_rate"]}
    with pytest.raises(UserError, match="stiffness"):
        Execution(_two_mass_with(fmus["norollback_plain"], {"b": side}), step=1e-3).initialize()
    system = _two_mass_with(fmus["norollback_plain"], {"b": side, "stiffness": 2e4, "damping": 10.0})
    ex = Execution(system, step=1e-3, stop_time=0.5)
    with ex:
        with pytest.warns(UserWarning, match="deflects"):
            ex.initialize()
        ex.run()
        df = ex.result()
    assert df.attrs["hinges"]["joint"]["mode"] == "penalty"
    assert df["hinge.joint.gap"].max() > 1e-6  # the bushing deflects


def test_w_estimated_from_acceleration_feedthrough(fmus):
    """A unit without W outputs but with rollback: constraint coupling with W from finite differences."""
    system = _two_mass_with(fmus["HingeMassPlain"])
    df, _ = run(system, None, 5e-3)
    assert df.attrs["hinges"]["joint"]["mode"] == "constraint"
    assert two_mass_error(df) < 2e-8 and df["hinge.joint.gap"].max() <= 1e-10


# ------------------------------------------------------------------------------------------ planar pitch
@pytest.mark.parametrize("kinematics, tol", [("nonlinear", 1e-7), ("linear", 1e-7)])
def test_planar_pitch_against_monolithic_dae(fmus, kinematics, tol):
    """Two beams pinned together at 0.3 rad initial pitch, against the monolithic DAE (rtol 1e-12)."""
    df, ref, calls = bh.simulate_pitch("constraint", 5e-3, kinematics=kinematics, max_substep=2.5e-4)
    err = bh.pitch_errors(df, ref)
    assert err["max_angle"] > 0.3
    assert err["position"] < tol and err["angle"] < 2 * tol, err
    assert err["gap"] <= 1e-10, err
    assert df.attrs["hinges"]["pin"]["axes"] == ["x", "z"]


def test_planar_nonlinear_integration_accuracy(fmus):
    """PlanarBody nonlinear RK4 (default max_substep 0.5 ms): < 1e-9 relative per macro step (H = 10 ms);
    linear kinematics (closed form): rounding level. One beam on its spring, forces linear in time."""
    from scipy.integrate import solve_ivp

    data = {"components": {"a": {"fmu": "HingeBeamA.fmu", "parameters": {
        "mount.kx": 200.0, "mount.kz": 200.0, "mount.cx": 0.5, "mount.cz": 0.5, "mount.anchor_x": -1.0,
        "theta0": 0.4, "omega0": 3.0, "vz0": 0.5}}}, "outputs": ["a.x", "a.z", "a.theta", "a.vx", "a.vz", "a.omega"]}
    b = bh.PITCH_BEAMS[0]
    f0, f1 = np.array([3.0, -5.0]), np.array([40.0, 100.0])  # pin force value (N) and slope (N/s)
    forcing = {"a.pin.fx": f0[0], "a.pin.fz": f0[1], "a.pin.fx_rate": f1[0], "a.pin.fz_rate": f1[1]}
    for kin, tol in (("nonlinear", 1e-9), ("linear", 1e-12)):
        data["components"]["a"]["parameters"]["kinematics"] = kin
        system = from_dict(data, Path("inline.toml"))
        ex = Execution(system, step=1e-2, stop_time=1e-2, method="jacobi", parameters=forcing)
        with ex:
            ex.initialize()
            ex.run()
            got = ex.result().iloc[-1].values
        linear = kin == "linear"

        def rhs(s, y, linear=linear):
            arms = []
            for r in (b.r_mount, b.r_pin):
                c, sn = (1.0, 0.0) if linear else (np.cos(y[2]), np.sin(y[2]))
                arms.append(np.array([c * r[0] - sn * r[1], sn * r[0] + c * r[1]]))
            am, ap = arms
            perp = np.array([-am[1], am[0]])
            pos = y[:2] + (np.array(b.r_mount) + y[2] * perp if linear else am)
            fs = -np.array(b.k) * (pos - np.array(b.anchor)) - np.array(b.c) * (y[3:5] + y[5] * perp)
            fp = f0 + f1 * s
            mom = am[0] * fs[1] - am[1] * fs[0] + ap[0] * fp[1] - ap[1] * fp[0]
            return [*y[3:], (fs[0] + fp[0]) / b.m, (fs[1] + fp[1]) / b.m - 9.81, mom / b.J]

        y0 = [0.0, 0.0, 0.4, 0.0, 0.5, 3.0]
        ref = solve_ivp(rhs, (0.0, 1e-2), y0, method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
        scale = np.max(np.abs(np.array(ref) - np.array(y0))) + 1e-300
        assert np.max(np.abs(got - ref)) / scale < tol, (kin, got - ref)


# ------------------------------------------------------------------------------------------ 3-D chain
def test_spherical_chain_block_tridiagonal(fmus):
    """Three point masses hanging at two spherical joints: G has the cross blocks of the middle body;
    the chain moves as one mass (closed-form reference)."""
    system = load("hinge-chain")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ex = Execution(system, step=1e-3, stop_time=1.0)
        with ex:
            ex.initialize()
            g = ex.algorithm.hs.read_w()
            assert not ex.algorithm.hs.missing_cross
            ex.run()
            df = ex.result()
    assert np.allclose(g[:3, 3:], -np.eye(3) * 1.0) and np.allclose(g[:3, :3], np.eye(3) * 1.5)
    assert np.allclose(g[3:, 3:], np.eye(3) * (1.0 + 1.0 / 1.5))
    m, grav = 4.5, 9.81
    axes = (("x", 50.0, 0.3, 0.1, 0.0), ("y", 40.0, 0.2, -0.05, 0.0), ("z", 100.0, 0.5, 0.02, -m * grav))
    for ax, k, c, x0, f in axes:
        a = np.array([[0.0, 1.0, 0.0], [-k / m, -c / m, f / m], [0.0, 0.0, 0.0]])
        ref = np.array([(expm(a * t) @ [x0, 0.0, 1.0])[0] for t in df.index.values])
        assert np.max(np.abs(df[f"end.top.{ax}"].values - ref)) < 1e-10
    assert df["hinge.upper.gap"].max() <= 1e-10 and df["hinge.lower.gap"].max() <= 1e-10


# ------------------------------------------------------------------------------------------ declarations
def test_hinge_declaration_errors_name_file_and_field(tmp_path):
    base = {"components": {"a": {"fmu": "HingeMassA.fmu"}, "b": {"fmu": "HingeMassB.fmu"}}}
    cases = [({"a": "a.hinge"}, "hinges[0]: missing field 'b'"),
             ({"a": "a.hinge", "b": "b.hinge", "axes": ["x", "x"]}, "hinges[0].axes"),
             ({"a": "a.hinge", "b": "b.hinge", "stiff": 1}, "hinges[0]: unknown field 'stiff'"),
             ({"a": "ahinge", "b": "b.hinge"}, "hinges[0].a: expected 'component.point'"),
             ({"a": {"component": "a", "position": ["p.x", "p.z"]}, "b": "b.hinge"}, "hinges[0].a.position"),
             ({"a": "a.hinge", "b": "b.hinge", "mode": "magic"}, "hinges[0].mode")]
    for hinge, message in cases:
        with pytest.raises(UserError, match=message.replace("[", r"\[").replace("]", r"\]")) as exc:
            from_dict({**base, "hinges": [hinge]}, tmp_path / "s.toml")
        assert "s.toml" in str(exc.value)


def test_hinges_need_a_hinge_method_and_real_variables(fmus, tmp_path):
    with pytest.raises(UserError, match="cannot couple"):
        Execution(load("hinge-two-mass"), method="jacobi")
    data = {"components": {"a": {"fmu": "HingeMassA.fmu"}, "b": {"fmu": "HingeMassB.fmu"}},
            "hinges": [{"name": "j", "a": "a.nothere", "b": "b.hinge"}], "experiment": {"method": "constraint"}}
    ex = Execution(from_dict(data, tmp_path / "s.toml"), step=1e-3, stop_time=0.01)
    with ex, pytest.raises(UserError, match="hinge j.a.position: a .* has no variable 'nothere.x'"):
        ex.initialize()


@pytest.mark.long
def test_cost_constraint_within_2p5x_penalty(fmus):
    """Wall time per macro step at equal H (1 ms): constraint <= 2.5 x penalty (timing: long-marked)."""
    import time

    walls = {}
    for m in ("penalty", "constraint"):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            run(load("hinge-two-mass"), m, 1e-3)
            best = min(best, time.perf_counter() - t0)
        walls[m] = best
    assert walls["constraint"] <= 2.5 * walls["penalty"], walls


def test_constraint_method_options():
    with pytest.raises(UserError):
        HingeCoupling(jacobian="exact")


def test_hinge_scenarios_default_to_the_constraint_method(fmus, tmp_path):
    """docs/algorithms.md: ``constraint`` is the default for hinges. hinge-two-mass without its ``method`` line runs
    with constraint, bit for bit as with the method named; a hinge-free scenario keeps jacobi."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10 (pyproject: tomli there)
        import tomli as tomllib
    from cosim.describe.scenario import builtin_path

    path = builtin_path("hinge-two-mass")
    data = tomllib.loads(path.read_text())
    del data["experiment"]["method"]
    system = from_dict(data, path)
    assert system.experiment.method == "constraint"
    a = cosim.simulate(system, stop_time=0.05, progress=False)
    b = cosim.simulate("hinge-two-mass", stop_time=0.05, progress=False, method="constraint")
    assert a.attrs["method"] == b.attrs["method"] and np.array_equal(a.to_numpy(), b.to_numpy())
    assert load("quarter-car").experiment.method == "jacobi"
