"""First-use friction (issue 20, section 5): FMU lookup beside the scenario, browsing an FMU's variables, the
units catalogue, and the messages a new user meets (path once, grammar, missing FMUs)."""

from __future__ import annotations

import json
import shutil

from shared import ROOT

from cosim.build import fmus_dir, lookup_folders
from cosim.build.catalogue import DEFAULT, catalogue
from cosim.cli import main
from cosim.describe.checks import check
from cosim.describe.scenario import load

CHAIN = """
name = "chain"
[components.mass1]
fmu = "{first}"
[components.mass2]
fmu = "SignalSpringMass.fmu"
[[connections]]
from = "mass1.v"
to = "mass2.v_in"
[[connections]]
from = "mass2.f"
to = "mass1.f"
"""


def test_lookup_also_in_a_fmus_folder_beside_the_scenario(tmp_path):
    (tmp_path / "fmus").mkdir()
    shutil.copy(ROOT / "fmus" / "SignalMass.fmu", tmp_path / "fmus" / "Mine.fmu")
    (tmp_path / "s.toml").write_text(CHAIN.format(first="Mine.fmu"))
    report = check(load(tmp_path / "s.toml"))
    assert report.ok, report.problems
    assert len(report.links) == 2 and not report.unconnected
    assert lookup_folders([tmp_path]) == [tmp_path, tmp_path / "fmus", fmus_dir()]
    shutil.copy(ROOT / "fmus" / "SignalSpringMass.fmu", tmp_path / "Mine.fmu")  # the scenario's folder first
    assert check(load(tmp_path / "s.toml")).problems == [  # SignalSpringMass: f is its output
        "connection mass2.f -> mass1.f: mass1.f is an output, expected an input"]


def test_missing_fmu_did_you_mean_and_only_the_cause(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(CHAIN.format(first="SignalMas.fmu"))
    report = check(load(tmp_path / "s.toml"))
    assert len(report.problems) == 1
    line = report.problems[0]
    assert line.startswith("component mass1: FMU 'SignalMas.fmu' not found in ")
    assert line.endswith("; did you mean SignalMass.fmu, SignalSpringMass.fmu, HingeMassB.fmu?")
    assert "cosim build" not in line
    assert report.unconnected == []  # mass2.v_in would be driven by the missing mass1: not listed
    (tmp_path / "t.toml").write_text(CHAIN.format(first="Zzzzzz.fmu"))
    assert main(["check", str(tmp_path / "t.toml")]) == 2
    err = capsys.readouterr().err
    assert "FMU 'Zzzzzz.fmu' not found in " in err and "(no FMU there has a similar name)" in err
    assert "unconnected" not in err
    assert err.strip().endswith("every input of the 1 of 2 components whose FMU was read is connected")


def test_a_scenario_path_is_said_once(tmp_path, capsys):
    path = tmp_path / "p.toml"
    path.write_text('name = "p"\n[components.m]\nfmu = "SignalMass.fmu"\nparameters = { mm = 1.0 }\n')
    for command in (["run", str(path)], ["params", str(path)]):
        assert main(command) == 2
        err = capsys.readouterr().err.strip()
        assert err == f"cosim: error: {path}: components.m.parameters: m has no variable 'mm'; did you mean m?"


def test_causality_with_its_article(tmp_path):
    (tmp_path / "s.toml").write_text(CHAIN.format(first="SignalMass.fmu").replace('to = "mass1.f"', 'to = "mass1.x"'))
    problems = check(load(tmp_path / "s.toml")).problems
    assert problems == ["connection mass2.f -> mass1.x: mass1.x is an output, expected an input"]


def test_params_of_an_fmu_lists_every_variable(capsys):
    fmu = str(ROOT / "fmus" / "SignalMass.fmu")
    assert main(["params", fmu]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line.split() for line in out[1:]}
    assert list(rows) == ["m", "k", "c", "x0", "v0", "substeps", "x", "v", "f", "f_rate"]
    assert rows["k"][1:4] == ["(parameter)", "N/m", "100"] and rows["x"][1:3] == ["(output)", "m"]
    assert main(["params", fmu, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {r["name"]: r["causality"] for r in data}["f"] == "input"
    assert [r for r in data if r["name"] == "m"][0]["range"] == "(0, inf)"


def test_units_catalogue_is_up_to_date():
    text = catalogue()
    assert DEFAULT.read_text(encoding="utf-8") == text, \
        "docs/units-catalogue.md is stale: python -m cosim.build.catalogue"
    for fmu in sorted((ROOT / "fmus").glob("*.fmu")):  # every built-in unit has its section
        assert f"FMU `{fmu.name}`" in text
    assert "| `k` | parameter | Real | N/m | 100.0 | [0, inf) | stiffness of the spring to ground [N/m] |" in text


def test_an_explicit_gain_declares_the_conversion(tmp_path):
    """Ends in different units: refused without a gain, with the message naming the rule; any explicit gain,
    1.0 included, declares the conversion (TOML, and the SSP export's LinearTransformation keeps it)."""
    base = CHAIN.format(first="SignalMass.fmu").replace('from = "mass1.v"', 'from = "mass1.x"')  # m -> m/s
    (tmp_path / "no.toml").write_text(base)
    assert check(load(tmp_path / "no.toml")).problems == [
        "connection mass1.x -> mass2.v_in: units differ (mass1.x is m, mass2.v_in is m/s); declare the conversion "
        "with an explicit gain (gain = 1.0 where the numbers carry over as they are)"]
    for gain in ("1.0", "100.0"):
        path = tmp_path / f"g{gain}.toml"
        path.write_text(base.replace('to = "mass2.v_in"', f'to = "mass2.v_in"\ngain = {gain}'))
        report = check(load(path))
        assert report.ok, report.problems
        assert [ln.gain for ln in report.links if ln.dst == ("mass2", "v_in")] == [float(gain)]
    ssp = tmp_path / "g.ssp"
    assert main(["export", str(tmp_path / "g1.0.toml"), "--ssp", str(ssp)]) == 0
    report = check(load(ssp))
    assert report.ok, report.problems


def test_ranges_have_one_spelling_per_meaning_in_every_command():
    from cosim.analysis.nonlinear import parse_range
    from cosim.analysis.sweep import parse_grid
    from cosim.describe.spans import span
    from cosim.errors import UserError

    assert span("10:30:5", "x") == [10.0, 15.0, 20.0, 25.0, 30.0]
    assert span("2:12/0.5", "x") == [2.0 + 0.5 * k for k in range(21)]
    assert span("0:1/0.3", "x") == [0.0, 0.3, 0.6, 0.8999999999999999]  # STOP not a whole number of steps away
    assert span("5:1/-2", "x") == [5.0, 3.0, 1.0]
    grid = parse_grid(["a.x=10:30:5", "a.y=10:30/5", "a.z=A,B"])
    assert grid == {"a.x": [10.0, 15.0, 20.0, 25.0, 30.0], "a.y": [10.0, 15.0, 20.0, 25.0, 30.0], "a.z": ["A", "B"]}
    notes: list[str] = []
    assert parse_range("road.frequency=2:12:5", notes)[1].tolist() == [2.0, 4.5, 7.0, 9.5, 12.0]
    assert parse_range("road.frequency=2:12/5", notes)[1].tolist() == [2.0, 7.0, 12.0]
    assert len(parse_range("road.frequency=2:12:0.5", notes)[1]) == 21  # the old step form, still a step
    assert parse_range("road.frequency=2:4:2", notes)[1].tolist() == [2.0, 4.0]  # old and new agree: no note
    assert notes == ["--vary road.frequency=2:12:5: 5 values (START:STOP:N is a count); a step of 5 is written "
                     "2:12/5",
                     "--vary road.frequency=2:12:0.5: read as a step, 2:12/0.5 (21 values); START:STOP:N is a count "
                     "of values"]
    for bad, why in (("1:2:1.5", "a whole number, got '1.5' (a step is written START:STOP/STEP)"),
                     ("1:2:0", "empty range (N = 0)"), ("1:2/0", "STEP must be non-zero"),
                     ("2:1/1", "STEP must be non-zero and lead from START to STOP"),
                     ("1:x:3", "STOP must be a number")):
        try:
            parse_grid([f"a.x={bad}"])
        except UserError as exc:
            assert str(exc).startswith(f"--grid a.x={bad}: ") and why in str(exc), exc
        else:
            raise AssertionError(bad)
