"""An FMU instance in a worker process, behind the interface of :class:`cosim.fmi.unit.Unit`.

:class:`IsolatedUnit` starts a worker process (:mod:`cosim.fmi.isolation.worker`), which instantiates the real
:class:`~cosim.fmi.unit.Unit`; every call goes over a pipe and waits for the reply under a deadline
(``call_timeout``, s). Real values of :meth:`IsolatedUnit.block` transfers sit in shared memory (one memfd
both processes map). The hot path costs one frame per unit and macro step plus one per get after a set: block
sets are queued and travel in the frame of the unit's next get or do_step (one batch, one reply), and that
frame's reply brings the values of the blocks the master read after the same frame last time (a prefetch the
worker makes right after it), so those gets need no round trip. A get of any other block is a round trip of
its own. A worker serving every unit of an exchange runs it whole (:mod:`cosim.fmi.isolation.exchange`): one
wait per exchange instead of one per dependency level.

When the worker dies (a signal, an exit), does not reply in time (it is killed) or exceeds its memory limit
(``RLIMIT_AS`` in the worker), the call raises :class:`cosim.errors.WorkerFailure` naming the unit, the FMI
call, the simulated time and the cause; the master process goes on (the execution keeps its rows).
Errors the FMU itself reports arrive as the same exceptions an in-process unit raises.
"""

from __future__ import annotations

import mmap
import os
import pickle
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time as _time
import weakref
from collections import deque
from pathlib import Path

import numpy as np

from ...errors import WorkerFailure
from ...run import interrupt
from ..unit import ModelInfo, Unit
from . import exchange, protocol
from .protocol import (
    BASE_OFFSET,
    EXCHANGE,
    FIRST_BLOCK,
    OP_BATCH,
    OP_CALL,
    OP_EXIT,
    PEAK_OFFSET,
    PREFETCHED,
    REC_CHECK,
    REC_GET,
    REC_PREFETCH,
    REC_SET,
    REC_STEP,
    RECORD,
    RECORD_OFFSET,
    REPLY_OK,
    STARTED_OFFSET,
    STEP,
    UNIT_OFFSET,
)

DEFAULT_CALL_TIMEOUT = 60.0
"""Seconds an isolated unit may take for one call before it is declared hung and killed."""

DEFAULT_MEMORY_LIMIT = 2048.0
"""MB (2**20 bytes) of address space a worker may add to its size at start before allocations fail."""

MAX_PENDING = 256
"""Posted commands (do_steps, queued sets sent ahead) at most awaiting their replies (a bound well inside the
pipes' buffers)."""

MAX_QUEUED = 64
"""Block sets at most queued before they are sent ahead in a frame of their own."""

WAIT_SLICE = 0.25
"""Seconds between checks for a requested stop while a call is running."""

STARTUP_TIMEOUT = 120.0
"""Seconds a worker may take to start (interpreter and imports) before its first call's deadline runs."""

_BOOTSTRAP = """import sys, types
package = types.ModuleType("cosim")
package.__path__ = [sys.argv[1]]
sys.modules["cosim"] = package
from cosim.fmi.isolation.worker import main
sys.exit(main(sys.argv[2:]))
"""
"""The worker's entry: cosim's modules without the package's __init__ (its pandas import alone costs 0.7 s of
a worker's start; a unit does not use the public API)."""

_SIGNAL_CAUSES = {signal.SIGSEGV: "SIGSEGV (segmentation fault)", signal.SIGABRT: "abort (SIGABRT)",
                  signal.SIGKILL: "SIGKILL (killed)", signal.SIGBUS: "SIGBUS (bus error)",
                  signal.SIGFPE: "SIGFPE (arithmetic fault)"}


class _Process:
    """The worker's OS resources, released by :meth:`close` (also by the finalizer of its last unit), and the
    frames on its pipes: several units may share one worker (``IsolatedUnit(share=)``), so every frame sent is
    recorded in :attr:`sent` (its unit, FMI call, unit time and the start of a step it carries) and each reply,
    which the worker sends in the order of the frames, goes to the inbox of that frame's unit."""

    def __init__(self, proc: subprocess.Popen, cmd: int, reply: int, shm: mmap.mmap, folder: str,
                 coalesce: bool = False) -> None:
        self.proc, self.cmd, self.reply, self.shm, self.folder = proc, cmd, reply, shm, folder
        self.replies = protocol.Reader(reply)
        # frames awaiting their reply: (unit, call, unit time, step start or None); None: the worker's start
        self.sent: deque[tuple[IsolatedUnit | None, str, float, float | None]] = deque([(None, "", 0.0, None)])
        self.coalesce = coalesce  # frames wait in ``out`` until a unit waits: one write (one wake) for them all
        self.spin = 0.0  # s the master polls the reply pipe before it sleeps in select (protocol.spin_budget)
        self.out: list[bytes] = []
        self.members = 0  # units using the worker
        self.units: list[weakref.ref[IsolatedUnit]] = []  # by their number in the worker
        self.writes = 0  # writes to the command pipe (each wakes the worker when it waits)
        self.used = FIRST_BLOCK // 8  # float64 slots of the shared memory handed out
        self.failed: str | None = None  # why the worker is gone, for the units sharing it
        self.answered = 0  # frames whose reply was read
        self.started = np.frombuffer(shm, dtype=np.int64, count=1, offset=STARTED_OFFSET)  # ... the worker began

    def running(self) -> int:
        """The position in :attr:`sent` of the frame the worker is running or last ran (from the frames it began
        and the replies read: normally the oldest without a reply)."""
        k = int(self.started[0]) - self.answered - 1 + (1 if self.sent and self.sent[0][0] is None else 0)
        return min(max(k, 0), len(self.sent) - 1)

    def flush(self) -> None:
        """Write the frames waiting in :attr:`out` (shared workers) in one write."""
        data, self.out = b"".join(self.out), []
        self.writes += 1
        protocol.write(self.cmd, data)

    def dispatch(self, frame: tuple[int, bytes]) -> IsolatedUnit | None:
        """Give reply ``frame`` to the unit of the oldest frame without a reply; that unit (None: the reply
        to the worker's start, which no unit takes)."""
        owner = self.sent.popleft()[0]
        if owner is not None:
            self.answered += 1
            owner._inbox.append(frame)
        return owner

    def member(self, index: int) -> IsolatedUnit | None:
        """The unit number ``index`` of the worker (None: unknown or gone)."""
        ref = self.units[index] if 0 <= index < len(self.units) else None
        return ref() if ref is not None else None

    def release(self) -> None:
        """One unit less; the last one closes the worker."""
        self.members -= 1
        if self.members <= 0:
            self.close()

    def reap(self, block: bool) -> int | None:
        """The worker's exit code (negative: the signal) once it ended."""
        if self.proc.returncode is None:
            try:
                pid, status = os.waitpid(self.proc.pid, 0 if block else os.WNOHANG)
            except ChildProcessError:
                return self.proc.returncode
            if pid == 0:
                return None
            self.proc.returncode = os.waitstatus_to_exitcode(status)
        return self.proc.returncode

    def kill(self) -> None:
        if self.proc.returncode is None:
            try:
                self.proc.kill()
            except ProcessLookupError:
                pass
            self.reap(block=True)

    def close(self, reason: str | None = None) -> None:
        if self.failed is None:
            self.failed = reason or "closed"
        self.kill()
        for fd in (self.cmd, self.reply):
            try:
                os.close(fd)
            except OSError:
                pass
        self.cmd = self.reply = -1
        shutil.rmtree(self.folder, ignore_errors=True)

    def log_tail(self) -> str:
        """The last line the worker wrote to its stdout/stderr (its log file), at most 200 characters."""
        try:
            with open(Path(self.folder) / "worker.log", "rb") as f:
                f.seek(max(0, f.seek(0, os.SEEK_END) - 4096))
                lines = f.read().decode(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return lines[-1].strip()[:200] if lines else ""


_RECORD_CALLS = {REC_SET: "fmi2SetReal", REC_STEP: "fmi2DoStep", REC_GET: "fmi2GetReal", REC_CHECK: "fmi2GetReal"}
"""The FMI call a failed batch record of an exchange frame is named by."""

REAL_TYPES = frozenset({"Real", "Float64", "Float32"})
"""Variable types whose blocks move float64 values through the shared memory (others go through the pipe)."""


class IsolatedBlock:
    """:class:`cosim.fmi.unit.RealBlock` of an isolated unit: ``values`` is a view on the shared memory that the
    worker fills (:meth:`get`); :meth:`set` queues them for the unit's next frame. The prefetch slice after
    ``values`` is where the worker puts the block's values right after a do_step or a get after a set
    (:meth:`IsolatedUnit._get`)."""

    def __init__(self, unit: IsolatedUnit, names: list[str], handle: int, offset: int) -> None:
        self.unit = unit
        self.names = list(names)
        self._n = len(self.names)
        shm = unit._process.shm
        self.values = np.frombuffer(shm, dtype=np.float64, count=self._n, offset=offset)
        self._prefetch = np.frombuffer(shm, dtype=np.float64, count=self._n, offset=offset + 8 * self._n)
        self.handle = handle
        self._get = RECORD.pack(REC_GET, handle)
        self._set = RECORD.pack(REC_SET, handle)
        self._check = RECORD.pack(REC_CHECK, handle)
        slots = unit._input_slots
        # the block's inputs: (positions in the block, slots in the unit's set values); all of them: echo
        pos = [k for k, name in enumerate(self.names) if name in slots]
        self._inputs = (np.array(pos, dtype=int), np.array([slots[self.names[k]] for k in pos], dtype=int))
        self._echo = self._inputs[1] if unit._echoes and self._n and len(pos) == self._n else None

    def get(self) -> np.ndarray:
        echo = self._echo
        if echo is not None:
            unit = self.unit
            if unit._inputs_known[echo].all():  # the values set, checked in the worker by the next frame
                self.values[:] = unit._inputs_set[echo]
                unit._queue_check(self._check + self.values.tobytes())
                return self.values
        if self._n:
            self.unit._get(self)
        return self.values

    def request(self) -> None:
        """Ask the worker for the values now, without waiting: the next :meth:`get` takes its reply. A master
        that gets several units' blocks in a row requests them all first, so the workers answer in parallel
        and the gets wait once (:meth:`cosim.run.coupling.wiring.Wiring.exchange`)."""
        if self._n and not (self._echo is not None and self.unit._inputs_known[self._echo].all()):
            self.unit._ask(self)

    def worker_exchange(self, ops: list, n: int) -> exchange.WorkerExchange | None:
        """The exchange ``ops`` over ``n`` slot values run whole in the worker, when this block's worker serves
        the units of all of them (:func:`cosim.fmi.isolation.exchange.plan`); else None."""
        return exchange.plan(ops, n)

    def set(self, values: np.ndarray | None = None) -> None:
        if self.unit._asked:  # a get requested ahead may be writing ``values`` in the worker: read it first
            self.unit._forget_asks()
        if values is not None:
            self.values[:] = values
        pos, slots = self._inputs
        if len(slots):
            self.unit._inputs_set[slots] = self.values[pos]
            self.unit._inputs_known[slots] = True
        if self._n:  # the values travel in the frame: the master may change them before the worker runs it
            self.unit._queue_set(self._set + self.values.tobytes())


class IsolatedTypedBlock:
    """:class:`cosim.fmi.unit.TypedBlock` (Integer, Enumeration, Boolean, String, ...) of an isolated unit: values
    travel pickled on the pipe, as the worker's block gives and takes them."""

    def __init__(self, unit: IsolatedUnit, names: list[str], handle: int) -> None:
        self.unit = unit
        self.names = list(names)
        types = {unit.info.variables[n].type for n in self.names}
        self.type = types.pop() if len(types) == 1 else None
        self._handle = handle

    def get(self) -> np.ndarray | list[str]:
        return self.unit._call("block_get", (self._handle,), f"fmi2Get{self.type}")

    def set(self, values: np.ndarray | list) -> None:
        self.unit._call("block_set", (self._handle, values), f"fmi2Set{self.type}")


class IsolatedUnit:
    """A :class:`cosim.fmi.unit.Unit` running in a worker process (same methods, same exceptions, plus
    :class:`cosim.errors.WorkerFailure`). ``call_timeout`` in s, ``memory_limit`` in MB (0: none, for the whole
    worker). The worker is the unit's own, or with ``shared`` one that serves further units, which join it with
    ``share=`` (one of its units; ``capacity``: the variables of them all, sizing the shared memory): their
    frames wait until one of them waits for a reply and go in one write."""

    isolated = True

    def __init__(self, path: str | Path, name: str, info: ModelInfo | None = None, logging: bool = True, *,
                 call_timeout: float = DEFAULT_CALL_TIMEOUT, memory_limit: float = DEFAULT_MEMORY_LIMIT,
                 shared: bool = False, share: IsolatedUnit | None = None, capacity: int = 0) -> None:
        self.name = name
        self.info = info or ModelInfo.read(path)
        self.time = 0.0
        self.fmi_calls = {"doStep": 0, "getState": 0, "setState": 0}
        self.frames = 0  # commands sent to the worker (each gets one reply)
        self.call_timeout = float(call_timeout)
        self.memory_limit = float(memory_limit)
        self._messages: list[str] = []
        self._errors_logged = 0
        self._saved: int | None = None
        self._saved_time = 0.0
        self._failed: str | None = None
        # posted without waiting for the reply: (call, unit time, the block asked for or -1, whether the reply
        # says if a prefetch was made)
        self._pending: list[tuple[str, float, int, bool]] = []
        self._asked: set[int] = set()  # blocks requested ahead (IsolatedBlock.request) not yet got
        self._ask_failed: dict[int, tuple[Exception, int]] = {}  # their errors and the record that failed
        self._failed_record = 0  # the batch record kind of the last error reply (0: not a batch)
        self._failed_position = -1  # the exchange op of the last error reply (-1: none, or before the exchange)
        self._bells: list = []  # rung after a frame is written: the worker may sleep on them between frames
        self._queued: list[bytes] = []  # block set records for the next frame
        self._queued_time = 0.0  # the unit time of the first of them
        self._step_at: float | None = None  # the start of a step waiting in the queue (do_step)
        self._exchange_step: float | None = None  # ... that travels in the exchange frame being run
        self._fresh: frozenset[int] = frozenset()  # blocks whose prefetch holds their values now
        self._prefetched = False  # the last reply with a prefetch said it was made
        self._follows: dict[int, list[int]] = {}  # per sync point (a step, a get after a set): the blocks got
        self._read: list[int] = []  # after it, before any other call, last time; the list being filled now
        self._reading = False  # no call but gets since the last sync point
        self._can_rollback: bool | None = None
        self._never_discards = self.info.never_discards  # a property of the description, asked every step
        self._prefetch_records: dict[tuple[int, ...], bytes] = {}  # prefetch records by the blocks prefetched
        # float64 inputs (a Float32 one stores its value rounded: a get of it does not give the value set)
        self._input_slots = {name: k for k, name in enumerate(
            n for n in self.info.inputs() if self.info.variables[n].type in ("Real", "Float64"))}
        self._inputs_set = np.zeros(len(self._input_slots))  # the Real inputs' values last set
        self._inputs_known = np.zeros(len(self._input_slots), dtype=bool)  # ... since the last call that may
        # change them (any generic call: states, reset, set_value, typed sets)
        tool = self.info.generation_tool
        self._echoes = tool.startswith("cosim ") and tool.endswith(("(native runtime)", "(python runtime)"))
        self._inbox: deque[tuple[int, bytes]] = deque()  # replies to this unit's frames not yet taken
        self.shared = shared or share is not None  # a worker that serves several units
        if share is not None and share._process.failed is None:  # the worker of ``share`` serves this unit too
            self._process = share._process
        else:
            self._process = self._start(capacity, coalesce=self.shared)
        self._index = self._process.members  # the unit's number in its worker
        self._process.members += 1
        self._process.units.append(weakref.ref(self))
        self._step_record = RECORD.pack(REC_STEP, self._index)  # a do_step's record names the unit
        self._finalizer = weakref.finalize(self, self._process.release)
        self._starting = True
        self._send(OP_CALL, pickle.dumps((self._index, "instantiate", (name, self.info, logging))),
                   "fmi2Instantiate")

    # -------------------------------------------------------------- the worker process
    def _start(self, capacity: int = 0, coalesce: bool = False) -> _Process:
        """The worker process with its folder, shared memory (memfd + mmap, for this unit's variables or
        ``capacity`` variables if more: the units that will share it) and pipes; whatever was made before a
        failure (memfd, pipes, Popen) is released before the error is raised."""
        made: list[int] = []  # descriptors to close on failure
        folder = tempfile.mkdtemp(prefix=f"cosim_worker_{self.name}_")
        shm = None
        try:
            shm_fd = os.memfd_create(f"cosim-{self.name}", 0)
            made.append(shm_fd)
            size = max(1 << 20, 64 * 8 * max(capacity, len(self.info.variables)))
            os.ftruncate(shm_fd, size)
            shm = mmap.mmap(shm_fd, size)
            cmd_r, cmd_w = os.pipe()
            made += [cmd_r, cmd_w]
            reply_r, reply_w = os.pipe()
            made += [reply_r, reply_w]
            # one malloc arena: another thread's arena would reserve 64 MiB of the address space the limit counts
            spin = protocol.spin_budget(coalesce)
            env = dict(os.environ, TMPDIR=folder, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MALLOC_ARENA_MAX="1")
            env[protocol.SPIN_ENV] = f"{spin * 1e6:g}"  # the worker polls as long as its master
            limit = int(self.memory_limit * (1 << 20))
            with open(os.path.join(folder, "worker.log"), "wb") as log:
                proc = subprocess.Popen(
                    [sys.executable, "-c", _BOOTSTRAP, str(Path(__file__).resolve().parents[2]), str(cmd_r),
                     str(reply_w), str(shm_fd), str(os.getpid()), str(limit)],
                    pass_fds=(cmd_r, reply_w, shm_fd), stdin=subprocess.DEVNULL, stdout=log, stderr=log, env=env,
                    start_new_session=True)  # Ctrl-C reaches the master only; the worker dies with it
        except BaseException as exc:
            for fd in made:
                try:
                    os.close(fd)
                except OSError:
                    pass
            if shm is not None:
                shm.close()
            shutil.rmtree(folder, ignore_errors=True)
            if isinstance(exc, OSError):
                raise WorkerFailure(self.name, self.time, "fmi2Instantiate",
                                    f"the worker process could not be started ({exc.strerror or exc})") from None
            raise
        for fd in (cmd_r, reply_w, shm_fd):
            os.close(fd)
        process = _Process(proc, cmd_w, reply_r, shm, folder, coalesce)
        process.spin = spin
        return process

    @property
    def pid(self) -> int:
        """The worker's process id."""
        return self._process.proc.pid

    @property
    def writes(self) -> int:
        """Writes to the worker's command pipe so far (each wakes the worker; counted for all units sharing it)."""
        return self._process.writes

    def _allocate(self, n: int) -> int:
        offset = self._process.used
        if (offset + n) * 8 > len(self._process.shm):
            raise WorkerFailure(self.name, self.time, "fmi2GetReal", f"more than {len(self._process.shm) // 8} "
                                "values in transfer blocks (shared memory of the worker is full)")
        self._process.used += n
        return offset * 8

    def _call_name(self, call: str) -> str:
        """The FMI function name for the unit's FMI version (calls are named in FMI 2.0 terms here)."""
        version = getattr(self.info, "fmi_version", "2.0")
        return "fmi3" + call[4:] if version.startswith("3") and call.startswith("fmi2") else call

    def _fail(self, call: str, cause: str) -> None:
        self._failed = cause
        self._process.close(f"unit {self.name!r} failed: {cause}")
        raise WorkerFailure(self.name, self.time, self._call_name(call), cause)

    def _lost(self, cause: str) -> None:
        """The worker died or hung (``cause``): raise the failure of the frame it was running, the oldest without
        a reply (in a shared worker possibly another unit's: that unit, its call and time are named)."""
        proc = self._process
        owner, call, time, step_at = proc.sent[proc.running()] if proc.sent else (self, "", self.time, None)
        if owner is None:  # the worker's start
            owner, call = self, "fmi2Instantiate"
        elif call == EXCHANGE:  # the unit whose set, step or get the exchange frame was at
            shm = proc.shm
            at, record = (int(np.frombuffer(shm, dtype=np.int64, count=1, offset=o)[0])
                          for o in (UNIT_OFFSET, RECORD_OFFSET))
            owner = proc.member(at) or owner  # -1 (no record begun): the frame's own unit
            call, time, step_at = _RECORD_CALLS.get(record, "fmi2GetReal"), owner.time, None
            if record == REC_STEP and owner._exchange_step is not None:
                time = owner._exchange_step
        owner.time = time
        owner._fail(owner._culprit(call, step_at), cause)

    @property
    def _gone(self) -> str | None:
        """Why the worker can no longer serve this unit (its failure, a failure of a unit sharing it, freed)."""
        return self._failed or self._process.failed

    def _death_cause(self) -> str:
        code = self._process.reap(block=True)
        tail = self._process.log_tail()
        said = f"; worker said: {tail}" if tail else ""
        if code is not None and code < 0:
            sig = signal.Signals(-code)
            cause = _SIGNAL_CAUSES.get(sig, sig.name)
            base, peak = (int(np.frombuffer(self._process.shm, dtype=np.int64, count=1, offset=o)[0])
                          for o in (BASE_OFFSET, PEAK_OFFSET))
            if self.memory_limit > 0 and base and (peak - base) * 1024 >= 0.5 * self.memory_limit * (1 << 20):
                return f"memory limit {self.memory_limit:g} MB exceeded (worker ended by {cause}){said}"
            return f"worker process ended by {cause}{said}"
        return f"worker process exited with code {code}{said}"

    def _send(self, op: int, payload: bytes, call: str, time: float | None = None,
              step_at: float | None = None, ring: bool = True) -> None:
        """Send one frame (``time``: the unit time its failure is named at, default now; ``step_at``: the start
        of a step it carries; ``ring``: ring the bells of the unit's exchanges, on which its worker sleeps between
        frames once it made one, :class:`cosim.fmi.isolation.exchange.UnitsExchange`; the exchange rings once
        for all its frames). A shared worker's frames wait until a unit waits for a reply."""
        if self._gone is not None:
            if self._failed is None:
                self._failed = self._process.failed
            raise WorkerFailure(self.name, self.time, self._call_name(call),
                                f"worker process already gone ({self._failed})")
        self.frames += 1
        proc = self._process
        proc.sent.append((self, call, self.time if time is None else time, step_at))
        frame = protocol.HEADER.pack(op, len(payload)) + payload
        if proc.coalesce:
            proc.out.append(frame)
            return
        try:
            proc.writes += 1
            protocol.write(proc.cmd, frame)
        except OSError:  # the worker closed its end: it died
            self._lost(self._death_cause())
        if ring:
            for bell in self._bells:
                bell()

    def _culprit(self, call: str, step_at: float | None, record: int | None = None) -> str:
        """The call a failed frame is named by: the step it carries (from ``step_at``) when the worker failed in
        that record (``record``, else the one the worker last said it was running), else ``call``."""
        if step_at is None:
            return call
        if record is None:
            record = int(np.frombuffer(self._process.shm, dtype=np.int64, count=1, offset=RECORD_OFFSET)[0])
        if record == REC_STEP:
            self.time = step_at
            return "fmi2DoStep"
        return call

    def _wait(self, call: str, timeout: float, step_at: float | None = None) -> bytes:
        """The reply to this unit's oldest frame without one: its payload, or the error it reports raised.
        Waits in slices of at most :data:`WAIT_SLICE` s so a stop requested by Ctrl-C or SIGTERM
        (:mod:`cosim.run.interrupt`) ends a long call at once (the worker is killed,
        :class:`~cosim.run.interrupt.Interrupted` raised). Replies to other units' frames (a shared worker) that
        come first go to their inboxes. A failure of the worker (death, no reply within ``timeout`` s; the
        worker's start has :data:`STARTUP_TIMEOUT` s more) is that of the frame it was running (:meth:`_lost`)."""
        inbox = self._inbox
        if not inbox:
            self._receive(call, timeout)
        status, payload = inbox.popleft()
        if status == REPLY_OK:
            return payload
        data = pickle.loads(payload)
        unit = self
        if call == EXCHANGE and data.get("index") is not None:  # the unit whose set, step or get failed
            unit = self._process.member(data["index"]) or self
            call, step_at = _RECORD_CALLS.get(data.get("record"), "fmi2GetReal"), None
        if data.get("time") is not None:
            unit.time = data["time"]
        unit._failed_record = data.get("record", 0)
        unit._failed_position = data.get("position", -1)
        unit._messages = data.get("messages", unit._messages)
        unit._errors_logged = data.get("errors_logged", unit._errors_logged)
        if data.get("memory"):
            fields = data.get("fields")
            said = (fields[-1] if fields else "") or data["message"]
            unit._fail(unit._culprit(call, step_at, unit._failed_record),
                       f"memory limit {unit.memory_limit:g} MB exceeded ({said[:200]})")
        raise protocol.decode_error(data)

    def _receive(self, call: str, timeout: float) -> None:
        """Read replies until one of this unit's arrives (:meth:`_wait`)."""
        proc = self._process
        inbox = self._inbox
        fd, replies, sent = proc.reply, proc.replies, proc.sent
        while replies.ready and sent[0][0] is not None:  # replies already read (no system call)
            proc.dispatch(replies.receive())
            if inbox:
                return
        try:
            if proc.out:
                proc.flush()
        except OSError:  # the worker closed its end: it died
            self._lost(self._death_cause())
        deadline = _time.monotonic() + (timeout if sent[0][0] is not None else STARTUP_TIMEOUT + timeout)
        began = int(proc.started[0])  # frames the worker began: a new one since has its own deadline
        if proc.spin and not replies.ready:
            protocol.poll_readable(fd, proc.spin)
        try:
            while not inbox:
                while not replies.ready:
                    ready, _, _ = select.select([fd], [], [],
                                                min(WAIT_SLICE, max(0.0, deadline - _time.monotonic())))
                    if ready:
                        break
                    if _time.monotonic() >= deadline:
                        if proc.started[0] == began:
                            self._lost(f"no reply within {timeout:g} s (worker killed)")
                        began, deadline = int(proc.started[0]), _time.monotonic() + timeout
                    signum = interrupt.requested()
                    if signum is not None:
                        self._failed = f"stopped by {interrupt.NAMES.get(signum, signum)}"
                        proc.close(self._failed)
                        raise interrupt.Interrupted(signum, self.time)
                frame = replies.receive()
                if frame is None:
                    self._lost(self._death_cause())
                if proc.dispatch(frame) is None:  # the worker started: the call deadlines begin
                    deadline = _time.monotonic() + timeout
        except BaseException as exc:  # e.g. KeyboardInterrupt: the reply is lost, the worker cannot go on
            if self._failed is None and not isinstance(exc, WorkerFailure):
                self._failed = f"{call} interrupted ({type(exc).__name__})"
                proc.close(self._failed)
            raise

    def _ready(self) -> None:
        """Before the first command: the worker started and instantiated the unit (or the error of that)."""
        self._starting = False
        self._wait("fmi2Instantiate", self.call_timeout)

    def _request(self, op: int, payload: bytes, call: str) -> bytes:
        """Send a command and wait for its reply (queued sets go ahead; prefetched values are no longer
        current once the unit does anything but a get)."""
        if self._starting:
            self._ready()
        if self._asked:
            self._forget_asks()
        self._inputs_known[:] = False
        self._fresh, self._reading = frozenset(), False
        if self._queued:
            self._flush()
        if self._pending:
            self._drain()
        self._send(op, payload, call)
        return self._wait(call, self.call_timeout)

    def _post(self, op: int, payload: bytes, call: str, time: float, asked: int = -1, prefetch: bool = True,
              step_at: float | None = None) -> None:
        """Send a command without waiting: its reply is read before the unit's next command that waits, and
        an error it reports is raised there, naming ``call`` at unit time ``time`` (``asked``: the block of a
        get requested ahead, whose error waits for that get; ``prefetch``: the reply says whether a prefetch
        was made; ``step_at``: the frame carries a step from that time, named if the worker fails in it)."""
        if len(self._pending) >= MAX_PENDING:
            self._drain()
        self._send(op, payload, call, time, step_at)
        self._pending.append((call, time, asked, prefetch, step_at))

    def _flush(self, prefetch: bool = True) -> None:
        """Post the queue (sets, checks, a deferred step) in a frame of its own."""
        if self._step_at is not None:
            call, time, step_at = "fmi2DoStep", self._step_at, self._step_at
        else:
            call, time, step_at = "fmi2SetReal", self._queued_time, None
        self._step_at = None
        self._post(OP_BATCH, self._take_queue(), call, time, prefetch=prefetch, step_at=step_at)

    def _with_queue(self, payload: bytes) -> tuple[bytes, float | None]:
        """``payload`` after the queued records, and the start of the deferred step among them (or None)."""
        step_at, self._step_at = self._step_at, None
        return self._take_queue() + payload, step_at

    def _take_queue(self) -> bytes:
        out = b"".join(self._queued)
        self._queued.clear()
        return out

    def _queue_set(self, record: bytes) -> None:
        """A block set for the next frame (its error is raised by the unit's next get, do_step or call, which is
        then not made: in the worker the batch stops at the failing set)."""
        if self._starting:
            self._ready()
        if self._asked:
            self._forget_asks()
        self._fresh, self._reading = frozenset(), False
        if not self._queued:
            self._queued_time = self.time
        self._queued.append(record)
        if len(self._queued) >= MAX_QUEUED:
            self._flush()

    def _queue_check(self, record: bytes) -> None:
        """A get answered with the inputs' values set (:attr:`_echoes`): the worker makes the get in the next
        frame, in the place it has among the unit's FMI calls, and fails that frame if its values differ."""
        if not self._queued:
            self._queued_time = self.time
        self._queued.append(record)
        if len(self._queued) >= MAX_QUEUED:
            self._flush(prefetch=False)

    def _sync_point(self, key: int) -> tuple[bytes, tuple[int, ...]]:
        """The prefetch record and blocks for a sync point (``key``: -1 a do_step, else the block of a get
        that follows a set or call): the blocks the master got after it last time before doing anything
        else. From here on the gets are recorded for the next time."""
        prefetch = tuple(self._follows.get(key, ()))
        self._read = self._follows[key] = []
        self._reading = True
        records = self._prefetch_records
        record = records.get(prefetch)
        if record is None:
            if len(records) > 64:  # a changing pattern of reads: keep the cache small
                records.clear()
            record = records[prefetch] = (RECORD.pack(REC_PREFETCH, len(prefetch))
                                          + struct.pack(f"<{len(prefetch)}I", *prefetch)) if prefetch else b""
        return record, prefetch

    def _get(self, block: IsolatedBlock) -> None:
        """Fill ``block.values``: from its prefetch when the last sync point (do_step, or a get after a set)
        made one and nothing but gets came since (the sync point's reply is read first, raising its error),
        else in one round trip carrying the queued sets (and the prefetch of the gets that followed it last
        time)."""
        handle = block.handle
        if handle in self._asked:  # requested ahead: the worker wrote block.values before its reply
            if self._pending:
                self._drain()
            self._asked.discard(handle)
            failure = self._ask_failed.pop(handle, None)
            if failure is not None:
                raise failure[0]
            return
        if handle in self._fresh:
            if self._pending:
                self._drain()
            if self._prefetched:
                block.values[:] = block._prefetch
                if handle not in self._read:
                    self._read.append(handle)
                return
            self._fresh = frozenset()
        if self._starting:
            self._ready()
        if self._reading:  # recorded for the prefetch of the last sync point; no new one
            if handle not in self._read:
                self._read.append(handle)
            record, prefetch = b"", ()
        else:
            record, prefetch = self._sync_point(handle)
        if self._pending:
            self._drain()
        payload, step_at = block._get + record, None
        if self._queued:
            payload, step_at = self._with_queue(payload)
        self._send(OP_BATCH, payload, "fmi2GetReal", step_at=step_at)
        reply = self._wait("fmi2GetReal", self.call_timeout, step_at)
        if prefetch:
            self._prefetched = reply == PREFETCHED
            self._fresh = frozenset(prefetch)

    def _ask(self, block: IsolatedBlock) -> None:
        """Post the round trip :meth:`_get` would make for ``block`` (nothing when its values come prefetched):
        the same frame (queued sets, the get, the prefetch of what followed it last time), its reply read by
        the get. The worker runs it in order, so the values are those a get made now would see."""
        handle = block.handle
        if handle in self._fresh or handle in self._asked:
            return
        if self._starting:
            self._ready()
        if self._reading:
            if handle not in self._read:
                self._read.append(handle)
            record, prefetch = b"", ()
        else:
            record, prefetch = self._sync_point(handle)
        payload, step_at = block._get + record, None
        if self._queued:
            payload, step_at = self._with_queue(payload)
        self._post(OP_BATCH, payload, "fmi2GetReal", self.time, handle, bool(prefetch), step_at)
        self._asked.add(handle)
        if prefetch:
            self._fresh = frozenset(prefetch)

    def _into_exchange(self, inputs: np.ndarray) -> bytes:
        """Before an exchange its worker runs (:class:`~cosim.fmi.isolation.exchange.WorkerExchange`): the
        queued records (sets, checks, a deferred step, whose start :attr:`_exchange_step` keeps for a failure)
        taken for the exchange's frame; no prefetch or echo kept (the exchange sets ``inputs``, slots of the
        Real inputs)."""
        if self._starting:
            self._ready()
        if self._asked:
            self._forget_asks()
        self._fresh, self._reading = frozenset(), False
        self._inputs_known[inputs] = False
        self._exchange_step, self._step_at = self._step_at, None
        return self._take_queue() if self._queued else b""

    def _forget_asks(self) -> None:
        """The unit does something else than the gets requested ahead: read their replies; an error of a
        set that travelled with one is raised now (as the get would have), that of a get never made dropped
        (in process that get would not have happened)."""
        if self._pending:
            self._drain()
        self._asked.clear()
        failures = [exc for exc, record in self._ask_failed.values() if record != REC_GET]
        self._ask_failed.clear()
        if failures:
            raise failures[0]

    def _drain(self) -> None:
        """Read the replies of posted commands; raise the first error (after reading them all), at the unit
        time of its command. The error of a get requested ahead waits for that get (:meth:`_get`)."""
        first = None
        now = self.time
        while self._pending:
            call, self.time, asked, prefetch, step_at = self._pending.pop(0)
            try:
                reply = self._wait(call, self.call_timeout, step_at)
                if prefetch:
                    self._prefetched = reply == PREFETCHED
            except WorkerFailure:
                self._pending.clear()
                raise
            except Exception as exc:  # noqa: BLE001 - an FMU error: the later replies are read first
                if asked >= 0:
                    self._ask_failed[asked] = (exc, self._failed_record)
                    if prefetch:
                        self._prefetched = False
                    continue
                first = first or exc
                now = self.time
        self.time = now
        if first is not None:
            raise first

    def _call(self, method: str, args: tuple, call: str) -> object:
        return pickle.loads(self._request(OP_CALL, pickle.dumps((self._index, method, args)), call))

    def __getattr__(self, name: str):
        """Methods of :class:`cosim.fmi.unit.Unit` not written out here run in the worker (same arguments and
        results, which must pickle): typed value access added to Unit keeps working when isolated."""
        if name.startswith("_") or not callable(getattr(Unit, name, None)):
            raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")
        return lambda *args: self._call(name, args, f"Unit.{name}")

    # -------------------------------------------------------------- what the worker reports
    @property
    def messages(self) -> list[str]:
        """The FMU's recent log messages (as :attr:`cosim.fmi.unit.Unit.messages`)."""
        if self._gone is None and not self._starting:
            self._messages = self._call("attribute", ("messages",), "fmi2GetReal")
        return self._messages

    @property
    def errors_logged(self) -> int:
        if self._gone is None and not self._starting:
            self._errors_logged = self._call("attribute", ("errors_logged",), "fmi2GetReal")
        return self._errors_logged

    @property
    def can_reset(self) -> bool:
        return bool(self._call("attribute", ("can_reset",), "fmi2Reset"))

    @property
    def alive(self) -> bool:
        """True until :meth:`free` (or the worker's failure)."""
        return self._gone is None

    @property
    def can_serialize(self) -> bool:
        return bool(self._call("attribute", ("can_serialize",), "fmi2SerializeFMUstate"))

    @property
    def can_rollback(self) -> bool:
        if self._can_rollback is None:
            self._can_rollback = bool(self._call("attribute", ("can_rollback",), "fmi2GetFMUstate"))
        return self._can_rollback

    # -------------------------------------------------------------- lifecycle
    def setup(self, start_time: float, stop_time: float | None = None, tolerance: float | None = None) -> None:
        self.time = start_time
        self._call("setup", (start_time, stop_time, tolerance), "fmi2SetupExperiment")

    def enter_initialization(self) -> None:
        self._call("enter_initialization", (), "fmi2EnterInitializationMode")

    def exit_initialization(self) -> None:
        self._call("exit_initialization", (), "fmi2ExitInitializationMode")

    def do_step(self, t: float, h: float) -> None:
        """One communication step [t, t+h] in the worker; raises what Unit.do_step raises, or WorkerFailure.
        For a unit whose step can only succeed or fail (:attr:`cosim.fmi.unit.ModelInfo.never_discards`: no
        discard, no termination request to handle) the step is posted and a failure raised by the next call
        that waits; when nothing is read right after it (a unit whose outputs are read after its inputs are
        set: feedthrough), it waits in the queue and travels with that next frame (one frame per macro step).
        The frame carries the queued sets (a refused one: the step is not made) and asks for the prefetch of
        the blocks read after the previous step."""
        self.fmi_calls["doStep"] += 1
        self.time = t
        if self._starting:
            self._ready()
        if self._asked:
            self._forget_asks()
        self._fresh = frozenset()
        if self._step_at is not None:  # the previous step is still queued: it goes (and is answered) first
            self._flush()
        if self._pending:  # the replies of the previous step and sets first: their errors come before this step
            self._drain()
        record, prefetch = self._sync_point(-1)
        payload = self._step_record + STEP.pack(t, h) + record
        if self._queued:
            payload = self._take_queue() + payload
        self._prefetched = False
        if self._never_discards and prefetch:
            self._post(OP_BATCH, payload, "fmi2DoStep", t, step_at=t)
        elif self._never_discards:
            self._queued = [payload]
            self._queued_time = self._step_at = t
        else:
            self._send(OP_BATCH, payload, "fmi2DoStep")
            self._prefetched = self._wait("fmi2DoStep", self.call_timeout) == PREFETCHED
        self._fresh = frozenset(prefetch)
        self.time = t + h

    def step_failed(self, t: float, status: int, errors_before: int) -> None:
        """The worker unit's error for a failed step (:meth:`cosim.fmi.unit.Unit.step_failed`)."""
        self._call("step_failed", (t, status, errors_before), "fmi2DoStep")

    def terminated(self) -> bool:
        return bool(self._call("terminated", (), "fmi2GetBooleanStatus"))

    @property
    def last_successful_time(self) -> float | None:
        return self._call("attribute", ("last_successful_time",), "fmi2GetRealStatus")

    def terminate(self) -> None:
        if self._gone is None:
            self._call("terminate", (), "fmi2Terminate")

    def reset(self) -> None:
        self._call("reset", (), "fmi2Reset")
        self._saved = None
        self.time = 0.0
        self._messages, self._errors_logged = [], 0
        self.fmi_calls = {"doStep": 0, "getState": 0, "setState": 0}

    def free(self) -> None:
        """fmi2FreeInstance in the worker, then the worker ends (killed if it does not within the deadline) when
        no other unit shares it; its extraction folder and shared memory go with it."""
        if self._gone is None:
            try:
                self._call("free", (), "fmi2FreeInstance")
                if self._process.members == 1:
                    self._request(OP_EXIT, b"", "fmi2FreeInstance")
                    try:
                        self._process.proc.wait(timeout=self.call_timeout)
                    except subprocess.TimeoutExpired:
                        pass
            finally:
                self._failed = "freed"
                self._finalizer()
        elif self._failed is None:
            self._failed = self._process.failed
            self._finalizer()

    def report(self) -> dict:
        """The worker unit's :meth:`cosim.fmi.unit.Unit.report`."""
        return self._call("report", (), "report")

    # -------------------------------------------------------------- values
    def block(self, names: list[str]) -> IsolatedBlock | IsolatedTypedBlock:
        """A reusable batched transfer of the given variables, as :meth:`cosim.fmi.unit.Unit.block` (Real values in
        shared memory, other types pickled)."""
        names = list(names)
        shared = all(self.info.variables[n].type in REAL_TYPES for n in names)
        offset = self._allocate(2 * len(names)) if shared else None  # values and prefetch
        handle = self._call("block", (names, offset), "fmi2GetReal")
        return IsolatedBlock(self, names, handle, offset) if shared else IsolatedTypedBlock(self, names, handle)

    def set_value(self, name: str, value: float | int | bool | str | bytes) -> None:
        self._call("set_value", (name, value), f"fmi2Set{self.info.variables[name].type}")

    def get_value(self, name: str) -> float | int | bool | str | bytes:
        return self._call("get_value", (name,), f"fmi2Get{self.info.variables[name].type}")

    # -------------------------------------------------------------- state
    def get_state(self, state: int | None = None) -> int:
        """Save the FMU state in the worker; returns its handle there (reused when ``state`` is given)."""
        self.fmi_calls["getState"] += 1
        return self._call("get_state", (state,), "fmi2GetFMUstate")

    def set_state(self, state: int, time: float) -> None:
        self.fmi_calls["setState"] += 1
        self._call("set_state", (state, time), "fmi2SetFMUstate")
        self.time = time

    def free_state(self, state: int) -> None:
        self._call("free_state", (state,), "fmi2FreeFMUstate")

    def save_state(self) -> None:
        """The worker unit's own rollback slot (:meth:`cosim.fmi.unit.Unit.save_state`)."""
        self.fmi_calls["getState"] += 1
        self._call("save_state", (), "fmi2GetFMUstate")
        self._saved_time = self.time

    def restore_state(self) -> None:
        self.fmi_calls["setState"] += 1
        self._call("restore_state", (), "fmi2SetFMUstate")
        self.time = self._saved_time

    def serialize_state(self) -> bytes:
        """The worker unit's state as bytes (:meth:`cosim.fmi.unit.Unit.serialize_state`)."""
        return self._call("serialize_state", (), "fmi2SerializeFMUstate")

    def deserialize_state(self, data: bytes, time: float) -> None:
        self._call("deserialize_state", (data, time), "fmi2DeSerializeFMUstate")
        self.time = time
