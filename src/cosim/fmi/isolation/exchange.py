"""A whole exchange made by the workers of the units it reads and sets: one worker serving all of them
(``isolate_shared``, :class:`WorkerExchange`) or a worker per unit (:class:`UnitsExchange`).

The master's exchange (:meth:`cosim.run.coupling.wiring.Wiring.exchange`) moves values level by level: the gets
of a dependency level, then the sets they feed. Through a shared worker each level is one round trip (its gets
wait), three per macro step in the quarter car. :class:`WorkerExchange` hands the worker the plan once (which
block's outputs go to which slots, which slots feed which inputs with which gain and offset) and then runs each
exchange as one frame: the units' queued sets, read-back checks and deferred steps first (in the plan's unit
order), then the exchange record, for which the worker makes the gets and sets in the plan's order with the same
numpy operations (the same bits); the slot values come back in the shared memory. One frame, one wake of the
worker and one wait of the master per exchange.

With a worker per unit, :class:`UnitsExchange` gives each worker its part of the plan once (its gets and sets in
the plan's order, and for each set which other units' gets it needs) and a memory all of them map (a memfd of the
master, opened through ``/proc``): the slot values, a progress word per unit and the master's completion counter
(:mod:`cosim.fmi.isolation.futex`). Each exchange is then one frame per unit (its queued records, then its part),
all written before the master waits; the workers wait for each other's outputs on the progress words, and the
last part to end wakes the master: one wait of the master per exchange instead of one per dependency level.
"""

from __future__ import annotations

import mmap
import os
import time as _time
from typing import TYPE_CHECKING

import numpy as np

from ...errors import SimulationError, WorkerFailure
from ...run import interrupt
from . import frameloop, futex
from .protocol import (
    ABORT_WORD,
    ABORTED,
    BELL_WORD,
    COUNT,
    COUNTER_WORD,
    EXCHANGE,
    OP_BATCH,
    REC_EXCHANGE,
    REC_JOIN,
    REC_PART,
    REC_WAIT,
    RECORD,
    RECORD_OFFSET,
    REPLY_OK,
    UNIT_STRIDE,
    UNIT_WORDS,
)

if TYPE_CHECKING:
    from .proxy import IsolatedUnit


class WorkerExchange:
    """The exchange ``ops`` (kinds "get" and "set", no delayed link) over blocks of one shared worker, over
    ``n`` slot values; called with the wiring's values array, it leaves them as the master's plan would."""

    def __init__(self, ops: list, n: int) -> None:
        units: dict[IsolatedUnit, list[np.ndarray]] = {}
        spec = []
        for op in ops:
            block = op.block
            inputs = units.setdefault(block.unit, [])
            if op.kind == "get":
                spec.append(("get", block.handle, op.slots))
            else:
                spec.append(("set", block.handle, op.slots, op.gains, op.offsets))
                inputs.append(block._inputs[1])
        self.units = list(units)
        self.owner = self.units[0]  # the exchange frame is sent as this unit's (its reply, its deadline)
        self.inputs = [np.concatenate(x).astype(int) if x else np.zeros(0, dtype=int) for x in units.values()]
        offset = self.owner._allocate(n)
        self.values = np.frombuffer(self.owner._process.shm, dtype=np.float64, count=n, offset=offset)
        handle = self.owner._call("plan", (spec, n, offset, frameloop.library()), "fmi2GetReal")  # FMI 2.0: in C
        self.record = RECORD.pack(REC_EXCHANGE, handle)

    def __call__(self, values: np.ndarray) -> None:
        """One exchange: one frame with every unit's queued records and the exchange record, one wait. The
        worker stops at the first failing record; its error names that record's unit, FMI call and time. The
        replies of frames posted before (their errors first) are read before the frame's own."""
        records = [unit._into_exchange(inputs) for unit, inputs in zip(self.units, self.inputs)]
        self.values[:] = values
        owner = self.owner
        records.append(self.record)
        owner._send(OP_BATCH, b"".join(records), EXCHANGE)
        first = None
        for unit in self.units:  # the replies of the frames ahead first (read all even after an error)
            if unit._pending:
                try:
                    unit._drain()
                except WorkerFailure:
                    raise
                except Exception as exc:  # noqa: BLE001 - raised below, after the exchange's reply is read
                    first = first or exc
        try:
            owner._wait(EXCHANGE, owner.call_timeout)
        except WorkerFailure:
            raise
        except Exception as exc:  # noqa: BLE001 - a failed step of a unit comes first
            first = first or exc
        if first is not None:
            raise first
        values[:] = self.values


_WRAP = 0xFFFFFFFF
SLICE = futex.timeout(0.05) if futex.AVAILABLE else None
"""Longest sleep of the master on the completion counter before it looks for a dead worker, a stop request or
the deadline."""


class _Bell:
    """What the workers of an exchange sleep on between frames (:meth:`cosim.fmi.isolation.worker.Part.sleep`):
    its bell, or for a part that begins by waiting for another unit's outputs that unit's progress word
    (``parks``: those units)."""

    def __init__(self, memory: mmap.mmap, parks: list[int]) -> None:
        self.addr = futex.address(memory, BELL_WORD)
        self.parks = [futex.address(memory, UNIT_WORDS + UNIT_STRIDE * u) for u in parks]

    def __call__(self) -> None:
        """A frame to a unit: the bell and the progress words workers sleep on (their count bits kept)."""
        futex.bump(self.addr)
        for addr in self.parks:
            futex.bump(addr, 24)

    def start(self) -> None:
        """An exchange's frames: the bell only (the parts sleeping on a progress word wake when it moves)."""
        futex.bump(self.addr)


class _Refused(Exception):
    """The plan cannot be split among the workers (the master runs it)."""


class UnitsExchange:
    """The exchange ``ops`` (Real gets and undelayed Real sets) over blocks of units with a worker each, over
    ``n`` slot values, made by the workers (module docstring); called with the wiring's values array, it leaves
    them as the master's plan would. Refused (:class:`_Refused`) when a slot is got twice or a set reads a slot
    that a later get writes (the order across units would matter), or when a worker cannot map the memory."""

    _made = 0  # exchanges made in this process (the units' bells change with each)

    def __init__(self, ops: list, n: int) -> None:
        last_get: dict[IsolatedUnit, int] = {}
        for pos, op in enumerate(ops):
            if op.kind == "get":
                last_get[op.block.unit] = pos
        # a unit's sets after its last get (trailing) change nothing this exchange reads: the master makes them
        # after the parts (IsolatedBlock.set: they travel at the head of the unit's next frame, the same calls
        # in the same order); a unit without gets has no part
        self.trailing = [op for pos, op in enumerate(ops) if op.kind == "set" and pos > last_get.get(op.block.unit, -1)]
        self.units = list(last_get)
        number = {unit: u for u, unit in enumerate(self.units)}
        writer: dict[int, int] = {}  # slot -> the position of the get writing it
        for pos, op in enumerate(ops):
            if op.kind == "get":
                for slot in map(int, op.slots):
                    if slot in writer:
                        raise _Refused
                    writer[slot] = pos
        needs: dict[int, set[int]] = {}  # set position -> positions of other units' gets it waits for
        parted = [pos for pos, op in enumerate(ops) if op.kind == "get" or pos <= last_get.get(op.block.unit, -1)]
        for pos in parted:
            op = ops[pos]
            if op.kind == "set":
                for slot in map(int, op.slots):
                    w = writer.get(slot)
                    if w is not None and w > pos:
                        raise _Refused
                    if w is not None and ops[w].block.unit is not op.block.unit:
                        needs.setdefault(pos, set()).add(w)
        published = sorted({w for ws in needs.values() for w in ws})
        ordinal: dict[int, tuple[int, int]] = {}  # get position -> (unit, its j-th published get, from 1)
        per = [0] * len(self.units)
        for w in published:
            u = number[ops[w].block.unit]
            per[u] += 1
            ordinal[w] = (u, per[u])
        specs: list[list[tuple]] = [[] for _ in self.units]
        # a part whose first op waits sleeps between frames on the progress word of the unit of the latest get it
        # waits for (woken when its work can begin, not by the bell); -1: the bell
        park = [-1] * len(self.units)
        self.inputs: list[list[np.ndarray]] = [[] for _ in self.units]
        for pos in parted:
            op = ops[pos]
            u = number[op.block.unit]
            if op.kind == "get":
                specs[u].append(("get", pos, op.block.handle, op.slots, ordinal.get(pos, (u, 0))[1], per[u]))
            else:
                if not specs[u] and needs.get(pos):
                    park[u] = number[ops[max(needs[pos])].block.unit]
                waits = {}
                for w in sorted(needs.get(pos, ())):
                    src, j = ordinal[w]
                    waits[src] = max(waits.get(src, 0), j)
                specs[u].append(("set", pos, op.block.handle, op.slots, op.gains, op.offsets,
                                 [(src, per[src], j) for src, j in waits.items()]))
                self.inputs[u].append(op.block._inputs[1])
        self.inputs = [np.concatenate(x).astype(int) if x else np.zeros(0, dtype=int) for x in self.inputs]
        count = len(self.units)
        values_at = -(-(UNIT_WORDS + UNIT_STRIDE * count) // 64) * 64
        size = -(-(values_at + 8 * n) // mmap.PAGESIZE) * mmap.PAGESIZE
        fd = os.memfd_create("cosim-exchange", 0)
        try:
            os.ftruncate(fd, size)
            self.memory = mmap.mmap(fd, size)
            path, loop = f"/proc/{os.getpid()}/fd/{fd}", frameloop.library()  # native workers: frames in C
            try:
                parts = [unit._call("part", (path, size, u, count, values_at, n, specs[u], park[u], loop),
                                    "fmi2GetReal")
                         for u, unit in enumerate(self.units)]
            except OSError as exc:  # the workers cannot open the master's memfd here: the master exchanges
                raise _Refused from exc
        finally:
            os.close(fd)
        self.words = np.frombuffer(self.memory, dtype=np.uint32, count=values_at // 4)
        self.values = np.frombuffer(self.memory, dtype=np.float64, count=n, offset=values_at)
        self.counter = futex.address(self.memory, COUNTER_WORD)
        self.progress = [futex.address(self.memory, UNIT_WORDS + UNIT_STRIDE * u) for u in range(count)]
        self.done = [(UNIT_WORDS + UNIT_STRIDE * u) // 4 + 1 for u in range(count)]
        self.quiet = [d + 1 for d in self.done]  # a part ended without an error, its reply this word (C loop)
        self.joins = [RECORD.pack(REC_JOIN, h) for h in parts]
        self.parts = [RECORD.pack(REC_PART, h) for h in parts]
        self.k = 0  # the exchange's number (modulo 2^32)
        self.per = per  # published gets per exchange, per unit
        self.bell = _Bell(self.memory, sorted({p for p in park if p >= 0}))
        for unit in self.units:  # rung after every frame to the unit (its worker may sleep on it)
            unit._bells.append(self.bell)
        UnitsExchange._made += 1
        self._rung, self._bells = -1, []  # the bells an exchange rings, kept while no exchange is made

    def __call__(self, values: np.ndarray) -> None:
        """One exchange: a frame per unit (its queued records, then its part), all written, then one wait for
        the completion counter. The error raised is that of the first failing op in the plan's order (a
        unit's queued records before every op; a death or a hang, named by its unit, call and time, first)."""
        k, units = self.k, self.units
        self.k = (k + 1) & _WRAP
        count = COUNT.pack(k)
        self.values[:] = values
        self.words[COUNTER_WORD // 4] = 0
        frames = [join + count + unit._into_exchange(inputs) + part  # all taken before any is sent
                  for unit, inputs, join, part in zip(units, self.inputs, self.joins, self.parts)]
        errors = []
        try:
            for unit, frame in zip(units, frames):
                unit._send(OP_BATCH, frame, EXCHANGE, ring=False)
            if self._rung != UnitsExchange._made:  # a worker sleeps on a bell of the last exchange it made a
                self._bells = list({id(b): b for unit in units for b in unit._bells}.values())  # part of
                self._rung = UnitsExchange._made  # (the units' bells change only when an exchange is made)
            for bell in self._bells:
                bell.start() if bell is self.bell else bell()
            for u, unit in enumerate(units):  # the replies of frames posted before (errors first)
                if unit._pending:
                    try:
                        unit._drain()
                    except WorkerFailure:
                        raise
                    except Exception as exc:  # noqa: BLE001 - the first in the plan's order is raised below
                        errors.append((-2, u, exc))
            self._await(k)
        except WorkerFailure as failure:
            self._settle(k, failure.unit)
            raise
        words, quiet, answer = self.words, self.quiet, (k + 1) & _WRAP
        for u, unit in enumerate(units):
            inbox = unit._inbox
            if not inbox and int(words[quiet[u]]) == answer:  # the native frame loop's part ended: its reply is
                proc = unit._process  # its quiet word (what dispatch and _wait make of an empty OK reply)
                proc.sent.popleft()
                proc.answered += 1
                continue
            try:
                if self._answered(k, u):
                    unit._process.dispatch((REPLY_OK, b""))
                elif not inbox:  # written before the count that ended the wait: no select
                    frame = unit._process.replies.receive()
                    if frame is None:
                        unit._lost(unit._death_cause())
                    unit._process.dispatch(frame)
                reply = unit._wait(EXCHANGE, unit.call_timeout)
            except WorkerFailure as failure:
                self._settle(k, failure.unit)
                raise
            except Exception as exc:  # noqa: BLE001 - the first in the plan's order is raised below
                errors.append((unit._failed_position, u, exc))
                continue
            if reply == ABORTED:
                errors.append((len(self.parts) << 20, u, None))
        if errors:
            self._resync(k)
            first = min(errors, key=lambda e: e[:2])[2]
            raise first or SimulationError("isolated exchange stopped without an error of any unit")
        values[:] = self.values
        for op in self.trailing:  # the master's plan arithmetic; queued for the units' next frames
            op.block.set(op.gains * values[op.slots] + op.offsets)

    def _await(self, k: int) -> None:
        """Sleep until every part of exchange ``k`` ended (one wake-up: the last part's). Every :data:`SLICE`:
        a dead worker, a stop request, the deadline (``call_timeout`` since the parts last made progress; the
        unit named is the first not done that runs an FMI call, not one waiting for another's outputs or asleep
        before its frame)."""
        words, target, units = self.words, len(self.units), self.units
        timeout = units[0].call_timeout
        deadline, seen = _time.monotonic() + timeout, None
        try:
            while True:
                c = int(words[COUNTER_WORD // 4])
                if c >= target:
                    return
                futex.wait(self.counter, c, SLICE)
                if int(words[COUNTER_WORD // 4]) >= target:
                    return
                pending = [u for u in range(target) if int(words[self.done[u]]) != (k + 1) & _WRAP]
                for u in pending:
                    unit = units[u]
                    if unit._process.reap(block=False) is not None:
                        self._settle(k, unit.name)
                        unit._lost(unit._death_cause())
                signum = interrupt.requested()
                if signum is not None:
                    for unit in units:
                        unit._failed = f"stopped by {interrupt.NAMES.get(signum, signum)}"
                        unit._process.close(unit._failed)
                    raise interrupt.Interrupted(signum, units[0].time)
                progress = bytes(words[:len(words)])
                now = _time.monotonic()
                if progress != seen:
                    deadline, seen = now + timeout, progress
                elif now >= deadline:
                    # not a part waiting for another's outputs, nor a worker asleep before its frame (0)
                    hung = [units[u] for u in pending if _running(units[u]) not in (0, REC_WAIT)] or [units[pending[0]]]
                    self._settle(k, hung[0].name)
                    hung[0]._lost(f"no reply within {timeout:g} s (worker killed)")
        except BaseException as exc:  # e.g. KeyboardInterrupt: the replies are lost, the workers cannot go on
            if not isinstance(exc, (WorkerFailure, interrupt.Interrupted)):
                for unit in units:
                    if unit._failed is None:
                        unit._failed = f"exchange interrupted ({type(exc).__name__})"
                        unit._process.close(unit._failed)
            raise

    def _resync(self, k: int) -> None:
        """After a stopped exchange ``k`` (every part ended): the progress words' counts as if it had ended (a
        stopped part published fewer), their bump bits kept, so a next exchange waits for the right counts."""
        for u, per in enumerate(self.per):
            w = (UNIT_WORDS + UNIT_STRIDE * u) // 4
            self.words[w] = (int(self.words[w]) & 0xFF000000) | (((k + 1) * per) & 0xFFFFFF)

    def _answered(self, k: int, u: int) -> bool:
        """Unit ``u``'s part of exchange ``k`` ended without an error and answered in memory (its quiet word: the
        native frame loop writes no reply frame then); read once the part ended (its done word)."""
        return int(self.words[self.quiet[u]]) == (k + 1) & _WRAP

    def _ended(self, k: int, u: int, unit: IsolatedUnit) -> bool:
        """Wait (polling, a failure's path) until unit ``u``'s part of exchange ``k`` ended (its done word), its
        worker died or ``call_timeout`` passed; True when it ended."""
        deadline = _time.monotonic() + unit.call_timeout
        while int(self.words[self.done[u]]) != (k + 1) & _WRAP:
            if unit._process.reap(block=False) is not None or _time.monotonic() >= deadline:
                return False
            _time.sleep(0.001)
        return True

    def _settle(self, k: int, failed: str) -> None:
        """After unit ``failed``'s worker died or hung in exchange ``k``: stop the other parts (the abort word,
        every sleeper woken) and read their replies, so their workers serve the run's next calls."""
        self.words[ABORT_WORD // 4] = (k + 1) & _WRAP
        for addr in self.progress:
            futex.wake(addr)
        for u, unit in enumerate(self.units):
            if unit.name == failed or unit._gone is not None:
                continue
            try:
                sent = unit._process.sent
                while sent or unit._inbox:
                    timeout = unit.call_timeout
                    if len(sent) == 1 and not unit._inbox and sent[0][1] == EXCHANGE:  # its exchange frame left:
                        start = _time.monotonic()  # once its part ended, its reply may be in memory
                        if self._ended(k, u, unit) and self._answered(k, u):
                            unit._process.dispatch((REPLY_OK, b""))
                        timeout = max(timeout - (_time.monotonic() - start), 0.05)
                    unit._wait(EXCHANGE, timeout)
            except Exception:  # noqa: BLE001 - the run fails with the first failure; these replies only go
                pass
            unit._pending.clear()
            unit._asked.clear()
            unit._ask_failed.clear()
        self._resync(k)


def _running(unit: IsolatedUnit) -> int:
    """The kind of the record ``unit``'s worker runs (:data:`REC_WAIT`: its part waits for another's outputs)."""
    return int(np.frombuffer(unit._process.shm, dtype=np.int64, count=1, offset=RECORD_OFFSET)[0])


def plan(ops: list, n: int) -> WorkerExchange | UnitsExchange | None:
    """The exchange ``ops`` run by the workers when every op is a Real get or an undelayed Real set of an
    isolated unit: by one worker (:class:`WorkerExchange`) when one serves all the units, by their workers
    (:class:`UnitsExchange`) when each unit has its own; else None (the master runs it)."""
    if not ops or any(op.kind not in ("get", "set") or (op.kind == "set" and op.delayed) for op in ops):
        return None
    units = [getattr(op.block, "unit", None) for op in ops]
    processes = [getattr(u, "_process", None) for u in units]
    if any(p is None for p in processes):
        return None
    process = processes[0]
    if process.coalesce and all(p is process for p in processes):
        return WorkerExchange(ops, n)
    distinct = {id(u): p for u, p in zip(units, processes)}
    if (not futex.AVAILABLE or len(distinct) < 2 or len(distinct) > 4095
            or any(p.coalesce or p.members != 1 for p in distinct.values())
            or len({id(p) for p in distinct.values()}) != len(distinct)):
        return None
    try:
        return UnitsExchange(ops, n)
    except _Refused:
        return None
