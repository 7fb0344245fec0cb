"""Model Exchange FMUs as units (cosim.fmi.me): the Reference FMUs' ME interfaces (FMI 2.0 and 3.0) against their
published results and exact solutions, and an ME FMU coupled with cosim's own units against a monolithic
reference.

What the published tables are: the Reference FMUs' own Co-Simulation runs, forward Euler with the fixed step
``FIXED_SOLVER_STEP`` of the FMU's ``sources/config.h`` (BouncingBall 1e-3 s, Dahlquist 0.1 s, VanDerPol
1e-2 s), events located at Euler step ends. CVODE (rtol 1e-10, the default) is far more accurate than that,
so for the integrating models the tests check ME - published == exact - Euler (the published table's own
discretization error, computed independently) to the stated ME tolerance, and the ME result against the
exact solution (analytic, or scipy's DOP853 at rtol = atol = 1e-13). Tables without integration (Stair's time
events, Resource, Feedthrough) are compared value for value.

Tolerances (default rtol 1e-10, measured on this machine): Dahlquist |x - exp(-t)| <= 1e-8 (measured 1.8e-9),
VanDerPol <= 2e-7 (measured 3.3e-8), BouncingBall bounce times <= 1e-6 s as required (measured 5.8e-9 s),
h and v between bounces <= 1e-6.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp

import cosim
from cosim.describe.scenario import from_dict
from cosim.errors import ModelError, UserError
from cosim.fmi.unit import ModelInfo, Unit
from cosim.run.execution import Execution

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT.parent / "shared" / "fmus" / "reference"
FMUS = ROOT / "fmus"
pytestmark = pytest.mark.skipif(not (REF / "fmi3").is_dir(), reason=f"Reference FMUs not found at {REF}")
VERSIONS = ["fmi2", "fmi3"]
# the coupled scenarios take seconds each: FMI 2.0 in the default suite, FMI 3.0 under `make test-long`
VERSIONS_FMI3_LONG = ["fmi2", pytest.param("fmi3", marks=pytest.mark.long)]
G, E, V_MIN = 9.81, 0.7, 0.1  # BouncingBall: gravity (m/s2), restitution, stop velocity (m/s)


def _system(version: str, name: str, stop: float, step: float, **component):
    comp = {"fmu": str(REF / version / f"{name}.fmu"), "interface": "me", **component}
    return from_dict({"name": name, "experiment": {"stop_time": stop, "step": step},
                      "components": {"m": comp}}, REF / f"{name}.toml")


def _run(system, **kw) -> tuple[pd.DataFrame, list[tuple[float, str]]]:
    with Execution(system, **kw) as ex:
        ex.initialize()
        ex.run()
        return ex.result(), list(ex.units["m"].events)


def _published(name: str) -> pd.DataFrame:
    return pd.read_csv(REF / f"{name}_out.csv")


def _euler_step(version: str, name: str) -> float:
    """FIXED_SOLVER_STEP (s) of the FMU's sources/config.h: the step of its published Euler table."""
    with zipfile.ZipFile(REF / version / f"{name}.fmu") as z:
        text = z.read("sources/config.h").decode()
    return float(re.search(r"#define FIXED_SOLVER_STEP\s+(\S+)", text).group(1))


def _bounce_times() -> np.ndarray:
    """Analytic bounce times (s): h0 = 1 m from rest, v -> -e v at h = 0, stop when e v < v_min."""
    t = np.sqrt(2.0 / G)
    v, out = G * t, [t]
    while E * v >= V_MIN:
        v *= E
        t += 2.0 * v / G
        out.append(t)
    return np.array(out)


@pytest.mark.parametrize("version", VERSIONS)
def test_me_only_and_forced_interfaces(version):
    """CS is the default when both interfaces exist; interface="me" gives an ME unit; the TOML key is checked."""
    path = REF / version / "Dahlquist.fmu"
    assert ModelInfo.read(path).interface == "cs"
    info = ModelInfo.read(path, "me")
    assert info.interface == "me" and info.me.n_states == 1 and info.can_handle_variable_step
    unit = Unit(path, "m", info)
    try:
        assert type(unit).__name__ == ("MeUnit3" if version == "fmi3" else "MeUnit2")
    finally:
        unit.free()
    with pytest.raises(UserError, match=r"components\.m\.interface: expected \"cs\" \(Co-Simulation\) or \"me\""):
        _system(version, "Dahlquist", 1.0, 0.1, interface="model-exchange")


def test_interface_the_fmu_lacks_is_one_line():
    """A cosim native unit has only Co-Simulation: interface = "me" is refused naming the FMU and what it has."""
    system = from_dict({"name": "x", "components": {"a": {"fmu": str(FMUS / "SignalMass.fmu"), "interface": "me"}}},
                       FMUS / "x.toml")
    with pytest.raises(UserError) as err:
        Execution(system)
    msg = str(err.value)
    assert "component a" in msg and "FMU has no Model Exchange interface" in msg and "it has Co-Simulation" in msg
    assert "\n" not in msg


@pytest.mark.parametrize("version", VERSIONS)
def test_dahlquist_exact_and_published(version):
    """x' = -k x, k = 1: ME equals exp(-t) to 1e-8; ME - published equals exp(-t) - (1 - k dt)^n (the published
    table's Euler error, dt from config.h) to 1e-8."""
    ref = _published("Dahlquist")
    df, _ = _run(_system(version, "Dahlquist", 10.0, 0.1))
    t = df.index.to_numpy()
    np.testing.assert_allclose(t, ref["time"], rtol=0, atol=1e-12)
    x = df["m.x"].to_numpy()
    assert np.max(np.abs(x - np.exp(-t))) <= 1e-8
    dt = _euler_step(version, "Dahlquist")
    euler = (1.0 - dt) ** np.rint(t / dt)
    np.testing.assert_allclose(ref["x"], euler, rtol=1e-12)  # the published table is Euler's
    assert np.max(np.abs((x - ref["x"]) - (np.exp(-t) - euler))) <= 1e-8
    me = df.attrs["model_exchange"]["m"]
    assert me["rtol"] == 1e-10 and me["states"] == ["x"] and me["steps"] > 0


@pytest.mark.parametrize("version", VERSIONS)
def test_dahlquist_tolerance_reaches_the_solver(version):
    """The component's tolerance is CVODE's rtol: 1e-6 is less accurate than the default 1e-10 and takes fewer
    steps; both within 1e3 rtol of exp(-t)."""
    loose, _ = _run(_system(version, "Dahlquist", 10.0, 0.1, tolerance=1e-6))
    tight, _ = _run(_system(version, "Dahlquist", 10.0, 0.1))
    t = tight.index.to_numpy()
    err = [np.max(np.abs(d["m.x"].to_numpy() - np.exp(-t))) for d in (loose, tight)]
    assert loose.attrs["model_exchange"]["m"]["rtol"] == 1e-6
    assert err[0] <= 1e-3 * 1e0 and err[1] <= 1e-7 and err[0] > 10 * err[1]
    assert loose.attrs["model_exchange"]["m"]["steps"] < tight.attrs["model_exchange"]["m"]["steps"]


@pytest.mark.parametrize("version", VERSIONS)
def test_van_der_pol_against_solve_ivp_and_published(version):
    """x0' = x1, x1' = mu (1 - x0^2) x1 - x0 (mu = 1) from (2, 0) over 20 s: ME within 2e-7 of DOP853 at
    rtol = atol = 1e-13; the published table is forward Euler with dt = 1e-2 s (rebuilt here to 1e-10)."""
    ref = _published("VanDerPol")
    df, _ = _run(_system(version, "VanDerPol", 20.0, 0.01))
    t = df.index.to_numpy()
    np.testing.assert_allclose(t, ref["time"], rtol=0, atol=1e-12)

    def f(_t, x):
        return [x[1], (1 - x[0] ** 2) * x[1] - x[0]]

    exact = solve_ivp(f, (0, 20), [2.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-13, t_eval=t).y
    assert np.max(np.abs(df["m.x0"].to_numpy() - exact[0])) <= 2e-7
    assert np.max(np.abs(df["m.x1"].to_numpy() - exact[1])) <= 2e-7
    dt = _euler_step(version, "VanDerPol")
    x = np.array([2.0, 0.0])
    euler = [x]
    for _ in range(len(t) - 1):
        x = x + dt * np.array(f(0, x))
        euler.append(x)
    euler = np.array(euler)
    np.testing.assert_allclose(ref[["x0", "x1"]].to_numpy(), euler, rtol=1e-10, atol=1e-10)
    # so ME - published is Euler's own error, up to the ME tolerance
    np.testing.assert_allclose(df[["m.x0", "m.x1"]].to_numpy() - euler, exact.T - euler, rtol=0, atol=2e-7)


@pytest.mark.parametrize("version", VERSIONS)
def test_bouncing_ball_bounce_times_and_trajectory(version):
    """State events by CVODE root finding: the 11 bounces at the analytic times within 1e-6 s (then the ball
    stops, v < v_min); h and v at every published time within 1e-6 of the analytic piecewise solution; before
    the first bounce ME - published equals the Euler error g dt t / 2 (dt = 1e-3 s) to 1e-8."""
    ref = _published("BouncingBall")
    df, events = _run(_system(version, "BouncingBall", 3.0, 0.01))
    bounces = np.array([t for t, kind in events if kind == "state"])
    want = _bounce_times()
    assert len(bounces) == len(want) == 11
    assert np.max(np.abs(bounces - want)) <= 1e-6
    assert df.attrs["model_exchange"]["m"]["events"]["state"] == 11
    t = df.index.to_numpy()
    np.testing.assert_allclose(t, ref["time"], rtol=0, atol=1e-12)
    # analytic: between bounces k and k+1, h = v_k (t - t_k) - g (t - t_k)^2 / 2
    starts = np.concatenate([[0.0], want])
    v_after = np.concatenate([[0.0], [np.sqrt(2 * G) * E ** (k + 1) for k in range(len(want))]])
    k = np.searchsorted(starts, t, side="right") - 1
    tau = t - starts[k]
    h = np.where(k < len(want), v_after[k] * tau - G * tau ** 2 / 2 + (k == 0), 0.0)
    v = np.where(k < len(want), v_after[k] - G * tau, 0.0)
    assert np.max(np.abs(df["m.h"].to_numpy() - h)) <= 1e-6
    assert np.max(np.abs(df["m.v"].to_numpy() - v)) <= 1e-6
    dt = _euler_step(version, "BouncingBall")
    before = t < want[0] - dt
    diff = df["m.h"].to_numpy() - ref["h"].to_numpy()
    np.testing.assert_allclose(diff[before], -G * dt * t[before] / 2, rtol=0, atol=1e-8)


@pytest.mark.parametrize("version", VERSIONS)
def test_bouncing_ball_twice_the_step(version):
    """The communication step does not move the events: 0.02 s gives the same bounce times within 1e-6 s."""
    _, events = _run(_system(version, "BouncingBall", 3.0, 0.02))
    bounces = np.array([t for t, kind in events if kind == "state"])
    assert len(bounces) == 11 and np.max(np.abs(bounces - _bounce_times())) <= 1e-6


@pytest.mark.parametrize("version", VERSIONS)
def test_stair_time_events_and_terminate(version):
    """Time events at 1, 2, ... s (nextEventTime), handled on the communication point they fall on: the counter
    equals the published table value for value, and the FMU's terminateSimulation at 9 s ends the run there."""
    ref = _published("Stair")
    df, events = _run(_system(version, "Stair", 10.0, 0.2))
    assert len(df) == len(ref)
    np.testing.assert_allclose(df.index.to_numpy(), ref["time"], rtol=0, atol=1e-12)
    assert df["m.counter"].tolist() == ref["counter"].tolist()
    assert [t for t, _ in events] == pytest.approx([1.0 * i for i in range(1, 10)], abs=1e-12)
    assert df.attrs["terminated"]["time"] == pytest.approx(9.0, abs=1e-12)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name, step", [("Resource", 1.0), ("Feedthrough", 0.1)])
def test_resource_and_feedthrough_published(version, name, step):
    """No states: the resource file's value (97) and Feedthrough's start outputs of every type equal the published
    table's, every column cosim records (FMI 3.0: all 15 and Binary_output, recorded as bytes: the published
    table's hex text)."""
    ref = pd.read_csv(REF / f"{name}_out.csv", dtype=str, keep_default_na=False)
    t = ref["time"].astype(float).to_numpy()
    df, _ = _run(_system(version, name, float(t[-1]), step))
    np.testing.assert_allclose(df.index.to_numpy(), t, rtol=0, atol=1e-12)
    compared = 0
    for col in ref.columns[1:]:
        if f"m.{col}" not in df.columns:
            continue
        got = df[f"m.{col}"]
        if got.dtype == bool:
            want = ref[col].map({"true": True, "false": False})
        elif col == "String_output":
            want = ref[col]
        elif col == "Binary_output":
            want = ref[col].map(bytes.fromhex)
        else:
            want = ref[col].astype(float)
        assert got.tolist() == want.tolist(), col
        compared += 1
    assert compared == (1 if name == "Resource" else (6 if version == "fmi2" else 16))


@pytest.mark.parametrize("version", VERSIONS)
def test_state_restore_repeats_a_step_and_validate(version):
    """fmi2GetFMUstate plus the unit's bookkeeping: a step redone after a restore, across the first bounce
    (0.4515 s), repeats the first run within the solver tolerance (1e-8: the first run continued CVODE's
    multistep history, the redo restarts it at the saved point), and every further redo bit for bit; cosim
    validate checks the ME interface too."""
    from cosim.fmi.validate import validate

    path = REF / version / "BouncingBall.fmu"
    unit = Unit(path, "m", ModelInfo.read(path, "me"))
    try:
        unit.setup(0.0, 3.0)
        unit.enter_initialization()
        unit.exit_initialization()
        block = unit.block(["h", "v"])
        unit.do_step(0.0, 0.4)
        state = unit.get_state()
        unit.do_step(0.4, 0.1)
        first = block.get().copy()
        redo = []
        for _ in range(2):
            unit.set_state(state, 0.4)
            unit.do_step(0.4, 0.1)
            redo.append(block.get().copy())
        assert first[1] > 0 and [k for _, k in unit.events] == ["state"] * 3
        np.testing.assert_allclose(redo[0], first, rtol=0, atol=1e-8)
        assert redo[1].tolist() == redo[0].tolist()
        unit.free_state(state)
    finally:
        unit.free()
    report = validate(path)
    assert report.ok and report.interfaces == ["cs", "me"], report.errors


def _oscillator_loop(version: str, step: float, through_me: bool) -> pd.DataFrame:
    comps = {"mass1": {"fmu": str(FMUS / "SignalMass.fmu"), "parameters": {"m": 1.0, "k": 100.0, "c": 0.2, "v0": 0.5}},
             "mass2": {"fmu": str(FMUS / "SignalSpringMass.fmu"),
                       "parameters": {"m": 2.0, "k": 150.0, "c": 0.3, "kc": 40.0}}}
    links = [{"from": "mass1.v", "to": "mass2.v_in"}]
    if through_me:
        comps["ft"] = {"fmu": str(REF / version / "Feedthrough.fmu"), "interface": "me"}
        links += [{"from": "mass2.f", "to": "ft.Float64_continuous_input"},
                  {"from": "ft.Float64_continuous_output", "to": "mass1.f"}]
    else:
        links.append({"from": "mass2.f", "to": "mass1.f"})
    return cosim.simulate(from_dict({"name": "loop", "experiment": {"stop_time": 0.5, "step": step, "method": "jacobi",
                                                                     "extrapolation": 0},
                                     "components": comps, "connections": links}, FMUS / "loop.toml"), progress=False)


@pytest.mark.parametrize("version", VERSIONS_FMI3_LONG)
def test_me_unit_in_a_feedback_loop(version):
    """An ME Feedthrough inside the two-way loop of the signal oscillators (mass2.f -> ft -> mass1.f; direct
    feedthrough, continuous input set in continuous-time mode) gives exactly the loop without it."""
    a = _oscillator_loop(version, 1e-3, True)
    b = _oscillator_loop(version, 1e-3, False)
    for c in ("mass1.x", "mass2.x", "mass2.f"):
        assert a[c].tolist() == b[c].tolist(), c


def _vdp_drives_mass(version: str, step: float) -> pd.DataFrame:
    comps = {"vdp": {"fmu": str(REF / version / "VanDerPol.fmu"), "interface": "me"},
             "mass": {"fmu": str(FMUS / "SignalMass.fmu"), "parameters": {"m": 1.0, "k": 100.0, "c": 2.0}}}
    system = from_dict({"name": "vdp-mass", "experiment": {"stop_time": 5.0, "step": step, "method": "jacobi",
                                                            "extrapolation": 0},
                        "components": comps, "connections": [{"from": "vdp.x0", "to": "mass.f", "gain": 10.0}]},
                       FMUS / "vdp.toml")
    return cosim.simulate(system, progress=False)


@pytest.mark.parametrize("version", VERSIONS_FMI3_LONG)
def test_me_fmu_drives_a_cosim_unit_against_monolithic(version):
    """VanDerPol (ME, CVODE) drives SignalMass (cosim native unit, RK4) through f = 10 x0 (N): against the
    monolithic system [x0, x1, x, v] by DOP853 (rtol = atol = 1e-12): the ME unit's x0 within 1e-7 (its own
    solver error), the mass within the zero-order-hold coupling error, which halves with the step (first order:
    ratio 2 +- 0.1; 1.4e-3 m at 0.01 s, of an amplitude of 0.34 m)."""
    def f(_t, y):
        a, b, x, v = y
        return [b, (1 - a * a) * b - a, v, -100 * x - 2 * v + 10 * a]

    errs = []
    for step in (0.01, 0.005):
        df = _vdp_drives_mass(version, step)
        t = df.index.to_numpy()
        mono = solve_ivp(f, (0, 5), [2, 0, 0, 0], method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t).y
        assert np.max(np.abs(df["vdp.x0"].to_numpy() - mono[0])) <= 1e-7
        errs.append(np.max(np.abs(df["mass.x"].to_numpy() - mono[2])))
        assert df.attrs["model_exchange"]["vdp"]["restarts"] == 1  # no input: one integration throughout
    assert errs[0] <= 2e-3 and 1.9 <= errs[0] / errs[1] <= 2.1, errs


def test_compiled_loop_falls_back_for_me_units():
    """fastloop's eligibility names the ME unit as the reason for the Python loop."""
    from cosim.run import fastloop

    system = _system("fmi2", "Dahlquist", 1.0, 0.1)
    with Execution(system, discard="fail") as ex:  # (retrying saves states every step: a reason of its own)
        ex.initialize()
        assert fastloop.why_not(ex) == "Model Exchange units (CVODE integrates them in Python between " \
                                      "communication points)"


def test_ssp_round_trip_keeps_interface_and_tolerance(tmp_path):
    """cosim export writes interface and tolerance into the org.cosim annotation (with a warning that other
    tools choose the interface themselves); the archive runs as ME again."""
    import warnings

    from cosim.describe.scenario import load
    from cosim.describe.ssp import export_ssp

    toml = tmp_path / "d.toml"
    toml.write_text(f'name = "d"\n[experiment]\nstop_time = 1.0\nstep = 0.1\n[components.m]\n'
                    f'fmu = "{REF / "fmi3" / "Dahlquist.fmu"}"\ninterface = "me"\ntolerance = 1e-9\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        notes = export_ssp(load(toml), tmp_path / "d.ssp")
    assert any("component m runs the FMU's Model Exchange interface" in n for n in notes), notes
    back = load(tmp_path / "d.ssp")
    assert back.components["m"].interface == "me" and back.components["m"].tolerance == 1e-9
    df = cosim.simulate(str(tmp_path / "d.ssp"), progress=False)
    assert df.attrs["model_exchange"]["m"]["rtol"] == 1e-9
    assert abs(df["m.x"].iloc[-1] - np.exp(-1.0)) <= 1e-7


def test_tolerance_out_of_range_is_one_line(tmp_path):
    with pytest.raises(UserError, match=r"components\.m\.tolerance: expected a relative tolerance between 0 and 1"):
        _system("fmi2", "Dahlquist", 1.0, 0.1, tolerance=2.0)


def test_me_only_fmu_without_binary_refused(tmp_path):
    """An ME-only FMU is read as ME (no 'Co-Simulation only' refusal); a missing binary is its one-line error."""
    md = ('<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" modelName="M" '
          'guid="{1}"><ModelExchange modelIdentifier="M"/><ModelVariables/><ModelStructure/></fmiModelDescription>')
    with zipfile.ZipFile(tmp_path / "M.fmu", "w") as z:
        z.writestr("modelDescription.xml", md)
    with pytest.raises(ModelError, match="no binary for this platform"):
        ModelInfo.read(tmp_path / "M.fmu")


@pytest.mark.parametrize("version", VERSIONS)
def test_time_events_inside_a_communication_step(version):
    """Stair at a 0.35 s step: the time events (1, 2, ... s) fall inside steps and are handled at their own
    times, to 1e-12 s; the counter at each communication point is 1 + floor(t)."""
    df, events = _run(_system(version, "Stair", 8.0, 0.35))
    t = df.index.to_numpy()
    last = int(np.floor(t[-1] + 1e-12))
    assert [t for t, k in events if k == "time"] == pytest.approx([1.0 * i for i in range(1, last + 1)], abs=1e-12)
    assert df["m.counter"].tolist() == (1 + np.floor(t + 1e-12)).astype(int).tolist()


@pytest.mark.parametrize("version", VERSIONS)
def test_discrete_inputs_set_in_event_mode(version):
    """Feedthrough's discrete input may be set in event mode only (the FMU refuses it in continuous-time mode):
    the unit waits in event mode at communication points, so a cosim unit can drive it; the discrete and the
    continuous output follow mass.x and mass.v exactly, one event iteration per step."""
    comps = {"mass": {"fmu": str(FMUS / "SignalMass.fmu"), "parameters": {"v0": 0.5}},
             "ft": {"fmu": str(REF / version / "Feedthrough.fmu"), "interface": "me"}}
    links = [{"from": "mass.x", "to": "ft.Float64_discrete_input"},
             {"from": "mass.v", "to": "ft.Float64_continuous_input"}]
    system = from_dict({"name": "d", "experiment": {"stop_time": 0.1, "step": 0.01}, "components": comps,
                        "connections": links, "outputs": ["mass.x", "mass.v", "ft.Float64_discrete_output",
                                                          "ft.Float64_continuous_output"]}, FMUS / "d.toml")
    df = cosim.simulate(system, progress=False)
    assert df["ft.Float64_discrete_output"].tolist() == df["mass.x"].tolist()
    assert df["ft.Float64_continuous_output"].tolist() == df["mass.v"].tolist()
    assert df["mass.x"].abs().max() > 0.01
    assert df.attrs["model_exchange"]["ft"]["discrete_input_event_iterations"] == 10


def test_predictor_corrector_rolls_back_an_me_unit():
    """Jacobi with 2 corrector passes saves and restores the ME unit every step (fmi2GetFMUstate): VanDerPol
    stays within 1e-6 of the monolithic solution (1e-7 without the passes: a restored unit restarts CVODE) and
    the driven mass is closer to it than without correction."""
    from cosim.run.algorithms.fixed_step import Jacobi

    comps = {"vdp": {"fmu": str(REF / "fmi2" / "VanDerPol.fmu"), "interface": "me"},
             "mass": {"fmu": str(FMUS / "SignalMass.fmu"), "parameters": {"m": 1.0, "k": 100.0, "c": 2.0}}}
    system = from_dict({"name": "pc", "experiment": {"stop_time": 2.0, "step": 0.01, "extrapolation": 1},
                        "components": comps, "connections": [{"from": "vdp.x0", "to": "mass.f", "gain": 10.0}]},
                       FMUS / "pc.toml")

    def f(_t, y):
        a, b, x, v = y
        return [b, (1 - a * a) * b - a, v, -100 * x - 2 * v + 10 * a]

    errs = []
    for passes in (0, 2):
        with Execution(system, method=Jacobi(iterations=passes)) as ex:
            ex.initialize()
            ex.run()
            df = ex.result()
            restored = ex.units["vdp"].fmi_calls["setState"]
        t = df.index.to_numpy()
        mono = solve_ivp(f, (0, 2), [2, 0, 0, 0], method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t).y
        # restored every step, CVODE restarts every step (order 1 again): 1.4e-7 measured against 7e-9
        assert np.max(np.abs(df["vdp.x0"].to_numpy() - mono[0])) <= (1e-6 if passes else 1e-7)
        errs.append(np.max(np.abs(df["mass.x"].to_numpy() - mono[2])))
        assert (restored >= 2 * 200) if passes else restored <= 2  # start-up steps only
    assert errs[1] < errs[0], errs


def test_missing_state_capability_is_named(tmp_path):
    """An ME FMU that does not declare canGetAndSetFMUstate cannot roll back: method adaptive says so in one line
    naming the unit; a fixed-step method runs it."""
    src = REF / "fmi2" / "BouncingBall.fmu"
    dst = tmp_path / "BouncingBall.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                head, me, rest = text.partition("<ModelExchange")
                me_el, close, tail = rest.partition(">")
                data = (head + me + me_el.replace('canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="false"')
                        + close + tail).encode()
            zout.writestr(item, data)
    assert not ModelInfo.read(dst, "me").can_get_set_state and ModelInfo.read(dst).can_get_set_state
    system = from_dict({"name": "b", "experiment": {"stop_time": 1.2, "step": 0.01},
                        "components": {"m": {"fmu": str(dst), "interface": "me"}}}, tmp_path / "b.toml")
    with pytest.raises(UserError) as err:
        with Execution(system, method="adaptive") as ex:
            ex.initialize()
    assert "method adaptive rejects steps by FMU state rollback, which m cannot do" in str(err.value)
    df, events = _run(system)
    assert len([e for e in events if e[1] == "state"]) == 2  # at 0.452 s and 1.084 s


def _build_mestep(folder: Path) -> Path:
    """tests/me_fmus/mestep.c compiled with gcc into an ME-only FMU (skips without gcc)."""
    import shutil
    import subprocess

    from cosim.fmi.fmi2 import platform_folder

    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found: the hand-written ME test FMU cannot be built")
    src = ROOT / "tests" / "me_fmus"
    lib = folder / "mestep.so"
    subprocess.run([gcc, "-shared", "-fPIC", "-O2", "-o", str(lib), str(src / "mestep.c")], check=True)
    fmu = folder / "mestep.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(src / "mestep.xml", "modelDescription.xml")
        z.write(lib, f"binaries/{platform_folder()}/mestep.so")
    return fmu


@pytest.mark.parametrize("step", [0.1, 0.2])
def test_step_events_and_input_events(tmp_path, step):
    """A hand-written FMI 2.0 ME FMU (tests/me_fmus/mestep.c): x' = u, a step event from
    fmi2CompletedIntegratorStep wraps x at 1 (y = x + wraps is the exact integral of u whenever the wraps
    happen), and the master's u jumping from 1 to 2 at 1 s crosses the event indicator u - 1.5 at a
    communication point (an input event, counted by the FMU). Over 2.8 s y = t, then 1 + 2 (t - 1), within 1e-8; at
    the step of 0.1 s and twice it."""
    fmu = _build_mestep(tmp_path)
    info = ModelInfo.read(fmu)
    assert info.interface == "me" and info.me.needs_completed_step and info.me.n_indicators == 1
    unit = Unit(fmu, "m", info)
    try:
        unit.setup(0.0, 3.0)
        unit.enter_initialization()
        unit.exit_initialization()
        out = unit.block(["y"])
        t, ys, times = 0.0, [], []
        for k in range(int(round(2.8 / step))):
            unit.set_value("u", 1.0 if t < 1.0 - 1e-9 else 2.0)
            unit.do_step(t, step)
            t = (k + 1) * step
            ys.append(out.get()[0])
            times.append(t)
        times = np.array(times)
        want = np.where(times <= 1.0 + 1e-9, times, 1.0 + 2.0 * (times - 1.0))
        np.testing.assert_allclose(ys, want, rtol=0, atol=1e-8)
        kinds = [k for _, k in unit.events]
        assert unit.get_value("n") == kinds.count("step") == 4  # y(2.8 s) = 4.6: x wrapped at y = 1, 2, 3, 4
        assert unit.get_value("flips") == kinds.count("input") == 1
        assert [tt for tt, k in unit.events if k == "input"] == pytest.approx([1.0], abs=1e-9)
        assert 0.0 <= unit.get_value("x") < 1.0
    finally:
        unit.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_cs_and_me_instances_of_one_fmu_side_by_side(version):
    """One FMU as a CS component and as an ME component of one run (one shared library, two instance types):
    the CS one reproduces the published table exactly, the ME one the analytic bounce times within 1e-6 s."""
    fmu = str(REF / version / "BouncingBall.fmu")
    system = from_dict({"name": "two", "experiment": {"stop_time": 3.0, "step": 0.01},
                        "components": {"cs": {"fmu": fmu}, "m": {"fmu": fmu, "interface": "me"}}}, REF / "two.toml")
    df, events = _run(system)
    ref = _published("BouncingBall")
    np.testing.assert_allclose(df["cs.h"].to_numpy(), ref["h"].to_numpy(), rtol=1e-12, atol=0)
    bounces = np.array([t for t, k in events if k == "state"])
    assert len(bounces) == 11 and np.max(np.abs(bounces - _bounce_times())) <= 1e-6
    assert list(df.attrs["model_exchange"]) == ["m"]
