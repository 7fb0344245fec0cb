"""Real-time runs (cosim.run.realtime): paced macro steps are bit-identical to unpaced ones, a paced run takes at
least its simulated time divided by the factor, steps that fall behind are counted and the run goes on, the
live status line shows the recorded values. The 5 s timing claim (within 2 % of the wall clock) is a long test
here and benchmarks/real_time.py."""

from __future__ import annotations

import io
import re
import subprocess
import sys
import time

import pandas as pd
import pytest

import cosim
from cosim.run.realtime import SLICE, LiveView


def _run(stop: float, runtime: str = "native", **kw) -> pd.DataFrame:
    return cosim.simulate("quarter-car", stop_time=stop, runtime=runtime, progress=False, **kw)


def _consistent(rt: dict, stop: float, factor: float) -> None:
    """What holds for every paced run, loaded machine or not: never ahead of the clock, and a run slower than
    asked has counted its lag."""
    target = stop / factor
    assert rt["factor"] == factor and rt["simulated_time"] == pytest.approx(stop, rel=1e-12)
    assert rt["wall_time"] >= target * (1 - 1e-6)  # the last slice waits for its deadline
    assert rt["achieved_factor"] == pytest.approx(stop / rt["wall_time"], rel=1e-12)
    if rt["wall_time"] > target + 2 * SLICE:  # slower than the clock: the lag was seen and counted
        assert rt["late_slices"] > 0 and rt["max_lag"] > 0
    assert rt["late_steps"] <= round(stop / 1e-4) and rt["late_slices"] <= rt["slices"]


@pytest.mark.parametrize("factor", [1.0, 2.0])
def test_paced_run_is_bit_identical_and_not_ahead_of_the_clock(native_fmus, factor):
    stop = 0.5
    free = _run(stop)
    t0 = time.perf_counter()
    paced = _run(stop, real_time=factor)
    outside = time.perf_counter() - t0
    pd.testing.assert_frame_equal(paced, free, check_exact=True)
    rt = paced.attrs["real_time"]
    _consistent(rt, stop, factor)
    assert outside >= rt["wall_time"]  # measured independently around the whole call
    assert rt["loop"] == "compiled" and rt["compiled_steps"] > 0.9 * round(stop / 1e-4)
    assert rt["slice_steps"] == round(100 * factor)  # 100 steps of 0.1 ms at factor 1: 10 ms of wall time
    assert rt["wall_time"] < stop / factor + 1.0  # loose: a loaded machine; the 2 % claim is the long test
    assert "real_time" not in free.attrs


def test_falling_behind_is_counted_and_the_run_goes_on(built_fmus):
    """The pythonfmu quarter car is far slower than 1000 x real time: every slice is late, all rows are there."""
    stop = 0.05
    free = _run(stop, runtime="python")
    paced = _run(stop, runtime="python", real_time=1000.0)
    pd.testing.assert_frame_equal(paced, free, check_exact=True)
    rt = paced.attrs["real_time"]
    _consistent(rt, stop, 1000.0)
    assert rt["late_slices"] == rt["slices"] > 0 and rt["late_steps"] == round(stop / 1e-4)
    assert rt["achieved_factor"] < 1000.0 and rt["max_lag"] > 0.5 * (rt["wall_time"] - stop / 1000.0)
    assert rt["slept"] == 0.0


def test_long_steps_are_paced_one_by_one_and_identical(native_fmus):
    """A macro step longer than the slice (H / FACTOR = 20 ms) is paced on its own."""
    stop, h = 0.2, 0.02
    free = cosim.simulate("quarter-car", stop_time=stop, step=h, method="jacobi", runtime="native", progress=False)
    paced = cosim.simulate("quarter-car", stop_time=stop, step=h, method="jacobi", runtime="native", progress=False,
                           real_time=1.0)
    pd.testing.assert_frame_equal(paced, free, check_exact=True)
    rt = paced.attrs["real_time"]
    _consistent(rt, stop, 1.0)
    assert rt["slice_steps"] == 1 and rt["slices"] == 10


def test_variable_step_run_is_paced(native_fmus):
    stop = 0.1
    kw = dict(stop_time=stop, method="adaptive", runtime="native", progress=False)
    free = cosim.simulate("quarter-car", **kw)
    paced = cosim.simulate("quarter-car", real_time=2.0, **kw)
    pd.testing.assert_frame_equal(paced, free, check_exact=True)
    rt = paced.attrs["real_time"]
    _consistent(rt, stop, 2.0)
    assert rt["loop"] == "python" and rt["slice_steps"] == 0 and rt["slices"] >= 1


def test_live_view_prints_the_recorded_values(native_fmus):
    stream = io.StringIO()
    view = LiveView(["sprung.x", "road.x"], stream=stream, period=0.1)
    df = cosim.simulate("quarter-car", stop_time=0.5, runtime="native", progress=False, real_time=1.0,
                        observers=[view], record=["sprung.x", "road.x"])
    lines = stream.getvalue().splitlines()
    assert 3 <= view.lines == len(lines) <= 7, lines  # about one per 0.1 s of wall time, and a last one
    pattern = re.compile(r"t = (\S+) s  RT (\S+)  sprung\.x = (\S+) m  road\.x = (\S+) m$")
    for line in lines:
        m = pattern.match(line)
        assert m, line
        t, rt, x, road = map(float, m.groups())
        row = df.iloc[(df.index.to_series() - t).abs().argmin()]
        assert abs(row.name - t) <= 5e-7 * max(1.0, t)  # the time printed (6 significant digits) is a row
        assert x == pytest.approx(row["sprung.x"], rel=1e-5, abs=1e-12)
        assert road == pytest.approx(row["road.x"], rel=1e-5, abs=1e-12)
        assert 0.2 < rt < 1.5  # paced at factor 1: about 1 over each interval
    assert float(pattern.match(lines[-1]).group(1)) == pytest.approx(0.5)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, timeout=300)


def test_cli_real_time_reports_factor_and_lag(native_fmus):
    res = _cli("run", "quarter-car", "--stop-time", "1.2", "--runtime", "native", "--real-time", "2",
               "--live", "sprung.x")
    assert res.returncode == 0, res.stderr
    m = re.search(r"real time: factor 2 requested, (\S+) achieved, 1\.2 s in (\S+) s wall, worst lag (\S+) ms",
                  res.stderr)
    assert m, res.stderr
    assert float(m.group(2)) >= 0.6 * (1 - 1e-6) and float(m.group(1)) == pytest.approx(1.2 / float(m.group(2)),
                                                                                         rel=2e-3)
    live = [ln for ln in res.stderr.splitlines() if ln.startswith("t = ")]
    assert live and all("sprung.x = " in ln and ln.endswith(" m") for ln in live)
    assert "t = 1.2 s" in live[-1]


@pytest.mark.parametrize("args, words", [
    (["--real-time", "0"], "FACTOR must be a positive number"),
    (["--live", "sprung.nothing"], "sprung.nothing"),
])
def test_cli_bad_real_time_options_one_line(built_fmus, args, words):
    res = _cli("run", "quarter-car", "--stop-time", "0.01", *args)
    assert res.returncode == 2, res.stderr
    assert words in res.stderr and "Traceback" not in res.stderr


@pytest.mark.long
def test_five_seconds_at_factor_one_take_five_seconds(native_fmus):
    """The issue's timing claim: 5 s of quarter car at factor 1 within 2 % of 5 s of wall time (the paced
    steps; benchmarks/real_time.py gives the medians). Bit-identical to the unpaced run."""
    stop = 5.0
    t0 = time.perf_counter()
    paced = _run(stop, real_time=1.0)
    outside = time.perf_counter() - t0
    rt = paced.attrs["real_time"]
    _consistent(rt, stop, 1.0)
    assert rt["wall_time"] == pytest.approx(5.0, rel=0.02), rt
    assert outside >= rt["wall_time"]
    pd.testing.assert_frame_equal(paced, _run(stop), check_exact=True)


def test_paced_run_with_checkpoints_is_bit_identical(native_fmus, tmp_path):
    """Checkpoint segments and pacing slices both cut the compiled loop's batches: the result is unchanged."""
    stop = 0.3
    free = _run(stop)
    paced = _run(stop, real_time=2.0, checkpoint=tmp_path / "ck", checkpoint_every=0.02)
    pd.testing.assert_frame_equal(paced, free, check_exact=True)
    _consistent(paced.attrs["real_time"], stop, 2.0)
    assert (tmp_path / "ck").is_file()
