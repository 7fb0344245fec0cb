"""Futex waits and wake-ups on 32-bit words of a shared memory mapping (Linux ``futex(2)`` through ctypes).

The workers of isolated units that each run one unit (a worker per unit) make a wiring's exchange among
themselves (:mod:`cosim.fmi.isolation.exchange`): a worker whose set needs another unit's outputs waits on that
unit's progress word, the producer wakes it after writing them, and the master sleeps on one completion word
that the last worker to finish wakes (``FUTEX_WAKE_OP``: an atomic add and a conditional wake in one call, so the
master wakes once per exchange). The words are shared between processes (no ``FUTEX_PRIVATE_FLAG``).

The lock-free reads around them (a consumer that sees a progress word already advanced reads the values without
a system call) rely on x86-64's total store order (stores seen in program order, loads not reordered with
loads): :data:`AVAILABLE` is False on other machines, whose exchanges the master makes as before.
"""

from __future__ import annotations

import ctypes
import platform

_SYS_FUTEX = {"x86_64": 202, "AMD64": 202}.get(platform.machine())
FUTEX_WAIT, FUTEX_WAKE, FUTEX_WAKE_OP = 0, 1, 5
_OP_ADD, _CMP_EQ, _OPARG_SHIFT = 1, 0, 8
ALL = 0x7FFFFFFF
"""Wake every waiter."""


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


def _syscall():
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.syscall
    except (OSError, AttributeError):
        return None
    fn.restype = ctypes.c_long
    fn.argtypes = (ctypes.c_long, ctypes.c_void_p, ctypes.c_int, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p,
                   ctypes.c_uint)
    return fn


_call = _syscall() if _SYS_FUTEX is not None else None
AVAILABLE = _call is not None
"""Futexes usable here (Linux on x86-64)."""


def address(buffer, offset: int) -> int:
    """The address of the 32-bit word at ``offset`` of ``buffer`` (a writable mmap), 4-byte aligned."""
    if offset % 4:
        raise ValueError(f"futex word at offset {offset} is not 4-byte aligned")
    return ctypes.addressof(ctypes.c_uint32.from_buffer(buffer, offset))


def timeout(seconds: float) -> _Timespec:
    """A relative timeout for :func:`wait` (made once, reused)."""
    return _Timespec(int(seconds), int((seconds - int(seconds)) * 1e9))


def wait(addr: int, expected: int, limit: _Timespec) -> None:
    """Sleep while the word at ``addr`` holds ``expected``, until a wake-up or ``limit`` (returns at once when
    it holds another value; the caller reads the word again in every case)."""
    _call(_SYS_FUTEX, addr, FUTEX_WAIT, expected & 0xFFFFFFFF, ctypes.addressof(limit), None, 0)


def wake(addr: int, n: int = ALL) -> None:
    """Wake up to ``n`` processes sleeping on the word at ``addr``."""
    _call(_SYS_FUTEX, addr, FUTEX_WAKE, n, None, None, 0)


def add_and_wake(dummy: int, addr: int, last: int) -> None:
    """Atomically add 1 to the word at ``addr`` and, when it held ``last`` before (this was the last of its
    adders), wake its sleepers (``FUTEX_WAKE_OP``; ``dummy`` is a word nobody sleeps on)."""
    op = (_OP_ADD << 28) | (_CMP_EQ << 24) | (1 << 12) | (last & 0xFFF)
    _call(_SYS_FUTEX, dummy, FUTEX_WAKE_OP, 0, ALL, addr, op)


def bump(addr: int, shift: int = 0) -> None:
    """Atomically add 2^``shift`` to the word at ``addr`` and wake its sleepers (``FUTEX_WAKE_OP`` on the word
    itself: a sleeper that read the old value never misses it, whoever else bumps the word at the same time)."""
    op = ((_OP_ADD | _OPARG_SHIFT) << 28) | (_CMP_EQ << 24) | (shift << 12)
    _call(_SYS_FUTEX, addr, FUTEX_WAKE_OP, ALL, 0, addr, op)
