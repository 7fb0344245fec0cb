"""Bad input through the real CLI (a subprocess): exit code 2 and a one-line message, never a traceback.

Also the pre-run checks (``cosim check``, :func:`cosim.describe.checks.check`): every problem at once, each naming
component and variable; unconnected inputs with the start values they keep; algebraic loops spelled out.
Real FMUs (built from models/ on demand) and real files only.
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import cosim
from cosim.describe.checks import check
from cosim.describe.scenario import load


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


def user_error(result: subprocess.CompletedProcess) -> str:
    """Assert exit 2, no traceback, one 'cosim: error:' line on stderr; return that line."""
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr and "Traceback" not in result.stdout
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("cosim: error:"), lines[0]
    return lines[0]


OSC = """
name = "osc"
[experiment]
stop_time = 0.01
step = 1e-3
extrapolation = 0
[components.mass1]
fmu = "SignalMass.fmu"
[components.mass2]
fmu = "SignalSpringMass.fmu"
[[connections]]
from = "mass1.v"
to = "mass2.v_in"
[[connections]]
from = "mass2.f"
to = "mass1.f"
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_malformed_toml_names_line(tmp_path):
    path = write(tmp_path, 'name = "x"\n[experiment]\nstop_time = 1.0 s\nstep = 1e-3\n')
    line = user_error(cli("run", str(path)))
    assert str(path) in line and "malformed TOML" in line and "line 3" in line


def test_unknown_field(tmp_path):
    path = write(tmp_path, "colour = 'red'\n" + OSC)
    line = user_error(cli("run", str(path)))
    assert "unknown top-level field 'colour'" in line
    path = write(tmp_path, OSC.replace("step = 1e-3", "stepp = 1e-3"))
    line = user_error(cli("run", str(path)))
    assert "experiment" in line and "'stepp'" in line


def test_unknown_scenario_suggests_close_match():
    line = user_error(cli("run", "quarter-cr"))
    assert "unknown scenario 'quarter-cr'" in line and "did you mean quarter-car" in line


def test_unknown_set_name_suggests_close_match():
    line = user_error(cli("run", "quarter-car", "--stop-time", "0.01", "--set", "road.amplitud=0.02"))
    assert "'amplitud'" in line and "did you mean road.amplitude" in line


def test_non_numeric_real():
    line = user_error(cli("run", "quarter-car", "--stop-time", "0.01", "--set", "road.amplitude=high"))
    assert "parameter road.amplitude: expected a number, got 'high'" in line


@pytest.mark.parametrize("step", ["0", "-1e-3"])
def test_zero_or_negative_step(step):
    line = user_error(cli("run", "oscillator-chain", "--stop-time", "0.01", f"--step={step}"))
    assert "step must be a positive number" in line


def test_stop_time_before_start(tmp_path):
    line = user_error(cli("run", "oscillator-chain", "--stop-time=-0.5"))
    assert "stop time -0.5 s must be after start time 0.0 s" in line
    path = write(tmp_path, OSC.replace("stop_time = 0.01", "start_time = 1.0\nstop_time = 0.5"))
    line = user_error(cli("run", str(path)))
    assert "stop time 0.5 s must be after start time 1.0 s" in line


def test_missing_fmu_file(tmp_path):
    path = write(tmp_path, OSC.replace("SignalSpringMass.fmu", "NoSuchUnit.fmu"))
    line = user_error(cli("run", str(path)))
    assert "component mass2" in line and "'NoSuchUnit.fmu' not found" in line


_MD_FMI1 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="Old" modelIdentifier="Old"
  guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}" numberOfContinuousStates="0" numberOfEventIndicators="0">
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>
"""

_MD_ME_ONLY = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="MeOnly" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f001}">
  <ModelExchange modelIdentifier="MeOnly"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="2"/></Outputs></ModelStructure>
</fmiModelDescription>
"""


@pytest.mark.parametrize("md, expect", [(_MD_FMI1, "FMI version 1.0, cosim needs FMI 2.0 or 3.0 (Co-Simulation or "
                                                  "Model Exchange)"),
                                        # read as Model Exchange (cosim.fmi.me): refused for its missing binary
                                        (_MD_ME_ONLY, "no binary for this platform")],
                         ids=["fmi1", "model-exchange-only"])
def test_fmu_not_fmi2_cosimulation(tmp_path, md, expect):
    with zipfile.ZipFile(tmp_path / "Bad.fmu", "w") as z:
        z.writestr("modelDescription.xml", md)
    path = write(tmp_path, OSC.replace("SignalSpringMass.fmu", "Bad.fmu"))
    line = user_error(cli("run", str(path)))
    assert "component mass2" in line and "Bad.fmu" in line and expect in line


def test_two_sources_for_one_input(tmp_path):
    path = write(tmp_path, OSC + '[[connections]]\nfrom = "mass2.x"\nto = "mass1.f"\ngain = 100.0\n')
    line = user_error(cli("run", str(path)))
    assert "input mass1.f has two sources: mass2.f and mass2.x" in line


def test_unit_mismatch(tmp_path):
    path = write(tmp_path, OSC.replace('from = "mass1.v"', 'from = "mass1.x"'))
    line = user_error(cli("run", str(path)))
    assert "connection mass1.x -> mass2.v_in: units differ (mass1.x is m, mass2.v_in is m/s)" in line
    # a declared conversion (a gain) is accepted: the check passes
    ok = cli("check", str(write(tmp_path, OSC.replace('from = "mass1.v"\n', 'from = "mass1.x"\ngain = 10.0\n'),
                                "ok.toml")))
    assert ok.returncode == 0, ok.stderr


# ---------------------------------------------------------------------------------------------- checks
def test_all_problems_at_once(tmp_path):
    text = OSC + """
[[connections]]
from = "mass2.x"
to = "mass1.f"
gain = 100.0
[[connections]]
from = "mass1.x"
to = "mass2.k"
[[connections]]
from = "mass1.vv"
to = "mass2.v_in"
[[connections]]
from = "mass1.f"
to = "mass2.c"
"""
    text = text.replace("[components.mass2]", "[components.mass2]\nparameters = { kk = 1.0, m = 'heavy' }")
    path = write(tmp_path, text)
    report = check(load(path))
    msgs = "\n".join(report.problems)
    assert "input mass1.f has two sources: mass2.f and mass2.x" in msgs
    assert "connection mass1.x -> mass2.k: units differ (mass1.x is m, mass2.k is N/m)" in msgs
    assert "connection mass1.vv -> mass2.v_in: mass1 has no variable 'vv' (did you mean v?)" in msgs
    assert "connection mass1.f -> mass2.c: mass1.f is an input, expected an output" in msgs
    assert "mass2 has no variable 'kk'" in msgs
    assert "parameter mass2.m: expected a number, got 'heavy'" in msgs
    assert len(report.problems) == 6, report.problems
    result = cli("check", str(path))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "6 problem(s):" in result.stderr
    run = cli("run", str(path))  # the execution reports the same set at once
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "6 problem(s):" in run.stderr and "units differ" in run.stderr and "'kk'" in run.stderr


LOOP = """
name = "loop"
[experiment]
stop_time = 0.005
step = 1e-3
[components.a]
fmu = "QuarterCarTire.fmu"
parameters = { x_bottom = 0.01 }
[components.b]
fmu = "QuarterCarTire.fmu"
[[connections]]
from = "a.force"
to = "b.x_top"
gain = 1e-3
[[connections]]
from = "b.force"
to = "a.x_top"
gain = 1e-3
"""


def test_algebraic_loop_spelled_and_unconnected_inputs(tmp_path):
    path = write(tmp_path, LOOP)
    report = check(load(path))
    assert report.ok, report.problems
    assert report.loops == [["a.force", "b.x_top", "b.force", "a.x_top"]]
    unconnected = {u.name: u.start for u in report.unconnected}
    assert unconnected == {"a.v_top": 0.0, "a.x_bottom": 0.01, "a.v_bottom": 0.0,
                           "b.v_top": 0.0, "b.x_bottom": 0.0, "b.v_bottom": 0.0}
    result = cli("check", str(path))
    assert result.returncode == 0, result.stderr
    assert "algebraic loop a.force -> b.x_top -> b.force -> a.x_top: solved by fixed-point iteration" in result.stdout
    assert "a.x_bottom = 0.01 m" in result.stdout
    # the run solves the loop by iteration: x_a = 1e-3 * 380.8 * (x_b - 0.01), x_b = 1e-3 * 380.8 * x_a
    df = cosim.simulate(path, progress=False)
    assert df.attrs["unconnected_inputs"] == unconnected
    k = 1e-3 * 380.8  # linear stiffness of the tire, the cubic terms are tiny here but included below
    fa, fb = df["a.force"].iloc[-1], df["b.force"].iloc[-1]
    ea, eb = 1e-3 * fb - 0.01, 1e-3 * fa  # extensions x_top - x_bottom
    assert fa == pytest.approx(380.8 * ea + 19041.0 * ea**2 + 563307.0 * ea**3, rel=1e-10)
    assert fb == pytest.approx(380.8 * eb + 19041.0 * eb**2 + 563307.0 * eb**3, rel=1e-10)
    assert abs(fa) > 0.1 * k  # nontrivial


def test_unconnected_inputs_empty_for_connected_scenarios():
    assert check(load("quarter-car")).unconnected == []
    assert check(load("oscillator-chain")).unconnected == []  # mass1.f_rate is driven with mass1.f


@pytest.mark.parametrize("edit, expect", [
    (("[components.mass2]", "[components.mass2]\nbogus_key = 3"), "components.mass2: unknown field 'bogus_key'"),
    (("[components.mass2]", "[components.mass2]\nsubstep = 4"), "components.mass2: unknown field 'substep'; did you "
                                                                 "mean substeps?"),
    (("[components.mass2]", "[components.mass2]\nisolte = true"), "components.mass2: unknown field 'isolte'; did "
                                                                   "you mean isolate?"),
    (("[components.mass2]", "[components.mass2]\ninterfac = 'me'"), "did you mean interface?"),
    (("step = 1e-3", "step = 1e-3\non_residuals = 'warn'"), "experiment: unknown field 'on_residuals'; did you mean "
                                                             "on_residual?"),
    (('to = "mass2.v_in"', 'to = "mass2.v_in"\ngian = 2.0'), "connections[0]: unknown field 'gian'; did you mean "
                                                              "gain?"),
    (('name = "osc"', 'outptus = []'), "unknown top-level field 'outptus'; did you mean outputs?"),
    (('name = "osc"', '[[ports]]\nconnect = ["mass1.a", "mass2.b"]\nconect = 1'), "ports[0]: unknown field "
                                                                                  "'conect'; did you mean connect?"),
])
def test_unknown_keys_are_refused_at_every_level_with_did_you_mean(tmp_path, edit, expect):
    """Component, experiment, connection, port and top-level tables: one line, exit 2, the closest known key."""
    path = write(tmp_path, OSC.replace(*edit, 1))
    assert edit[1] in path.read_text()
    line = user_error(cli("run", str(path)))
    assert expect in line and str(path) in line
