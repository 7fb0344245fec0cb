"""The result rows the compiled loop writes straight into the run's storage (cosim.run.recording: the Recorder's
columns, spare rows for what only the checks read): the frame, its checks and every observer's rows equal the
Python loop's bit for bit, for a run whose length is not a multiple of the step, twice the step, a decimated
result, a user observer and a run stopped early."""

from __future__ import annotations

import signal

import numpy as np
import pytest

from cosim.describe.scenario import load
from cosim.errors import SimulationError
from cosim.io.observers import Observer
from cosim.run import fastloop, interrupt
from cosim.run.execution import Execution

pytestmark = pytest.mark.skipif(fastloop.load() is None, reason="compiled loop unavailable (no gcc)")


class PerRow(Observer):
    """A user observer overriding ``observe``: called once per communication point, copies kept."""

    def start(self, columns, units, meta):
        self.rows = []

    def observe(self, t, values):
        self.rows.append(np.concatenate([[t], values]))


class Blocks(Observer):
    """An observer taking the compiled loop's blocks (``record_block``); asks for a stop after ``stop_after``
    rows (as SIGINT would, between batches)."""

    def __init__(self, every: int = 1, stop_after: int | None = None) -> None:
        super().__init__(every)
        self.stop_after = stop_after

    def start(self, columns, units, meta):
        self.rows = []

    def record(self, t, values):
        self.rows.append(np.concatenate([[t], values]))

    def record_block(self, rows):
        assert not rows.flags.writeable  # a view of the result storage
        self.rows.extend(np.array(rows))
        if self.stop_after is not None and len(self.rows) >= self.stop_after:
            interrupt._requested = signal.SIGINT


def _run(monkeypatch, fast: bool, stop: float, step: float = 1e-3, every: int = 1, stop_after: int | None = None,
         **kw):
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
    monkeypatch.setattr(interrupt, "_requested", None)
    per_row, blocks = PerRow(), Blocks(every, stop_after)
    with Execution(load("tractor-semitrailer"), stop_time=stop, step=step, runtime="native", every=every,
                   observers=[per_row, blocks], **kw) as ex:
        ex.initialize()
        assert (fastloop.why_not(ex) is None) == fast
        try:
            ex.run()
            df = ex.result()
        except SimulationError as exc:
            df = exc.partial
            df.attrs["error"] = str(exc)
    return df, np.array(per_row.rows), np.array(blocks.rows)


def _same(a, b) -> None:
    assert list(a.columns) == list(b.columns)
    assert a.index.values.tobytes() == b.index.values.tobytes()
    assert a.values.tobytes() == b.values.tobytes()
    assert a.attrs == b.attrs  # the checks (hinge gap, bonds, the tractor's limits) too


@pytest.mark.parametrize("step, stop", [(1e-3, 0.2503), (2e-3, 0.3)])
def test_engine_rows_equal_the_python_loop_and_reach_every_observer(monkeypatch, step, stop):
    fast, per_row, blocks = _run(monkeypatch, True, stop, step)
    slow, per_row_slow, blocks_slow = _run(monkeypatch, False, stop, step)
    _same(fast, slow)
    assert fast.index[-1] == stop and len(fast) == int(np.ceil(stop / step - 1e-9)) + 1
    table = np.column_stack([fast.index.values, fast.values])
    for rows in (per_row, blocks, per_row_slow, blocks_slow):
        assert rows.tobytes() == table.tobytes()
    assert {c["name"] for c in fast.attrs["checks"]} >= {"hinge_gap", "power_bond", "beyond_table"}


def test_a_decimated_result_with_power_columns_keeps_the_checks_of_every_point(monkeypatch):
    full, _, _ = _run(monkeypatch, True, 0.2, power=True)
    fast, per_row, blocks = _run(monkeypatch, True, 0.2, every=3, power=True)
    slow, _, blocks_slow = _run(monkeypatch, False, 0.2, every=3, power=True)
    _same(fast, slow)
    assert fast.values.tobytes() == full.iloc[::3].values.tobytes()
    assert fast.attrs["checks"] == full.attrs["checks"]  # read at every communication point, not every third
    assert blocks.tobytes() == blocks_slow.tobytes() == np.column_stack([fast.index.values, fast.values]).tobytes()
    assert len(per_row) == len(full)  # observe is called per communication point; decimation is record's


def test_a_run_stopped_early_keeps_every_row_computed(monkeypatch):
    full, _, _ = _run(monkeypatch, True, 6.0)  # more than one batch (4096 steps)
    part, per_row, blocks = _run(monkeypatch, True, 6.0, stop_after=1000)  # the stop asked in the first batch
    assert "interrupted by SIGINT" in part.attrs["error"]
    n = len(part)
    assert 1000 <= n < len(full) and len(blocks) == len(per_row) == n
    assert part.values.tobytes() == full.values[:n].tobytes()
    assert part.index.values.tobytes() == full.index.values[:n].tobytes()
    assert blocks.tobytes() == np.column_stack([part.index.values, part.values]).tobytes()
    assert [c["name"] for c in part.attrs["checks"]] == [c["name"] for c in full.attrs["checks"]]


def test_a_long_decimated_run_keeps_only_the_checked_columns_of_every_point(monkeypatch):
    # 10 s at 1 ms: 10001 points in three batches; every=7 keeps 1429 rows, the checks all 10001
    monkeypatch.setenv("COSIM_FASTLOOP", "1")
    full, _, _ = _run(monkeypatch, True, 10.0, power=True)
    with Execution(load("tractor-semitrailer"), stop_time=10.0, step=1e-3, runtime="native", every=7,
                   power=True) as ex:
        ex.initialize()
        batch = fastloop.runner(ex, 10_000).batch
        assert batch < 10_000
        ex.run()
        df = ex.result()
        rec, kept, store = ex.recorder, ex._kept, ex._store
        assert rec._data.shape == (len(rec.columns) + 1, 1429)  # reserved for the decimated rows, nothing grew
        names = ex._checker.names
        assert 0 < len(names) < len(rec.columns) and kept._data.shape == (1 + len(names), 10_001)
        assert store._data.shape[1] <= batch and len(store) == 0  # one batch's rows, emptied after each
    assert df.values.tobytes() == full.iloc[::7].values.tobytes()
    assert df.attrs["checks"] == full.attrs["checks"]  # of every point, as the full result's
