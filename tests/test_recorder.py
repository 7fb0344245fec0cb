"""The in-memory result (Recorder, column-major with a reserved capacity) and the checks' rows
(InvariantRecorder): same rows whatever the capacity, frames independent of each other and of the recorder."""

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


def test_invariant_rows_grow_and_are_read_only_views():
    rows = _rows(300)
    chk = InvariantRecorder(["c", "a"])
    chk.reserve(10)
    chk.start(["a", "b", "c"], {}, {})
    chk.observe_block(rows[:120])
    for row in rows[120:]:
        chk.observe(float(row[0]), row[1:])
    values = chk.values()
    assert list(values) == ["time", "c", "a"]
    assert values["c"].tobytes() == rows[:, 3].tobytes() and values["time"].tobytes() == rows[:, 0].tobytes()
    with pytest.raises(ValueError):
        values["a"][0] = 1.0
    assert chk.rows_from(290).tobytes() == rows[290:, [0, 3, 1]].tobytes()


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
