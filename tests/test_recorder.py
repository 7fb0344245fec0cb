"""The in-memory result (Recorder, column-major with a reserved capacity) and the checks' rows
(InvariantRecorder, rows of the same storage): same rows whatever the capacity, frames independent of each other
and of the recorder."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.io.observers import Recorder
from cosim.run.invariants import InvariantRecorder, bond_checks


def _rows(n: int) -> np.ndarray:
    rng = np.random.default_rng(3)
    rows = rng.standard_normal((n, 4))
    rows[:, 0] = np.arange(n) * 1e-3
    return rows


@pytest.mark.parametrize("reserve", [None, 1, 250, 10_000])
def test_recorder_rows_whatever_the_capacity(reserve):
    rows = _rows(1001)
    rec = Recorder(every=2)
    if reserve is not None:
        rec.reserve(reserve)
    rec.start(["a", "b", "c"], {"a": "m"}, {})
    rec.observe(float(rows[0, 0]), rows[0, 1:].copy())  # one row, then blocks (the compiled loop's batches)
    for lo, hi in ((1, 7), (7, 600), (600, 1001)):
        rec.observe_block(rows[lo:hi])
    kept = rows[::2]
    assert len(rec) == len(kept)
    assert rec.rows().tobytes() == kept.tobytes()
    assert rec.rows_from(100).tobytes() == kept[100:].tobytes()
    df = rec.frame()
    assert df.index.name == "time" and list(df.columns) == ["a", "b", "c"]
    assert df.to_numpy().tobytes() == kept[:, 1:].tobytes() and df.index.to_numpy().tobytes() == kept[:, 0].tobytes()
    assert df.attrs["units"] == {"time": "s", "a": "m"}


def test_frames_are_independent_of_each_other_and_of_the_recorder():
    rows = _rows(50)
    rec = Recorder()
    rec.start(["a", "b", "c"], {}, {})
    rec.observe_block(rows)
    first = rec.frame()
    first.iloc[0, 0] = 99.0
    first.columns.name = "renamed"
    second = rec.frame()
    assert second.iloc[0, 0] == rows[0, 1] and second.columns.name is None
    assert rec.rows().tobytes() == rows.tobytes()


def test_checked_columns_are_rows_of_the_storage_read_only_and_beyond_its_capacity():
    """The checks' columns (InvariantRecorder) read the storage a recorder keeps, its spare rows too (a column the
    result does not show); the rows written by the engine (room, wrote) as by record_block; growing past the
    reserve keeps every row."""
    rows = _rows(300)
    store = Recorder()
    store.reserve(10, spare=1)
    store.start(["a", "b"], {}, {})
    chk = InvariantRecorder(["c", "a"])
    chk.bind(store, {"a": 1, "b": 2, "c": 3})
    store.record_block(rows[:50, :3])  # the shown columns only (a resumed run's journal); c written below
    store.room(0)[3, :50] = rows[:50, 3]
    for lo, hi in ((50, 51), (51, 300)):  # the engine's writes: every value of each row
        data = store.room(hi - lo)
        data[:, len(store):len(store) + hi - lo] = rows[lo:hi].T
        store.wrote(hi - lo)
    assert len(chk) == len(store) == 300 and store.room(0).shape[1] >= 300
    values = chk.values()
    assert list(values) == ["time", "c", "a"]
    assert values["c"].tobytes() == rows[:, 3].tobytes() and values["time"].tobytes() == rows[:, 0].tobytes()
    with pytest.raises(ValueError):
        values["a"][0] = 1.0
    assert chk.rows_from(290).tobytes() == rows[290:, [0, 3, 1]].tobytes()
    assert store.rows().tobytes() == rows[:, :3].tobytes()  # the spare row is no column of the result
    assert list(store.frame().columns) == ["a", "b"]
    again = Recorder()
    again.reserve(300, spare=1)
    again.start(["a", "b"], {}, {})
    resumed = InvariantRecorder(["c", "a"])
    resumed.bind(again, {"a": 1, "b": 2, "c": 3})
    resumed.load_rows(chk.rows_from(0))
    assert len(again) == 300 and resumed.rows_from(0).tobytes() == chk.rows_from(0).tobytes()


def test_a_kept_storage_is_written_again_only_when_it_fits():
    kept = np.full((4, 500), 7.0)
    rec = Recorder()
    rec.reserve(400, spare=1, reuse=kept)
    rec.start(["a", "b"], {}, {})
    assert rec.room(0) is kept and len(rec) == 0
    longer = Recorder()
    longer.reserve(600, spare=1, reuse=kept)  # a longer run: a new array
    longer.start(["a", "b"], {}, {})
    assert longer.room(0) is not kept and longer.room(0).shape == (4, 600)
    wider = Recorder()
    wider.reserve(10, reuse=kept)  # another layout
    wider.start(["a", "b"], {}, {})
    assert wider.room(0) is not kept


def test_bond_checks_are_the_residual_over_the_energy_through_the_bond():
    """The ratio of the monitor's two sums; beside: no energy through a bond (0 residual: 0, else inf), a
    non-finite residual or energy (inf, a warning)."""
    checks = bond_checks({"bond.x--y": (1e-6, 2.0), "bond.u--v": (-2e-2, 6.0), "bond.z--w": (0.0, 0.0),
                          "bond.p--q": (1e-9, 0.0), "bond.n--m": (float("nan"), 1.0), "bond.i--j": (0.0, np.inf)})
    assert [c.subject for c in checks] == ["x--y", "u--v", "z--w", "p--q", "n--m", "i--j"]
    assert [c.value for c in checks] == [5e-7, 2e-2 / 6.0, 0.0, np.inf, np.inf, np.inf]
    assert [c.ok for c in checks] == [True, False, True, False, False, False]
    assert "|residual work| 0.02 J over the energy through the bond 6 J" in checks[1].measure


def test_frames_without_copy_on_write_are_copies(monkeypatch):
    from cosim.io import observers

    monkeypatch.setattr(observers, "_copy_on_write", lambda: False)  # pandas 2.x without the option
    test_frames_are_independent_of_each_other_and_of_the_recorder()
    rec = Recorder()
    rec.start(["a"], {}, {})
    rec.observe_block(_rows(5)[:, :2])
    assert not np.shares_memory(rec.frame()["a"].to_numpy(), rec._data)


@pytest.mark.parametrize("every", [1, 10])
def test_a_long_run_reserves_all_its_rows_where_they_fit(native_fmus, every):
    """A quarter car of 300 001 points (beyond the 2^18 rows always reserved): the storage holds all of them from the
    start, so it never copies its rows to grow (a doubled capacity would hold 524 288); decimated, the result's one
    row in 10 and the checks' columns at every point alike. Beside: a budget that fits fewer rows reserves at least
    2^18 and doubles from there."""
    from cosim.describe.scenario import load
    from cosim.run import recording
    from cosim.run.execution import Execution

    points = 300_001
    with Execution(load("quarter-car"), stop_time=30.0, every=every, progress=False, runtime="native") as ex:
        ex.initialize()
        ex.run()
        capacities = [ex.recorder.room(0).shape[1]] + ([ex._kept.room(0).shape[1]] if every > 1 else [])
    assert capacities == ([points] if every == 1 else [-(-points // every), points])
    fit = recording._reserve_bytes() // (8 * 36)  # rows of 36 values the budget holds
    assert recording.reserved_rows(10 * fit, 36) == max(recording.RESERVE_ROWS, fit) < 10 * fit
    assert recording.reserved_rows(10, 36) == 10
