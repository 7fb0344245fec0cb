"""Checkpoint and restart of a fixed-step run: ``cosim run ... --checkpoint FILE --checkpoint-every S``,
then ``cosim run ... --resume FILE`` continues bit-identically to an uninterrupted run.

A checkpoint is taken between macro steps (the compiled loop returns to Python after every segment, so the
Python objects hold the whole master state there). The format (version :data:`VERSION`, docs/checkpoints.md)
holds no code and no reader executes any: no pickle anywhere.

``FILE``, written to ``FILE.part`` and renamed (a process killed while writing keeps the previous one)::

    cosim-checkpoint 3\\n                     line 1: magic and format version
    <sha256 hex> <payload bytes>\\n          line 2: SHA-256 and length of the payload
    <payload>                               a zip archive:
        meta.json     scenario, run arguments, result file, macro step, time, SHA-256 of every FMU file,
                      per unit: time, FMI call counts, state member; observation count; the rows journal's
                      rows, bytes and SHA-256; the master's state (cosim.run.state: JSON, arrays by key)
        arrays.npz    the master state's arrays (read with allow_pickle=False)
        units/K.bin   unit K's FMU state, serialized by the FMU (fmi2SerializeFMUstate / fmi3SerializeFMUState)

The reader checks the magic, the version, the length and the SHA-256 of the payload before it opens the zip;
anything else is refused in one line. The rows recorded so far are not in the checkpoint: they are appended
to the journal ``FILE.rows`` (raw little-endian float64 rows ``[t, values...]``, as the recorder keeps them),
and the checkpoint names the journal's length and the SHA-256 of that prefix. A checkpoint's size therefore
does not grow with the run, and each row is written once.

Resume: the execution is built and initialized as at the start (units loaded, instantiated, parameters set,
equilibrium solved), then the FMU states are deserialized into the units, the master's state is put back
through the explicit state interface (:meth:`cosim.run.execution.Execution.set_state`, which calls every
algorithm's and coupling piece's ``set_state``), the rows so far are read from the journal (verified),
given to the recorder and replayed into the result files, and the run goes on from the checkpoint's step.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import time as _time
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import CosimError, UserError
from ..run.state import decode, encode

if TYPE_CHECKING:
    from ..run.execution import Execution

MAGIC = "cosim-checkpoint"
VERSION = 3
_HEADER_MAX = 128  # bytes of each header line, at most


class CheckpointWriteError(CosimError):
    """A checkpoint or its rows journal could not be written (disk full, ...); the previous one is kept."""


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def journal_name(path: str | Path, kind: str = "rows") -> Path:
    """A rows journal of checkpoint ``path``: ``FILE.rows`` (the results), ``FILE.checks`` (the checked columns)."""
    path = Path(path)
    return path.with_name(f"{path.name}.{kind}")


def plain(value: Any) -> Any:
    """A run argument as JSON data (paths as text, tuples as lists); UserError for what JSON cannot hold."""
    def refuse(obj: object) -> object:
        if isinstance(obj, Path):
            return str(obj)
        if isinstance(obj, (np.integer, np.floating, np.bool_)):
            return obj.item()
        what = "a DataFrame input table; give it as a CSV file" if type(obj).__name__ == "DataFrame" else \
            f"a {type(obj).__name__}"
        raise UserError(f"--checkpoint: the run's settings hold {what} (a checkpoint records plain values)")
    return json.loads(json.dumps(value, default=refuse))


class Checkpointer:
    """Writes checkpoints of one execution to ``path`` every ``every`` s of wall-clock time (and at none
    other time); ``arguments`` are the ``simulate`` arguments the run was started with, ``out`` its result file
    (a resume writes there unless told otherwise)."""

    def __init__(self, path: str | Path, every: float = 60.0, arguments: dict | None = None,
                 out: str | Path | None = None) -> None:
        if not every > 0:
            raise UserError(f"--checkpoint-every {every}: expected a positive number of seconds")
        self.path = Path(path)
        self.every = float(every)
        self.arguments = plain(dict(arguments or {}))
        self.out = None if out is None else str(out)
        self.written = 0
        self.journal = _Journal(journal_name(self.path), self.path)  # the recorder's rows
        self.checks = _Journal(journal_name(self.path, "checks"), self.path)  # the plausibility checks' rows
        self.restart_clock()

    def check(self, ex: Execution) -> None:
        """Refuse, in one line, a run whose state cannot be checkpointed (before anything is loaded)."""
        if ex.capabilities.variable_step:
            raise UserError(f"--checkpoint: method {ex.algorithm.name} takes variable steps; checkpoints are "
                            "written for fixed-step methods")
        if not ex.algorithm.exposes_state:
            raise UserError(f"--checkpoint: method {ex.algorithm.name} does not expose its state "
                            "(get_state/set_state); run without --checkpoint")
        for name, info in ex.infos.items():
            if name in getattr(ex, "isolated", ()):
                raise UserError(f"--checkpoint: component {name} runs in a worker process (isolate); checkpoints "
                                "are written for units in the master's process")
            if getattr(info, "interface", "cs") == "me":
                raise UserError(f"--checkpoint: component {name} is a Model Exchange unit (FMU {info.path}); its "
                                "event bookkeeping is not part of the FMU state, so checkpoints are not written")
            if not (info.can_serialize_state and info.can_get_set_state):
                raise UserError(f"--checkpoint: FMU {info.path} (component {name}) cannot serialize its state "
                                "(canSerializeFMUstate is false); run without --checkpoint")

    def restart_clock(self) -> None:
        """The interval counts from the first macro step (not from loading)."""
        self._last = self._seg_start = _time.monotonic()
        self._rate = None

    def segment(self, batch: int) -> int:
        """Steps for the compiled loop's next segment: about a quarter of the interval at the measured rate."""
        self._seg_start = _time.monotonic()
        if self._rate is None:
            return 16
        return int(min(batch, max(16, self._rate * self.every / 4)))

    def advanced(self, steps: int) -> None:
        """``steps`` were taken since :meth:`segment`: update the measured rate (steps per second)."""
        dt = _time.monotonic() - self._seg_start
        if steps > 0 and dt > 0:
            self._rate = steps / dt

    def due(self) -> bool:
        return _time.monotonic() - self._last >= self.every

    def adopt(self, ck: dict) -> None:
        """Go on with the journals of the checkpoint ``ck`` being resumed (the same files): their verified rows."""
        self.journal.adopt(ck["rows"], Path(ck["path"]))
        if ck.get("checks"):
            self.checks.adopt(ck["checks"], Path(ck["path"]))

    def write(self, ex: Execution, step: int) -> None:
        """Write the state of ``ex`` before macro step ``step`` (atomically: ``FILE.part``, renamed)."""
        units, blobs = {}, {}
        for k, (name, unit) in enumerate(ex.units.items()):
            if not unit.can_serialize:
                raise UserError(f"--checkpoint: FMU {unit.info.path} (component {name}) does not export the "
                                "state serialization functions; run without --checkpoint")
            member = f"units/{k}.bin"
            blobs[member] = unit.serialize_state()
            units[name] = {"state": member, "time": unit.time, "fmi_calls": dict(unit.fmi_calls)}
        arrays: dict[str, np.ndarray] = {}
        master = encode(ex.get_state(), arrays)
        checker = ex.__dict__.get("_checker")  # cosim.run.invariants: every communication point of the checked columns
        meta = {"scenario": ex.system.name, "arguments": self.arguments, "out": self.out, "step": step,
                "time": ex.time, "fmus": {n: file_digest(i.path) for n, i in ex.infos.items()}, "units": units,
                "count": ex.recorder._count, "rows": self.journal.append(ex.recorder.rows_from(self.journal.rows)),
                "checks": None if checker is None else self.checks.append(checker.rows_from(self.checks.rows)),
                "master": master}
        payload = io.BytesIO()
        with zipfile.ZipFile(payload, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("meta.json", json.dumps(meta))
            npz = io.BytesIO()
            np.savez(npz, **arrays)
            z.writestr("arrays.npz", npz.getvalue())
            for member, blob in blobs.items():
                z.writestr(member, blob)
        body = payload.getvalue()
        head = f"{MAGIC} {VERSION}\n{hashlib.sha256(body).hexdigest()} {len(body)}\n".encode("ascii")
        part = self.path.with_name(self.path.name + ".part")
        try:
            with open(part, "wb") as f:
                f.write(head)
                f.write(body)
                f.flush()
                os.fsync(f.fileno())
            os.replace(part, self.path)
        except OSError as exc:
            part.unlink(missing_ok=True)
            raise CheckpointWriteError(f"--checkpoint {self.path}: writing the checkpoint failed "
                                       f"({exc.strerror or exc}); {_kept(self.path)}") from None
        self.written += 1
        self._last = _time.monotonic()

    def maybe_write(self, ex: Execution, step: int) -> None:
        if self.due():
            self.write(ex, step)


def _kept(checkpoint: Path) -> str:
    """What a failed checkpoint write leaves: the previous checkpoint, or none when this was the first."""
    return "the previous checkpoint is kept" if checkpoint.exists() else "no checkpoint was written before this one"


class _Journal:
    """An append-only file of little-endian float64 rows beside a checkpoint, which references it by its
    length and the SHA-256 of that prefix; each append first cuts the file back to the known length, so a
    failed append (disk full) leaves nothing behind."""

    def __init__(self, path: Path, checkpoint: Path) -> None:
        self.path, self.checkpoint = path, checkpoint
        self.rows = self.bytes = 0
        self.hash = hashlib.sha256()
        self.fresh = True  # (re)created at the first append

    def adopt(self, entry: dict, checkpoint: Path) -> None:
        """Continue the journal of a resumed checkpoint when it is this file."""
        if checkpoint.with_name(entry["file"]).resolve() != self.path.resolve():
            return
        with open(self.path, "rb") as f:
            self.hash = _prefix_hash(f, entry["bytes"])
        self.rows, self.bytes, self.fresh = entry["rows"], entry["bytes"], False

    def append(self, rows: np.ndarray) -> dict:
        """Append ``rows``; returns the checkpoint's entry for the journal (file, rows, width, bytes, sha256)."""
        rows = np.ascontiguousarray(rows, dtype="<f8")
        data = rows.tobytes()
        try:
            with open(self.path, "wb" if self.fresh else "r+b") as f:
                f.seek(self.bytes)
                f.truncate()
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            raise CheckpointWriteError(f"--checkpoint {self.checkpoint}: writing the rows journal {self.path} "
                                       f"failed ({exc.strerror or exc}); {_kept(self.checkpoint)}") from None
        self.fresh = False
        self.hash.update(data)
        self.rows += len(rows)
        self.bytes += len(data)
        return {"file": self.path.name, "rows": self.rows, "width": int(rows.shape[1]), "bytes": self.bytes,
                "sha256": self.hash.hexdigest()}


def _prefix_hash(f, length: int):
    """A running SHA-256 over the first ``length`` bytes of the open file ``f``."""
    h, left = hashlib.sha256(), length
    while left > 0:
        chunk = f.read(min(left, 1 << 20))
        if not chunk:
            break
        h.update(chunk)
        left -= len(chunk)
    return h


def _header_line(f, where: str, what: str) -> str:
    line = f.readline(_HEADER_MAX)
    if not line.endswith(b"\n"):
        raise UserError(f"{where}: not a cosim checkpoint (no {what} line)")
    try:
        return line.decode("ascii").strip()
    except UnicodeDecodeError:
        raise UserError(f"{where}: not a cosim checkpoint (no {what} line)") from None


def read(path: str | Path) -> dict:
    """A checkpoint file's contents; one-line UserError if it is missing, not a cosim checkpoint, of another
    format version, truncated or damaged. Magic, version, length and SHA-256 are checked before the payload
    is parsed; nothing in the file is ever executed."""
    path = Path(path)
    where = f"--resume {path}"
    try:
        with open(path, "rb") as f:
            if f.read(len(MAGIC) + 1) != f"{MAGIC} ".encode():
                raise UserError(f"{where}: not a cosim checkpoint (it does not begin with '{MAGIC}')")
            version = _header_line(f, where, "header")
            if version != str(VERSION):
                raise UserError(f"{where}: a checkpoint of format version {version[:16]!r}; this cosim reads "
                                f"version {VERSION} only (resume it with the cosim that wrote it, or run again)")
            digest, _, size = _header_line(f, where, "digest").partition(" ")
            if not (len(digest) == 64 and size.isdigit()):
                raise UserError(f"{where}: the checkpoint is damaged (its digest line is not '<sha256> <bytes>')")
            body = f.read(int(size) + 1)
    except FileNotFoundError:
        raise UserError(f"{where}: checkpoint file not found") from None
    except OSError as exc:
        raise UserError(f"{where}: cannot read the checkpoint ({exc.strerror or exc})") from None
    if len(body) != int(size):
        raise UserError(f"{where}: the checkpoint is truncated or has trailing bytes ({len(body)} payload bytes, "
                        f"its header says {size})")
    if hashlib.sha256(body).hexdigest() != digest:  # never hand damaged bytes to an FMU or a parser
        raise UserError(f"{where}: the checkpoint is damaged (its SHA-256 does not match)")
    try:
        with zipfile.ZipFile(io.BytesIO(body)) as z:
            meta = json.loads(z.read("meta.json"))
            with np.load(io.BytesIO(z.read("arrays.npz")), allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
            for unit in meta["units"].values():
                unit["state"] = z.read(unit["state"])
        meta["master"] = decode(meta["master"], arrays)
        for key in ("scenario", "arguments", "step", "fmus", "count", "rows"):
            meta[key]  # noqa: B018 - present
    except (zipfile.BadZipFile, KeyError, ValueError, TypeError, AttributeError, NotImplementedError,
            RuntimeError) as exc:  # (zipfile: an unknown compression method, an encrypted entry)
        raise UserError(f"{where}: not a readable cosim checkpoint ({type(exc).__name__}: {exc})") from None
    meta["path"] = str(path)
    return meta


def read_rows(ck: dict, key: str = "rows") -> np.ndarray:
    """The rows so far from the checkpoint's journal ``key`` ("rows", "checks"), verified by length and SHA-256
    (one-line UserError)."""
    rows = ck[key]
    journal = Path(ck["path"]).with_name(rows["file"])
    where = f"--resume {ck['path']}"
    try:
        with open(journal, "rb") as f:
            data = f.read(rows["bytes"])
    except OSError as exc:
        raise UserError(f"{where}: cannot read its rows journal {journal} ({exc.strerror or exc})") from None
    if len(data) != rows["bytes"]:
        raise UserError(f"{where}: its rows journal {journal} is truncated ({len(data)} of {rows['bytes']} bytes)")
    if hashlib.sha256(data).hexdigest() != rows["sha256"]:
        raise UserError(f"{where}: its rows journal {journal} is damaged (the SHA-256 of its first "
                        f"{rows['bytes']} bytes does not match)")
    return np.frombuffer(data, dtype="<f8").astype(float).reshape(rows["rows"], rows["width"])


def same(a: object, b: object) -> bool:
    """Whether two run arguments are equal (compared as the plain data a checkpoint records)."""
    a, b = (None if isinstance(x, (dict, list, tuple)) and not x else x for x in (a, b))  # {} is no parameters
    if a is b:
        return True
    frames = [type(x).__name__ == "DataFrame" for x in (a, b)]
    if any(frames):
        return all(frames) and bool(a.equals(b))
    return plain(a) == plain(b)


def merge_arguments(ck: dict, given: dict) -> dict:
    """The checkpoint's run arguments, with ``given`` ones (not None) allowed only where they agree."""
    merged = dict(ck["arguments"])
    for key, value in given.items():
        if value is None or key not in merged:
            continue
        if not same(value, merged[key]):
            raise UserError(f"--resume {ck['path']}: {key} = {value!r} differs from the checkpointed run's "
                            f"{merged[key]!r}; resume with the same settings")
    return merged


def verify(ex: Execution, ck: dict) -> None:
    """Refuse, in one line, a checkpoint of another scenario or of other FMU files than ``ex`` has."""
    where = f"--resume {ck['path']}"
    if ck["scenario"] != ex.system.name:
        raise UserError(f"{where}: a checkpoint of scenario {ck['scenario']!r}, not {ex.system.name!r}")
    for name, info in ex.infos.items():
        if ck["fmus"].get(name) != file_digest(info.path):
            raise UserError(f"{where}: FMU {info.path} (component {name}) differs from the one checkpointed "
                            "(rebuilt or replaced); resume with the same FMUs")
    if set(ck["units"]) != set(ex.infos):
        raise UserError(f"{where}: a checkpoint of components {sorted(ck['units'])}, not {sorted(ex.infos)}")


def restore(ex: Execution, ck: dict) -> int:
    """Put the initialized execution ``ex`` (checked by :func:`verify`) into the checkpoint's state; returns
    the next macro step."""
    rows = read_rows(ck)
    checker = ex.__dict__.get("_checker")
    if (checker is None) != (ck.get("checks") is None):
        raise UserError(f"--resume {ck['path']}: its plausibility-check rows do not fit this run")
    checked = read_rows(ck, "checks") if checker is not None else None
    for name, saved in ck["units"].items():
        unit = ex.units[name]
        unit.deserialize_state(saved["state"], saved["time"])
        unit.fmi_calls.update(saved["fmi_calls"])
    try:
        ex.set_state(ck["master"])
    except (KeyError, ValueError, TypeError, IndexError) as exc:
        raise UserError(f"--resume {ck['path']}: its master state does not fit this run ({exc})") from None
    ex.recorder.record_block(rows)
    if checker is not None:
        checker.load_rows(checked)
    for obs in ex.observers:
        if obs is not ex.recorder:
            for row in rows:
                obs.record(float(row[0]), row[1:])
        obs._count = ck["count"]
    if ex.checkpoint is not None:
        ex.checkpoint.adopt(ck)
    return int(ck["step"])
