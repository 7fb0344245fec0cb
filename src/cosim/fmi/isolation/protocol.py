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
import math
import os
import pickle
import select
import struct
import time

from ... import errors
from . import cores

HEADER = struct.Struct("<BI")
STEP = struct.Struct("<dd")
RECORD = struct.Struct("<BI")
"""One record of a batch: its kind and an argument, the block handle (a set's float64 values follow it), for
a step the unit's number (its ``STEP`` (t, h) follows), for a prefetch the number of blocks (their uint32
handles follow), for a check the block handle (the float64 values the master took for its get follow), for an
exchange the plan handle (nothing follows: the plan's values are in the shared memory); for a join the part handle
(the exchange's number, uint32 :data:`COUNT`, follows: the frame takes part in that exchange of workers per unit,
whose part record, the part handle, runs the unit's gets and sets)."""
COUNT = struct.Struct("<I")
BASE_OFFSET, PEAK_OFFSET, RECORD_OFFSET, STARTED_OFFSET, UNIT_OFFSET, FIRST_BLOCK = 0, 8, 16, 24, 32, 64
"""Shared memory: the worker's address space at start and the largest seen [kB, int64], the kind of the batch
record it runs (int64, 0 between frames: a frame that dies or hangs is named by it; in an exchange the kind of its
get or set), the number of frames it began (int64: with replies held back, which frame it was running), the unit of
the batch record it runs (int64: its number, -1 before a frame's first record: in a frame carrying several units'
records, an exchange, the unit a death or a hang is named by), then block values."""

COUNTER_WORD, ABORT_WORD, DUMMY_WORD, BELL_WORD, UNIT_WORDS, UNIT_STRIDE = 0, 64, 128, 192, 256, 64
"""The memory of an exchange of workers per unit (one memfd all of them and the master map): byte offsets of the
completion counter (uint32, the master sleeps on it; each worker adds 1 when its part ends), the abort word (the
exchange's number + 1 once a part failed), a word nobody sleeps on, the bell (the master adds 1 after it wrote
frames to workers that wait on it between frames: one wake-up call for all), then per unit a 64-byte line: its progress
word (how many of its published gets are done, counted over all exchanges), its done word (the exchange's number
+ 1 once its part ended) and its quiet word (the same, written before the done word, when the part ended without an
error and its reply is this word, not a frame on the pipe: the native frame loop, cosim.fmi.isolation.frameloop); the
slot values (float64) follow, 64-byte aligned."""

OP_CALL, OP_BATCH, OP_EXIT = range(1, 4)
REC_SET, REC_GET, REC_STEP, REC_PREFETCH, REC_CHECK, REC_EXCHANGE, REC_JOIN, REC_PART, REC_WAIT = range(1, 10)
"""Batch record kinds (REC_WAIT: not a record, the kind a worker shows while its part waits for another
unit's outputs)."""
REPLY_OK, REPLY_ERROR = 0, 1
EXCHANGE = "exchange"
"""The call an exchange frame is recorded with (its failure names the unit and the get or set it was at)."""
PREFETCHED = b"\x01"
"""The reply payload of a batch whose prefetch filled its blocks' slices (empty: no prefetch, or it failed)."""
ABORTED = b"\x02"
"""The reply payload of an exchange part stopped because another unit of the exchange failed."""


SPIN_ENV = "COSIM_ISOLATION_SPIN_US"
"""Environment variable: microseconds a shared worker and its master poll their pipe before they sleep in a read
(0: never; unset: :data:`SPIN_S` where both have a core of their own, :func:`spin_budget`)."""
SPIN_S = 200e-6
"""The poll before a blocking read of a shared worker's pipes, where the worker and the master each have a core: a
wake-up from a blocking read costs tens of microseconds on a virtual machine (67 us per round trip measured here),
about what the shared worker's whole macro step of native units takes."""


def spin_budget(shared: bool) -> float:
    """Seconds to poll a pipe before a blocking read (:func:`poll_readable`): :data:`SPIN_S` for a shared worker and
    its master when the process may run on at least two cores (the two then never take each other's core), else 0;
    :data:`SPIN_ENV` overrides it (microseconds); a value that is not a finite number >= 0 is refused in one line."""
    text = os.environ.get(SPIN_ENV, "").strip()
    if text:
        try:
            us = float(text)
        except ValueError:
            us = math.nan
        if not (math.isfinite(us) and us >= 0.0):
            raise errors.UserError(f"environment variable {SPIN_ENV}={text!r}: expected the microseconds an isolated "
                                   "unit's worker and the master poll their pipe before they sleep, a number >= 0 "
                                   "(0: no polling); unset it for the default")
        return us * 1e-6
    if not shared:
        return 0.0
    return SPIN_S if cores.usable() >= 2 else 0.0


def poll_readable(fd: int, budget: float) -> bool:
    """Poll ``fd`` (``select`` with no timeout) for up to ``budget`` s: True as soon as it is readable. The caller
    then reads or waits as it would have: the poll only delays its sleep."""
    end = time.perf_counter() + budget
    while True:
        if select.select([fd], [], [], 0)[0]:
            return True
        if time.perf_counter() >= end:
            return False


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
                 index: int | None = None, position: int = -1) -> bytes:
    """``exc`` raised in the worker as a pickled dict (type name, fields, the unit's recent log state, the kind
    of the batch record that failed or 0, the number of the unit that failed when the frame was not its own: an
    exchange; ``position``: the exchange op that failed, -1 before the exchange)."""
    data: dict = {"type": type(exc).__name__, "message": str(exc), "memory": memory, "record": record,
                  "index": index, "position": position}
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
