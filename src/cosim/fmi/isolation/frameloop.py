"""The frame loop of an FMI 2.0 worker in C (``_frameloop.c``, boundary ``_frameloop.h``; docs/isolation.md).

A worker whose units are FMI 2.0 Co-Simulation libraries (native, or pythonfmu builds: their calls take the GIL
inside the FMU, released by ctypes around the loop, as in process; the worker's own Python is what goes) serves its
exchange frames without its worker's Python: a worker per unit those of the exchanges made by workers per unit
(:class:`~cosim.fmi.isolation.exchange.UnitsExchange`: ``fl_serve`` sleeps on the bell, reads the pipe, runs the
frame's records, join, queued sets, read-back checks, the deferred step, the part, and counts the part done), a
worker shared by several units those of its exchanges (:class:`~cosim.fmi.isolation.exchange.WorkerExchange`: the
units' queued sets, checks and steps, then the exchange's gets and sets, answered on the pipe), through the FMUs'
function pointers: the same calls in the same order with the same doubles as the Python loop
(:meth:`cosim.fmi.isolation.worker.Host.serve`). Any other frame (a generic call, state calls, termination, a
prefetch, a frame of another kind) is handed back unrun: the Python loop reads it from its buffer. A record that
fails (an FMI status above fmi2Warning or an error logged during the call, a read-back that differs) stops the
frame; :meth:`FrameLoop.serve` gives the Python loop a :class:`Failed` that raises the error the Python records
raise (the unit's own ``raise_error`` / ``step_failed``: the same messages), and the Python loop answers it.

The library is compiled with gcc by the master on first use into cosim's cache folder (a name hashed from the
sources; :func:`library`) and loaded by the workers; no compiler, or ``COSIM_FRAMELOOP=0``: the Python loop.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...run.cabi import compile_library
from ...run.cabi import read as read_abi
from . import futex, protocol

if TYPE_CHECKING:
    from .worker import Host

SOURCE = Path(__file__).with_name("_frameloop.c")
HEADER = Path(__file__).with_name("_frameloop.h")
ABI = read_abi(HEADER)
_Unit, _Block, _Op, _Part, _Ctx = (ABI.structs[f"fl_{n}"] for n in ("unit", "block", "op", "part", "ctx"))
HANDBACK, FAILED, MISMATCH, IO_ERROR = (ABI.constants[f"FL_{n}"] for n in ("HANDBACK", "FAILED", "MISMATCH",
                                                                           "IO_ERROR"))
CFLAGS = ["-O2", "-shared", "-fPIC", "-ffp-contract=off", "-fno-fast-math"]
BUFFER = 1 << 16
"""Bytes of the loop's pipe buffer (a larger frame is handed back to the Python loop)."""
BACKOFF = 6
"""After n calls of the loop in a row that ran no frame (n <= BACKOFF), the Python loop reads the next 2^n - 1 frames
itself (frames the loop hands back, generic calls or gets, cost the call more)."""

_PROTOCOL = {"OP_BATCH": protocol.OP_BATCH, "REC_SET": protocol.REC_SET, "REC_GET": protocol.REC_GET,
             "REC_STEP": protocol.REC_STEP, "REC_CHECK": protocol.REC_CHECK, "REC_EXCHANGE": protocol.REC_EXCHANGE,
             "REC_JOIN": protocol.REC_JOIN, "REC_PART": protocol.REC_PART, "REC_WAIT": protocol.REC_WAIT,
             "REPLY_OK": protocol.REPLY_OK, "COUNTER_WORD": protocol.COUNTER_WORD, "ABORT_WORD": protocol.ABORT_WORD,
             "DUMMY_WORD": protocol.DUMMY_WORD}
_error: str | None = None


def library() -> str | None:
    """The compiled loop's path (compiled into the cache on first use), or None: disabled (``COSIM_FRAMELOOP=0``),
    not x86-64 Linux (:data:`cosim.fmi.isolation.futex.AVAILABLE`), no compiler or a failed build (:func:`error`)."""
    global _error
    if os.environ.get("COSIM_FRAMELOOP", "1").strip().lower() in ("0", "no", "false", "off"):
        return None
    if not futex.AVAILABLE or not sys.platform.startswith("linux"):
        return None
    wrong = [k for k, v in _PROTOCOL.items() if ABI.constants[f"FL_{k}"] != v]
    if wrong:
        _error = f"{HEADER.name}: {', '.join(wrong)} differ from cosim.fmi.isolation.protocol"
        return None
    from ...paths import user_cache

    try:
        key = hashlib.sha1(SOURCE.read_bytes() + HEADER.read_bytes() + platform.machine().encode()
                           + " ".join(CFLAGS).encode()).hexdigest()
        target = user_cache() / f"_frameloop-{key[:16]}.so"
        if not target.exists():
            _compile(target)
    except (OSError, RuntimeError) as exc:
        _error = f"{type(exc).__name__}: {exc}"
        return None
    return str(target)


def error() -> str | None:
    """Why :func:`library` gave None after a failed build, or None."""
    return _error


def _compile(target: Path) -> None:
    compile_library(SOURCE, target, CFLAGS)


def runs(unit: object) -> bool:
    """True when the frame loop can run ``unit``'s FMI calls: an FMI 2.0 Co-Simulation unit (a native library or a
    pythonfmu build, whose calls take the GIL themselves)."""
    from ..unit import Unit2

    return type(unit) is Unit2


class Failed:
    """The record of a frame that failed in the C loop (:meth:`FrameLoop.serve`): :meth:`throw` raises its error
    as the Python records do."""

    def __init__(self, host: Host, ctx, code: int, frame: bytes) -> None:
        self.host, self.code = host, code
        self.kind, self.block, self.status, self.before, self.t = ctx.kind, ctx.block, ctx.status, ctx.before, ctx.t
        self.unit, self.position, self.k = ctx.unit, ctx.position, ctx.k
        self.part = host.parts[ctx.part] if ctx.part >= 0 else None  # None: a shared worker's frame
        self.taken = frame[ctx.taken:ctx.taken + 8 * len(host.blocks[ctx.block][2])] if code == MISMATCH else b""

    def enter(self) -> None:
        """The host's bookkeeping at the failed record (what the Python loop had set when it raised)."""
        host = self.host
        host.record = host.running[0] = self.kind
        host.index = host.at[0] = self.unit
        host.unit = host.units[self.unit]
        host.position = self.position
        host.joined = (self.part, self.k) if self.part is not None else None
        host.busy = True

    def throw(self) -> bytes:
        """Raise the error of the failed record (``Host._batch``'s, the unit's own messages)."""
        unit = self.host.unit
        if self.kind == protocol.REC_STEP:
            unit.step_failed(self.t, self.status, self.before)
        block = self.host.blocks[self.block][1]
        if self.code == MISMATCH:
            raise self.host.mismatch(block, block.values, self.taken)
        unit.raise_error("fmi2SetReal" if self.kind == protocol.REC_SET else "fmi2GetReal", self.status, self.before)
        raise AssertionError("unreachable: raise_error raises")


class FrameLoop:
    """The C loop of ``host``'s worker (FMI 2.0 units, :func:`runs`: one with parts of exchanges of workers per unit,
    or several sharing the worker with its exchanges, :meth:`Host.op_plan`), library ``path`` (:func:`library`);
    ``spin``: the seconds a shared worker polls its pipe before a blocking read."""

    def __init__(self, host: Host, path: str, cmd: int, reply: int, spin: float = 0.0) -> None:
        lib = ctypes.CDLL(path, use_errno=True)  # releases the GIL: the address-space watch, the FMU logger run
        self.serve_c = lib.fl_serve
        self.serve_c.restype = ctypes.c_int64
        self.serve_c.argtypes = [ctypes.POINTER(_Ctx)]
        self.host = host
        self.busy = ctypes.c_int64(0)
        self.buffer = ctypes.create_string_buffer(BUFFER)
        shm = host.shm
        self.ctx = _Ctx(cmd=cmd, reply=reply, cap=BUFFER, spin=spin, buf=ctypes.addressof(self.buffer),
                        busy=ctypes.addressof(self.busy), running=_address(shm, protocol.RECORD_OFFSET),
                        started=_address(shm, protocol.STARTED_OFFSET), at=_address(shm, protocol.UNIT_OFFSET))
        self._tables = (0, 0, 0, 0)
        self._keep: list = []
        self.units = (_Unit * 1)()
        self.misses = self.skip = 0  # calls in a row that ran no frame; frames left to the Python loop (BACKOFF)

    def wanted(self) -> bool:
        """True when the loop may take the next frame: every unit of the worker instantiated (not freed), and not
        within a back-off (:data:`BACKOFF`; the Python loop reads the frame)."""
        if self.skip:
            self.skip -= 1
            return False
        return all(unit is not None and unit.alive for unit in self.host.units)

    def _refresh(self) -> None:
        """The unit, block, part and plan tables (rebuilt when the host has new ones)."""
        host = self.host
        if self._tables == (len(host.units), len(host.blocks), len(host.parts), len(host.plans)):
            return
        keep = []
        units = (_Unit * max(len(host.units), 1))()
        for c, unit in zip(units, host.units):
            c.component, c.do_step, c.errors = unit.c_instance, unit.c_function("fmi2DoStep"), unit.c_errors
        blocks = (_Block * max(len(host.blocks), 1))()
        for c, (unit, block, view, _pre, index) in zip(blocks, host.blocks):
            real = view is not None and getattr(block, "addressable", False) and hasattr(block, "buffer_address")
            c.n, c.unit = (len(view) if real else -1), index
            if real:
                c.get, c.set = unit.c_function("fmi2GetReal"), unit.c_function("fmi2SetReal")
                c.vr, c.buf = block.vr_address, block.buffer_address
        parts = (_Part * max(len(host.parts), 1))()
        for c, part in zip(parts, host.parts):  # (get, position, block, slots, published, per) or (set, position,
            ops = [(op[0], op[1], -1, op[2], op[3]) + ((op[4],) if op[0] else op[4:])  # block, slots, gains,
                   for op in part.ops]  # offsets, waits)
            _fill(c, host, ops, keep)
            c.words, c.values = _address(part.memory, 0), part.values.ctypes.data
            c.mine, c.bell, c.units = part.mine, part.bell_word, part.units
        plans = (_Part * max(len(host.plans), 1))()
        for c, (values, plan) in zip(plans, host.plans):  # (get, unit number, unit, block, slots[, gains, offsets])
            _fill(c, host, [(op[0], -1, op[1], op[3], op[4]) + ((0,) if op[0] else (op[5], op[6], ())) for op in plan],
                  keep)
            c.values = values.ctypes.data
        ctx = self.ctx
        ctx.units, ctx.nunits = ctypes.addressof(units), len(host.units)
        ctx.blocks, ctx.nblocks = ctypes.addressof(blocks), len(host.blocks)
        ctx.parts = ctypes.addressof(parts)
        ctx.nparts = len(host.parts) if all(p.nops >= 0 for p in parts[:len(host.parts)]) else 0
        ctx.plans, ctx.nplans = ctypes.addressof(plans), len(host.plans)
        self.units = units
        self._keep = [units, blocks, parts, plans, *keep]
        self._tables = (len(host.units), len(host.blocks), len(host.parts), len(host.plans))

    def serve(self, commands: protocol.Reader) -> Failed | None:
        """Serve frames in C until one needs Python (left in ``commands``' buffer: None) or a record failed
        (:class:`Failed`; the bytes after its frame left in the buffer). The units' step counts and times follow."""
        host, ctx = self.host, self.ctx
        self._refresh()
        ctx.parked = host.parts.index(host.parked) if host.parked is not None else -1
        ctx.len, ctx.frames, ctx.answered = 0, 0, 0
        host.busy = False
        code = self.serve_c(ctypes.byref(ctx))
        self.misses = 0 if ctx.frames else min(self.misses + 1, BACKOFF)
        self.skip = (1 << self.misses) - 1
        if ctx.frames:
            for unit, c in zip(host.units, self.units):
                unit.fmi_calls["doStep"] += c.steps
                if c.time == c.time:  # a step ended (not NaN)
                    unit.time = c.time
        if ctx.parked >= 0:
            host.parked = host.parts[ctx.parked]
        data = ctypes.string_at(self.buffer, ctx.len)
        if code == HANDBACK:
            commands.buffer = data
            return None
        if code == IO_ERROR:
            raise OSError(ctypes.get_errno() or 0, "frame loop: the worker's pipes failed")
        end = protocol.HEADER.size + protocol.HEADER.unpack_from(data)[1]
        commands.buffer = data[end:]
        return Failed(host, ctx, code, data)


def _fill(c, host: Host, ops: list[tuple], keep: list) -> None:
    """Part or plan ``c``'s op table from ``ops``: ``(True, position, at, block, slots, published)`` and ``(False,
    position, at, block, slots, gains, offsets, waits)`` (``at``: the unit word's value while it runs, -1: left);
    ``c.nops`` -1 when a set's gains or offsets are not float64 arrays (numpy's arithmetic, in Python)."""
    table = (_Op * max(len(ops), 1))()
    keep.append(table)
    c.ops, c.nops = ctypes.addressof(table), len(ops)
    for o, op in zip(table, ops):
        slots = np.ascontiguousarray(op[4], dtype=np.int64)
        keep.append(slots)
        o.get, o.position, o.at, o.block = op[0], op[1], op[2], _handle(host, op[3])
        o.n, o.slots = len(slots), _ptr(slots)
        if op[0]:
            o.publish = bool(op[5])
            continue
        gains, offsets = _doubles(op[5], len(slots)), _doubles(op[6], len(slots))
        if gains is None or offsets is None:
            c.nops = -1
            return
        waits = np.array([w[i] for w in op[7] for i in (0, 2, 3)] or [0], dtype=np.int64)
        keep += [gains, offsets, waits]
        o.gains, o.offsets, o.waits, o.nwaits = _ptr(gains), _ptr(offsets), _ptr(waits), len(op[7])


def _address(buffer, offset: int) -> int:
    return ctypes.addressof(ctypes.c_char.from_buffer(buffer, offset))


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data


def _handle(host: Host, block: object) -> int:
    return next(h for h, b in enumerate(host.blocks) if b[1] is block)


def _doubles(a: object, n: int) -> np.ndarray | None:
    """``a`` as it is when it is a float64 array of ``n`` values (numpy's product and sum on it are C's), else
    None."""
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (n,):
        return np.ascontiguousarray(a)
    return None
