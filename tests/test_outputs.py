"""Nothing computed is lost: output paths checked before the run, one-line errors, results written to
``FILE.part`` and renamed into place, Ctrl-C / SIGTERM keep the rows so far, plot failures keep the results.
All through the real command line in subprocesses."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest


def cosim(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


def read(path: Path) -> pd.DataFrame:
    return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)


def blocked(tmp_path: Path) -> Path:
    """A folder no file can be written into: under a regular file (binds root too)."""
    (tmp_path / "plain-file").write_text("x")
    return tmp_path / "plain-file" / "sub"


COMMANDS = {
    "run --out": lambda d: ["run", "quarter-car", "--stop-time", "0.01", "--out", str(d / "r.csv")],
    "run --out parquet": lambda d: ["run", "quarter-car", "--stop-time", "0.01", "--out", str(d / "r.parquet")],
    "run --plot": lambda d: ["run", "quarter-car", "--stop-time", "0.01", "--plot", str(d / "r.png")],
    "export --ssp": lambda d: ["export", "quarter-car", "--ssp", str(d / "q.ssp")],
    "build --out": lambda d: ["build", "--out", str(d / "fmus")],
    "report --plot-dir": lambda d: ["report", "tractor-semitrailer", "--plot-dir", str(d / "plots")],
    "bode --plot-dir": lambda d: ["bode", "tractor-semitrailer", "--plot-dir", str(d / "plots")],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_impossible_output_path_is_one_line_exit_2(command, tmp_path):
    res = cosim(*COMMANDS[command](blocked(tmp_path)))
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    option = command.split()[1]
    assert lines[0].startswith(f"cosim: error: {option} ") and "plain-file is a file, not a folder" in lines[0]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders (the impossible-path test binds)")
@pytest.mark.parametrize("command", ["run --out", "run --plot", "export --ssp", "report --plot-dir"])
def test_read_only_folder_is_one_line_exit_2(command, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        res = cosim(*COMMANDS[command](ro))
    finally:
        ro.chmod(0o755)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "cannot write into" in res.stderr and "Traceback" not in res.stderr


def test_unknown_result_suffix_is_refused_before_the_run(tmp_path):
    res = cosim("run", "quarter-car", "--out", str(tmp_path / "r.txt"))
    assert res.returncode == 2
    assert res.stderr.strip() == (f"cosim: error: --out {tmp_path / 'r.txt'}: unknown result format '.txt'; "
                                  "name the file .csv or .parquet")
    assert not list(tmp_path.iterdir())


def test_csv_units_sidecar_and_no_part_file_left(tmp_path):
    from cosim.io.outputs import read_units

    out = tmp_path / "q.csv"
    res = cosim("run", "quarter-car", "--stop-time", "0.01", "--step", "1e-3", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.csv", "q.units.json"]
    assert out.read_text().splitlines()[1].split(",")[0] == "0.0"  # one header line, then numbers
    units = json.loads((tmp_path / "q.units.json").read_text())
    assert units["time"] == "s" and units["sprung.x"] == "m" and set(units) == set(pd.read_csv(out).columns)
    assert read_units(out) == units


def test_parquet_is_streamed_in_row_groups_with_units(tmp_path):
    import pyarrow.parquet as pq

    import cosim

    out = tmp_path / "q.parquet"
    df = cosim.simulate("quarter-car", stop_time=2.0, step=1e-4, out=out, progress=False)
    f = pq.ParquetFile(out)
    assert f.metadata.num_row_groups == 3  # 20001 rows in groups of 8192
    assert json.loads(f.schema_arrow.metadata[b"cosim.units"])["sprung.x"] == "m"
    back = pd.read_parquet(out)
    assert back["time"].tolist() == df.index.tolist() and back["sprung.x"].tolist() == df["sprung.x"].tolist()


def test_parquet_merged_row_groups_are_whole_whatever_the_row_group_files(tmp_path):
    """The merged file, written beside the row-group files by the writer thread, has row groups of rows_per_group
    rows (the last shorter) with every row in order, also when a slow run's once-a-second flush cut a short
    row-group file (here 35 rows, after a 1.1 s pause); the units are in its schema and no FILE.part is left."""
    import numpy as np
    import pyarrow.parquet as pq

    from cosim.io.observers import ParquetWriter

    out = tmp_path / "r.parquet"
    rows = np.column_stack([np.arange(350) * 1e-3, np.random.default_rng(1).normal(size=(350, 2))])
    w = ParquetWriter(out, rows_per_group=100)
    w.start(["a.x", "b.f"], {"a.x": "m", "b.f": "N"}, {})
    w.record_block(rows[:130])  # a file of 100 rows, 30 held
    time.sleep(1.1)
    w.record_block(rows[130:135])  # 35 rows, flushed by the time since the last file
    w.record_block(rows[135:])  # two files of 100, 15 held for finish
    w.finish()
    meta = pq.ParquetFile(out).metadata
    assert [meta.row_group(i).num_rows for i in range(meta.num_row_groups)] == [100, 100, 100, 50]
    back = pd.read_parquet(out)
    assert back.columns.tolist() == ["time", "a.x", "b.f"] and np.array_equal(back.to_numpy(), rows)
    assert json.loads(pq.ParquetFile(out).schema_arrow.metadata[b"cosim.units"]) == {"time": "s", "a.x": "m",
                                                                                    "b.f": "N"}
    assert not (tmp_path / "r.parquet.part").exists()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_signal_mid_run_keeps_the_rows_so_far(sig, suffix, tmp_path):
    out = tmp_path / f"x{suffix}"
    part = tmp_path / f"x{suffix}.part"
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "quarter-car", "--stop-time", "120",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    def started() -> bool:  # the run has written rows: a CSV's lines, a Parquet folder's first row group
        if suffix == ".parquet":
            return part.is_dir() and any(part.glob("*.parquet"))
        return part.exists() and part.stat().st_size > 20_000

    while not started() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert started(), "no rows written in 120 s"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    lines = err.strip().splitlines()
    name = "SIGINT" if sig == signal.SIGINT else "SIGTERM"
    assert len(lines) == 1 and lines[0].startswith(f"cosim: interrupted by {name} at t=") and str(out) in lines[0]
    df = read(out)
    rows = int(lines[0].split("; ")[1].split()[0])
    assert len(df) == rows > 100 and 0 < df["time"].iloc[-1] < 120
    assert df["time"].diff().iloc[1:].max() == pytest.approx(1e-4, rel=1e-9)  # consecutive rows, none missing
    assert not part.exists()


def test_plot_failure_is_reported_and_keeps_the_results(tmp_path):
    out, bad = tmp_path / "q.csv", tmp_path / "q.nosuchformat"
    res = cosim("run", "quarter-car", "--stop-time", "0.05", "--step", "1e-3", "--out", str(out), "--plot", str(bad))
    assert res.returncode == 1
    lines = res.stderr.strip().splitlines()
    errors = [x for x in lines if x.startswith("cosim: error:")]
    assert len(errors) == 1 and f"--plot {bad}: plotting failed" in errors[0] and str(out) in errors[0]
    assert "Traceback" not in res.stderr and "sprung.x [m]" in res.stdout
    assert len(pd.read_csv(out)) == 51


def test_header_and_equilibrium_go_to_stderr_when_stdout_is_a_pipe(tmp_path):
    res = cosim("run", "quarter-car", "--stop-time", "0.01", "--step", "1e-3")
    assert res.returncode == 0
    assert res.stdout.splitlines()[0].split()[:2] == ["time", "[s]"]  # the table only
    assert "equilibrium" not in res.stdout and "method:" not in res.stdout
    assert "equilibrium: suspension.delta = 0.0228410709" in res.stderr
    assert res.stderr.splitlines()[0].startswith("quarter-car: ")


def test_bode_and_report_plot_by_default_into_results_scenario(tmp_path):
    res = cosim("bode", "tractor-semitrailer", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    res = cosim("report", "tractor-semitrailer", "--stop-time", "2", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    plots = sorted(p.name for p in (tmp_path / "results" / "tractor-semitrailer").iterdir())
    assert plots == ["bode.png", "dlc.png", "ride_spectra.png", "tyre_forces.png"]
    assert all((tmp_path / "results" / "tractor-semitrailer" / p).read_bytes()[:4] == b"\x89PNG" for p in plots)
    quiet = tmp_path / "quiet"
    quiet.mkdir()
    assert cosim("bode", "tractor-semitrailer", "--no-plot", cwd=quiet).returncode == 0
    assert not (quiet / "results").exists()


def test_report_too_short_for_its_settling_time_is_one_line(tmp_path):
    res = cosim("report", "tractor-semitrailer", "--stop-time", "0.5", "--no-plot", cwd=tmp_path)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines() == ["cosim: error: stop time 0.5 s leaves too few samples after the "
                                               "settling time 1.0 s: give a longer --stop-time or a shorter --settle"]


def test_result_csv_with_units_sidecar_reads_back_as_an_input_table(built_fmus, tmp_path):
    """cosim's own CSV reader (input tables) takes a result CSV as written, and checks its sidecar units."""
    scenario = tmp_path / "mass.toml"
    scenario.write_text(f'name = "mass"\n[experiment]\nstop_time = 0.5\nstep = 0.1\n[components.m]\n'
                        f'fmu = "{built_fmus["SignalMass"].resolve()}"\n')
    table = tmp_path / "force.csv"
    table.write_text("time,m.f\n0,2.0\n1,2.0\n")
    (tmp_path / "force.units.json").write_text(json.dumps({"time": "s", "m.f": "N"}))
    out = tmp_path / "r.csv"
    res = cosim("run", str(scenario), "--input", str(table), "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "r.units.json").read_text())["m.x"] == "m"
    (tmp_path / "force.units.json").write_text(json.dumps({"time": "s", "m.f": "kN"}))
    res = cosim("run", str(scenario), "--input", str(table))
    assert res.returncode == 2
    assert res.stderr.strip() == (f"cosim: error: {scenario}: {table}: column 'm.f': unit 'kN' in its .units.json, "
                                  "the input is in 'N'; convert the column")
