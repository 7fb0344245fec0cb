"""Input tables: measured signals driving unconnected inputs (``--input FILE.csv``, scenario ``input``).

A table has a column ``time`` (s, non-decreasing; a time given twice is an event: the later row holds from
that time on) and one column per driven input, named ``component.variable``. At every exchange at time t the
master sets each driven input to the table's value at t:

* continuous Real inputs (variability ``continuous``): linear interpolation between the rows around t;
* discrete inputs (Real with variability ``discrete``, Integer, Enumeration, Boolean, String): the value of
  the last row at or before t (held);
* before the first row the first value, after the last row the last value.

A CSV table with a sidecar ``FILE.units.json`` (as cosim writes its results, :mod:`cosim.io.outputs`) has
its units checked against the inputs' declared units. Values are read in the input's declared type
(:func:`cosim.fmi.values.coerce`: Boolean true/false or 1/0, Enumeration item values or names). The inputs are
set at communication points only: a step that crosses a table time sees the value at its start (no input
derivatives, no step cut at table times).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UserError, article, close_matches, did_you_mean
from ..fmi.unit import ModelInfo
from ..fmi.values import coerce


@dataclass
class InputSignal:
    """One driven input: ``times`` (s) and ``values`` (float64 in the exchange's representation, or str for
    String inputs); ``linear`` for continuous Real inputs, held otherwise."""

    component: str
    variable: str
    type: str
    times: np.ndarray
    values: np.ndarray | list[str]
    linear: bool

    def at(self, t: float) -> float | str:
        """The signal's value at ``t`` (module docstring); ``table_value`` in ``cosim/run/_fastloop.c`` makes the
        same operations in the same order (bit-identical, tests/test_fastloop_tables.py)."""
        times = self.times
        k = int(np.searchsorted(times, t, side="right"))  # rows 0..k-1 are at or before t
        if k == 0:
            return self.values[0]
        if not self.linear or k == len(times) or times[k - 1] == t:
            return self.values[k - 1]
        t0, t1 = times[k - 1], times[k]
        v0, v1 = self.values[k - 1], self.values[k]
        return v0 + (v1 - v0) * ((t - t0) / (t1 - t0))


def read_table(source: str | Path | object) -> tuple[str, np.ndarray, dict[str, list]]:
    """(name for messages, times, {column: values}) of a CSV file, or of a pandas DataFrame with a ``time``
    column (or index)."""
    import pandas as pd

    if isinstance(source, pd.DataFrame):
        name = "input table"
        df = source if "time" in source.columns else source.reset_index()
    else:
        name = str(source)
        path = Path(source)
        if not path.exists():
            raise UserError(f"--input {name}: file not found")
        try:
            df = pd.read_csv(path, keep_default_na=False, dtype=str)
        except (ValueError, pd.errors.ParserError) as exc:
            raise UserError(f"{name}: not a readable CSV table ({exc})") from exc
    df.columns = [str(c).strip() for c in df.columns]
    if "time" not in df.columns:
        raise UserError(f"{name}: no column 'time' (expected time, then component.variable columns)")
    if len(df) == 0:
        raise UserError(f"{name}: the table has no rows")
    try:
        times = np.asarray(df["time"], dtype=float)
    except ValueError as exc:
        raise UserError(f"{name}: column time: not a number ({exc})") from exc
    if not np.all(np.isfinite(times)):
        raise UserError(f"{name}: column time: every time must be a finite number of seconds")
    back = np.nonzero(np.diff(times) < 0)[0]
    if len(back):
        i = int(back[0]) + 1
        raise UserError(f"{name}: column time decreases at row {i + 1} ({times[i - 1]:g} s then {times[i]:g} s); "
                        "sort the table by time")
    return name, times, {c: list(df[c]) for c in df.columns if c != "time"}


def _sidecar_units(source: str | Path | object) -> dict[str, str]:
    """The units of a CSV table's sidecar ``FILE.units.json`` (as cosim writes result CSVs), or {}."""
    if not isinstance(source, (str, Path)):
        return {}
    from .outputs import read_units

    try:
        return read_units(Path(source))
    except (OSError, ValueError) as exc:
        raise UserError(f"{source}: its units file is not readable JSON ({exc})") from exc


def resolve(source: str | Path | object, infos: dict[str, ModelInfo], connected: set[tuple[str, str]],
            problems: list[str]) -> list[InputSignal]:
    """The signals of table ``source`` checked against the model descriptions: every column an input that
    no connection drives, every value of the input's type. Problems are appended (one per column)."""
    name, times, columns = read_table(source)
    units = _sidecar_units(source)
    signals = []
    for col, raw in columns.items():
        comp, _, var = col.partition(".")
        info = infos.get(comp)
        v = info.variables.get(var) if info is not None else None
        if v is None:
            near = close_matches(col, [f"{c}.{n}" for c, i in infos.items() for n in i.inputs()])
            problems.append(f"{name}: column {col!r}: no such variable{did_you_mean(near)}")
            continue
        if v.causality != "input":
            problems.append(f"{name}: column {col!r}: is {article(v.causality)}; a table drives inputs")
            continue
        if (comp, var) in connected:
            problems.append(f"{name}: column {col!r}: the input is already driven by a connection")
            continue
        if units.get(col) and v.unit and units[col] != v.unit:
            problems.append(f"{name}: column {col!r}: unit {units[col]!r} in its .units.json, the input is in "
                            f"{v.unit!r}; convert the column")
            continue
        try:
            values = [coerce(v, x, f"{name}: column {col!r}, row {i + 1}") for i, x in enumerate(raw)]
        except UserError as exc:
            problems.append(str(exc))
            continue
        if v.type == "String":
            signals.append(InputSignal(comp, var, v.type, times, values, False))
            continue
        arr = np.array([float(x) for x in values])
        if not all(math.isfinite(x) for x in arr):
            problems.append(f"{name}: column {col!r}: values must be finite")
            continue
        linear = v.type == "Real" and v.variability == "continuous"
        signals.append(InputSignal(comp, var, v.type, times, arr, linear))
    return signals
