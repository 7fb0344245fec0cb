"""The worker process of an isolated unit: one :class:`cosim.fmi.unit.Unit` serving the master's commands.

Started by :class:`cosim.fmi.isolation.proxy.IsolatedUnit`, which calls :func:`main` with
``CMD_FD REPLY_FD SHM_FD MASTER_PID LIMIT_BYTES`` (``proxy._BOOTSTRAP``). It dies with the master
(``PR_SET_PDEATHSIG`` = SIGKILL, and the command pipe closing ends the loop), ignores Ctrl-C (the master
handles it) and limits its own address space to its size at start plus ``LIMIT_BYTES`` (``RLIMIT_AS``) so a
unit that allocates without bound fails here, not on the machine.
"""

from __future__ import annotations

import ctypes
import mmap
import os
import pickle
import resource
import select
import signal
import struct
import sys
import threading
import time

import numpy as np

from ..unit import Unit
from . import frameloop, futex, protocol
from .protocol import (
    ABORT_WORD,
    ABORTED,
    BASE_OFFSET,
    BELL_WORD,
    COUNT,
    COUNTER_WORD,
    DUMMY_WORD,
    OP_BATCH,
    OP_CALL,
    OP_EXIT,
    PEAK_OFFSET,
    PREFETCHED,
    REC_CHECK,
    REC_EXCHANGE,
    REC_GET,
    REC_JOIN,
    REC_PART,
    REC_PREFETCH,
    REC_SET,
    REC_STEP,
    REC_WAIT,
    RECORD,
    RECORD_OFFSET,
    REPLY_ERROR,
    REPLY_OK,
    STARTED_OFFSET,
    STEP,
    UNIT_OFFSET,
    UNIT_STRIDE,
    UNIT_WORDS,
)

_PR_SET_PDEATHSIG = 1
WATCH_PERIOD = 0.002
"""Seconds between two looks at the worker's address space while one command runs long."""
PART_WAIT = futex.timeout(0.05) if futex.AVAILABLE else None
"""Longest sleep of a part waiting for another unit's outputs before it looks at the abort word again."""
BELL_WAIT = futex.timeout(1.0) if futex.AVAILABLE else None
"""Longest sleep on an exchange's bell between frames before the worker looks at its command pipe again (a
frame comes with a ring; this is a safeguard)."""
_WRAP, _HALF = 0xFFFFFFFF, 0x80000000
_COUNT, _COUNT_HALF = 0xFFFFFF, 0x800000
"""A progress word counts published gets in its low 24 bits (modulo 2^24); the master's bumps (a frame for a unit
that sleeps on the word between frames) add 2^24."""
IDLE_WATCH_PERIOD = 0.01
"""Seconds between two looks while the worker waits for a command (each wake of the watch costs about as
much as a command, and the address space grows only while one runs)."""


def _die_with(master: int) -> None:
    """SIGKILL this process when the master's thread that started it ends; exit now if it already did."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the closing command pipe still ends the loop
        pass
    if os.getppid() != master:
        os._exit(0)


def watch_address_space(shm: mmap.mmap, host: Host, period: float = WATCH_PERIOD,
                        idle_period: float = IDLE_WATCH_PERIOD) -> None:
    """Keep the largest address space seen [kB] in the shared memory's first word (a daemon thread): the
    master reads it after a crash, when the process and its /proc entry are gone. The next look is in
    ``period`` s when ``host`` was running a command at this one, else in ``idle_period`` s."""
    peak = np.frombuffer(shm, dtype=np.int64, count=1, offset=PEAK_OFFSET)
    page_kb = os.sysconf("SC_PAGE_SIZE") // 1024
    fd = os.open("/proc/self/statm", os.O_RDONLY)

    def run() -> None:
        while True:
            size = int(os.pread(fd, 64, 0).split()[0]) * page_kb
            if size > peak[0]:
                peak[0] = size
            busy = host.busy or (host.loop is not None and host.loop.busy.value)  # the C loop's flag
            time.sleep(period if busy else idle_period)

    threading.stack_size(256 * 1024)  # its stack counts against RLIMIT_AS
    threading.Thread(target=run, name="address-space watch", daemon=True).start()


def vm_kb(field: str) -> int:
    """A ``Vm*`` line of /proc/self/status in kB (0 where unavailable)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


class Host:
    """The worker's state: its units (one, or several sharing the worker), their blocks (each with its slice of
    the shared memory) and saved FMU states by handle. ``op_*`` methods answer the master's generic calls; any
    other name is the unit's. :attr:`unit` is the unit of the command or batch record running (named in an
    error reply)."""

    def __init__(self, shm: mmap.mmap, vm0_kb: int, limit: int) -> None:
        self.shm = shm
        self.vm0_kb = vm0_kb
        self.limit = limit
        self.unit = None
        self.units: list[Unit | None] = []  # by their number in the master (IsolatedUnit._index)
        self.blocks: list[tuple[Unit, object, np.ndarray | None, np.ndarray | None, int]] = []  # unit, block,
        # values, prefetch, the unit's number
        self.plans: list[tuple[np.ndarray, list[tuple]]] = []  # exchanges (op_plan): values, ops
        self.states: dict[int, ctypes.c_void_p] = {}
        self._next_state = 1
        self.record = 0  # the kind of the batch record running (named in an error reply)
        self.running = np.frombuffer(shm, dtype=np.int64, count=1, offset=RECORD_OFFSET)  # ... for the master
        self.started = np.frombuffer(shm, dtype=np.int64, count=1, offset=STARTED_OFFSET)  # frames begun
        self.at = np.frombuffer(shm, dtype=np.int64, count=1, offset=UNIT_OFFSET)  # the unit a batch record is
        # for, -1 before the first (for the master: a death or a hang in an exchange frame names it)
        self.index: int | None = None  # ... here (named in an error reply)
        self.busy = False  # a command is running (watch_address_space)
        self.parts: list[Part] = []  # this unit's parts of exchanges of workers per unit (op_part)
        self.joined: tuple[Part, int] | None = None  # the part the running frame takes part in, its exchange
        self.finishing: tuple[Part, int] | None = None  # ... a part that ended: counted once its reply is written
        self.parked: Part | None = None  # the last part run: between frames the worker sleeps on its bell
        self.position = -1  # the exchange op a part runs (named in an error reply)
        self.loop_path: str | None = None  # the frame loop's library, for FMI 2.0 units (op_part, op_plan)
        self.loop: frameloop.FrameLoop | None = None  # ... loaded when the worker first parks or waits

    def op_instantiate(self, name: str, info: object, logging: bool) -> None:
        self.units.append(None)  # its number is taken even when it fails
        self.unit = self.units[-1] = Unit(info.path, name, info, logging=logging)

    def op_block(self, names: list[str], offset: int | None) -> int:
        """A block of the unit; its values live in the shared memory at ``offset`` and its prefetch right after
        them (Real values), or travel pickled (``offset`` None: :meth:`op_block_get`, :meth:`op_block_set`)."""
        block = self.unit.block(names)
        n = len(names)
        view = pre = None
        if offset is not None:
            view = np.frombuffer(self.shm, dtype=np.float64, count=n, offset=offset)
            pre = np.frombuffer(self.shm, dtype=np.float64, count=n, offset=offset + 8 * n)
        self.blocks.append((self.unit, block, view, pre, self.units.index(self.unit)))
        return len(self.blocks) - 1

    def op_block_get(self, handle: int) -> object:
        return self.blocks[handle][1].get()

    def op_block_set(self, handle: int, values: object) -> None:
        self.blocks[handle][1].set(values)

    def op_plan(self, ops: list[tuple], n: int, offset: int, loop: str | None = None) -> int:
        """An exchange over blocks of this worker's units (``ops``: ``("get", block, slots)`` and ``("set",
        block, slots, gains, offsets)`` in order, as :class:`cosim.run.coupling.wiring.ExchangePlan` has them),
        its ``n`` slot values in the shared memory at ``offset``; its handle for :data:`REC_EXCHANGE`. ``loop``:
        the frame loop's library (:func:`cosim.fmi.isolation.frameloop.library`), which serves the exchange frames
        of FMI 2.0 units in C (:mod:`cosim.fmi.isolation.frameloop`)."""
        values = np.frombuffer(self.shm, dtype=np.float64, count=n, offset=offset)
        units = {id(u): k for k, u in enumerate(self.units)}
        plan = []
        for op in ops:
            unit, block = self.blocks[op[1]][:2]
            plan.append((op[0] == "get", units[id(unit)], unit, block) + tuple(op[2:]))
        self.plans.append((values, plan))
        if loop and all(frameloop.runs(u) for u in self.units):
            self.loop_path = loop
        return len(self.plans) - 1

    def exchange(self, handle: int) -> None:
        """Run exchange ``handle``: the gets and sets the master's :meth:`Wiring._run_plan
        <cosim.run.coupling.wiring.Wiring._run_plan>` makes (``values[slots] = get()``, ``set(gains *
        values[slots] + offsets)``: the same numpy operations, the same bits), here in one frame."""
        values, plan = self.plans[handle]
        at = self.at
        for op in plan:
            self.index = at[0] = op[1]
            self.unit = op[2]
            if op[0]:
                self.record = self.running[0] = REC_GET
                values[op[4]] = op[3].get()
            else:
                self.record = self.running[0] = REC_SET
                op[3].set(op[5] * values[op[4]] + op[6])
        self.index = None

    def op_part(self, path: str, size: int, me: int, units: int, values_at: int, n: int, ops: list[tuple],
                park: int, loop: str | None = None) -> int:
        """This unit's part of an exchange made by workers per unit (:class:`cosim.fmi.isolation.exchange.
        UnitsExchange`): the exchange's memory (``path``, the master's memfd, ``size`` bytes; this unit is number
        ``me`` of ``units``, the ``n`` slot values at ``values_at``) and its ops in the plan's order; its handle
        for :data:`REC_JOIN` and :data:`REC_PART`. ``park``: the unit whose progress word the worker sleeps on
        between frames (-1: the bell). ``loop``: the frame loop's library (:func:`cosim.fmi.isolation.frameloop.
        library`), which serves the exchange frames of a native unit in C (:mod:`cosim.fmi.isolation.frameloop`)."""
        fd = os.open(path, os.O_RDWR)
        try:
            memory = mmap.mmap(fd, size)
        finally:
            os.close(fd)
        self.parts.append(Part(self, memory, me, units, values_at, n, ops, park))
        if loop and len(self.units) == 1 and frameloop.runs(self.units[0]):
            self.loop_path = loop
        return len(self.parts) - 1

    def op_get_state(self, handle: int | None) -> int:
        if handle is None:
            handle, self._next_state = self._next_state, self._next_state + 1
            self.states[handle] = self.unit.get_state()
        else:
            self.unit.get_state(self.states[handle])
        return handle

    def op_set_state(self, handle: int, time: float) -> None:
        self.unit.set_state(self.states[handle], time)

    def op_free_state(self, handle: int) -> None:
        self.unit.free_state(self.states.pop(handle))

    def batch(self, payload: bytes) -> bytes:
        """Run a batch's records in order (protocol.RECORD); the first failing one ends it (later records, the
        step a failed set precedes, are not made) and its error is the reply. A failing prefetch (the last
        record) only leaves the reply empty: the master's own get of that block then meets the error."""
        try:
            return self._batch(payload) if isinstance(payload, bytes) else payload.throw()
        except BaseException:
            if self.joined is not None:  # the units waiting for this one's outputs stop their parts
                part, k = self.joined
                self.joined = None
                part.abort(k)
            raise

    def _batch(self, payload: bytes) -> bytes:
        pos, end, out = 0, len(payload), b""
        blocks = self.blocks
        while pos < end:
            kind, arg = RECORD.unpack_from(payload, pos)
            pos += RECORD.size
            self.record = self.running[0] = kind
            if kind == REC_SET:  # the values travel in the batch: the master may be writing the next ones
                self.unit, block, view, _pre, self.index = blocks[arg]
                self.at[0] = self.index
                n = len(view)
                block.set(np.frombuffer(payload, dtype=np.float64, count=n, offset=pos))
                pos += 8 * n
            elif kind == REC_GET:
                self.unit, block, view, _pre, self.index = blocks[arg]
                self.at[0] = self.index
                view[:] = block.get()
            elif kind == REC_CHECK:  # a get of inputs the master answered with the values it set
                self.unit, block, view, _pre, self.index = blocks[arg]
                self.at[0] = self.index
                n = len(view)
                taken = payload[pos:pos + 8 * n]
                pos += 8 * n
                got = block.get()
                if got.tobytes() != taken:  # bit for bit
                    raise self.mismatch(block, got, taken)
            elif kind == REC_STEP:
                t, h = STEP.unpack_from(payload, pos)
                pos += STEP.size
                self.unit, self.index = self.units[arg], arg
                self.at[0] = arg
                self.unit.do_step(t, h)
            elif kind == REC_EXCHANGE:
                self.exchange(arg)
            elif kind == REC_JOIN:
                self.joined = (self.parts[arg], COUNT.unpack_from(payload, pos)[0])
                pos += COUNT.size
            elif kind == REC_PART:
                part, k = self.joined
                out = part.run(k)
                self.joined = None
            elif kind == REC_PREFETCH:
                handles = struct.unpack_from(f"<{arg}I", payload, pos)
                pos += 4 * arg
                try:
                    for handle in handles:
                        _unit, block, _view, pre, _index = blocks[handle]
                        pre[:] = block.get()
                    out = PREFETCHED
                except Exception:  # noqa: BLE001 - reported by the master's own get of that block
                    out = b""
            else:
                raise ValueError(f"unknown batch record {kind}")
        return out

    def mismatch(self, block: object, got: np.ndarray, taken: bytes) -> ValueError:
        """The error of a read-back check whose get gave ``got``, not the values set (``taken``)."""
        return ValueError(f"{self.unit.name}: fmi2GetReal of the inputs {', '.join(block.names)} gave {list(got)}, "
                          f"not the values set {list(np.frombuffer(taken))}; run it in process (isolate false) and "
                          "report the FMU")

    def op_attribute(self, name: str) -> object:
        return getattr(self.unit, name)

    def call(self, index: int, method: str, args: tuple) -> object:
        """Method ``method`` of the unit number ``index`` (``op_*`` here first)."""
        self.unit = self.units[index] if index < len(self.units) else None  # None: being instantiated
        fn = getattr(self, "op_" + method, None) or getattr(self.unit, method)
        return fn(*args)

    def near_limit(self) -> bool:
        """True when the address space reached 90 % of the limit (an allocation failure is the limit's)."""
        return self.limit > 0 and (vm_kb("VmPeak") - self.vm0_kb) * 1024 >= 0.9 * self.limit

    def serve(self, cmd: int, reply: int) -> None:
        """Answer commands until the master says exit or closes the pipe (:attr:`started` counts the frames
        begun: in a worker serving several units the master tells from it whose frame ran long or died). The
        replies to frames that came in one write (a shared worker's macro step: the units' steps, then the
        exchange) go in one write too, made before the worker waits for more: one wake of the master."""
        commands = protocol.Reader(cmd)
        replies: list[bytes] = []
        spin = protocol.spin_budget(False)  # the master's budget, in the environment it gave (0: none)
        while True:
            if replies and not commands.ready:
                protocol.write(reply, b"".join(replies))
                replies.clear()
            failed = None
            if not commands.ready and (self.parked is not None or (self.plans and self.loop_path is not None)):
                if self.loop is None and self.loop_path is not None:
                    self.loop = frameloop.FrameLoop(self, self.loop_path, cmd, reply, spin)
                if self.loop is not None and not commands.buffer and self.loop.wanted():
                    failed = self.loop.serve(commands)  # frames in C until one needs Python
                elif self.parked is not None:
                    self.parked.sleep(cmd)
            if failed is not None:  # a record of a frame the C loop ran failed: raised and answered here
                op, payload = OP_BATCH, failed
                failed.enter()
            else:
                if spin and not commands.ready:
                    protocol.poll_readable(cmd, spin)
                frame = commands.receive()
                if frame is None:
                    return
                op, payload = frame
                self.record = self.running[0] = 0
                self.at[0] = -1
                self.position = -1
                self.started[0] += 1
                self.busy = True
            try:
                if op == OP_BATCH:
                    out = self.batch(payload)
                elif op == OP_CALL:
                    index, method, args = pickle.loads(payload)
                    out = pickle.dumps(self.call(index, method, args))
                elif op == OP_EXIT:
                    protocol.write(reply, b"".join(replies) + protocol.HEADER.pack(REPLY_OK, 0))
                    return
                else:
                    raise ValueError(f"unknown operation {op}")
            except Exception as exc:  # noqa: BLE001 - every failure goes back to the master as data
                self.running[0] = 0
                memory = isinstance(exc, MemoryError) or "MemoryError" in str(exc) or self.near_limit()
                self.busy = False
                error = protocol.encode_error(exc, self.unit, memory, self.record, self.index, self.position)
                replies.append(protocol.HEADER.pack(REPLY_ERROR, len(error)) + error)
                self.index = None
            else:
                self.busy = False
                self.running[0] = 0
                replies.append(protocol.HEADER.pack(REPLY_OK, len(out)) + out)
            if self.finishing is not None:  # an exchange part: its reply first, then the count that wakes
                protocol.write(reply, b"".join(replies))
                replies.clear()
                part, k = self.finishing
                self.finishing = None
                part.finish(k)
                self.parked = part


class Part:
    """One unit's part of an exchange made by the workers per unit themselves: its gets and sets in the plan's
    order with the master's numpy operations (``values[slots] = get()``, ``set(gains * values[slots] +
    offsets)``: the same bits). After a get that another unit's set needs it advances its progress word and wakes
    the sleepers; before such a set it waits (futex) until the producers' words say their gets are done. Progress
    words count over all exchanges (exchange ``k``'s j-th published get of a unit that publishes P per exchange
    sets it to k * P + j, modulo 2^32), so a stopped exchange leaves nothing to reset. Every part ends by adding 1
    to the master's completion counter (the last one wakes the master); a failed one first sets the abort word
    and wakes every sleeper, whose parts then stop (:data:`ABORTED`)."""

    def __init__(self, host: Host, memory: mmap.mmap, me: int, units: int, values_at: int, n: int,
                 ops: list[tuple], park: int) -> None:
        self.host, self.memory, self.units = host, memory, units
        self.words = np.frombuffer(memory, dtype=np.uint32, count=values_at // 4)
        self.values = np.frombuffer(memory, dtype=np.float64, count=n, offset=values_at)
        self.mine = (UNIT_WORDS + UNIT_STRIDE * me) // 4  # this unit's progress word (its done word follows)
        self.progress = [futex.address(memory, UNIT_WORDS + UNIT_STRIDE * u) for u in range(units)]
        self.my_addr = self.progress[me]
        at = BELL_WORD if park < 0 else UNIT_WORDS + UNIT_STRIDE * park  # slept on between frames
        self.bell, self.bell_word = futex.address(memory, at), at // 4
        self.counter = futex.address(memory, COUNTER_WORD)
        self.dummy = futex.address(memory, DUMMY_WORD)
        self.ops = []
        for op in ops:  # ("get", position, block, slots, published: j or 0, per exchange) or
            block = host.blocks[op[2]][1]  # ("set", position, block, slots, gains, offsets, waits)
            if op[0] == "get":
                self.ops.append((True, op[1], block, op[3], op[4], op[5]))
            else:
                waits = tuple(((UNIT_WORDS + UNIT_STRIDE * u) // 4, self.progress[u], per, j) for u, per, j in op[6])
                self.ops.append((False, op[1], block, op[3], op[4], op[5], waits))

    def run(self, k: int) -> bytes:
        """Exchange number ``k``: the part's ops, then the completion count; :data:`ABORTED` when another unit's
        part failed while this one waited for it."""
        host, words, values = self.host, self.words, self.values
        running = host.running
        for op in self.ops:
            host.position = op[1]
            if op[0]:
                host.record = running[0] = REC_GET
                values[op[3]] = op[2].get()
                if op[4]:  # one more (k P + j: exchanges that all ended publish P each) and its sleepers woken
                    futex.bump(self.my_addr)
                continue
            for word, addr, per, j in op[6]:
                target = (k * per + j) & _COUNT
                while True:
                    seen = int(words[word])
                    if (seen - target) & _COUNT < _COUNT_HALF:
                        break
                    if int(words[ABORT_WORD // 4]) == (k + 1) & _WRAP:
                        host.position = -1
                        host.finishing = (self, k)
                        return ABORTED
                    host.record = running[0] = REC_WAIT
                    host.busy = False  # no allocation while it waits (watch_address_space looks less often)
                    futex.wait(addr, seen, PART_WAIT)
                    host.busy = True
            host.record = running[0] = REC_SET
            op[2].set(op[4] * values[op[3]] + op[5])
        host.finishing = (self, k)
        return b""

    def sleep(self, cmd: int) -> None:
        """Until the command pipe ``cmd`` has data (or is closed): the master writes a macro step's frames to every
        worker of the exchange, then rings the bell once (one wake-up call instead of one per pipe write; a pipe
        write wakes the worker only when it sleeps in a read); a part that begins by waiting for another unit's
        outputs sleeps on that unit's progress word instead (it wakes when there is work). The bell is read before
        the pipe is looked at: a frame written after that look comes with a ring the futex wait sees. After the wait
        the worker reads the pipe; should the wake have been for another unit, that read sleeps until a frame."""
        rung = int(self.words[self.bell_word])
        if not select.select([cmd], [], [], 0)[0]:  # after a ring or a spurious wake the read blocks: a pipe
            futex.wait(self.bell, rung, BELL_WAIT)  # write wakes a reader

    def finish(self, k: int) -> None:
        """The part of exchange ``k`` ended and its reply is written: its done word, then 1 more on the counter
        (the last wakes the master, who finds every reply in its pipe)."""
        self.words[self.mine + 1] = (k + 1) & _WRAP
        futex.add_and_wake(self.dummy, self.counter, self.units - 1)

    def abort(self, k: int) -> None:
        """The part of exchange ``k`` failed: the abort word, every sleeper woken; :meth:`finish` follows the
        error reply."""
        self.words[ABORT_WORD // 4] = (k + 1) & _WRAP
        for addr in self.progress:
            futex.wake(addr)
        self.host.finishing = (self, k)


def main(argv: list[str]) -> int:
    cmd, reply, shm_fd, master, limit = (int(a) for a in argv)
    _die_with(master)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    shm = mmap.mmap(shm_fd, os.fstat(shm_fd).st_size)
    vm0 = vm_kb("VmSize")
    np.frombuffer(shm, dtype=np.int64, count=1, offset=BASE_OFFSET)[0] = vm0
    host = Host(shm, vm0, limit)
    watch_address_space(shm, host)
    if limit > 0:
        _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        want = vm0 * 1024 + limit
        resource.setrlimit(resource.RLIMIT_AS, (want if hard == resource.RLIM_INFINITY else min(want, hard), hard))
    protocol.send(reply, REPLY_OK)  # started: the master's call deadlines begin
    host.serve(cmd, reply)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
