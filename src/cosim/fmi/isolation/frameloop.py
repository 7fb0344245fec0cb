"""The frame loop of an FMI 2.0 unit's worker in C (``_frameloop.c``, boundary ``_frameloop.h``; docs/isolation.md).

A worker per unit whose unit is an FMI 2.0 Co-Simulation library (native, or a pythonfmu build: its calls take the
GIL inside the FMU, released by ctypes around the loop, as in process; the worker's own Python is what goes) serves
the frames of the exchanges made by workers per unit (:class:`~cosim.fmi.isolation.exchange.UnitsExchange`)
without its worker's Python: ``fl_serve`` sleeps on the bell, reads the pipe, runs the frame's records (join,
queued sets, read-back checks, the deferred step, the part) through the FMU's function pointers, writes the reply
and counts the part done, the same calls in the same order with the same doubles as the Python loop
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
_Block, _Op, _Part, _Ctx = (ABI.structs[f"fl_{n}"] for n in ("block", "op", "part", "ctx"))
HANDBACK, FAILED, MISMATCH, IO_ERROR = (ABI.constants[f"FL_{n}"] for n in ("HANDBACK", "FAILED", "MISMATCH",
                                                                           "IO_ERROR"))
CFLAGS = ["-O2", "-shared", "-fPIC", "-ffp-contract=off", "-fno-fast-math"]
BUFFER = 1 << 16
"""Bytes of the loop's pipe buffer (a larger frame is handed back to the Python loop)."""

_PROTOCOL = {"OP_BATCH": protocol.OP_BATCH, "REC_SET": protocol.REC_SET, "REC_GET": protocol.REC_GET,
             "REC_STEP": protocol.REC_STEP, "REC_CHECK": protocol.REC_CHECK, "REC_JOIN": protocol.REC_JOIN,
             "REC_PART": protocol.REC_PART, "REC_WAIT": protocol.REC_WAIT, "COUNTER_WORD": protocol.COUNTER_WORD,
             "ABORT_WORD": protocol.ABORT_WORD, "DUMMY_WORD": protocol.DUMMY_WORD}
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
        self.position, self.part, self.k = ctx.position, host.parts[ctx.part], ctx.k
        self.taken = frame[ctx.taken:ctx.taken + 8 * len(host.blocks[ctx.block][2])] if code == MISMATCH else b""

    def enter(self) -> None:
        """The host's bookkeeping at the failed record (what the Python loop had set when it raised)."""
        host = self.host
        host.record = host.running[0] = self.kind
        host.index = host.at[0] = len(host.units) - 1
        host.unit = host.units[-1]
        host.position = self.position
        host.joined = (self.part, self.k)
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
    """The C loop of ``host``'s worker (one native unit, :func:`runs`), library ``path`` (:func:`library`)."""

    def __init__(self, host: Host, path: str, cmd: int, reply: int) -> None:
        lib = ctypes.CDLL(path, use_errno=True)  # releases the GIL: the address-space watch, the FMU logger run
        self.serve_c = lib.fl_serve
        self.serve_c.restype = ctypes.c_int64
        self.serve_c.argtypes = [ctypes.POINTER(_Ctx)]
        self.host = host
        unit = host.units[0]
        self.busy = ctypes.c_int64(0)
        self.buffer = ctypes.create_string_buffer(BUFFER)
        shm = host.shm
        ctx = self.ctx = _Ctx(cmd=cmd, reply=reply, component=unit.c_instance, do_step=unit.c_function("fmi2DoStep"),
                              errors=unit.c_errors, index=0, cap=BUFFER,
                              buf=ctypes.addressof(self.buffer), busy=ctypes.addressof(self.busy),
                              running=_address(shm, protocol.RECORD_OFFSET),
                              started=_address(shm, protocol.STARTED_OFFSET),
                              at=_address(shm, protocol.UNIT_OFFSET))
        self._tables = (0, 0)
        self._keep: list = []
        del ctx

    def _refresh(self) -> None:
        """The block and part tables (rebuilt when the host has new ones)."""
        host = self.host
        if self._tables == (len(host.blocks), len(host.parts)):
            return
        keep = []
        blocks = (_Block * max(len(host.blocks), 1))()
        get, set_ = host.units[0].c_function("fmi2GetReal"), host.units[0].c_function("fmi2SetReal")
        for c, (_unit, block, view, _pre, _index) in zip(blocks, host.blocks):
            real = view is not None and getattr(block, "addressable", False) and hasattr(block, "buffer_address")
            c.n = len(view) if real else -1
            if real:
                c.get, c.set, c.vr, c.buf = get, set_, block.vr_address, block.buffer_address
        parts = (_Part * max(len(host.parts), 1))()
        for c, part in zip(parts, host.parts):
            ops = (_Op * max(len(part.ops), 1))()
            for o, op in zip(ops, part.ops):
                slots = np.ascontiguousarray(op[3], dtype=np.int64)
                keep.append(slots)
                o.get, o.position, o.block, o.n, o.slots = op[0], op[1], _handle(host, op[2]), len(slots), _ptr(slots)
                if op[0]:
                    o.publish = bool(op[4])
                    continue
                gains, offsets = _doubles(op[4], len(slots)), _doubles(op[5], len(slots))
                if gains is None or offsets is None:  # not float64 arrays: numpy's arithmetic, in Python
                    c.nops = -1
                    break
                waits = np.array([w[i] for w in op[6] for i in (0, 2, 3)] or [0], dtype=np.int64)
                keep += [gains, offsets, waits]
                o.gains, o.offsets, o.waits, o.nwaits = _ptr(gains), _ptr(offsets), _ptr(waits), len(op[6])
            else:
                c.nops = len(part.ops)
            c.words, c.values = _address(part.memory, 0), part.values.ctypes.data
            c.ops, c.mine, c.bell, c.units = ctypes.addressof(ops), part.mine, part.bell_word, part.units
            keep.append(ops)
        ctx = self.ctx
        ctx.blocks, ctx.nblocks = ctypes.addressof(blocks), len(host.blocks)
        ctx.parts = ctypes.addressof(parts)
        ctx.nparts = len(host.parts) if all(p.nops >= 0 for p in parts[:len(host.parts)]) else 0
        self._keep = [blocks, parts, *keep]
        self._tables = (len(host.blocks), len(host.parts))

    def serve(self, commands: protocol.Reader) -> Failed | None:
        """Serve frames in C until one needs Python (left in ``commands``' buffer: None) or a record failed
        (:class:`Failed`; the bytes after its frame left in the buffer). The unit's step count and time follow."""
        host, ctx = self.host, self.ctx
        self._refresh()
        ctx.parked, ctx.len, ctx.frames, ctx.steps, ctx.time = host.parts.index(host.parked), 0, 0, 0, np.nan
        host.busy = False
        code = self.serve_c(ctypes.byref(ctx))
        unit = host.units[0]
        unit.fmi_calls["doStep"] += ctx.steps
        if ctx.time == ctx.time:  # a step ended (not NaN)
            unit.time = ctx.time
        host.parked = host.parts[ctx.parked]
        data = self.buffer.raw[:ctx.len]
        if code == HANDBACK:
            commands.buffer = data
            return None
        if code == IO_ERROR:
            raise OSError(ctypes.get_errno() or 0, "frame loop: the worker's pipes failed")
        end = protocol.HEADER.size + protocol.HEADER.unpack_from(data)[1]
        commands.buffer = data[end:]
        return Failed(host, ctx, code, data)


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
