"""Ctrl-C and SIGTERM end a run between macro steps, keeping the rows so far.

:func:`stop_on_signals` (used by the command line) replaces the SIGINT and SIGTERM handlers with one that
only records the signal; the execution checks :func:`requested` between macro steps (the compiled loop
between batches) and raises :class:`Interrupted`, so no exception is ever raised inside an FMU's code and
the observers finish normally (result files closed and renamed into place). A second signal of the same
kind acts as usual (the default handler is back).
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

from ..errors import SimulationError

_requested: int | None = None
NAMES = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}


class Interrupted(SimulationError):
    """The run was stopped by SIGINT (exit code 130) or SIGTERM (143); ``partial`` holds the rows so far."""

    def __init__(self, signum: int, time: float, partial: object = None) -> None:
        self.signum, self.time = signum, time
        self.exit_code = 128 + signum
        super().__init__(f"interrupted by {NAMES.get(signum, signum)} at t={time:.9g} s", partial)


def requested() -> int | None:
    """The signal number received since :func:`stop_on_signals` began, or None."""
    return _requested


def check(time: float) -> None:
    """Raise :class:`Interrupted` if a stop was requested (called between macro steps at ``time`` s)."""
    if _requested is not None:
        raise Interrupted(_requested, time)


def _handler(signum: int, frame: object) -> None:
    global _requested
    _requested = signum
    signal.signal(signum, signal.SIG_DFL if signum == signal.SIGTERM else signal.default_int_handler)


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM request a stop at the next macro step instead of raising."""
    global _requested
    _requested = None
    old = {s: signal.signal(s, _handler) for s in NAMES}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _requested = None
