"""Result writers and observers under failure: a full disk (a real file-size limit, RLIMIT_FSIZE, in a real
subprocess) for CSV, Parquet and checkpoints, Parquet killed with SIGKILL at random moments, an observer
failing beside the writers, a unit whose fmi2Terminate fails. Each: one line naming the file, and nothing
already written is lost."""

from __future__ import annotations

import random
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.errors import SimulationError
from cosim.io.observers import CsvWriter, Observer

LIMIT = 2 << 20  # bytes: the file-size limit of the full-disk runs (the FMUs' own files are smaller)


def cosim_cli(*args: str, limit: int | None = None, **kw) -> subprocess.CompletedProcess:
    def small_disk() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, timeout=600,
                          preexec_fn=small_disk if limit else None, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The uninterrupted CSV of quarter-car over 4 s at 0.1 ms (40001 rows, about 4 MB)."""
    ref = tmp_path_factory.mktemp("ref") / "ref.csv"
    res = cosim_cli("run", "quarter-car", "--stop-time", "4", "--step", "1e-4", "--out", str(ref))
    assert res.returncode == 0, res.stderr
    return ref


def test_csv_on_a_full_disk_is_one_line_and_keeps_every_complete_row(reference, tmp_path):
    out = tmp_path / "r.csv"
    res = cosim_cli("run", "quarter-car", "--stop-time", "4", "--step", "1e-4", "--out", str(out), limit=LIMIT)
    assert res.returncode == 1, res.stderr
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr, res.stderr
    assert f"--out {out}: writing the results failed (File too large)" in res.stderr
    assert out.exists() and not (tmp_path / "r.csv.part").exists()
    data, ref = out.read_bytes(), reference.read_bytes()
    assert 0.5 * LIMIT < len(data) <= LIMIT and data.endswith(b"\n")
    assert ref.startswith(data)  # every row written is the uninterrupted run's, none cut in the middle


def test_parquet_on_a_full_disk_keeps_its_row_groups_readable(reference, tmp_path):
    out = tmp_path / "r.parquet"
    res = cosim_cli("run", "quarter-car", "--stop-time", "4", "--step", "1e-4", "--out", str(out), limit=LIMIT)
    assert res.returncode == 1, res.stderr
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr, res.stderr
    part = tmp_path / "r.parquet.part"
    assert f"--out {out}: merging the row groups failed (" in res.stderr and "File too large" in res.stderr
    assert res.stderr.strip().endswith(f"rows computed so far kept in {part}")
    got, ref = pd.read_parquet(part), pd.read_csv(reference)
    assert len(got) == len(ref)  # every row group was written; only the merged file did not fit
    assert np.array_equal(got.to_numpy(), ref.to_numpy())
    from cosim.io.outputs import recover

    assert recover(part) == (out, len(ref))  # where there is space again
    assert np.array_equal(pd.read_parquet(out).to_numpy(), ref.to_numpy()) and not part.exists()


def test_checkpoint_on_a_full_disk_keeps_the_previous_one_which_resumes(reference, tmp_path):
    ck = tmp_path / "c.ck"
    # paced to real time (bit-identical to an unpaced run): checkpoints every 0.05 s of wall time fall every
    # 0.05 s of the run however fast the machine steps, so several are written before the rows reach LIMIT
    res = cosim_cli("run", "quarter-car", "--stop-time", "4", "--step", "1e-4", "--real-time", "1",
                    "--checkpoint", str(ck), "--checkpoint-every", "0.05", limit=LIMIT)
    assert res.returncode == 1, res.stderr
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr, res.stderr
    assert (f"--checkpoint {ck}: writing the rows journal {ck}.rows failed (File too large); the previous checkpoint "
            "is kept") in res.stderr
    out = tmp_path / "resumed.csv"
    res = cosim_cli("run", "quarter-car", "--resume", str(ck), "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert out.read_bytes() == reference.read_bytes()


def test_parquet_killed_at_random_moments_is_readable_up_to_its_last_row_group(reference, tmp_path):
    ref = pd.read_csv(reference)
    rng = random.Random(21)
    groups = []
    for k in range(3):
        out = tmp_path / f"k{k}.parquet"
        part = tmp_path / f"k{k}.parquet.part"
        # paced to twice real time (bit-identical to an unpaced run): the 4 s run lasts 2 s of wall time, so a
        # kill at most 1.5 s after the first row group lands mid-run however fast the machine steps
        proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "quarter-car", "--stop-time", "4",
                                 "--step", "1e-4", "--real-time", "2", "--out", str(out)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        while not (part.is_dir() and any(part.glob("*.parquet"))) and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 1.5))  # a random moment after the first row group
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
        assert proc.returncode == -signal.SIGKILL, "the run ended before it could be killed"
        got = pd.read_parquet(part)  # as it is: a dataset of complete row-group files
        assert 0 < len(got) < len(ref)
        assert np.array_equal(got.to_numpy(), ref.iloc[: len(got)].to_numpy())  # a prefix of the full run
        groups.append(len(list(part.glob("*.parquet"))))
        res = subprocess.run([sys.executable, "-m", "cosim.cli", "recover", str(part)], capture_output=True,
                             text=True, timeout=120)
        assert res.returncode == 0 and f"{len(got)} rows" in res.stdout, res.stderr
        assert np.array_equal(pd.read_parquet(out).to_numpy(), got.to_numpy())
    assert max(groups) >= 1


class Failing(Observer):
    """Fails in finish (a real exception of a user observer)."""

    def finish(self) -> None:
        raise RuntimeError("observer finish failed")


class FailingRecord(Observer):
    def record(self, t: float, values: np.ndarray) -> None:
        if t >= 0.05:
            raise RuntimeError("observer record failed")


def test_a_failing_observer_leaves_the_other_writers_finished(tmp_path):
    out = tmp_path / "a.csv"
    with pytest.raises(SimulationError) as info:
        cosim.simulate("quarter-car", stop_time=0.1, out=out, progress=False,
                       observers=[Failing(), FailingRecord(), CsvWriter(tmp_path / "c.csv")])
    err = info.value
    # the first failure (finish) is raised after all were finished, with the run's own error in it and chained
    assert str(err).startswith("RuntimeError: observer finish failed; the run had failed before: run failed at t=")
    assert "observer record failed" in str(err) and isinstance(err.__cause__, SimulationError)
    assert err.partial is not None and len(err.partial) > 100
    for f in (out, tmp_path / "c.csv"):  # both writers finished: renamed, the rows they were given kept
        assert f.exists() and not f.with_name(f.name + ".part").exists()
        got = pd.read_csv(f).to_numpy()
        assert len(got) >= 1 and np.array_equal(got, err.partial.reset_index().to_numpy()[: len(got)])


class FailingObserve(Observer):
    def observe(self, t: float, values: np.ndarray) -> None:
        if t >= 0.05:
            raise RuntimeError("observer observe failed")


@pytest.mark.parametrize("loop", ["compiled", "python"])
def test_a_failing_observer_is_named_with_the_time_of_its_row(monkeypatch, loop):
    """The compiled loop hands a batch's rows over once the batch is made, so the run's time is the batch's end
    (0.1 s) when the observer fails on the row of 0.05 s: the message names the observer and that row either way
    (an observer of blocks, in the compiled loop: their first and last time; the quarter car steps 0.1 ms)."""
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if loop == "compiled" else "0")
    with pytest.raises(SimulationError) as info:
        cosim.simulate("quarter-car", stop_time=0.1, progress=False, runtime="native", observers=[FailingObserve()])
    message = str(info.value)
    assert message.startswith(f"run failed at t={0.1 if loop == 'compiled' else 0.05:g} s: RuntimeError: observer "
                              "observe failed (observer FailingObserve failed on the row of t = 0.05 s)"), message
    assert info.value.partial.index[-1] >= 0.05
    with pytest.raises(SimulationError) as info:
        cosim.simulate("quarter-car", stop_time=0.1, progress=False, runtime="native", observers=[FailingRecord()])
    expected = "(observer FailingRecord failed on the row" + ("s of t = 0.0001 .. 0.1 s)" if loop == "compiled" else
                                                              " of t = 0.05 s)")
    assert expected in str(info.value), str(info.value)


def test_csv_writer_thread_is_joined_when_its_file_fails(tmp_path):
    w = CsvWriter(tmp_path / "x.csv", flush_every=16)
    w.start(["a"], {"a": "m"}, {})
    w.record(0.0, np.array([1.0]))
    w.record_block(np.column_stack([np.arange(1, 33) * 1e-3, np.ones(32)]))  # two blocks to the thread
    time.sleep(0.5)  # the thread wrote them
    w._f.close()  # the file fails under the writer thread (a closed file)
    w.record_block(np.column_stack([np.arange(33, 65) * 1e-3, np.ones(32)]))
    from cosim.errors import OutputError

    with pytest.raises(OutputError, match=r"--out .*x\.csv: writing the results failed \(write to closed file\)"):
        w.finish()
    assert not [t for t in threading.enumerate() if t.name == "cosim-csv-writer"]
    rows = pd.read_csv(tmp_path / "x.csv")  # the rows written before the failure, renamed into place
    assert len(rows) == 33 and rows["time"].iloc[-1] == pytest.approx(0.032, abs=0)


def test_fmi2terminate_failure_frees_the_unit_and_is_one_line(tmp_path):
    from cosim.build.cfmu import build_all_c_fmus

    fmus = build_all_c_fmus(tmp_path / "c")
    path = tmp_path / "t.toml"
    path.write_text(f'name = "t"\n[experiment]\nstop_time = 0.1\nstep = 0.01\n[components.f]\n'
                    f'fmu = "{fmus["cfault"]}"\nparameters = {{ mode = 5 }}\n')
    out = tmp_path / "t.csv"
    res = cosim_cli("run", str(path), "--out", str(out))
    assert res.returncode == 1 and res.stderr.count("\n") == 1, res.stderr
    assert "component f: terminate failed: unit 'f' failed at t=0.1 s: fmi2Terminate returned error" in res.stderr
    assert len(pd.read_csv(out)) == 11  # the results are complete
    from cosim.describe.scenario import load
    from cosim.run.execution import Execution

    ex = Execution(load(str(path)))
    ex.initialize()
    ex.run()
    unit = ex.units["f"]
    ex.close()
    assert not unit._c and ex.close_failures and "fmi2Terminate returned error" in ex.close_failures[0]
