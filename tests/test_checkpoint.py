"""Checkpoint and restart (cosim.io.checkpoint), and determinism: real CLI processes killed with SIGKILL after a
checkpoint, resumed, and compared bit for bit with an uninterrupted run; a crash mid-run resumed through the
API for every coupling feature the compiled loop covers."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.errors import SimulationError, UserError
from cosim.io.checkpoint import VERSION, read
from cosim.io.observers import Observer


def cosim_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, timeout=600)


def checkpoint_step(path: Path) -> int:
    """The macro step a checkpoint file was written before (0 if there is none yet)."""
    try:
        return read(path)["step"]
    except UserError:
        return 0


@pytest.mark.parametrize("scenario, stop", [("quarter-car", "3"), ("tractor-semitrailer", "3")])
def test_kill_9_after_a_checkpoint_then_resume_is_bit_identical(scenario, stop, tmp_path):
    ref, out, ck = tmp_path / "ref.csv", tmp_path / "run.csv", tmp_path / "run.ck"
    # the pythonfmu units: a run long enough (a few tenths of a second of stepping at least) to be killed between
    # checkpoints; a checkpoint every 0.05 s of wall time, looked for every 0.01 s, so that the kill comes soon after
    # the first one however fast the machine (every 0.3 s, a 3 s tractor run on a fast machine ended first)
    res = cosim_cli("run", scenario, "--stop-time", stop, "--out", str(ref), "--runtime", "python")
    assert res.returncode == 0, res.stderr
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", scenario, "--stop-time", stop, "--out",
                             str(out), "--checkpoint", str(ck), "--checkpoint-every", "0.05", "--runtime", "python"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while checkpoint_step(ck) == 0 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL, "the run ended before it could be killed mid-way"
    step = checkpoint_step(ck)
    n = len(pd.read_csv(ref))
    assert 0 < step < n - 1  # killed mid-way, after at least one checkpoint
    assert not out.exists() and (tmp_path / "run.csv.part").exists()  # what a kill -9 leaves
    # the settings and the result file come from the checkpoint; repeating one is allowed, changing one is refused
    res = cosim_cli("run", scenario, "--resume", str(ck), "--stop-time", stop)
    assert res.returncode == 0, res.stderr
    assert out.read_bytes() == ref.read_bytes()
    a, b = pd.read_csv(ref), pd.read_csv(out)
    assert np.array_equal(a.to_numpy(), b.to_numpy()) and len(b) == n
    res = cosim_cli("run", scenario, "--resume", str(ck), "--stop-time", "9")
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "stop_time = 9.0 differs" in res.stderr


class Crash(Observer):
    """Fails the run (a real exception in the master) once time ``at`` s is reached. Halfway there (from the first
    row it sees) it pauses ``pause`` s of wall-clock time once, so that a checkpoint written every 2 ms of wall time
    (the tests' interval) is due before the crash however fast the machine and the loop are: a native quarter car
    steps 0.4 s in about 4 ms, and without the pause a run could crash before its first checkpoint."""

    def __init__(self, at: float, pause: float = 0.01) -> None:
        super().__init__()
        self.at, self.pause = at, pause
        self._first: float | None = None

    def record(self, t: float, values: np.ndarray) -> None:
        if self._first is None:
            self._first = t
        if self.pause and t >= 0.5 * (self._first + self.at):
            time.sleep(self.pause)
            self.pause = 0.0
        if t >= self.at:
            raise RuntimeError("crash")


LONG = pytest.mark.long
CASES = [  # (scenario, options, compiled loop); the long ones under make test-long
    ("quarter-car", {"stop_time": 0.4, "method": "jacobi-pc"}, "1"),
    ("quarter-car", {"stop_time": 0.4, "method": "jacobi-pc"}, "0"),
    ("quarter-car", {"stop_time": 0.4, "method": "gauss-seidel"}, "1"),
    ("quarter-car", {"stop_time": 0.4, "power": True, "extrapolation": 3, "every": 7}, "1"),
    ("quarter-car", {"stop_time": 0.4, "substeps": {"sprung": 3}}, "1"),
    ("quarter-car", {"stop_time": 0.4, "runtime": "native"}, "1"),
    ("quarter-car", {"stop_time": 0.4, "runtime": "native3"}, "1"),  # FMI 3.0 units (fmi3SerializeFMUState)
    ("quarter-car", {"stop_time": 0.4, "runtime": "native3"}, "0"),
    ("oscillator-chain", {"stop_time": 0.5}, "1"),
    ("hinge-chain", {"stop_time": 0.2}, "1"),
    ("hinge-chain", {"stop_time": 0.2}, "0"),
    ("tractor-semitrailer", {"stop_time": 0.2, "record": ["road.kind", "road.road_class"]}, "1"),  # String columns
    pytest.param("quarter-car", {"stop_time": 0.6, "method": "gauss-seidel"}, "0", marks=LONG),
    pytest.param("quarter-car", {"stop_time": 0.6, "power": True, "extrapolation": 3}, "0", marks=LONG),
    pytest.param("hinge-two-mass", {"stop_time": 0.3, "method": "baumgarte"}, "1", marks=LONG),
    pytest.param("balloon", {"stop_time": 1.0}, "1", marks=LONG),
    pytest.param("triple-pendulum", {"stop_time": 1.0}, "1", marks=LONG),
    pytest.param("ship", {"stop_time": 5.0}, "1", marks=LONG),
]


def _case_id(case) -> str:
    scenario, options, fast = case.values if hasattr(case, "values") else case
    return f"{scenario}-{'-'.join(f'{k}={v}' for k, v in options.items() if k != 'stop_time')}-fastloop{fast}"


@pytest.mark.parametrize("scenario, options, fastloop", CASES, ids=[_case_id(c) for c in CASES])
def test_resume_after_a_crash_is_bit_identical(scenario, options, fastloop, tmp_path, monkeypatch):
    """Checkpoints every 2 ms of wall-clock time, a crash at 60 % of the run, resume from the last one: the same
    values and the same result checks."""
    monkeypatch.setenv("COSIM_FASTLOOP", fastloop)
    options = {"runtime": "python", **options}  # the cases were written for the pythonfmu units (one is native)
    ref = cosim.simulate(scenario, progress=False, **options)
    ck = tmp_path / "c.ck"
    at = ref.index[0] + 0.6 * (ref.index[-1] - ref.index[0])
    with pytest.raises(SimulationError, match="crash"):
        cosim.simulate(scenario, progress=False, checkpoint=ck, checkpoint_every=0.002, observers=[Crash(at)],
                       **options)
    step = read(ck)["step"]
    assert 0 < step
    res = cosim.simulate(scenario, progress=False, resume=ck)
    assert res.index.equals(ref.index) and list(res.columns) == list(ref.columns)
    assert np.array_equal(res.to_numpy(), ref.to_numpy())
    # the result checks too: the power monitor's sums resumed with its state, the others over the journal's rows
    assert res.attrs["checks"] == ref.attrs["checks"] and res.attrs["warnings"] == ref.attrs["warnings"]


def test_checkpoint_refused_for_an_fmu_that_cannot_serialize(tmp_path):
    from cosim.build.cfmu import build_all_c_fmus

    fmus = build_all_c_fmus(tmp_path / "c")
    path = tmp_path / "gain.toml"
    path.write_text(f'name = "gain"\n[experiment]\nstop_time = 1.0\nstep = 0.1\n[components.g]\n'
                    f'fmu = "{fmus["cgain"]}"\n')
    res = cosim_cli("run", str(path), "--checkpoint", str(tmp_path / "g.ck"))
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert f"--checkpoint: FMU {fmus['cgain']} (component g) cannot serialize its state" in res.stderr
    res = cosim_cli("run", str(path), "--resume", str(path))
    assert res.returncode == 2 and "not a cosim checkpoint" in res.stderr and "Traceback" not in res.stderr


def test_same_scenario_and_seed_give_bit_identical_results_across_runs(tmp_path):
    """Two processes, the ISO 8608 random road with a seed: byte-identical CSV files."""
    args = ["run", "tractor-semitrailer", "--stop-time", "1", "--set", "road.kind=iso8608", "--set",
            "road.road_class=C", "--set", "road.seed=7"]
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert cosim_cli(*args, "--out", str(a)).returncode == 0
    assert cosim_cli(*args, "--out", str(b)).returncode == 0
    assert a.read_bytes() == b.read_bytes()
    assert pd.read_csv(a)["road.front_z"].abs().max() > 1e-4  # the random road is really there


def test_sigterm_writes_a_last_checkpoint_that_resumes_bit_identically(tmp_path):
    ref, out, ck = tmp_path / "ref.csv", tmp_path / "run.csv", tmp_path / "run.ck"
    assert cosim_cli("run", "quarter-car", "--stop-time", "3", "--out", str(ref)).returncode == 0
    # paced to real time (bit-identical to an unpaced run): the 3 s run lasts 3 s of wall time, so the SIGTERM
    # lands mid-run however fast the machine steps
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "quarter-car", "--stop-time", "3", "--out",
                             str(out), "--checkpoint", str(ck), "--real-time", "1"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    part = tmp_path / "run.csv.part"
    deadline = time.monotonic() + 300
    while not (part.exists() and part.stat().st_size > 20_000) and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)  # long before the 60 s default interval: the stop writes the checkpoint
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    rows = len(pd.read_csv(out))
    assert err.strip().endswith(f"{rows} rows computed so far kept in {out}; resume from the last checkpoint with "
                                f"--resume {ck}")
    assert checkpoint_step(ck) == rows - 1  # rows t0 .. t_k kept: the checkpoint is before step k
    assert cosim_cli("run", "quarter-car", "--resume", str(ck)).returncode == 0
    assert out.read_bytes() == ref.read_bytes()


def test_damaged_checkpoint_and_other_settings_are_refused_in_one_line(tmp_path):
    ck = tmp_path / "c.ck"
    with pytest.raises(SimulationError, match="crash"):
        cosim.simulate("quarter-car", stop_time=0.3, progress=False, checkpoint=ck, checkpoint_every=0.002,
                       observers=[Crash(0.2)])
    res = cosim_cli("run", "quarter-car", "--resume", str(ck), "--set", "road.frequency=3")
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "parameters = {'road.frequency': '3'} differs" \
        in res.stderr
    res = cosim_cli("run", "oscillator-chain", "--resume", str(ck))
    assert res.returncode == 2 and "a checkpoint of scenario 'quarter-car', not 'oscillator-chain'" in res.stderr
    raw = ck.read_bytes()
    flipped = bytearray(raw)
    flipped[len(raw) // 2] ^= 0x01  # one bit of the payload (an FMU state or the master's state)
    bad = tmp_path / "flipped.ck"
    bad.write_bytes(bytes(flipped))
    res = cosim_cli("run", "quarter-car", "--resume", str(bad))
    assert res.returncode == 2
    assert res.stderr.strip() == f"cosim: error: --resume {bad}: the checkpoint is damaged (its SHA-256 does not match)"
    bad.write_bytes(raw[: len(raw) - 100])
    res = cosim_cli("run", "quarter-car", "--resume", str(bad))
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "the checkpoint is truncated" in res.stderr
    # the rows journal is checked too (by length and SHA-256) before anything is resumed
    journal = tmp_path / "c.ck.rows"
    rows = journal.read_bytes()
    journal.write_bytes(rows[:8] + bytes([rows[8] ^ 0x40]) + rows[9:])
    res = cosim_cli("run", "quarter-car", "--resume", str(ck))
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert f"its rows journal {journal} is damaged" in res.stderr


PICKLE_BOMB = """
import os, pickle, sys
class Bomb:
    def __reduce__(self):
        return (os.system, ("touch " + sys.argv[2],))
open(sys.argv[1], "wb").write(pickle.dumps({"format": "cosim-checkpoint-1", "bomb": Bomb()}))
"""


def test_a_checkpoint_that_would_run_code_is_refused_and_runs_nothing(tmp_path):
    ck, marker = tmp_path / "evil.ck", tmp_path / "ran"
    subprocess.run([sys.executable, "-c", PICKLE_BOMB, str(ck), str(marker)], check=True)
    assert not marker.exists()
    res = cosim_cli("run", "quarter-car", "--resume", str(ck))
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert res.stderr.strip() == (f"cosim: error: --resume {ck}: not a cosim checkpoint (it does not begin with "
                                  "'cosim-checkpoint')")
    assert not marker.exists()  # nothing was unpickled
    # the same payload behind a valid header and digest: the zip reader finds no meta.json and no code runs
    import hashlib
    body = ck.read_bytes()
    ck.write_bytes(f"cosim-checkpoint {VERSION}\n{hashlib.sha256(body).hexdigest()} {len(body)}\n".encode() + body)
    res = cosim_cli("run", "quarter-car", "--resume", str(ck))
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "not a readable cosim checkpoint" in res.stderr
    assert not marker.exists()


def test_a_checkpoint_of_another_format_version_is_refused_in_one_line(tmp_path):
    ck = tmp_path / "c.ck"
    with pytest.raises(SimulationError, match="crash"):
        cosim.simulate("quarter-car", stop_time=0.3, progress=False, checkpoint=ck, checkpoint_every=0.002,
                       observers=[Crash(0.2)])
    raw = ck.read_bytes()
    head = f"cosim-checkpoint {VERSION}\n".encode()
    assert raw.startswith(head)
    for version in (str(VERSION - 1), str(VERSION + 1)):  # the one before (no energy through each bond) and after
        other = tmp_path / f"v{version}.ck"
        other.write_bytes(raw.replace(head, f"cosim-checkpoint {version}\n".encode(), 1))
        res = cosim_cli("run", "quarter-car", "--resume", str(other))
        assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
        assert (f"--resume {other}: a checkpoint of format version '{version}'; this cosim reads version {VERSION} only"
                in res.stderr)


def test_checkpoint_size_is_constant_over_a_ten_times_longer_run(tmp_path):
    """The rows go to the journal once; the checkpoint holds FMU states and bounded histories only."""
    sizes, journals, times = [], [], []
    for stop in (0.3, 3.0):
        ck = tmp_path / f"{stop}.ck"
        with pytest.raises(SimulationError, match="crash"):
            cosim.simulate("quarter-car", stop_time=stop, progress=False, checkpoint=ck, checkpoint_every=0.01,
                           observers=[Crash(0.95 * stop)], real_time=1.0)  # paced: checkpoints every 0.01 s of run
        data = read(ck)
        assert data["time"] >= 0.5 * stop  # the last checkpoint is late in the run
        sizes.append(ck.stat().st_size)
        journal = data["rows"]
        journals.append((tmp_path / f"{stop}.ck.rows").stat().st_size)
        # written once: the journal holds exactly the rows so far (one per macro step and t = 0), nothing twice
        assert journals[-1] == journal["bytes"] == 8 * journal["width"] * journal["rows"], (journals, journal)
        assert journal["rows"] == data["step"] + 1, (journal, data["step"])  # step: the macro steps taken
        times.append(data["time"])
    assert abs(sizes[1] - sizes[0]) <= 64, sizes  # constant up to the digits of the step and time numbers
    # the rows grow linearly with the run (a re-written journal would grow as the square of the time)
    assert journals[1] / journals[0] == pytest.approx(times[1] / times[0], rel=0.01), (journals, times)


def test_mixed_fmi2_and_fmi3_system_resumes_bit_identically_in_another_folder(tmp_path, monkeypatch):
    """Reference FMUs of both versions in one scenario (FMI 2.0 Dahlquist driving the FMI 3.0 Feedthrough,
    FMI 3.0 BouncingBall and VanDerPol beside them), files named relative to the scenario's folder: a crash at
    60 % of the run, the folder moved (the old one deleted), the resume there equals the uninterrupted run bit
    for bit; and the FMI 3.0 states really are in the checkpoint (their members, sizes above zero)."""
    from shared import write_mixed_reference_scenario

    run = tmp_path / "first"
    run.mkdir()
    write_mixed_reference_scenario(run, 0.005)
    monkeypatch.chdir(run)
    ref = cosim.simulate("mixed.toml", progress=False)
    assert len(ref) == 1201 and (ref["ball.v"].diff() > 1.0).sum() >= 3  # the ball bounced
    with pytest.raises(SimulationError, match="crash"):
        cosim.simulate("mixed.toml", progress=False, checkpoint="run.ck", checkpoint_every=0.002,
                       observers=[Crash(3.6)])
    ck = read("run.ck")
    assert 0 < ck["step"] < 0.6 * 1200 + 1
    sizes = {name: len(unit["state"]) for name, unit in ck["units"].items()}
    assert set(sizes) == {"dq", "ft", "ball", "vdp"} and min(sizes.values()) > 0
    moved = tmp_path / "second"
    run.rename(moved)
    monkeypatch.chdir(moved)
    res = cosim.simulate("mixed.toml", progress=False, resume="run.ck")
    assert res.index.equals(ref.index) and list(res.columns) == list(ref.columns)
    assert np.array_equal(res.to_numpy(), ref.to_numpy())
