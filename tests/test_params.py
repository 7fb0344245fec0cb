"""``cosim params SCENARIO`` / :func:`cosim.parameters`: every settable name with unit, default, range and
description, read from the real built FMUs' model descriptions."""

from __future__ import annotations

import json
import math

import pytest

import cosim
from cosim.cli import main
from cosim.describe.checks import Overrides, check
from cosim.describe.ranges import range_problem
from cosim.describe.scenario import builtin_names


def test_quarter_car_parameters_table():
    df = cosim.parameters("quarter-car")
    assert list(df.columns) == ["name", "target", "causality", "type", "unit", "default", "min", "max", "range",
                                "description"]
    m = df.set_index("name").loc["sprung.m"]
    assert (m.unit, m.default, m["min"], m.range) == ("kg", pytest.approx(0.694, abs=1e-12), 0.0, "(0, inf)")
    assert m.description.startswith("mass")
    c = df.set_index("name").loc["suspension.c"]
    assert (c.unit, c.range, math.isnan(c["max"])) == ("N.s/m", "[0, inf)", True)
    lift = df.set_index("name").loc["tire.liftoff"]
    assert (lift["min"], lift["max"], lift.range) == (0.0, 1.0, "[0, 1]")
    assert df.set_index("name").loc["road.kind"].default == "sine"
    assert "equilibrium solve" in df.set_index("name").loc["suspension.delta"].description


def test_aliases_listed_with_their_targets():
    df = cosim.parameters("tractor-semitrailer").set_index("name")
    speed = df.loc["vehicle.speed"]
    assert (speed.target, speed.unit, speed.range) == ("road.speed", "m/s", "(0, inf)")
    assert df.loc["front_axle.M3"].target == "front_axle.m, tractor.M3"


@pytest.mark.parametrize("scenario", builtin_names())
def test_every_listed_name_is_settable_and_its_default_inside_its_range(scenario):
    df = cosim.parameters(scenario)
    assert len(df) > 0 and df.name.is_unique
    values = {r.name: r.default for r in df.itertuples() if r.type in ("Real", "Integer") and r.default is not None}
    report = check(cosim.load(scenario), Overrides(values, "--set"))
    assert report.problems == [], report.problems[:3]
    for r in df.itertuples():
        if r.type == "Real" and r.default is not None:
            lo, hi = (None if math.isnan(r.min) else r.min), (None if math.isnan(r.max) else r.max)
            assert range_problem(float(r.default), lo, hi, r.range.startswith("(0")) is None, r


def test_cli_params_table_and_json(capsys):
    assert main(["params", "quarter-car"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["name", "unit", "default", "range", "description"]
    assert any(line.split()[:4] == ["sprung.m", "kg", "0.694", "(0,"] for line in out), out
    assert main(["params", "tractor-semitrailer", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    speed = next(r for r in rows if r["name"] == "vehicle.speed")
    assert speed["target"] == "road.speed" and speed["min"] == 0.0 and speed["max"] is None


def test_cli_params_unknown_scenario_is_user_error(capsys):
    assert main(["params", "quater-car"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean quarter-car" in err[0]


PHYSICAL = {"kg": "mass", "kg.m2": "moment of inertia", "N/m": "stiffness", "N.s/m": "damping",
            "N.m.s": "rotational damping"}
SIGNED = {"ShipPitchRollEnergy": {"Ixz", "I2", "I4", "I7", "I8"},
          "ShipPitchRollCubic": {"Ixz", "I2", "I4", "I7", "I8", "I9", "I10", "I11", "I12", "I13", "I14", "I17", "D9"},
          # added-mass derivatives other than the diagonal m1, m4, m7, m10, m13, m16, cross dampings D7..D12
          "ShipSixDof": ({"Ixz"} | {f"m{k}" for k in range(1, 46)} - {"m1", "m4", "m7", "m10", "m13", "m16"}
                         | {"V3"} | {f"D{k}" for k in range(7, 13)})}  # products of inertia, changes per rad: signed


def test_every_built_in_unit_declares_physical_ranges(built_fmus):
    """Masses and inertias are declared > 0 (or >= 0 where 0 has a meaning, e.g. m_x), stiffnesses and
    dampings >= 0, in every unit of models/ (read from the built model descriptions)."""
    from cosim.fmi.unit import ModelInfo

    missing = []
    for name, path in sorted(built_fmus.items()):
        info = ModelInfo.read(path)
        for v in info.variables.values():
            if v.name in SIGNED.get(name, ()):
                continue
            if v.causality == "parameter" and v.unit in PHYSICAL and (v.min is None or v.min < 0):
                missing.append(f"{name}.{v.name} [{v.unit}]")
    assert missing == [], missing
