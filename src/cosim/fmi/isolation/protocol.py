"""The wire format between the master and an isolated unit's worker process.

Commands and replies are frames on two pipes: a 5-byte header (operation or status, payload length) and the
payload. The hot path is one frame, :data:`OP_BATCH`: a sequence of struct-packed records (block sets with
their values, then a block get or a do_step, or a whole exchange of a worker serving every unit of it) answered
by one reply; the rest carry a pickled
``(method, args)``. Values a block gets do not travel on the pipe: both processes map one shared-memory
block (a memfd) and each Real block owns two slices of it, its values and its prefetch (the values read
right after a do_step, for the master to take without asking).

Exceptions cross as plain data (:func:`encode_error` / :func:`decode_error`): cosim's FMU errors keep their
type and fields (unit, time, FMI call, status, log), so the master raises what an in-process unit raises.
"""

from __future__ import annotations

import builtins
import os
import pickle
import struct

from ... import errors

HEADER = struct.Struct("<BI")
STEP = struct.Struct("<dd")
RECORD = struct.Struct("<BI")
"""One record of a batch: its kind and an argument, the block handle (a set's float64 values follow it), for
a step the unit's number (its ``STEP`` (t, h) follows), for a prefetch the number of blocks (their uint32
handles follow), for a check the block handle (the float64 values the master took for its get follow), for an
exchange the plan handle (nothing follows: the plan's values are in the shared memory)."""
BASE_OFFSET, PEAK_OFFSET, RECORD_OFFSET, STARTED_OFFSET, UNIT_OFFSET, FIRST_BLOCK = 0, 8, 16, 24, 32, 64
"""Shared memory: the worker's address space at start and the largest seen [kB, int64], the kind of the batch
record it runs (int64, 0 between frames: a frame that dies or hangs is named by it; in an exchange the kind of its
get or set), the number of frames it began (int64: with replies held back, which frame it was running), the unit of
the batch record it runs (int64: its number, -1 before a frame's first record: in a frame carrying several units'
records, an exchange, the unit a death or a hang is named by), then block values."""

OP_CALL, OP_BATCH, OP_EXIT = range(1, 4)
REC_SET, REC_GET, REC_STEP, REC_PREFETCH, REC_CHECK, REC_EXCHANGE = range(1, 7)
REPLY_OK, REPLY_ERROR = 0, 1
EXCHANGE = "exchange"
"""The call an exchange frame is recorded with (its failure names the unit and the get or set it was at)."""
PREFETCHED = b"\x01"
"""The reply payload of a batch whose prefetch filled its blocks' slices (empty: no prefetch, or it failed)."""


def send(fd: int, op: int, payload: bytes = b"") -> None:
    """Write one frame (header and payload in one write: frames up to the pipe buffer are atomic)."""
    write(fd, HEADER.pack(op, len(payload)) + payload)


def write(fd: int, data: bytes) -> None:
    """Write ``data`` (frames) whole."""
    while data:
        n = os.write(fd, data)
        data = data[n:]


class Reader:
    """Frames from the pipe ``fd``, read in chunks: one ``read`` takes whatever frames have arrived (posted
    commands' replies come back to back), so a frame costs one system call, not one per header and payload."""

    CHUNK = 1 << 16

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.buffer = b""

    @property
    def ready(self) -> bool:
        """A whole frame is buffered (:meth:`receive` makes no system call)."""
        buf = self.buffer
        return len(buf) >= HEADER.size and len(buf) >= HEADER.size + HEADER.unpack_from(buf)[1]

    def receive(self) -> tuple[int, bytes] | None:
        """One frame (operation or status, payload), or None when the other end closed the pipe."""
        buf = self.buffer
        while True:
            if len(buf) >= HEADER.size:
                op, n = HEADER.unpack_from(buf)
                end = HEADER.size + n
                if len(buf) >= end:
                    self.buffer = buf[end:]
                    return op, buf[HEADER.size:end]
            chunk = os.read(self.fd, self.CHUNK)
            if not chunk:
                self.buffer = buf
                return None
            buf += chunk


_FMU_ERRORS = ("FmuError", "StepDiscarded")


def encode_error(exc: BaseException, unit: object | None = None, memory: bool = False, record: int = 0,
                 index: int | None = None) -> bytes:
    """``exc`` raised in the worker as a pickled dict (type name, fields, the unit's recent log state, the kind
    of the batch record that failed or 0, the number of the unit that failed when the frame was not its own: an
    exchange)."""
    data: dict = {"type": type(exc).__name__, "message": str(exc), "memory": memory, "record": record,
                  "index": index}
    if type(exc).__name__ in _FMU_ERRORS and isinstance(exc, errors.FmuError):
        data["fields"] = (exc.unit, exc.time, exc.call, exc.status, exc.log)
    elif isinstance(exc, errors.TerminateRequested):
        data["fields"] = (exc.unit, exc.time, exc.log)
    if unit is not None:
        data["time"] = getattr(unit, "time", None)
        data["messages"] = list(getattr(unit, "messages", []))
        data["errors_logged"] = getattr(unit, "errors_logged", 0)
    return pickle.dumps(data)


def decode_error(data: dict) -> Exception:
    """The exception :func:`encode_error` described: the same cosim error type with the same fields;
    builtin exception types by name; anything else as a :class:`cosim.errors.SimulationError`."""
    name = data["type"]
    fields = data.get("fields")
    cls = getattr(errors, name, None)
    if fields is not None and isinstance(cls, type):
        return cls(*fields)
    if isinstance(cls, type) and issubclass(cls, errors.CosimError) and name not in _FMU_ERRORS:
        return cls(data["message"])
    builtin = getattr(builtins, name, None)
    if isinstance(builtin, type) and issubclass(builtin, Exception):
        return builtin(data["message"])
    return errors.SimulationError(f"{name}: {data['message']}")
