"""One run configuration (cosim.run.config): every RunConfig option has a `cosim run` flag (or a stated reason it is
Python-only) that sets it, reaches an Execution when set to a non-default value, and is checked in one line."""

from __future__ import annotations

import dataclasses
import inspect

import pandas as pd
import pytest
from test_checkpoint import Crash

import cosim
from cosim import RunConfig
from cosim.cli import parser, run_config
from cosim.describe.scenario import load
from cosim.errors import SimulationError, UserError
from cosim.io.observers import CsvWriter, ParquetWriter, ProgressBar, Recorder
from cosim.run.config import DEFAULTS, OPTIONS, cli_flags, documentation, python_only
from cosim.run.execution import Execution
from cosim.run.realtime import LiveView

# one non-default command-line value per flag, and the RunConfig value it must give
CLI_VALUES = {
    "stop_time": (["--stop-time", "0.3"], 0.3), "step": (["--step", "2e-4"], 2e-4),
    "method": (["--method", "gauss-seidel"], "gauss-seidel"),
    "parameters": (["--set", "road.amplitude=0.02"], {"road.amplitude": "0.02"}),
    "outputs": (["--outputs", "sprung.x"], ["sprung.x"]), "record": (["--record", "unsprung.x"], ["unsprung.x"]),
    "input": (["--input", "t.csv"], "t.csv"), "start_time": (["--start-time", "0.1"], 0.1),
    "extrapolation": (["--extrapolation", "1"], 1), "out": (["--out", "r.csv"], "r.csv"),
    "progress": (["--no-progress"], False), "every": (["--every", "3"], 3),
    "substeps": (["--substeps", "tire=2"], {"tire": 2}), "rtol": (["--rtol", "1e-5"], 1e-5),
    "atol": (["--atol", "1e-7"], 1e-7), "min_step": (["--min-step", "1e-6"], 1e-6),
    "max_step": (["--max-step", "1e-3"], 1e-3), "control": (["--control", "energy"], "energy"),
    "on_residual": (["--on-residual", "warn"], "warn"), "discard": (["--discard", "fail"], "fail"),
    "power": (["--power"], True), "runtime": (["--runtime", "python"], "python"), "isolate": (["--isolate"], True),
    "isolate_shared": (["--isolate-shared"], True), "isolate_cores": (["--isolate-cores", "all"], "all"),
    "call_timeout": (["--call-timeout", "5"], 5.0), "memory_limit": (["--memory-limit", "100"], 100.0),
    "checkpoint": (["--checkpoint", "c.ck"], "c.ck"), "checkpoint_every": (["--checkpoint-every", "7"], 7.0),
    "resume": (["--resume", "c.ck"], "c.ck"), "real_time": (["--real-time", "4"], 4.0),
    "live": (["--live", "sprung.x", "unsprung.x"], ["sprung.x", "unsprung.x"]),
}


def test_every_option_has_a_cli_flag_or_a_reason_and_the_flag_sets_it():
    flags, only, docs = cli_flags(), python_only(), documentation()
    assert set(flags) | set(only) == set(OPTIONS) and not set(flags) & set(only)
    assert all(len(reason) > 10 for reason in only.values()), only  # a reason, not a placeholder
    assert all(docs[name] for name in OPTIONS)
    cli = parser()
    run = cli._subparsers._group_actions[0].choices["run"]
    declared = {s for action in run._actions for s in action.option_strings}
    assert set(flags.values()) <= declared
    assert set(CLI_VALUES) == set(flags)  # this test covers every flag
    for name, (argv, expected) in CLI_VALUES.items():
        args = cli.parse_args(["run", "quarter-car", *argv])
        config = run_config(args)
        assert getattr(config, name) == expected != DEFAULTS[name], name
        others = {k: v for k, v in config.changed().items() if k != name}
        assert others == {}, (name, others)  # the flag sets its option and nothing else


def test_fmi3_flag_gives_runtime_native3():
    assert run_config(parser().parse_args(["run", "quarter-car", "--runtime", "native", "--fmi", "3"])).runtime \
        == "native3"


def test_simulate_signature_is_runconfigs_fields():
    params = inspect.signature(cosim.simulate).parameters
    assert list(params)[:2] == ["scenario", "config"]
    assert {k: p.default for k, p in list(params.items())[2:]} == DEFAULTS
    assert [f.name for f in dataclasses.fields(RunConfig)] == list(params)[2:]


def _checkpoint(tmp_path):
    ck = tmp_path / "run.ck"
    with pytest.raises(SimulationError, match="crash"):
        cosim.simulate("quarter-car", stop_time=0.3, progress=False, checkpoint=ck, checkpoint_every=0.002,
                       observers=[Crash(0.2)])
    return ck


def test_every_option_reaches_the_execution(tmp_path):
    """Each option set to a non-default value, in groups that go together (a checkpoint needs a fixed-step method
    in process, rtol a variable-step one, on_residual a hinge), arrives where the execution uses it."""
    table = tmp_path / "t.csv"
    pd.DataFrame({"time": [0.0, 1.0]}).to_csv(table, index=False)
    mine = Recorder(1)
    fixed = dict(stop_time=0.3, step=2e-4, method="gauss-seidel", parameters={"road.amplitude": 0.02},
                 outputs=["sprung.x"], record=["unsprung.x"], input=str(table), start_time=0.1, extrapolation=1,
                 out=str(tmp_path / "r.parquet"), observers=[mine], progress=False, every=3, substeps={"tire": 2},
                 min_step=1e-6, discard="fail", power=True, runtime="python", call_timeout=5.0, memory_limit=100.0,
                 checkpoint=str(tmp_path / "c.ck"), checkpoint_every=7.0, real_time=4.0, live=["road.x"])
    variable = dict(method="adaptive", rtol=1e-5, atol=1e-7, max_step=1e-3, control="energy", isolate=True,
                    isolate_shared=True, isolate_cores="one", progress=True)
    hinge = dict(method="constraint", on_residual="warn")
    resume = dict(resume=str(_checkpoint(tmp_path)))
    groups = [("quarter-car", fixed), ("quarter-car", variable), ("hinge-pitch", hinge), ("quarter-car", resume)]
    covered = set().union(*(g for _, g in groups))
    assert covered == set(OPTIONS)
    arrived = {}
    for scenario, options in groups:
        ex = Execution(load(scenario), RunConfig(**options))
        assert ex.config.changed().keys() >= options.keys() - {"progress"} or options.get("progress")
        kinds = [type(o) for o in ex.observers]
        alg = ex.algorithm
        checks = {
            "stop_time": ex.stop_time == 0.3, "step": ex.step_size == 2e-4,
            "method": alg.name == options.get("method", alg.name),
            "parameters": ex.parameters.get("road.amplitude") == 0.02,
            "outputs": ex.record[0] == ("sprung", "x"),
            "record": ("unsprung", "x") in ex.record and ("road", "x") in ex.record,  # live adds road.x
            "input": str(ex.input) == str(table), "start_time": ex.start_time == 0.1 and ex.clock.time == 0.1,
            "extrapolation": ex.extrapolation == 1, "out": ParquetWriter in kinds and CsvWriter not in kinds,
            "observers": mine in ex.observers, "progress": ProgressBar not in kinds, "every": ex.recorder.every == 3,
            "substeps": ex.substeps == {"tire": 2}, "min_step": ex.min_step == 1e-6, "discard": ex.discard == "fail",
            "power": ex.power is True, "runtime": ex.runtime_requested == "python" and ex.runtime == "python",
            "call_timeout": ex.call_timeout == 5.0, "memory_limit": ex.memory_limit == 100.0,
            "checkpoint": ex.checkpoint is not None and ex.checkpoint.path == tmp_path / "c.ck",
            "checkpoint_every": ex.checkpoint is not None and ex.checkpoint.every == 7.0,
            "real_time": ex.pacer is not None and ex.pacer.factor == 4.0, "live": LiveView in kinds,
        } if options is fixed else {
            "method": alg.name == "adaptive", "rtol": alg.rtol == 1e-5, "atol": alg.atol == 1e-7,
            "max_step": alg.max_step == 1e-3, "control": alg.control == "energy",
            "isolate": ex.isolated == set(ex.system.components), "progress": ProgressBar in kinds,
            "isolate_shared": ex.isolate_shared is True, "isolate_cores": ex.config.isolate_cores == "one",
        } if options is variable else {
            "method": alg.name == "constraint", "on_residual": alg.on_residual == "warn",
        } if options is hinge else {
            "resume": ex.resumed is not None and ex.resumed["step"] > 0 and ex.stop_time == 0.3,
        }
        for name, ok in checks.items():
            assert ok, f"{scenario}: option {name} did not arrive"
            arrived[name] = True
    assert set(arrived) == set(OPTIONS)


@pytest.mark.parametrize("options, message", [
    ({"step": -1.0}, "step must be a positive number of seconds, got -1.0"),
    ({"every": 0}, "every must be a whole number >= 1, got 0"),
    ({"discard": "skip"}, "discard must be one of retry, fail, got 'skip'"),
    ({"outputs": "sprung.x"}, "outputs must be a list of 'component.variable' names"),
    ({"runtime": "fast"}, "runtime must be one of auto, python, native, native3"),
    ({"stoptime": 1.0}, "unknown run option 'stoptime'; did you mean stop_time"),
    ({"progress": "no"}, "progress must be True or False"),
    ({"real_time": 0}, "--real-time: FACTOR must be a positive number"),
])
def test_bad_options_are_one_line_naming_the_option(options, message):
    with pytest.raises(UserError, match=message.replace("(", r"\(").replace(")", r"\)")) as exc:
        cosim.simulate("quarter-car", **options)
    assert "\n" not in str(exc.value)


def test_config_and_keywords_give_the_same_bits():
    """simulate(config) and simulate(**keywords) are one path; keywords override the config."""
    config = RunConfig(stop_time=0.2, step=5e-4, progress=False, parameters={"road.amplitude": 0.03})
    a = cosim.simulate("quarter-car", config)
    b = cosim.simulate("quarter-car", stop_time=0.2, step=5e-4, progress=False, parameters={"road.amplitude": 0.03})
    c = cosim.simulate("quarter-car", config, stop_time=0.1)
    assert a.to_numpy().tobytes() == b.to_numpy().tobytes() and len(a) == 401
    assert c.index[-1] == pytest.approx(0.1, abs=1e-12)


def test_sweep_takes_the_run_options_and_refuses_the_per_run_ones(tmp_path):
    """A RunConfig option the sweep had no keyword for (base parameters, extrapolation) reaches every run: the
    metric equals the one of simulate with the same options, bit for bit; options of one interactive run are
    refused in one line before any run."""
    with pytest.raises(UserError, match="sweep: option live applies to one run"):
        cosim.sweep("quarter-car", grid={"road.frequency": [2.0]}, live=["sprung.x"], progress=False)
    options = dict(stop_time=0.2, parameters={"road.amplitude": 0.02}, extrapolation=1)
    s = cosim.sweep("quarter-car", grid={"road.frequency": [3.0]}, metrics=["sprung.x:max"], workers=1,
                    progress=False, out=tmp_path / "s", runtime="python", **options)
    df = cosim.simulate("quarter-car", progress=False, runtime="python",
                        **{**options, "parameters": {"road.amplitude": 0.02, "road.frequency": 3.0}})
    assert s["status"].tolist() == ["ok"]
    assert s["sprung.x:max"].iloc[0] == df["sprung.x"].max()
    default = cosim.simulate("quarter-car", progress=False, runtime="python", stop_time=0.2,
                             parameters={"road.frequency": 3.0})
    assert default["sprung.x"].max() != df["sprung.x"].max()  # the options changed the result


def test_cli_flags_reach_the_run(tmp_path):
    """`cosim run` with flags that had no CLI before (--every, --start-time): the result file shows them."""
    import subprocess
    import sys

    out = tmp_path / "r.csv"
    res = subprocess.run([sys.executable, "-m", "cosim.cli", "run", "quarter-car", "--start-time", "0.1",
                          "--stop-time", "0.2", "--every", "10", "--no-progress", "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    t = pd.read_csv(out)["time"].to_numpy()
    assert t[0] == pytest.approx(0.1, abs=1e-12) and len(t) == 101 and t[1] - t[0] == pytest.approx(1e-3, rel=1e-9)
