"""Every analysis honours every setting (issue 18, section 2): a ``--set`` reaches both the co-simulated and
the monolithic side of ``cosim modes | averaging | bode``, and a ``--set`` naming no parameter is refused in
one line (exit 2) by every analysis command as by ``cosim run``.

The modes check is generic: for every scenario with registered modes (cosim.describe.registry), one setting that
moves the monolithic modes (a mass, a stiffness, the float altitude) must move the co-simulated ones by the
same relative amount, within the identification's tolerance (the co-simulated and monolithic frequencies
agree to 6e-5 or better at each setting: measured in the assertion messages).
"""

from __future__ import annotations

import json

import pytest

from cosim.analysis.modes import DRIFT, pair
from cosim.cli import main
from cosim.describe.registry import providers

#: scenario -> (the base settings of the case, the setting that moves its modes). The balloon's default-suite
#: case holds the balloon (pendulation only, 3 s of runs); the free balloon with its bounce is the long case.
MOVES = {
    "balloon": (["balloon.held=1"], "balloon.altitude=40880"),
    "quarter-car": ([], "sprung.m=1"),
    "triple-pendulum": ([], "link2.m=2"),
    "tractor-semitrailer": ([], "tractor.M1=5000"),
    "oscillator-chain": ([], "mass2.kc=80"),
    "hinge-two-mass": ([], "b.k_x=800"),
}
#: beside each case: a second setting of another kind (a length, an inertia, a spring, a damper)
BESIDE = {
    "balloon": ([], ["gondola.m=2500", "balloon.solid_mass=4400"]),  # floating with the heavier gondola
    "quarter-car": ([], "tire.k1=250000"),
    "triple-pendulum": ([], "pendulum.l=2"),
    "tractor-semitrailer": ([], "front_suspension.K2=800000"),
    "oscillator-chain": ([], "mass1.m=2"),
    "hinge-two-mass": ([], "a.m=3"),
}
TOL = 1e-3  # relative: the shift of each co-simulated frequency against the monolithic shift


def modes_json(capsys, scenario: str, sets: list[str], *more: str) -> dict:
    argv = ["modes", scenario, "--json", "--runtime", "native", *more]
    for item in sets:
        argv += ["--set", item]
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def oscillatory(doc: dict) -> list[tuple[dict, dict]]:
    return [(m, c) for m, c, _rel in pair([m for m in doc["monolithic"] if m["label"] != DRIFT and m["frequency_hz"]],
                                          doc["cosim"]) if c is not None and c["frequency_hz"] > 0]


def check_shift(capsys, scenario: str, base: list[str], move: str | list[str], *more: str) -> list[str]:
    """The relative shift of every paired oscillatory mode, co-simulated against monolithic."""
    before = oscillatory(modes_json(capsys, scenario, base, *more))
    after = oscillatory(modes_json(capsys, scenario, [*base, *([move] if isinstance(move, str) else move)], *more))
    assert before and len(before) == len(after), (before, after)
    lines, moved = [], 0.0
    for (m0, c0), (m1, c1) in zip(before, after):
        mono = m1["frequency_hz"] / m0["frequency_hz"]
        co = c1["frequency_hz"] / c0["frequency_hz"]
        moved = max(moved, abs(mono - 1.0))
        lines.append(f"{m0['label']}: monolithic x{mono:.6f}, co-simulated x{co:.6f}")
        assert abs(co / mono - 1.0) < TOL, (scenario, move, lines)
        assert abs(c1["frequency_hz"] / m1["frequency_hz"] - 1.0) < 2e-3, (scenario, move, m1, c1)
    assert moved > 10 * TOL, (scenario, move, "the setting does not move the monolithic modes", lines)
    return lines


def test_every_scenario_with_modes_is_covered():
    """The cases below cover every scenario that registers modes: a new registration must add its own."""
    assert set(providers("modes")) <= set(MOVES) and set(MOVES) == set(BESIDE)


@pytest.mark.parametrize("scenario", sorted(MOVES))
def test_a_setting_moves_both_sides_of_modes(native_fmus, capsys, scenario):
    """The balloon at 40880 m: co-simulated (held) pendulation periods 20.04 / 3.00 / 1.84 s at 36 km become those of
    the monolithic model at 40880 m (before the fix they stayed at 36 km, a 7 % error with no warning)."""
    base, move = MOVES[scenario]
    check_shift(capsys, scenario, base, move)


@pytest.mark.long
@pytest.mark.parametrize("scenario", sorted(BESIDE))
def test_a_second_setting_moves_both_sides_of_modes(native_fmus, capsys, scenario):
    """Beside the case above: another setting of another kind, and the balloon free (bounce included)."""
    base, move = BESIDE[scenario]
    check_shift(capsys, scenario, base, move)
    if scenario == "balloon":
        check_shift(capsys, scenario, [], MOVES["balloon"][1])


@pytest.mark.long
def test_balloon_modes_at_twice_the_step(native_fmus, capsys):
    """--step reaches every identification run: at 0.01 s (the pendulation's own default is 0.01 s, the
    bounce's 0.02 s) the altitude shift is still followed."""
    check_shift(capsys, "balloon", ["balloon.held=1"], "balloon.altitude=40880", "--step", "0.01")


def test_averaging_follows_a_stiffness_on_both_sides(native_fmus):
    """`cosim averaging quarter-car --set suspension.k1=...` (x1.3): the averaged (monolithic) first-harmonic
    amplitudes and the direct co-simulated ones shift alike (sprung.x +6.7 % averaged, +6.5 % direct; before,
    the averaged side ignored every setting but the road's). Averaging's own error is 0.6 % or less here."""
    from cosim.systems.quarter_car.averaging import report
    from cosim.systems.quarter_car.modes import params

    base = report(direct=True, runtime="native", parameters={"road.frequency": 2.0})
    stiff = report(direct=True, runtime="native",
                   parameters={"road.frequency": 2.0, "suspension.k1": 1.3 * params().ks1})
    moved = 0.0
    for name in base.amplitude_averaged:
        mono = stiff.amplitude_averaged[name] / base.amplitude_averaged[name]
        co = stiff.amplitude_direct[name] / base.amplitude_direct[name]
        moved = max(moved, abs(mono - 1.0))
        assert co / mono == pytest.approx(1.0, abs=0.01), (name, mono, co)
    assert moved > 0.05  # the setting moves the averaged answer


def test_bode_checks_follow_a_mass(native_fmus):
    """The co-simulated steady-state checks of `cosim bode` run with the settings of the monolithic curves
    (before: always the data file's vehicle): with tractor.M1 = 5000 kg they agree within 1e-3."""
    from cosim.systems.tractor_semitrailer.report import params_from_settings, steady_state_checks

    settings = {"tractor.M1": 5000.0}
    p, speed = params_from_settings(settings)
    tab = steady_state_checks(p, speed, [8.0], parameters=settings, runtime="native")
    assert tab["rel_diff"].max() < 1e-3, tab


ANALYSES = [
    ["modes", "quarter-car", "--no-cosim"],
    ["modes", "balloon", "--no-cosim"],
    ["averaging", "quarter-car", "--no-direct"],
    ["bode", "tractor-semitrailer", "--no-plot"],
    ["report", "triple-pendulum", "--no-plot"],
    ["poincare", "quarter-car"],
    ["lyapunov", "quarter-car"],
    ["bifurcation", "quarter-car", "--vary", "road.frequency=2:3/1"],
]


@pytest.mark.parametrize("argv", ANALYSES, ids=lambda a: a[0] + "-" + a[1])
@pytest.mark.parametrize("bad", ["nosuch.x=1", "road.nosuch=1"])
def test_unknown_setting_refused_in_one_line(built_fmus, capsys, argv, bad):
    """As `cosim run`: exit 2 and one line naming the scenario file and the parameter, before any run."""
    scenario = argv[1]
    if bad.startswith("road.") and scenario not in ("quarter-car", "tractor-semitrailer"):
        bad = "pivot.nosuch=1" if scenario == "triple-pendulum" else "aero.nosuch=1"
    assert main([*argv, "--set", bad]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cosim: error: ") and "nosuch" in err[0], err
    assert main(["run", scenario, "--set", bad, "--stop-time", "0.001"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == err[0]


def test_balloon_not_at_float_refused(built_fmus, capsys):
    """A heavier gondola without the solid mass that floats it: the balloon sinks, it has no modes about
    float; refused in one line naming the setting to add (before: co-simulated bounce 27 % off, no warning)."""
    assert main(["modes", "balloon", "--no-cosim", "--set", "gondola.m=2500"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--set balloon.solid_mass=4400" in err[0], err


def test_unknown_varied_parameter_refused(built_fmus, capsys):
    assert main(["bifurcation", "quarter-car", "--vary", "road.freq=2:3/1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "road.frequency" in err[0], err


def test_a_scenario_file_reaches_the_monolithic_side(native_fmus, capsys, tmp_path):
    """`cosim modes FILE.toml` for a copy of the quarter car with its own sprung mass: the monolithic model
    takes the file's value (as --set sprung.m=1 on the built-in scenario), not the built-in file's, and the
    co-simulated column agrees with it (before: 3.15331 Hz, the built-in mass, beside a co-simulated 3.22038)."""
    from cosim.describe.scenario import builtin_path

    text = builtin_path("quarter-car").read_text()
    assert "[components.sprung]\n" in text
    scenario = tmp_path / "heavier.toml"
    scenario.write_text(text.replace("[components.sprung]\n", "[components.sprung]\nparameters = { m = 1.0 }\n"))
    own = modes_json(capsys, str(scenario), [])
    builtin = modes_json(capsys, "quarter-car", ["sprung.m=1"], "--no-cosim")
    default = modes_json(capsys, "quarter-car", [], "--no-cosim")
    f = [m["frequency_hz"] for m in own["monolithic"]]
    assert f == pytest.approx([m["frequency_hz"] for m in builtin["monolithic"]], rel=1e-12)
    assert abs(f[0] / default["monolithic"][0]["frequency_hz"] - 1.0) > 0.01
    assert [c["frequency_hz"] for c in own["cosim"]] == pytest.approx(f, rel=1e-6)


def test_report_of_a_scenario_file_refused(built_fmus, capsys, tmp_path):
    """The systems' reports run their built-in scenario: a file of that name is refused in one line (its
    values would not be used), naming the --set way."""
    from cosim.describe.scenario import builtin_path

    scenario = tmp_path / "ts.toml"
    scenario.write_text(builtin_path("tractor-semitrailer").read_text())
    assert main(["report", str(scenario), "--no-plot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cosim report tractor-semitrailer --set" in err[0], err
