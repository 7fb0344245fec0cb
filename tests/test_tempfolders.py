"""Unpacked FMU folders (``$TMPDIR/cosim_*``) are removed when a run ends: normally, on failure, on a
user error, when a unit pool closes, and after Ctrl-C / SIGTERM of a real CLI process. Each test counts
the folders in a TMPDIR of its own."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

import cosim
from cosim.errors import SimulationError, UserError


@pytest.fixture
def tmpdir_own(tmp_path, monkeypatch) -> Path:
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


def unpacked(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("cosim_"))


@pytest.mark.parametrize("runtime", ["python", "native"])
def test_runs_and_failures_leave_no_folder(tmpdir_own, native_fmus, runtime):
    for _ in range(2):
        df = cosim.simulate("quarter-car", stop_time=0.01, progress=False, runtime=runtime)
        assert len(df) == 101
        assert unpacked(tmpdir_own) == []
    with pytest.raises(SimulationError, match="unit .* failed at t="):  # 1/m overflows in the run
        cosim.simulate("quarter-car", stop_time=0.01, progress=False, runtime=runtime,
                       parameters={"sprung.m": 1e-300})
    assert unpacked(tmpdir_own) == []
    with pytest.raises(UserError):
        cosim.simulate("quarter-car", progress=False, runtime=runtime, parameters={"sprung.m": -1.0})
    assert unpacked(tmpdir_own) == []


def test_unit_pool_keeps_folders_until_it_closes(tmpdir_own):
    from cosim.fmi.unit import UnitPool
    from cosim.run.execution import Execution

    pool = UnitPool()
    system = cosim.load("quarter-car")
    for _ in range(2):
        with Execution(system, stop_time=0.01, pool=pool) as ex:
            ex.initialize()
            ex.run()
            assert len(ex.result()) == 101
        held = unpacked(tmpdir_own)  # the idle units hold their FMUs' folders: one each, or none (cosim native
        # units without resource files whose libraries this process loaded: cosim.fmi.unpack.acquire)
        assert len(held) in (0, 5), held
    assert pool.reused == 5 and pool.created == 5
    pool.close()
    assert unpacked(tmpdir_own) == []


@pytest.mark.parametrize("runtime, sig, code", [("python", signal.SIGINT, 130), ("native", signal.SIGINT, 130),
                                                ("python", signal.SIGTERM, 143)])
def test_interrupted_cli_run_leaves_no_folder(tmpdir_own, native_fmus, tmp_path, runtime, sig, code):
    env = {**os.environ, "TMPDIR": str(tmpdir_own)}
    out = tmp_path / "r.csv"
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "quarter-car", "--stop-time", "1e4",
                             "--runtime", runtime, "--out", str(out)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        part = out.with_name(out.name + ".part")
        while time.monotonic() < deadline and not (part.exists() and part.stat().st_size > 100_000):
            time.sleep(0.1)  # running: rows are being written
        assert len(unpacked(tmpdir_own)) == 5, unpacked(tmpdir_own)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    assert "Traceback" not in err, err
    assert unpacked(tmpdir_own) == []


def test_ssp_cache_stays_bounded(tmp_path, monkeypatch):
    """Twelve extractions idle for two hours: the eight most recently used stay, the rest go; a fresh one is added."""
    import zipfile

    from cosim.describe.ssp import CACHE_KEEP, extract_archive

    root = tmp_path / "cache"
    monkeypatch.setenv("COSIM_SSP_CACHE", str(root))
    old = time.time() - 7200
    for i in range(12):
        d = root / f"old{i:02d}-0123456789abcdef"
        d.mkdir(parents=True)
        (d / ".complete").write_text("x")
        os.utime(d / ".complete", (old + i, old + i))
    stale = root / ".half-done"  # a killed extraction
    stale.mkdir()
    os.utime(stale, (old, old))
    archive = tmp_path / "a.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("SystemStructure.ssd", "<x/>")
    target = extract_archive(archive)
    left = sorted(p.name for p in root.iterdir())
    assert target.name in left and len(left) == CACHE_KEEP + 1
    assert [n for n in left if n.startswith("old")] == [f"old{i:02d}-0123456789abcdef" for i in range(4, 12)]


def test_folders_of_a_killed_process_are_removed_by_the_next_one(tmpdir_own, built_fmus):
    """SIGKILL leaves the folders (no exit hook runs); the next process that unpacks removes them (and its
    own at exit); a live process's folder is never taken for an orphan."""
    env = {**os.environ, "TMPDIR": str(tmpdir_own)}

    def killed_process() -> list[str]:
        code = ("import sys, time; from cosim.fmi.unpack import acquire; acquire(sys.argv[1]); "
                "print('ready', flush=True); "
                "time.sleep(600)")
        proc = subprocess.Popen([sys.executable, "-c", code, str(built_fmus["SignalMass"])], env=env,
                                stdout=subprocess.PIPE, text=True)
        try:
            assert proc.stdout.readline().strip() == "ready"
            left = unpacked(tmpdir_own)
            assert len(left) == 1 and f"-{proc.pid}." in left[0]
        finally:
            proc.kill()
            proc.wait(timeout=60)
        return left

    killed_process()
    next_one = subprocess.run([sys.executable, "-c", "import sys; from cosim.fmi.unpack import acquire, release; "
                               "release(acquire(sys.argv[1])[0])", str(built_fmus["SignalSpringMass"])], env=env,
                              timeout=120)
    assert next_one.returncode == 0 and unpacked(tmpdir_own) == []

    from cosim.fmi.unpack import acquire, release, remove_orphans

    left = killed_process()
    assert [p.name for p in remove_orphans(tmpdir_own)] == left
    key, mine = acquire(built_fmus["SignalSpringMass"])
    try:
        assert remove_orphans(tmpdir_own) == [] and unpacked(tmpdir_own) == [mine.name]
    finally:
        release(key)
    assert unpacked(tmpdir_own) == []
