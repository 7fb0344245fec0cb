"""Observers record what an execution computes; they are the only part that writes files.

Order of calls: :meth:`Observer.start` once after initialization (columns, units and metadata known); then, in
time order, one row per communication point (t0 and after every macro step): :meth:`Observer.observe` for a point
the Python loop computed, :meth:`Observer.observe_block` for consecutive points the compiled loop computed
(by default the same decimation by ``every``, then :meth:`Observer.record_block`; an observer that overrides
``observe`` gets it per row instead); then :meth:`Observer.finish` exactly once, also when the run fails or is
interrupted (so every row computed before is kept).

The compiled loop writes its rows straight into the result storage, the run's :class:`Recorder` (``every`` 1;
:mod:`cosim.run.recording`), and hands every other observer a read-only view of them (``rows[i]`` is
``[t, values...]``, strided): an observer that keeps rows beyond its call copies them.

Rows are float64 arrays. A column whose FMI type (``meta["types"]``) is not Real carries its values as
:mod:`cosim.fmi.values` describes (Integer, Enumeration, Boolean exact; String as codes of ``meta["strings"]``);
the Recorder and the writers turn them into typed results.
"""

from __future__ import annotations

import os
import sys
import time as _time
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import OutputError
from ..fmi.values import csv_text, typed_column


class Observer:
    """Base observer; ``every`` records one communication point in ``every`` (decimation)."""

    def __init__(self, every: int = 1) -> None:
        self.every = max(1, int(every))
        self._count = 0

    def start(self, columns: list[str], units: dict[str, str], meta: dict) -> None:
        """Called once with the recorded column names and their units."""

    def observe(self, t: float, values: np.ndarray) -> None:
        """Called after each communication point with the recorded values."""
        self._count += 1
        if (self._count - 1) % self.every == 0:
            self.record(t, values)

    def record(self, t: float, values: np.ndarray) -> None:
        """Store one row (after decimation)."""

    def observe_block(self, rows: np.ndarray) -> None:
        """Called by the compiled loop with the rows ``[t, values...]`` of consecutive communication points:
        the same decimation and result as :meth:`observe` row by row."""
        first = self._count  # rows get counts first+1 ... first+m; a row is kept when (count - 1) % every == 0
        self._count += len(rows)
        self.record_block(rows if self.every == 1 else rows[(-first) % self.every::self.every])

    def record_block(self, rows: np.ndarray) -> None:
        """Store many rows ``[t, values...]`` (already decimated); by default :meth:`record` row by row."""
        for row in rows:
            self.record(float(row[0]), row[1:].copy())

    def finish(self) -> None:
        """Called once at the end of the run, successful or not."""


def note_failure(exc: BaseException, obs: Observer, first: float, last: float | None = None) -> None:
    """Note on ``exc``, raised by observer ``obs``, which observer failed on which row (its time ``first``, s) or rows
    (``first`` .. ``last``): the run's own time may be past them (the compiled loop hands a batch over at its end)."""
    rows = f"the row of t = {first:.9g} s" if last is None else f"the rows of t = {first:.9g} .. {last:.9g} s"
    exc.add_note(f"observer {type(obs).__name__} failed on {rows}")


def with_room(data: np.ndarray, n: int, m: int) -> np.ndarray:
    """``data`` (columns x capacity, its first ``n`` columns used) with room for ``m`` more columns: itself, or a
    copy of its used part in an array of twice the capacity (at least n + m)."""
    if n + m <= data.shape[1]:
        return data
    grown = np.empty((data.shape[0], max(n + m, 2 * data.shape[1])))
    grown[:, :n] = data[:, :n]
    return grown


class Recorder(Observer):
    """Keeps rows in memory and gives a DataFrame with units in ``attrs``.

    The rows are kept column-major, one preallocated float64 array of (1 + columns + spare) x rows (time first):
    the layout of the DataFrame's float block, so :meth:`frame` takes it as it is (no transpose, no copy).
    :meth:`reserve` sizes it for a run's rows (and may hand it an array to reuse); without it, or beyond it, the
    capacity doubles. Its ``spare`` rows hold columns beyond the result's (what the result's checks read,
    :mod:`cosim.run.recording`), never shown by :meth:`frame`, :meth:`rows` or :meth:`rows_from`.

    The compiled loop writes the rows itself (:meth:`room`, then :meth:`wrote`): a recorder with ``every`` 1 is
    the run's result storage (:class:`cosim.run.recording.Recording`); it is then not called per row."""

    chunk = 4096  # rows of the first allocation without reserve

    def start(self, columns: list[str], units: dict[str, str], meta: dict) -> None:
        self.columns, self.units, self.meta = columns, units, meta
        width = len(columns) + 1 + getattr(self, "_spare", 0)
        rows = max(1, getattr(self, "_reserved", self.chunk))
        kept = self.__dict__.pop("_reuse", None)
        fits = kept is not None and kept.shape[0] == width and kept.shape[1] >= rows and kept.flags.c_contiguous
        self._data = kept if fits else np.empty((width, rows))
        self._n = 0

    def reserve(self, rows: int, spare: int = 0, reuse: np.ndarray | None = None) -> None:
        """Room for ``rows`` recorded rows (before decimation by ``every``) without growing, and ``spare`` rows
        of values beyond the columns; ``reuse``: a C-contiguous float64 array of that shape (or longer rows)
        to write into instead of a new one (an earlier pooled run's, that nothing else holds). Call before
        :meth:`start`."""
        self._reserved = -(-max(1, int(rows)) // self.every)
        self._spare = int(spare)
        if reuse is not None:
            self._reuse = reuse

    def room(self, m: int) -> np.ndarray:
        """The data array ((1 + columns + spare) x capacity, C order) with room for ``m`` more rows after the
        :meth:`__len__` recorded ones (a larger copy if needed: take it again after each call)."""
        self._data = with_room(self._data, self._n, m)
        return self._data

    def wrote(self, m: int) -> None:
        """``m`` rows were written into :meth:`room`'s array after the recorded ones (every value of each
        row, the spare ones too): they are recorded, as ``m`` calls of :meth:`observe` would have done
        (``every`` 1)."""
        self._n += m
        self._count += m

    def clear(self) -> None:
        """Forget the recorded rows (the array is kept for the next ones)."""
        self._n = 0

    def record(self, t: float, values: np.ndarray) -> None:
        col = self.room(1)[:, self._n]
        col[0] = t
        col[1:1 + len(values)] = values
        self._n += 1

    def record_block(self, rows: np.ndarray) -> None:
        """Store many rows ``[t, values...]`` at once (already decimated); same result as :meth:`record`
        row by row (the spare values of these rows are left as they are)."""
        m = len(rows)
        self.room(m)[:rows.shape[1], self._n:self._n + m] = rows.T
        self._n += m

    def rows(self) -> np.ndarray:
        """All recorded rows ``[t, values...]`` as one array."""
        return self.rows_from(0) if hasattr(self, "_data") else np.empty((0, 1))

    def __len__(self) -> int:
        return self._n if hasattr(self, "_data") else 0

    def rows_from(self, start: int) -> np.ndarray:
        """The recorded rows ``[t, values...]`` from row ``start`` on (a new array)."""
        if not hasattr(self, "_data"):
            return np.empty((0, len(getattr(self, "columns", [])) + 1))
        return np.ascontiguousarray(self._data[:len(self.columns) + 1, start:self._n].T)

    def frame(self) -> pd.DataFrame:
        """All recorded rows: index ``time`` (s), columns ``component.variable`` in their types' dtypes
        (float64, int64 for Integer and Enumeration, bool, string; :mod:`cosim.fmi.values`).

        No copy under copy-on-write (pandas 3, or its option in 2.x): the frame is a shallow copy of a frame over
        the recorder's own rows that the recorder keeps, so pandas copies them before anything writes into a
        returned frame (the recorder never rewrites them; later rows go beyond them). Without it, one copy."""
        columns = getattr(self, "columns", [])
        n = len(self)
        cow = _copy_on_write()
        base = self.__dict__.get("_base") if cow else None
        if base is None or len(base) != n:
            data = self._data[:len(columns) + 1, :n] if n else np.empty((len(columns) + 1, 0))
            if not cow:
                data = data.copy()
            base = pd.DataFrame(data[1:].T, index=pd.Index(data[0], name="time", copy=False),
                                columns=_column_index(columns), copy=False)
            if cow:
                self._base = base
        df = base.copy(deep=False) if cow else base
        df.index, df.columns = base.index.copy(), base.columns.copy()  # renaming one frame's axes: only its own
        meta = dict(getattr(self, "meta", {}))
        texts = meta.pop("strings", [])
        types = meta.get("types", {})
        for c in columns:
            kind = types.get(c, "Real")
            if kind != "Real":
                df[c] = typed_column(base[c].to_numpy(), kind, texts)
        df.attrs["units"] = {"time": "s", **getattr(self, "units", {})}
        df.attrs.update(meta)
        return df


def _copy_on_write() -> bool:
    """pandas copies a block shared by two frames before writing into it: always from 3.0, an option in 2.x."""
    return int(pd.__version__.split(".")[0]) >= 3 or pd.get_option("mode.copy_on_write") is True


_INDEXES: dict[tuple[str, ...], pd.Index] = {}  # the column Index of each structure seen (runs of a sweep share it)


def _column_index(columns: list[str]) -> pd.Index:
    """The columns' Index: built once per column list (0.2 ms); the kept frame of every recorder of these columns
    has it (a returned frame has a shallow copy of its own, :meth:`Recorder.frame`)."""
    key = tuple(columns)
    index = _INDEXES.get(key)
    if index is None:
        if len(_INDEXES) >= 64:
            _INDEXES.clear()
        index = _INDEXES[key] = pd.Index(columns)
    return index


class CsvWriter(Observer):
    """Streams rows to a CSV file as they are computed (written every ``flush_every`` rows).

    First column ``time``, then one column per ``component.variable``; the units go to the sidecar
    ``FILE.units.json`` (:mod:`cosim.io.outputs`). Rows are written to ``FILE.part`` and :meth:`finish` (also
    after a failed or interrupted run) writes the last rows and renames it to ``FILE``; a killed process
    leaves ``FILE.part`` with the rows up to the last write (``cosim recover FILE.part`` cuts a last partial
    line and renames it). Values by type (:func:`cosim.fmi.values.csv_text`):
    Integer and Enumeration as whole numbers, Boolean as ``true``/``false``, String double-quoted, Real as
    the shortest text that reads back to the same double. An all-Real table is formatted in blocks by
    :func:`csv_lines`, in a writer thread (so the formatting and the file writes overlap the stepping): the
    first row, written at once, as Python's ``repr``, the others as orjson writes them (``1.0``, ``-0.0``,
    ``1e-7`` where ``repr`` gives ``1e-07``, ``0.00001`` for its ``1e-05``): the same doubles.

    A failed write (disk full, file size limit) raises :class:`~cosim.errors.OutputError` naming the file;
    the file is cut back to the last complete block written, renamed into place by :meth:`finish`, and the
    writer thread is always joined.
    """

    def __init__(self, path: str | Path, every: int = 1, flush_every: int = 4096) -> None:
        super().__init__(every)
        self.path = Path(path)
        self.flush_every = max(1, int(flush_every))

    def start(self, columns: list[str], units: dict[str, str], meta: dict) -> None:
        from .outputs import part_name, write_units

        self.path.parent.mkdir(parents=True, exist_ok=True)
        write_units(self.path, {"time": "s", **{c: units.get(c, "") for c in columns}})
        self._part = part_name(self.path)
        self._f = self._part.open("wb")
        self._good = 0  # bytes of complete lines known to be in the file
        self._rows = 0
        types = meta.get("types", {})
        self._kinds = [types.get(c, "Real") for c in columns]
        self._typed = any(k != "Real" for k in self._kinds)
        self._texts = meta.get("strings", [])
        self._buf = np.empty((self.flush_every, len(columns) + 1))
        self._n = 0
        self._writer: _Background | None = None
        self._written = _time.perf_counter()
        self._line(",".join(["time", *columns]), flush=True)

    def _failed(self, exc: BaseException) -> OutputError:
        return OutputError(f"--out {self.path}: writing the results failed ({_reason(exc)}); the rows written before "
                           f"are kept in {self.path}")

    def _append(self, block: np.ndarray) -> None:
        """Write ``block`` as CSV lines (in the writer thread); ``_good`` then counts them."""
        self._f.write(csv_lines(block))
        self._f.flush()
        self._good = self._f.tell()

    def _line(self, text: str, flush: bool = False) -> None:
        """Write one line (in the run's thread); ``flush``: to the file now."""
        try:
            self._f.write(text.encode() + b"\n")
            if flush:
                self._f.flush()
                self._good = self._f.tell()
        except OSError as exc:
            raise self._failed(exc) from None

    def record(self, t: float, values: np.ndarray) -> None:
        if self._typed:
            cells = [csv_text(v, k, self._texts) for v, k in zip(values, self._kinds)]
            self._rows += 1
            self._line(",".join([repr(float(t)), *cells]), flush=self._rows % self.flush_every == 0)
            return
        if self._rows == 0:
            self._line(",".join([repr(float(t)), *(repr(float(v)) for v in values)]), flush=True)
            self._rows = 1
            return
        row = self._buf[self._n]
        row[0] = t
        row[1:] = values
        self._n += 1
        self._rows += 1
        # a slow run (a row every few ms) also reaches the file at least once a second
        if self._n == self.flush_every or (self._n % 64 == 0 and _time.perf_counter() - self._written > 1.0):
            self._write_buffer()

    def record_block(self, rows: np.ndarray) -> None:
        if self._typed:
            super().record_block(rows)
            return
        if self._rows == 0 and len(rows):
            self.record(float(rows[0, 0]), rows[0, 1:])
            rows = rows[1:]
        i, m = 0, len(rows)
        while i < m:
            take = min(self.flush_every - self._n, m - i)
            self._buf[self._n:self._n + take] = rows[i:i + take]
            self._n += take
            self._rows += take
            i += take
            if self._n == self.flush_every:
                self._write_buffer()

    def _write_buffer(self) -> None:
        if not self._n:
            return
        if self._writer is None:
            self._writer = _Background(self._append, self._failed, "cosim-csv-writer")
        self._writer.put(self._buf[: self._n].copy())
        self._n = 0
        self._written = _time.perf_counter()

    def finish(self) -> None:
        """Write the last rows, join the writer thread, close and rename the file, whatever fails; then raise
        the first failure (the file holds every complete line written before it)."""
        if not hasattr(self, "_f") or getattr(self, "_finished", False):
            return
        self._finished = True
        failure: BaseException | None = None
        try:
            self._write_buffer()
        except BaseException as exc:  # noqa: BLE001 - the thread is joined and the file renamed first
            failure = exc
        if self._writer is not None:
            try:
                self._writer.close()  # always joins the thread
            except BaseException as exc:  # noqa: BLE001
                failure = failure or exc
        try:
            self._f.flush()
            if failure is None:
                self._good = self._f.tell()
        except (OSError, ValueError) as exc:  # ValueError: the file was closed under the writer
            failure = failure or self._failed(exc)
        try:
            self._f.close()
        except OSError:
            pass  # the flush above failed already: the file is cut back to its last complete line below
        if failure is not None:
            os.truncate(self._part, self._good)
        os.replace(self._part, self.path)
        if failure is not None:
            raise failure


def csv_lines(block: np.ndarray) -> bytes:
    """The CSV lines (``\\n`` after each) of the rows of a 2-D float64 ``block``, each value as the shortest
    text that reads back to the same double: orjson's numpy serialization of the values in row order
    (``[a,b,c,d]``, about 40 ns a value, against pyarrow's CSV cast, about 300 ns), each row's last comma made a
    newline (about 20 ns a value more). orjson writes NaN and infinities as ``null``, so a block holding one is
    written with Python's ``repr`` (``nan``, ``inf``, ``-inf``) instead."""
    import orjson

    if not block.size:
        return b""
    if not np.isfinite(block).all():
        return "".join(",".join(map(repr, row)) + "\n" for row in block.tolist()).encode()
    flat = orjson.dumps(np.ascontiguousarray(block, dtype=np.float64).ravel(), option=orjson.OPT_SERIALIZE_NUMPY)
    text = np.frombuffer(flat, np.uint8)[1:].copy()  # without the "[" (no comma or bracket inside a number)
    cols = block.shape[1]
    text[np.flatnonzero(text == ord(","))[cols - 1::cols]] = ord("\n")
    text[-1] = ord("\n")  # the "]"
    return text.tobytes()


def _reason(exc: BaseException) -> object:
    """What a writer's error message says of ``exc``: an OSError's text without its number (``No space left on
    device``), another exception as it prints."""
    return exc.strerror or exc if isinstance(exc, OSError) else exc


class _Background:
    """Runs ``work(item)`` for each item :meth:`put`, in one thread, in order (a bounded queue: the run waits rather
    than piling up rows). The first failure is raised by the next :meth:`put` or by :meth:`close` (which always
    joins the thread) as ``failed(exc)``, the owner's OutputError; the items after it are dropped."""

    def __init__(self, work, failed, name: str) -> None:
        import queue
        import threading

        self._work_item, self._failed = work, failed
        self._q: queue.Queue = queue.Queue(maxsize=4)
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while (item := self._q.get()) is not None:
            if self._error is not None:
                continue
            try:
                self._work_item(item)
            except BaseException as exc:  # noqa: BLE001 - handed to the run's thread
                self._error = exc

    def _raise(self) -> None:
        err = self._error  # kept: the items after a failure are dropped
        if err is not None:
            raise self._failed(err) from (None if isinstance(err, OSError) else err)

    def put(self, item) -> None:
        self._raise()
        self._q.put(item)

    def close(self) -> None:
        self._q.put(None)
        self._thread.join()
        self._raise()


class ProgressBar(Observer):
    """A progress bar on stderr, shown only on a terminal and only for runs longer than ``after`` s."""

    def __init__(self, stop_time: float, after: float = 2.0) -> None:
        super().__init__(1)
        self.stop_time, self.after = stop_time, after
        self.enabled = sys.stderr.isatty()
        self._t0 = _time.perf_counter()
        self._last = 0.0

    def record(self, t: float, values: np.ndarray) -> None:
        if not self.enabled:
            return
        now = _time.perf_counter()
        if now - self._t0 < self.after or now - self._last < 0.2:
            return
        self._last = now
        frac = min(1.0, t / self.stop_time) if self.stop_time else 1.0
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r[{bar:<30}] {100 * frac:5.1f} %  t = {t:.3f} s")
        sys.stderr.flush()

    def record_block(self, rows: np.ndarray) -> None:
        if len(rows):
            self.record(float(rows[-1, 0]), rows[-1, 1:])

    def finish(self) -> None:
        if self.enabled and self._last:
            sys.stderr.write("\n")


class ParquetWriter(Observer):
    """Streams rows to a Parquet file (pyarrow) that survives a killed process up to its last row group.

    Columns ``time`` and one per ``component.variable`` (float64; int64, bool and string for the other FMI
    types, :mod:`cosim.fmi.values`); the units are stored in the schema metadata (key ``cosim.units``, JSON).
    While the run goes on, row groups are written as complete Parquet files into the folder ``FILE.part``
    (``000000.parquet``, ``000001.parquet``, ...; each under a temporary name, then renamed), one per
    ``rows_per_group`` rows and, for a slow run, at least one a second. The same rows go, in the same writer
    thread (which overlaps the stepping: pyarrow releases the GIL), into the merged file, open as
    ``FILE.part/.merged.tmp`` (hidden: a dataset reader and ``cosim recover`` skip it) in row groups of
    ``rows_per_group`` rows. :meth:`finish` (also after a failed or interrupted run) writes the last rows, closes
    the merged file, renames it to ``FILE`` and removes the folder. A killed process (SIGKILL) leaves
    ``FILE.part``: a Parquet dataset readable as it is (``pandas.read_parquet("FILE.part")``) with every row up
    to its last group, which ``cosim recover FILE.part`` merges into ``FILE`` (:func:`cosim.io.outputs.recover`).
    A merged file that cannot be written (disk full, file size limit) leaves the row-group files, which every
    row reaches, and fails the run at :meth:`finish` naming them.
    """

    def __init__(self, path: str | Path, every: int = 1, rows_per_group: int = 8192) -> None:
        super().__init__(every)
        self.path = Path(path)
        self.rows_per_group = int(rows_per_group)

    def start(self, columns: list[str], units: dict[str, str], meta: dict) -> None:
        import json
        import shutil

        import pyarrow as pa

        from .outputs import dictionary_columns, part_name

        self.path.parent.mkdir(parents=True, exist_ok=True)
        names = ["time", *columns]
        types = meta.get("types", {})
        self._kinds = ["Real", *(types.get(c, "Real") for c in columns)]
        self._texts = meta.get("strings", [])
        arrow = {"Real": pa.float64(), "Integer": pa.int64(), "Enumeration": pa.int64(), "Boolean": pa.bool_(),
                 "String": pa.string(), "Binary": pa.binary()}
        self._schema = pa.schema([pa.field(n, arrow[k]) for n, k in zip(names, self._kinds)],
                                 metadata={"cosim.units": json.dumps({"time": "s", **units})})
        self._dictionary = dictionary_columns(self._schema)
        self._part = part_name(self.path)
        if self._part.is_dir():
            shutil.rmtree(self._part)  # a killed earlier run's groups: this run writes its own
        elif self._part.exists():
            self._part.unlink()
        self._part.mkdir()
        self._groups = 0
        self._buf = np.empty((self.rows_per_group, len(names)))
        self._n = 0
        self._written = _time.perf_counter()
        self._merged = None  # pyarrow.parquet.ParquetWriter of FILE.part/.merged.tmp (the writer thread's)
        self._pending: list = []  # tables of fewer rows than a merged row group, not yet in it
        self._merge_error: OSError | None = None
        self._writer = _Background(self._write_group, self._group_failed, "cosim-parquet-writer")
        self._open = True

    def record(self, t: float, values: np.ndarray) -> None:
        row = self._buf[self._n]
        row[0] = t
        row[1:] = values
        self._n += 1
        if self._n == self.rows_per_group or (self._n % 64 == 0 and _time.perf_counter() - self._written > 1.0):
            self._flush()

    def record_block(self, rows: np.ndarray) -> None:
        i, m = 0, len(rows)
        while i < m:
            take = min(self.rows_per_group - self._n, m - i)
            self._buf[self._n:self._n + take] = rows[i:i + take]
            self._n += take
            i += take
            if self._n == self.rows_per_group or _time.perf_counter() - self._written > 1.0:
                self._flush()

    def _flush(self) -> None:
        """Hand the buffered rows to the writer thread (a failure of an earlier group is raised here)."""
        if not self._n:
            return
        block = self._buf[: self._n].copy()
        self._n = 0
        self._written = _time.perf_counter()
        self._writer.put(block)

    def _group_failed(self, exc: BaseException) -> OutputError:
        return OutputError(f"--out {self.path}: writing a row group to {self._part} failed ({_reason(exc)}); the "
                           f"rows written before are in {self._part}")

    def _write_group(self, block: np.ndarray) -> None:
        """In the writer thread: ``block`` as the next row-group file, then into the merged file."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        cols = [pa.array(typed_column(block[:, j], k, self._texts)) for j, k in enumerate(self._kinds)]
        table = pa.Table.from_arrays(cols, schema=self._schema)
        name = self._part / f"{self._groups:06d}.parquet"
        tmp = self._part / f".{self._groups:06d}.tmp"
        try:
            pq.write_table(table, tmp, use_dictionary=self._dictionary)
            os.replace(tmp, name)
        except OSError:
            tmp.unlink(missing_ok=True)
            raise
        self._groups += 1
        self._merge(table)

    def _merge(self, table, last: bool = False) -> None:
        """Append ``table`` to the merged file in whole row groups of ``rows_per_group`` rows (``last``: the rest
        too, and close it); a failure stops the merging (:attr:`_merge_error`), the row-group files go on."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        if self._merge_error is not None:
            return
        if table is not None:
            self._pending.append(table)
        rows = sum(t.num_rows for t in self._pending)
        whole = rows if last else rows - rows % self.rows_per_group
        try:
            if self._merged is None:
                self._merged = pq.ParquetWriter(self._part / ".merged.tmp", self._schema,
                                                use_dictionary=self._dictionary)
            if whole:
                joined = pa.concat_tables(self._pending)
                self._merged.write_table(joined.slice(0, whole), row_group_size=max(1, self.rows_per_group))
                self._pending = [joined.slice(whole)] if whole < rows else []
            if last:
                self._merged.close()
        except OSError as exc:
            self._merge_error = exc

    def finish(self) -> None:
        """Write the last rows, join the writer thread, close the merged file and rename it to ``FILE``, whatever
        fails; then raise the first failure: a merged file not written (the row groups kept in ``FILE.part``), or
        a row group not written (``FILE`` holds the rows before it)."""
        import shutil

        if not getattr(self, "_open", False):
            return
        self._open = False
        failed = None
        try:
            self._flush()
        except OutputError as exc:
            failed = exc
        try:
            self._writer.close()  # always joins the thread
        except OutputError as exc:
            failed = failed or exc
        self._merge(None, last=True)  # the thread has ended: the rest of what it wrote
        merged, exc = self._part / ".merged.tmp", self._merge_error
        if exc is None:
            try:
                os.replace(merged, self.path)
                shutil.rmtree(self._part)
            except OSError as error:
                exc = error
        if exc is not None:
            try:
                self._merged.close()
            except (OSError, AttributeError):  # AttributeError: never opened
                pass
            merged.unlink(missing_ok=True)  # the folder: the row-group files only
            raise OutputError(f"--out {self.path}: merging the row groups failed ({_reason(exc)}); the rows "
                              f"so far are in {self._part} (a Parquet dataset; cosim recover {self._part})") from None
        if failed is not None:
            raise OutputError(f"{failed}; the rows written before are in {self.path}") from None
