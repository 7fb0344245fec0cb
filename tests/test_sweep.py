"""cosim sweep (issue 14): specifications, seeds, local process pool, resume after SIGKILL, Dask LocalCluster
bit for bit against the local run, registered metrics against their direct evaluation, plots.

Real processes and real files; runs are short quarter-car drives (about 0.3-1 s each) so the default set
stays fast; the tractor runs are 1.5 s drives of the native FMUs.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.analysis.sweep import parse_distribution, parse_grid, runs
from cosim.cli import main
from cosim.errors import UserError

QC = dict(stop_time=1.0, step=1e-3)


# ------------------------------------------------------------------------------------------- specifications
def test_grid_values_and_product_order():
    g = parse_grid(["road.frequency=1:3:3", "road.kind=sine", "tire.k=1,2.5"])
    assert g == {"road.frequency": [1.0, 2.0, 3.0], "road.kind": ["sine"], "tire.k": [1, 2.5]}
    r = runs(g)
    assert len(r) == 6
    assert r[0] == {"road.frequency": 1.0, "road.kind": "sine", "tire.k": 1.0}  # one type per column: float
    assert r[1]["tire.k"] == 2.5 and r[2]["road.frequency"] == 2.0  # first name outermost


def test_monte_carlo_seeds_are_per_draw():
    d = {"tire.k": "normal(100,5)", "sprung.m": "uniform(0.5,0.9)"}
    a = runs(monte_carlo=5, dist=d, seed=3)
    b = runs(monte_carlo=8, dist=dict(reversed(d.items())), seed=3)  # more draws, other order: same first 5
    assert [x["tire.k"] for x in a] == [x["tire.k"] for x in b[:5]]
    assert [x["sprung.m"] for x in a] == [x["sprung.m"] for x in b[:5]]
    assert runs(monte_carlo=5, dist=d, seed=4)[0] != a[0]
    combined = runs({"road.frequency": [1, 2]}, monte_carlo=5, dist=d, seed=3)  # common random numbers
    assert [x["tire.k"] for x in combined[:5]] == [x["tire.k"] for x in combined[5:]] == [x["tire.k"] for x in a]


def test_distributions_moments():
    n = 4000
    for text, mean, std in (("normal(2,0.5)", 2.0, 0.5), ("uniform(1,3)", 2.0, 2 / np.sqrt(12)),
                            ("lognormal(0,0.25)", np.exp(0.25**2 / 2), np.sqrt((np.exp(0.25**2) - 1)
                                                                                 * np.exp(0.25**2)))):
        x = np.array([r["a.b"] for r in runs(monte_carlo=n, dist={"a.b": text}, seed=1)])
        assert abs(x.mean() - mean) < 4 * std / np.sqrt(n), text  # 4 standard errors
        assert abs(x.std() - std) < 0.05 * std, text
    assert parse_distribution(("uniform", 0, 1)).kind == "uniform"


@pytest.mark.parametrize("argv, message", [
    (["--grid", "road.frequencyy=1,2"], "did you mean road.frequency"),
    (["--grid", "road.frequency=1:2:0"], "empty range"),
    (["--grid", "road.frequency="], "empty list"),
    (["--grid", "road.frequency=1:2:1.5"], "whole number"),
    (["--monte-carlo", "3", "--dist", "road.frequency=normal(1,-1)"], "sigma must be > 0"),
    (["--monte-carlo", "3", "--dist", "road.frequency=uniform(2,1)"], "a < b"),
    (["--monte-carlo", "3", "--dist", "road.frequency=gamma(1,1)"], "unknown distribution"),
    (["--monte-carlo", "0", "--dist", "road.frequency=normal(1,1)"], ">= 1"),
    (["--monte-carlo", "3"], "needs at least one --dist"),
    (["--dist", "road.frequency=normal(1,1)"], "needs --monte-carlo"),
    ([], "nothing to sweep"),
    (["--grid", "road.frequency=a,b"], "expected a number"),
    (["--grid", "road.frequency=1", "--metric", "sprung.x:median"], "unknown statistic"),
    (["--grid", "road.frequency=1", "--metric", "sprung.y:max"], "not a recorded output"),
    (["--grid", "road.frequency=1", "--metric", "tension"], "not a registered metric"),
])
def test_bad_specs_exit_2_with_one_line(argv, message, capsys, tmp_path):
    assert main(["sweep", "quarter-car", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "runs").exists()


# ------------------------------------------------------------------------------------------- local runs
def test_local_sweep_results_and_failed_run(tmp_path):
    grid = {"road.frequency": [2.0, 11.0], "sprung.m": [0.694, -1.0]}  # sprung.m < 0: outside its range
    s = cosim.sweep("quarter-car", grid=grid, metrics=["sprung.x:max", "sprung.x:rms", "tire.force:min",
                                                       "tire_tension_fraction"],
                    workers=2, out=tmp_path, progress=False, **QC)
    assert list(s.columns) == ["run", "road.frequency", "sprung.m", "status", "error", "warnings", "wall_time_s",
                               "sprung.x:max", "sprung.x:rms", "tire.force:min", "tire_tension_fraction"]
    assert s["status"].tolist() == ["ok", "failed", "ok", "failed"]
    # the 11 Hz run's tyre is in tension 12 % of the time: its plausibility check is one warning, not lost
    assert s["warnings"].tolist() == [0, 0, 1, 0] and s.loc[2, "tire_tension_fraction"] > 0.05
    from cosim.analysis.sweep import run_warnings

    assert run_warnings(tmp_path, 2)[0].startswith("check tire_tension tire: 0.121 exceeds 0")
    assert run_warnings(tmp_path, 0) == [] and run_warnings(tmp_path, 1) == []
    assert "parameter sprung.m = -1.0 kg" in s.loc[1, "error"] and "must be > 0" in s.loc[1, "error"]
    assert s.loc[s.status == "failed", "sprung.x:max"].isna().all()
    assert (s.loc[s.status == "ok", "wall_time_s"] > 0).all()
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "summary.parquet"), s)
    # the metrics equal the direct evaluation of a simulate() of the same run, bit for bit
    df = cosim.simulate("quarter-car", parameters={"road.frequency": 11.0, "sprung.m": 0.694}, progress=False, **QC)
    row = s.iloc[2]
    assert row["sprung.x:max"] == df["sprung.x"].max()
    assert row["sprung.x:rms"] == float(np.sqrt(np.mean(df["sprung.x"].to_numpy() ** 2)))
    assert row["tire.force:min"] == df["tire.force"].min()
    assert row["tire_tension_fraction"] == float(np.mean(df["tire.force"].to_numpy() > 0.0)) > 0.05
    # the runs dataset: one partition per run, parameters as columns; failed runs stopped before a row
    r = pd.read_parquet(tmp_path / "runs")
    assert sorted(r["run"].astype(int).unique()) == [0, 2]
    one = r[r["run"].astype(int) == 2].sort_values("time").reset_index(drop=True)
    assert (one["road.frequency"] == 11.0).all() and (one["sprung.m"] == 0.694).all()
    np.testing.assert_array_equal(one["time"].to_numpy(), df.index.to_numpy())
    np.testing.assert_array_equal(one["sprung.x"].to_numpy(), df["sprung.x"].to_numpy())


def test_rerun_skips_complete_runs_and_adds_metrics(tmp_path):
    kw = dict(grid={"road.frequency": [2.0, 5.0]}, workers=1, out=tmp_path, progress=False, **QC)
    a = cosim.sweep("quarter-car", metrics=["sprung.x:max"], **kw)
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "runs").rglob("*.parquet")}
    b = cosim.sweep("quarter-car", metrics=["sprung.x:max", "unsprung.x:min"], **kw)  # from the stored runs
    assert stamps == {p.name: p.stat().st_mtime_ns for p in (tmp_path / "runs").rglob("*.parquet")}
    pd.testing.assert_frame_equal(a, b[a.columns])
    assert b["unsprung.x:min"].notna().all()
    c = cosim.sweep("quarter-car", metrics=["sprung.x:max"], **{**kw, "stop_time": 0.5})  # other runs: redone
    assert (c["sprung.x:max"] <= a["sprung.x:max"]).all() and not c["wall_time_s"].equals(a["wall_time_s"])


def test_resume_after_sigkill_gives_the_same_summary(tmp_path):
    out, ref = tmp_path / "killed", tmp_path / "reference"
    argv = [sys.executable, "-m", "cosim.cli", "sweep", "quarter-car", "--grid", "road.frequency=1:8:8",
            "--metric", "sprung.x:max", "--metric", "tire_tension_fraction", "--stop-time", "2", "--step", "1e-3",
            "--workers", "2", "--runtime", "python", "--out", str(out)]
    # pythonfmu units (about 1 s a run here): the kill lands with runs still to do even on a loaded machine
    # (native runs take milliseconds, and all 8 could finish between two looks)
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    try:
        while time.time() < deadline and len(list((out / "status").glob("run-*.json"))) < 2:
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, as a crash would
        proc.wait()
    done = len(list((out / "status").glob("run-*.json")))
    assert 2 <= done < 8, done
    assert not (out / "summary.parquet").exists()
    res = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"of 8 runs already complete in {out}, skipped" in res.stderr
    skipped = int(res.stderr.split("sweep quarter-car: ")[1].split(" of 8")[0])
    assert skipped >= done
    again = pd.read_parquet(out / "summary.parquet")
    full = cosim.sweep("quarter-car", grid={"road.frequency": list(np.linspace(1, 8, 8))},
                       metrics=["sprung.x:max", "tire_tension_fraction"], stop_time=2.0, step=1e-3, workers=2,
                       runtime="python", out=ref, progress=False)
    pd.testing.assert_frame_equal(again.drop(columns="wall_time_s"), full.drop(columns="wall_time_s"))
    a = pd.read_parquet(out / "runs").sort_values(["run", "time"]).reset_index(drop=True)
    b = pd.read_parquet(ref / "runs").sort_values(["run", "time"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(a, b)
    assert len(a) == 8 * 2001


def test_cli_sweep_writes_summary_and_plots(tmp_path):
    out = tmp_path / "s"
    code = main(["sweep", "quarter-car", "--grid", "road.frequency=2,11", "--monte-carlo", "3", "--dist",
                 "road.amplitude=uniform(0.005,0.015)", "--seed", "7", "--metric", "sprung.x:max", "--stop-time",
                 "0.5", "--step", "1e-3", "--workers", "2", "--runtime", "native", "--out", str(out), "--plot",
                 str(out / "summary.png")])
    assert code == 0
    s = pd.read_parquet(out / "summary.parquet")
    assert len(s) == 6 and (s.status == "ok").all()
    assert s["road.amplitude"].tolist()[:3] == s["road.amplitude"].tolist()[3:]
    assert (out / "summary.png").stat().st_size > 10_000 and (out / "summary-scatter.png").stat().st_size > 10_000
    spec = json.loads((out / "sweep.json").read_text())
    assert spec["runs"] == 6 and spec["seed"] == 7 and spec["runtime"] == "native"


def test_cli_sweep_names_the_runs_with_warnings_and_resume_keeps_them(tmp_path, capsys):
    """A run whose plausibility check fails (the quarter car's tyre in tension at 11 Hz) is ok with one warning:
    the summary counts it, the CLI prints its line on stderr and counts it in its last line, the record keeps it.
    Beside it: re-running skips both runs and says the same; a record of an earlier version (no warnings in it:
    its checks unknown) runs again, and then has its warning."""
    out = tmp_path / "s"
    argv = ["sweep", "quarter-car", "--grid", "road.frequency=2,11", "--stop-time", "1.0", "--step", "1e-3",
            "--workers", "1", "--runtime", "native", "--out", str(out)]
    assert main(argv) == 0
    first = capsys.readouterr()
    assert "cosim: warning: run 1: check tire_tension tire: 0.121 exceeds 0" in first.err
    assert "(2 runs, 0 failed, 1 with warnings)" in first.out
    assert pd.read_parquet(out / "summary.parquet")["warnings"].tolist() == [0, 1]
    assert main(argv) == 0
    again = capsys.readouterr()
    assert "2 of 2 runs already complete" in again.err and "(2 runs, 0 failed, 1 with warnings)" in again.out
    record = out / "status" / "run-1.json"
    old = json.loads(record.read_text())
    del old["warnings"]
    record.write_text(json.dumps(old))
    assert main(argv) == 0
    third = capsys.readouterr()
    assert "1 of 2 runs already complete" in third.err and "cosim: warning: run 1:" in third.err
    assert len(json.loads(record.read_text())["warnings"]) == 1


# ------------------------------------------------------------------------------------------- FMU reuse
def _resolved(scenario: str, runtime: str):
    from cosim.describe.checks import read_infos
    from cosim.describe.scenario import load

    system = load(scenario)
    for comp, info in read_infos(system, runtime)[0].items():
        system.components[comp].fmu = str(Path(info.path).resolve())
    return system


def _run(system, pool, parameters, stop_time, **options):
    from cosim.run.execution import Execution

    ex = Execution(system, stop_time=stop_time, parameters=parameters, pool=pool, **options)
    with ex:
        ex.initialize()
        ex.run()
        return ex.result()


@pytest.mark.parametrize("runtime", ["native", "python"])
def test_reset_units_give_bit_identical_results(runtime):
    """Units kept in a UnitPool and re-initialized with fmi2Reset give every value of a fresh run, through
    parameter changes that move the static equilibrium (masses), rebuild tables (ISO road class) and change
    the road's axle delays (speed), and after a run that failed in initialization."""
    from cosim.errors import SimulationError
    from cosim.fmi.unit import UnitPool

    stop = 1.0 if runtime == "native" else 0.2
    system = _resolved("tractor-semitrailer", runtime)
    cases = [{"vehicle.speed": 12.0},
             {"vehicle.speed": 25.0, "tractor.M1": 7000.0, "road.kind": "iso8608", "road.road_class": "C"},
             {"vehicle.speed": 12.0}]
    pool = UnitPool()
    reused = [_run(system, pool, p, stop) for p in cases]
    assert pool.created == 12 and pool.reused == 24
    for p, got in zip(cases, reused):
        pd.testing.assert_frame_equal(got, _run(system, None, p, stop), check_exact=True)
    assert not reused[0].equals(reused[1])
    with pytest.raises(SimulationError, match="cannot read table file"):  # fails in initialization
        _run(system, pool, {"road.kind": "table", "road.table_file": "/nonexistent/road.csv"}, stop)
    pd.testing.assert_frame_equal(_run(system, pool, cases[1], stop), reused[1], check_exact=True)
    assert pool.created == 13  # the unit that logged the error was freed and instantiated again, the others reset
    pool.close()


def test_pool_keeps_the_preflight_and_plan_per_structure_only():
    """A pool serves a run the preflight (links, recorded variables, checks) and the exchange plan of an earlier
    run only for an equal System, the same outputs and the same names of parameters: each of these runs equals a
    run on new instances, bit for bit, whatever the pool kept before."""
    import copy

    from cosim.fmi.unit import UnitPool

    system = _resolved("quarter-car", "native")
    pool = UnitPool()
    first = _run(system, pool, {"sprung.m": 0.694}, 0.2)
    second = _run(system, pool, {"sprung.m": 0.9}, 0.2)  # parameter value only: kept preflight and plan
    # model descriptions, preflight, exchange plan, the power monitor's bonds, the result storage and layout, the
    # compiled loop's tables (every step in C, its start-up window too: no compiled reads of Python steps)
    assert pool.planned == 1 and set(pool.plans(system)) >= {("described", "auto"), ("wiring",), ("power bonds",),
                                                             ("rows",), ("layout",), ("fastloop",)}
    assert not {("power",), ("rates",)} & set(pool.plans(system))
    rows = {k for k in pool.plans(system) if k[0] == "start-up rows"}  # the weights of the window and its start-up
    assert len(pool.plans(system)) == 7 + len(rows) and len(rows) == 2
    pd.testing.assert_frame_equal(second, _run(system, None, {"sprung.m": 0.9}, 0.2), check_exact=True)
    assert not first.equals(second)
    changed = copy.deepcopy(system)  # another structure: fewer outputs, another scenario parameter
    changed.outputs = ["sprung.x", "unsprung.x"]
    changed.components["road"].parameters["amplitude"] = 0.02
    got = _run(changed, pool, {"sprung.m": 0.9}, 0.2)
    assert list(got.columns) == ["sprung.x", "unsprung.x"]
    pd.testing.assert_frame_equal(got, _run(changed, None, {"sprung.m": 0.9}, 0.2), check_exact=True)
    more = _run(system, pool, {"sprung.m": 0.9, "tire.c": 120.0}, 0.2)  # another parameter name set
    pd.testing.assert_frame_equal(more, _run(system, None, {"sprung.m": 0.9, "tire.c": 120.0}, 0.2),
                                  check_exact=True)
    pool.close()


def test_pool_keeps_the_hinge_set_and_bonds_for_the_same_units_only():
    """The tractor's hinge set and power bonds (names, indices, the units' blocks) are the last run's while the
    pool hands out the very same (reset) units, and new once one unit is instantiated anew; each run equals a run
    on new instances, bit for bit."""
    from cosim.errors import SimulationError
    from cosim.fmi.unit import UnitPool

    system = _resolved("tractor-semitrailer", "native")
    pool = UnitPool()
    kept = []
    for p in ({"vehicle.speed": 12.0}, {"vehicle.speed": 20.0}, "fail", {"vehicle.speed": 20.0}):
        if p == "fail":  # the road unit logs an error: freed, the next run instantiates it anew
            with pytest.raises(SimulationError):
                _run(system, pool, {"road.kind": "table", "road.table_file": "/nonexistent/road.csv"}, 0.2)
            continue
        got = _run(system, pool, p, 0.2)
        plans = pool.plans(system)
        kept.append((plans["hinge set",]["set"], plans["power bonds",]["bonds"]))
        pd.testing.assert_frame_equal(got, _run(system, None, p, 0.2), check_exact=True)
    assert kept[0][0] is kept[1][0] and kept[0][1] is kept[1][1]  # same units: kept
    assert kept[2][0] is not kept[1][0] and kept[2][1] is not kept[1][1]  # a new road unit: built anew
    assert pool.created == 13
    pool.close()


def _same_result(got, fresh):
    """Every value, column, dtype and the metadata (but the run's wall time) of two results."""
    pd.testing.assert_frame_equal(got, fresh, check_exact=True)
    assert set(got.attrs) == set(fresh.attrs)
    for key in got.attrs:
        if key != "wall_time_s":
            assert got.attrs[key] == fresh.attrs[key], key


def test_pool_keeps_the_result_layout_only_for_equal_columns_and_checks():
    """A pooled run serves the result layout (columns, SI units, types, storage rows, checked columns) of an
    earlier run only when everything it is made of is equal: each run below changes one dependency (a parameter,
    twice the step, power columns shown, other outputs, a decimated result, another method) after a run that
    kept a layout, and equals a run on new instances, every value and the metadata. A run's metadata is its own:
    changing one result's attrs leaves the next run's as they were. Decimated runs (``every`` > 1) write into
    the arrays of the last one (decimated rows, batch, checked columns), with another parameter and twice the
    step too."""
    from cosim.fmi.unit import UnitPool

    system = _resolved("tractor-semitrailer", "native")
    pool = UnitPool()
    base = {"vehicle.speed": 12.0}
    cases = [({}, base), ({}, {"vehicle.speed": 21.0}), ({"step": 2e-3}, base), ({"power": True}, base), ({}, base),
             ({"outputs": ["tractor.z", "trailer.z", "front_tire.force"]}, base), ({"every": 3}, base),
             ({"every": 3}, {"vehicle.speed": 21.0}), ({"every": 2, "step": 2e-3}, base),
             ({"method": "baumgarte"}, base), ({}, base)]
    layouts, decimated = [], []
    for options, parameters in cases:
        got = _run(system, pool, parameters, 0.2, **options)
        plans = pool.plans(system)
        layouts.append(plans["layout",])
        decimated.append([id(plans.get(("rows", part))) for part in ("decimated", "batch", "checked")])  # not held
        _same_result(got, _run(system, None, parameters, 0.2, **options))
        got.attrs["types"]["tractor.z"] = "Integer"  # a user's change of one result's metadata
        got.attrs["units"]["tractor.z"] = "ft"
        del got  # nothing holds this run's rows now
    first, power, plain, outputs = layouts[0], layouts[3], layouts[4], layouts[5]
    assert layouts[1] is first and layouts[2] is first  # a parameter value, the step: the same columns
    assert power is not first and "bond.front_tire.top--front_axle.bottom.power" in power["columns"]
    assert plain is not power and outputs is not plain and outputs["columns"][:3] == cases[5][0]["outputs"]
    # decimated runs write into the last decimated run's arrays (nothing holds them): the same three arrays
    assert decimated[6] == decimated[7] and id(None) not in decimated[6]
    assert decimated[8][2] == decimated[7][2]  # twice the step: fewer points fit the checked columns' array
    pool.close()


def test_pool_instantiates_units_whose_reset_is_not_known_complete():
    import dataclasses

    from cosim.fmi.unit import UnitPool

    system = _resolved("quarter-car", "native")
    pool = UnitPool()
    info = pool.info(system.components["sprung"].fmu)
    assert info.resets_completely and pool.info(system.components["sprung"].fmu) is info
    other = dataclasses.replace(info, generation_tool="SomeTool 1.0")  # a third-party FMU: reset not trusted
    assert not other.resets_completely
    for _ in range(2):
        pool.give(pool.take("sprung", other))
    assert (pool.created, pool.reused) == (2, 0)
    for _ in range(2):
        pool.give(pool.take("sprung", info))
    assert (pool.created, pool.reused) == (3, 1)
    pool.close()


def test_sweep_with_and_without_reuse_bit_for_bit(tmp_path):
    kw = dict(grid={"road.frequency": [2.0, 11.0, 2.0], "sprung.m": [0.694, -1.0]}, metrics=["sprung.x:max"],
              workers=1, progress=False, runtime="native", **QC)
    a = cosim.sweep("quarter-car", out=tmp_path / "a", **kw)
    b = cosim.sweep("quarter-car", out=tmp_path / "b", reuse=False, **kw)
    pd.testing.assert_frame_equal(a.drop(columns="wall_time_s"), b.drop(columns="wall_time_s"))
    ra = pd.read_parquet(tmp_path / "a" / "runs").sort_values(["run", "time"]).reset_index(drop=True)
    rb = pd.read_parquet(tmp_path / "b" / "runs").sort_values(["run", "time"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(ra, rb)
    assert a["status"].tolist() == ["ok", "failed"] * 3


# ------------------------------------------------------------------------------------------- registered metrics
def test_tractor_metrics_equal_the_report():
    from cosim.systems.tractor_semitrailer.report import loads_and_ride

    s = cosim.sweep("tractor-semitrailer", grid={"vehicle.speed": [25.0], "road.fade_in": [10.0]},
                    metrics=["dlc.front", "dlc.rear", "dlc.trailer", "iso2631.vertical", "iso2631.fore-aft"],
                    stop_time=1.5, workers=1, runtime="native", progress=False)
    r = loads_and_ride({"vehicle.speed": 25.0}, stop_time=1.5)  # pythonfmu FMUs, fade-in 10 m by default
    got = s.iloc[0]
    # native against pythonfmu FMUs of the same units: equal to 1e-12 relative
    np.testing.assert_allclose([got["dlc.front"], got["dlc.rear"], got["dlc.trailer"]], r.dlc, rtol=1e-12)
    np.testing.assert_allclose([got["iso2631.vertical"], got["iso2631.fore-aft"]],
                               [r.weighted_rms["vertical"], r.weighted_rms["fore-aft"]], rtol=1e-12)
    assert 0.05 < got["dlc.rear"] < 1.0


def test_tractor_dlc_metrics_alone_are_the_report_dlc_without_the_ride(monkeypatch):
    """The dlc.* metrics alone take the DLC without the ride's filters (dlc_from_result, 0.6 against 5.8 ms a 10 s
    run): the same bits as loads_from_result's dlc, for every axle; after the ride's evaluation, its dlc. Beside it
    a drive too short for the settling time is the one-line error of the report."""
    import importlib

    from cosim.describe.registry import metrics
    from cosim.errors import UserError

    report = importlib.import_module("cosim.systems.tractor_semitrailer.report")
    settings = {"vehicle.speed": 25.0}
    df = cosim.simulate("tractor-semitrailer", stop_time=1.5, runtime="native", progress=False, parameters=settings)
    full = report.loads_from_result(df, settings).dlc
    registered = metrics("tractor-semitrailer")
    dlc = [f"dlc.{axle}" for axle in ("front", "rear", "trailer")]
    with monkeypatch.context() as m:
        m.setattr(report, "loads_from_result", lambda *a, **k: pytest.fail("the ride evaluated for dlc.* alone"))
        alone = np.array([registered[name](df, parameters=settings) for name in dlc])
    assert alone.tobytes() == full.tobytes() and 0.05 < alone[1] < 1.0
    again = df.copy()  # a new result: the ride first (iso2631.*), then dlc.* take its values
    ride = registered["iso2631.vertical"](again, parameters=settings)
    assert np.array([registered[name](again, parameters=settings) for name in dlc]).tobytes() == full.tobytes()
    assert ride == report.loads_from_result(again, settings).weighted_rms["vertical"]
    short = cosim.simulate("tractor-semitrailer", stop_time=1.0, runtime="native", progress=False)
    with pytest.raises(UserError, match="too few samples after the settling time 1.0 s"):
        registered["dlc.rear"](short, parameters={})


# ------------------------------------------------------------------------------------------- Dask
@pytest.mark.parametrize("runtime", ["native", "python"])
def test_dask_local_cluster_bit_for_bit(tmp_path, runtime):
    distributed = pytest.importorskip("distributed")
    kw = dict(grid={"road.frequency": [1.0, 2.0, 11.0]}, monte_carlo=2, dist={"road.amplitude": "uniform(0.005,0.02)"},
              metrics=["sprung.x:max", "tire_tension_fraction"], runtime=runtime, progress=False, **QC)
    local = cosim.sweep("quarter-car", workers=2, out=tmp_path / "local", **kw)
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        remote = cosim.sweep("quarter-car", client=client, out=tmp_path / "dask", **kw)
        workers = {json.loads(p.read_text())["worker"] for p in (tmp_path / "dask" / "status").glob("*.json")}
    pd.testing.assert_frame_equal(local.drop(columns="wall_time_s"), remote.drop(columns="wall_time_s"))
    a = pd.read_parquet(tmp_path / "local" / "runs").sort_values(["run", "time"]).reset_index(drop=True)
    b = pd.read_parquet(tmp_path / "dask" / "runs").sort_values(["run", "time"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(a, b)  # bit for bit: exact equality of every value
    assert len(workers) >= 1 and all(w.split(":")[1] != str(os.getpid()) for w in workers)


def test_user_error_is_raised_by_the_api():
    with pytest.raises(UserError, match="empty range"):
        cosim.sweep("quarter-car", grid=parse_grid(["road.frequency=1:2:0"]))


def test_summary_paths_are_reported(tmp_path):
    s = cosim.sweep("quarter-car", grid={"road.frequency": [2.0]}, workers=1, progress=False, out=tmp_path, **QC)
    assert Path(s.attrs["out"]) == tmp_path and (tmp_path / "runs" / "run=0" / "part-0.parquet").exists()


def test_pooled_runs_reuse_the_result_storage_only_when_nothing_holds_it():
    """The engine writes a pooled run's rows into the storage the pool kept from an earlier run only when no
    frame (or view) of that run is alive and the run fits (another stop time, twice the step); a held frame keeps
    its values. Each run equals a run on new instances, bit for bit."""
    from cosim.fmi.unit import UnitPool

    system = _resolved("quarter-car", "native")
    pool = UnitPool()
    first = _run(system, pool, {"sprung.m": 0.694}, 0.2)
    held = first.copy(deep=True)
    kept = pool.plans(system)["rows",]
    assert np.shares_memory(first.to_numpy(), kept)
    second = _run(system, pool, {"sprung.m": 0.9}, 0.2)  # first is alive: a new storage
    assert not np.shares_memory(second.to_numpy(), kept)
    pd.testing.assert_frame_equal(first, held, check_exact=True)
    del first, kept
    storage = id(pool.plans(system)["rows",])  # second's
    del second
    shorter = _run(system, pool, {"sprung.m": 0.8}, 0.1003)  # not a multiple of the step: its rows in second's
    assert id(pool.plans(system)["rows",]) == storage
    pd.testing.assert_frame_equal(shorter, _run(system, None, {"sprung.m": 0.8}, 0.1003), check_exact=True)
    del shorter
    coarse = _run(system, pool, {"sprung.m": 0.8}, 0.2, step=2e-4)  # twice the step
    assert id(pool.plans(system)["rows",]) == storage
    pd.testing.assert_frame_equal(coarse, _run(system, None, {"sprung.m": 0.8}, 0.2, step=2e-4),
                                  check_exact=True)
    del coarse
    longer = _run(system, pool, {"sprung.m": 0.8}, 0.3)  # more rows than the storage holds: a new one
    assert id(pool.plans(system)["rows",]) != storage
    pd.testing.assert_frame_equal(longer, _run(system, None, {"sprung.m": 0.8}, 0.3), check_exact=True)
    pool.close()

