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


def test_bond_checks_against_the_trapezoid_per_bond():
    t = np.linspace(0.0, 2.0, 2001)
    values = {"time": t, "bond.x--y.power": np.sin(7 * t), "bond.x--y.residual": 1e-6 * t,
              "bond.u--v.power": -3.0 * t, "bond.u--v.residual": np.full_like(t, -2e-3)}
    checks = bond_checks(values, ["bond.x--y", "bond.missing", "bond.u--v"])
    assert [c.subject for c in checks] == ["x--y", "u--v"]
    for c, name in zip(checks, ["bond.x--y", "bond.u--v"]):
        scale = np.trapezoid(np.abs(values[f"{name}.power"]), t)
        assert c.value == pytest.approx(abs(values[f"{name}.residual"][-1]) / scale, rel=1e-12)
    assert checks[1].value == pytest.approx(2e-3 / 6.0, rel=1e-12)  # integral of 3 t over [0, 2] s: 6 J


def test_frames_without_copy_on_write_are_copies(monkeypatch):
    from cosim.io import observers

    monkeypatch.setattr(observers, "_copy_on_write", lambda: False)  # pandas 2.x without the option
    test_frames_are_independent_of_each_other_and_of_the_recorder()
    rec = Recorder()
    rec.start(["a"], {}, {})
    rec.observe_block(_rows(5)[:, :2])
    assert not np.shares_memory(rec.frame()["a"].to_numpy(), rec._data)
