"""Tractor-semitrailer nonlinear options (Potts, Ch. IV goals; cosim_units/suspension.py, the road unit's
contact_length): off by default (bit-identical linear forces, both runtimes); each tested against an
independent reference: closed forms (Coulomb decay 4 F / k per cycle, the moving average of a sine and of
a bump) or the event-handled monolithic solution of cosim.systems.tractor_semitrailer.elements. SI units."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.describe.scenario import from_dict, load
from cosim.run.execution import Execution
from cosim.systems.tractor_semitrailer import elements as el
from cosim.systems.tractor_semitrailer import reference as ref

HERE = Path(__file__).resolve().parent
P = ref.TractorParams.from_json()


def _roads():
    return ref.roads_module()


def _result(ex: Execution):
    """The result table of one Execution, run from start to end."""
    with ex:
        ex.initialize()
        ex.run()
        return ex.result()


def _run(stop: float, step: float | None = None, **parameters):
    return _result(Execution(load("tractor-semitrailer"), stop_time=stop, step=step, parameters=parameters))


def _rel(df, r, names=ref.RESULT_NAMES) -> dict[str, float]:
    return {c: float(np.max(np.abs(df[c].to_numpy() - r[c].to_numpy())) / np.max(np.abs(r[c].to_numpy())))
            for c in names}


@pytest.mark.parametrize("runtime", ["python", "native"])
def test_defaults_give_the_linear_force_bit_for_bit(built_fmus, native_fmus, runtime) -> None:
    """Every option off: force == K d + C d' to the last bit on 200 random inputs (tyre and suspension)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    rng = np.random.default_rng(7)
    for name, k, c in (("TsFrontTire", P.K1, P.C1), ("TsRearSuspension", P.K4, P.C4)):
        path = str(built_fmus[name] if runtime == "python" else native_fmus[name])
        md = read_model_description(path)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName="bits")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        ins = [vr[n] for n in ("x_top", "x_bottom", "v_top", "v_bottom")]
        for i in range(200):
            xt, xb, vt, vb = (rng.standard_normal(4) * [0.05, 0.05, 1.0, 1.0]).tolist()
            fmu.setReal(ins, [xt, xb, vt, vb])
            fmu.doStep(i * 1e-3, 1e-3)
            force, = fmu.getReal([vr["force"]])
            assert force == k * (xb - xt + 0.0) + c * (vb - vt), (name, runtime, i)
        fmu.terminate()
        fmu.freeInstance()


def _friction_system(stop: float, step: float, x0: float, friction: float, v_eps: float):
    """Front axle mass M3 on the front spring K2 (no damper) to a fixed ground, Coulomb friction F."""
    d = {"name": "coulomb", "experiment": {"stop_time": stop, "step": step},
         "components": {"axle": {"fmu": "TsFrontAxle.fmu", "parameters": {"z0": x0}},
                        "susp": {"fmu": "TsFrontSuspension.fmu",
                                 "parameters": {"c": 0.0, "friction": friction, "friction_velocity": v_eps}},
                        "ground": {"fmu": "TsGround.fmu"}},
         "ports": [{"connect": ["axle.top", "susp.bottom"]}, {"connect": ["susp.top", "ground.point"]}],
         "outputs": ["axle.z", "axle.v"]}
    return _result(Execution(from_dict(d, HERE / "coulomb.toml")))


def test_coulomb_decay_is_linear_4F_over_k_per_cycle(built_fmus) -> None:
    """Dry friction F on an undamped oscillator: the amplitude falls by 4 F / k per cycle at the undamped
    period (closed form, e.g. Den Hartog). M3 = 550 kg on K2 = 4e5 N/m, F = 800 N (4 F / k = 8 mm), x0 = 5 cm,
    tanh regularization v_eps = 1e-3 m/s (peak speed 1.35 m/s), step 1e-3 s: the peaks (every half period)
    agree with x0 - (2 F / k) n within 0.5 % of 4 F / k (measured 4.2e-4)."""
    m, k, friction, x0 = P.M3, P.K2, 800.0, 0.05
    period = 2 * math.pi * math.sqrt(m / k)
    df = _friction_system(3.5 * period, 1e-3, x0, friction, 1e-3)
    z = df["axle.z"].to_numpy()
    t = df.index.to_numpy()
    peaks = [i for i in range(1, z.size - 1) if abs(z[i]) >= abs(z[i - 1]) and abs(z[i]) > abs(z[i + 1])
             and abs(z[i]) > 0.2 * x0]
    assert len(peaks) >= 6
    n = np.arange(1, len(peaks) + 1)
    closed = x0 - 2.0 * friction / k * n
    err = np.abs(np.abs(z[peaks]) - closed) / (4 * friction / k)
    print(f"\nCoulomb peaks vs closed form: worst {err.max():.2e} of 4F/k")
    assert err.max() <= 5e-3, err
    half = np.diff(t[peaks])
    assert np.max(np.abs(half - period / 2) / (period / 2)) <= 0.01  # the period stays the undamped one
    linear = _friction_system(3.5 * period, 1e-3, x0, 0.0, 1e-3)["axle.z"].to_numpy()
    assert np.max(np.abs(linear[peaks])) >= 0.999 * x0  # without friction the amplitude stays


def _envelope(parameters: dict, stop: float = 1.0, step: float = 1e-2):
    d = {"name": "road", "experiment": {"stop_time": stop, "step": step},
         "components": {"road": {"fmu": "TsRoad.fmu", "parameters": parameters}},
         "outputs": ["road.front_z", "road.front_v", "road.rear_z"]}
    return _result(Execution(from_dict(d, HERE / "road.toml")))


def test_envelope_of_a_sine_road_closed_form(built_fmus) -> None:
    """Sine of wavelength 2 m under a 0.6 m contact patch: the moving average is sin(k l/2)/(k l/2) = 0.858
    times the sine; the rate (exact derivative of the average) within 1e-12, the height (corrected trapezoid,
    5 points) within 1e-4 of the amplitude; contact_length 0 is the point follower."""
    lam, lc, a, v = 2.0, 0.6, 0.01, 20.0
    df = _envelope({"kind": "sine", "amplitude": a, "wavelength": lam, "speed": v, "contact_length": lc},
                   stop=0.5, step=1e-3)
    t = df.index.to_numpy()
    kw = 2 * math.pi / lam
    sinc = math.sin(kw * lc / 2) / (kw * lc / 2)
    assert sinc < 0.86
    err = np.max(np.abs(df["road.front_z"].to_numpy() - sinc * a * np.sin(kw * v * t)))
    print(f"\nsine envelope: height {err / a:.2e} of the amplitude")
    assert err <= 1e-4 * a
    rate = sinc * a * kw * v * np.cos(kw * v * t)
    assert np.max(np.abs(df["road.front_v"].to_numpy() - rate)) <= 1e-12 * a * kw * v
    point = _envelope({"kind": "sine", "amplitude": a, "wavelength": lam, "speed": v}, stop=0.5, step=1e-3)
    assert np.max(np.abs(point["road.front_z"].to_numpy() - a * np.sin(kw * v * t))) <= 1e-15  # point follower


def _bump_xy(a: float, b: float, s0: float) -> tuple[np.ndarray, np.ndarray]:
    """The raised-cosine bump sampled finely (for np.interp of its height at the patch ends)."""
    x = np.linspace(s0 - 1.0, s0 + b + 1.0, 400_001)
    u = np.clip((x - s0) / b, 0.0, 1.0)
    return x, 0.5 * a * (1.0 - np.cos(2 * math.pi * u))


def test_envelope_of_a_bump_closed_form(built_fmus) -> None:
    """Raised-cosine bump (0.05 m high, 0.5 m long) under a 0.3 m patch: the continuous moving average
    (1/l) int h, in closed form, within 2e-3 of the bump height (measured 1.1e-3: the curvature jumps at the
    bump ends); the rate is its exact derivative; the peak is cut by the filter."""
    a, b, lc, s0, v = 0.05, 0.5, 0.3, 1.0, 10.0
    df = _envelope({"kind": "bump", "amplitude": a, "bump_length": b, "bump_start": s0, "speed": v,
                    "contact_length": lc}, stop=0.25, step=5e-4)
    s = v * df.index.to_numpy()

    def integral(x):  # int_0^x of the bump, x clipped to the bump
        x = np.clip(x - s0, 0.0, b)
        return 0.5 * a * (x - b / (2 * math.pi) * np.sin(2 * math.pi * x / b))

    mean = (integral(s + lc / 2) - integral(s - lc / 2)) / lc
    err = np.max(np.abs(df["road.front_z"].to_numpy() - mean))
    print(f"\nbump envelope vs moving average: {err / a:.2e} of the height")
    assert err <= 2e-3 * a
    rate = v * (np.interp(s + lc / 2, *_bump_xy(a, b, s0)) - np.interp(s - lc / 2, *_bump_xy(a, b, s0))) / lc
    assert np.max(np.abs(df["road.front_v"].to_numpy() - rate)) <= 1e-6 * np.max(np.abs(rate))
    assert np.max(mean) <= 0.85 * a and np.max(df["road.front_z"].to_numpy()) <= 0.85 * a


def test_reference_with_linear_laws_is_the_linear_model() -> None:
    """elements.simulate with the default (linear) laws reproduces reference.simulate_linear (1e-7)."""
    road = _roads().Bump(0.05, 2.0, 1.0)
    t = np.linspace(0.0, 1.0, 201)
    a = el.simulate(P, el.laws_from_settings(P), road, 10.0, t)
    b = ref.simulate_linear(P, road, 10.0, t, x0=np.zeros(12))
    assert max(_rel(a, b).values()) <= 1e-7
    assert a.attrs["events"] == 0


HOP = {"road.kind": "bump", "road.amplitude": 0.08, "road.bump_start": 2.0, "road.bump_length": 0.8,
       "vehicle.speed": 15.0}


def _hop_settings() -> dict:
    loads = el.static_element_loads(P)
    out = dict(HOP)
    for tyre in el.TYRES:
        out[f"{tyre}.liftoff"] = 1.0
        out[f"{tyre}.preload"] = loads[tyre]
    return out


def test_wheel_hop_matches_event_reference(built_fmus) -> None:
    """An 8 cm, 0.8 m bump at 15 m/s throws the axles off the road (tension-free tyres, preload = static
    load): the co-simulation at the default step (1e-3 s) follows the event-handled monolithic reference;
    the front wheel is airborne for a while and the linear model's tyre pulls instead."""
    settings = _hop_settings()
    df = _run(1.0, **settings)
    t = df.index.to_numpy()
    r = el.simulate(P, el.laws_from_settings(P, settings), _roads().Bump(0.08, 0.8, 2.0), 15.0, t)
    assert r.attrs["events"] >= 2
    airborne = r["front_tire.contact"].to_numpy() < 0.5
    assert airborne.sum() * (t[1] - t[0]) >= 0.01  # at least 10 ms off the road
    err = _rel(df, r)
    print(f"\nwheel hop vs event reference: {min(err.values()):.2e} .. {max(err.values()):.2e}")
    assert max(err.values()) <= 2e-3, err  # measured 4.4e-5 .. 4.3e-4
    lin = ref.simulate_linear(P, _roads().Bump(0.08, 0.8, 2.0), 15.0, t, x0=np.zeros(12))
    assert np.min(lin["front_tire.force"].to_numpy()) < -1.2 * settings["front_tire.preload"]
    assert np.min(df["front_tire.force"].to_numpy()) >= -settings["front_tire.preload"] * (1 + 1e-12)
    coarse = _run(1.0, 2e-3, **settings)  # twice the step
    r2 = r.iloc[::2]
    err2 = _rel(coarse, r2)
    print(f"wheel hop at 2e-3 s: {max(err2.values()):.2e}")
    assert max(err2.values()) <= 5e-3, err2  # measured 2.4e-3: order about 2.5 in the step


NONLINEAR_SUSPENSION = {
    "front_suspension.spring": "polynomial", "front_suspension.spring_coefficients": "0, 0, 0, 4e8",
    "front_suspension.bump_gap": 0.01, "front_suspension.bump_stiffness": 2e6,
    "rear_suspension.damper": "digressive", "rear_suspension.knee_velocity": 0.05,
    "rear_suspension.high_damping": 5e3,
    "trailer_suspension.damper": "digressive", "trailer_suspension.knee_velocity": 0.05,
    "trailer_suspension.high_damping": 5e3, "trailer_suspension.bump_gap": 0.008,
    "trailer_suspension.bump_stiffness": 3e6,
    "front_suspension.friction": 300.0, "front_suspension.friction_velocity": 0.01,
}


def test_nonlinear_springs_and_dampers_match_event_reference(built_fmus) -> None:
    """Progressive (cubic) front spring with a bump stop and Coulomb friction (300 N, tanh, v_eps 1 cm/s),
    digressive rear and trailer dampers, a trailer bump stop, over a 5 cm, 1.5 m bump at 15 m/s: co-simulation
    (1e-3 s) against the event-handled monolithic reference, which differs from the linear model by more than
    ten times the co-simulation error."""
    settings = {**HOP, "road.amplitude": 0.05, "road.bump_length": 1.5, **NONLINEAR_SUSPENSION}
    df = _run(1.2, **settings)
    t = df.index.to_numpy()
    road = _roads().Bump(0.05, 1.5, 2.0)
    r = el.simulate(P, el.laws_from_settings(P, settings), road, 15.0, t)
    assert r.attrs["events"] >= 4
    err = _rel(df, r)
    lin = ref.simulate_linear(P, road, 15.0, t, x0=np.zeros(12))
    diff = _rel(lin, r)
    print(f"\nsprings/dampers vs event reference: {max(err.values()):.2e}; linear vs nonlinear "
          f"{min(diff.values()):.2e} .. {max(diff.values()):.2e}")
    assert max(err.values()) <= 2e-3, err  # measured 3.6e-4; linear vs nonlinear 0.27 .. 1.2
    assert max(diff.values()) >= 10 * max(err.values())


def test_spring_and_damper_tables(built_fmus, tmp_path) -> None:
    """Tables: a spring table of the cubic law (201 rows, pchip) and a damper table of the bilinear law
    (5 rows, exact in linear interpolation) reproduce the polynomial/digressive run (1e-5 of the amplitudes)."""
    d = np.linspace(-0.1, 0.1, 201)
    spring = tmp_path / "spring.csv"
    spring.write_text("compression,force\n" + "".join(f"{x!r},{P.K2 * x + 4e8 * x ** 3!r}\n" for x in d.tolist()))
    damper = tmp_path / "damper.csv"
    c, vk, ch = P.C4, 0.05, 5e3
    # beyond its ends a table holds the end force: it must span the rates met (2.05 m/s here)
    end = c * vk + ch * (5.0 - vk)
    rows = [(-5.0, -end), (-vk, -c * vk), (0.0, 0.0), (vk, c * vk), (5.0, end)]
    damper.write_text("rate,force\n" + "".join(f"{x!r},{f!r}\n" for x, f in rows))
    base = {**HOP, "road.amplitude": 0.05, "road.bump_length": 1.5}
    poly = {**base, "front_suspension.spring": "polynomial", "front_suspension.spring_coefficients": "0, 0, 0, 4e8",
            "rear_suspension.damper": "digressive", "rear_suspension.knee_velocity": vk,
            "rear_suspension.high_damping": ch}
    tab = {**base, "front_suspension.spring": "table", "front_suspension.spring_table": str(spring),
           "front_suspension.table_interpolation": "pchip", "rear_suspension.damper": "table",
           "rear_suspension.damper_table": str(damper), "rear_suspension.table_interpolation": "linear"}
    a, b = _run(1.0, **poly), _run(1.0, **tab)
    err = _rel(b, a)
    print(f"\ntables vs polynomial/digressive: {max(err.values()):.2e}")
    assert max(err.values()) <= 1e-5, err
    lin = _run(1.0, **base)
    assert max(_rel(lin, a).values()) >= 1e-2
    # the tables cover the stroke and the rates: the beyond_table check of every element is 0, no warning
    beyond = {c["subject"]: c["value"] for c in b.attrs["checks"] if c["name"] == "beyond_table"}
    assert beyond == dict.fromkeys(beyond, 0.0) and len(beyond) == 6, beyond
    assert not [w for w in b.attrs["warnings"] if "beyond_table" in w]


@pytest.mark.parametrize("runtime", ["native", "python"])
def test_a_table_short_of_the_rates_met_is_warned_about(built_fmus, native_fmus, tmp_path, runtime) -> None:
    """Beside the covering tables: the same bilinear damper table cut at +-0.5 m/s, where the run meets
    2.05 m/s, holds its end force beyond; the run says so (attrs["warnings"], one line naming the element)
    in both runtimes, with the fraction of communication points beyond the table."""
    c, vk, ch = P.C4, 0.05, 5e3
    end = c * vk + ch * (0.5 - vk)
    rows = [(-0.5, -end), (-vk, -c * vk), (0.0, 0.0), (vk, c * vk), (0.5, end)]
    damper = tmp_path / "short.csv"
    damper.write_text("rate,force\n" + "".join(f"{x!r},{f!r}\n" for x, f in rows))
    pars = {**HOP, "road.amplitude": 0.05, "road.bump_length": 1.5, "rear_suspension.damper": "table",
            "rear_suspension.damper_table": str(damper)}
    df = _result(Execution(load("tractor-semitrailer"), stop_time=1.0, parameters=pars, runtime=runtime))
    beyond = {c["subject"]: c["value"] for c in df.attrs["checks"] if c["name"] == "beyond_table"}
    assert 0.0 < beyond["rear_suspension"] < 1.0, beyond
    assert all(v == 0.0 for k, v in beyond.items() if k != "rear_suspension"), beyond
    lines = [w for w in df.attrs["warnings"] if "beyond_table" in w]
    assert len(lines) == 1 and lines[0].startswith("check beyond_table rear_suspension: "), lines
    assert "extend the table" in lines[0]


def test_report_gives_linear_and_nonlinear_side_by_side(built_fmus, tmp_path, capsys) -> None:
    """`cosim report tractor-semitrailer --set front_tire.liftoff=1 ...`: the linear-against-nonlinear section
    (maximum deviation and RMS error per output, Ch. IV), the preload filled in from the static load, the
    step-halving check, and the plot; the linear column's front tyre peak is the linear reference's."""
    from cosim.cli import main

    args = ["report", "tractor-semitrailer", "--stop-time", "1.2", "--plot-dir", str(tmp_path)]
    for k, v in {**HOP, "road.bump_start": 12.0, "front_tire.liftoff": 1}.items():
        args += ["--set", f"{k}={v}"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "LINEAR AGAINST NONLINEAR" in out and "nonlinear settings: front_tire.liftoff" in out
    static = el.static_element_loads(P)["front_tire"]
    assert f"front_tire.preload = {static:.6g} N" in out
    assert "step check: the nonlinear run at half the step" in out
    row = next(line.split() for line in out.splitlines() if line.strip().startswith("front_tire.force") and
               len(line.split()) == 7)
    t = np.linspace(0.0, 1.2, 1201)
    road = _roads().FadeIn(_roads().Bump(0.08, 0.8, 12.0), 10.0)
    lin = ref.simulate_linear(P, road, 15.0, t, x0=np.zeros(12))
    assert float(row[3]) == pytest.approx(np.max(np.abs(lin["front_tire.force"].to_numpy())), rel=1e-3)
    assert float(row[2]) < float(row[3])  # the tension-free tyre's peak force is lower
    assert (tmp_path / "linear_vs_nonlinear.png").stat().st_size > 10_000


def test_table_choice_without_a_file_is_one_clear_line(built_fmus) -> None:
    """spring = table without spring_table: the run stops with a message naming the unit and the parameter."""
    from cosim.errors import CosimError

    with pytest.raises(CosimError, match=r"front_suspension.*spring_table"):
        _run(0.01, **{"front_suspension.spring": "table"})


class _AveragedBump:
    """The raised-cosine bump's moving average over a contact length l, in closed form (height, slope)."""

    def __init__(self, a: float, b: float, s0: float, lc: float) -> None:
        self.a, self.b, self.s0, self.lc = a, b, s0, lc

    def _integral(self, x):
        x = np.clip(np.asarray(x, float) - self.s0, 0.0, self.b)
        return 0.5 * self.a * (x - self.b / (2 * math.pi) * np.sin(2 * math.pi * x / self.b))

    def _h(self, x):
        u = np.clip((np.asarray(x, float) - self.s0) / self.b, 0.0, 1.0)
        return 0.5 * self.a * (1.0 - np.cos(2 * math.pi * u))

    def height(self, s):
        return (self._integral(s + self.lc / 2) - self._integral(s - self.lc / 2)) / self.lc

    def slope(self, s):
        return (self._h(s + self.lc / 2) - self._h(s - self.lc / 2)) / self.lc


def test_enveloped_road_through_the_full_vehicle(built_fmus) -> None:
    """road.contact_length = 0.3 m on a 5 cm, 0.5 m bump at 10 m/s: the co-simulated vehicle follows the linear
    reference driven by the exact moving average of the bump (the unit's 5-point height is within 1.1e-3 of the
    bump height of it), and the enveloping lowers the front tyre's peak force against the point contact."""
    par = {"road.kind": "bump", "road.amplitude": 0.05, "road.bump_start": 2.0, "road.bump_length": 0.5,
           "vehicle.speed": 10.0}
    df = _run(1.0, **par, **{"road.contact_length": 0.3})
    t = df.index.to_numpy()
    r = ref.simulate_linear(P, _AveragedBump(0.05, 0.5, 2.0, 0.3), 10.0, t, x0=np.zeros(12))
    err = _rel(df, r)
    print(f"\nenveloped bump, full vehicle: {max(err.values()):.2e}")
    assert max(err.values()) <= 5e-3, err  # measured 2.1e-3 (the 5-point quadrature of the height)
    point = _run(1.0, **par)
    peak = lambda d: float(np.max(np.abs(d["front_tire.force"].to_numpy())))  # noqa: E731
    assert peak(df) <= 0.9 * peak(point)


def _element_forces(path: str, parameters: dict, inputs: np.ndarray) -> list[float]:
    """force of one element FMU (fmpy, one instance) for each row (x_top, x_bottom, v_top, v_bottom)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="options")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in parameters.items():
        if isinstance(value, str):
            fmu.setString([vr[name]], [value])
        else:
            fmu.setReal([vr[name]], [float(value)])
    fmu.exitInitializationMode()
    ins = [vr[n] for n in ("x_top", "x_bottom", "v_top", "v_bottom")]
    out = []
    for i, row in enumerate(inputs.tolist()):
        fmu.setReal(ins, row)
        fmu.doStep(i * 1e-3, 1e-3)
        out.append(fmu.getReal([vr["force"]])[0])
    fmu.terminate()
    fmu.freeInstance()
    return out


def test_options_give_the_same_bits_in_both_runtimes(built_fmus, native_fmus, tmp_path) -> None:
    """Every option on (polynomial spring, bump stop, digressive damper, friction, lift-off; then tables with
    pchip): the python and native FMUs of TsFrontSuspension give identical forces on 300 random inputs, and
    these are the reference law of elements.Law (1e-9 relative; pchip: scipy's, 1e-9)."""
    table = tmp_path / "spring.csv"
    d = np.linspace(-0.1, 0.1, 41)
    table.write_text("".join(f"{x!r},{P.K2 * x + 4e8 * x ** 3!r}\n" for x in d.tolist()))
    cases = [{"spring": "polynomial", "spring_coefficients": "0, 0, 0, 4e8", "bump_gap": 0.01,
              "bump_stiffness": 2e6, "damper": "digressive", "knee_velocity": 0.05, "high_damping": 5e3,
              "friction": 300.0, "friction_velocity": 0.01, "liftoff": 1.0, "preload": 5000.0},
             {"spring": "table", "spring_table": str(table), "table_interpolation": "pchip"}]
    rng = np.random.default_rng(3)
    inputs = rng.standard_normal((300, 4)) * [0.03, 0.03, 0.3, 0.3]
    for par in cases:
        py = _element_forces(str(built_fmus["TsFrontSuspension"]), par, inputs)
        nat = _element_forces(str(native_fmus["TsFrontSuspension"]), par, inputs)
        assert py == nat, par
        law = el.laws_from_settings(P, {f"front_suspension.{k}": v for k, v in par.items()})["front_suspension"]
        for (xt, xb, vt, vb), f in zip(inputs.tolist(), py):
            expected = law.force(xb - xt, vb - vt)
            assert f == pytest.approx(expected, rel=1e-9, abs=1e-9), (par, xt, xb, vt, vb)


def test_preload_defaults_are_the_static_loads(built_fmus) -> None:
    """Each tyre's and suspension's preload start value (the lift-off threshold; units' statics from the data
    file) equals the master's statics (elements.static_element_loads, report.static_tyre_loads) to 1e-12."""
    from fmpy import read_model_description

    loads = el.static_element_loads(P)
    for name in el.ELEMENTS:
        model = "Ts" + "".join(w.capitalize() for w in name.split("_"))
        md = read_model_description(str(built_fmus[model]))
        start = next(float(v.start) for v in md.modelVariables if v.name == "preload")
        assert start == pytest.approx(loads[name], rel=1e-12), name


def test_a_linear_tyre_in_tension_is_warned_about(built_fmus, native_fmus) -> None:
    """The tyre-tension limit of every tractor result: a linear tyre (liftoff 0) whose static load plus dynamic
    force goes below 0 N pulls its wheel to the road where a real one lifts off. On the ISO class C road at 30 m/s
    (DLC 0.4) each tyre is in tension at some points: the check's fraction is the direct count against the report's
    static loads, and a warning names it; on class A at 20 m/s no point, no warning; with liftoff 1 on every tyre
    the same drive has none (the wheels lift off). A heavier trailer changes the static load the check uses."""
    import importlib
    import warnings

    import cosim
    from cosim.systems import tractor_semitrailer as ts

    report = importlib.import_module("cosim.systems.tractor_semitrailer.report")

    def drive(**extra):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return cosim.simulate("tractor-semitrailer", stop_time=10.0, runtime="native", progress=False,
                                  parameters={"road.kind": "iso8608", **extra})

    def tension(df):
        return {c["subject"]: c["value"] for c in df.attrs["checks"] if c["name"] == "tire_tension"}

    rough = drive(**{"road.road_class": "C", "vehicle.speed": 30.0})
    static = report.static_tyre_loads(report.params_from_settings({})[0])
    got = tension(rough)
    assert list(got) == list(ts.TIRES) and all(v > 0 for v in got.values()), got
    for name, weight in zip(ts.TIRES, static):
        assert got[name] == np.count_nonzero(rough[f"{name}.force"].to_numpy() < -weight) / len(rough)
    assert [w for w in rough.attrs["warnings"] if w.startswith("check tire_tension rear_tire:")]
    smooth = drive(**{"road.road_class": "A", "vehicle.speed": 20.0})
    assert set(tension(smooth).values()) == {0.0} and not [w for w in smooth.attrs["warnings"] if "tension" in w]
    with warnings.catch_warnings():  # the scenario as shipped (its sine road): checked, no tension
        warnings.simplefilter("ignore")
        shipped = cosim.simulate("tractor-semitrailer", runtime="native", progress=False)
    assert set(tension(shipped).values()) == {0.0} and not [w for w in shipped.attrs["warnings"] if "tension" in w]
    lifting = drive(**{"road.road_class": "C", "vehicle.speed": 30.0, **{f"{t}.liftoff": 1.0 for t in ts.TIRES}})
    assert set(tension(lifting).values()) == {0.0}
    m2 = 2 * ref.TractorParams.from_json().M2
    heavy = report.static_tyre_loads_of({"trailer.m": m2})
    want = report.static_tyre_loads(report.params_from_settings({"trailer.M2": m2})[0])
    assert heavy == tuple(float(x) for x in want) and heavy[2] > static[2]
