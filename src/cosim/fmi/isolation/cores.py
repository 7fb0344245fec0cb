"""The cores an isolated run's master thread and worker processes run on (``RunConfig.isolate_cores``).

A macro step of isolated units is a chain of wake-ups: the master wakes the workers, they wake each other for
outputs, the last one wakes the master (docs/isolation.md). A wake-up sent to a core that went idle waits for
that core to come out of its halt, which on a virtual machine costs tens of microseconds (the host has to run the
virtual CPU again), often more than the unit's step. On one core every wake-up is a switch on a core that is
running: no halt, no inter-processor interrupt. The steps of the units are then made one after another, as in
process; what is lost is their overlap on several cores, which pays only where each process has a core of its
own (and the units do not share one worker, whose steps are one after another anyway).

Measured here (2 cores, the quarter car's 5 native units, 1e-4 s steps; docs/isolation.md "Cores"): idle, a
worker per unit 45 us per FMU-step on one core against 112 on both (the in-process Python loop 17); loaded by other
work, 31-39 against 42-65, and the shared worker 45-48 against 122-124 (on both cores it polls its pipe, which takes
the core a loaded machine needs).

The master's thread is pinned when the execution starts its first worker (the workers inherit its affinity) and
given back its cores when the execution closes (:class:`Pin`); threads it starts meanwhile inherit the one core.
"""

from __future__ import annotations

import os
import threading

AVAILABLE = hasattr(os, "sched_setaffinity") and hasattr(os, "sched_getaffinity")
"""Thread affinity can be set here (Linux)."""


def usable() -> int:
    """The number of CPUs the calling thread may run on (its affinity; the machine's count where there is none)."""
    return len(os.sched_getaffinity(0)) if AVAILABLE else (os.cpu_count() or 1)


def one_core(choice: str, workers: int, shared: bool, cores: int | None = None) -> bool:
    """Whether ``workers`` worker processes (``shared``: one serving every isolated unit) and the master go on one
    core, for ``isolate_cores`` = ``choice`` where the master may use ``cores`` cores (default: the calling
    thread's). ``auto``: yes when the workers share one (its steps and the master's work alternate: nothing to
    overlap) or when the workers and the master outnumber the cores."""
    if not AVAILABLE or choice == "all":
        return False
    if choice == "one":
        return True
    return shared or workers + 1 > (usable() if cores is None else cores)


def current_cpu() -> int | None:
    """The CPU the calling thread last ran on (``/proc/thread-self/stat``, field 39), None where unreadable."""
    try:
        with open("/proc/thread-self/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[36])
    except (OSError, ValueError, IndexError):
        return None


class Pin:
    """The calling thread held on one core while an execution's isolated units run (:meth:`hold`), then given
    back the cores it had (:meth:`release`, from any thread: the thread is named by its id)."""

    def __init__(self) -> None:
        self.thread: int | None = None
        self.saved: set[int] | None = None

    def hold(self) -> None:
        """Pin the calling thread to the CPU it runs on (among those it may use): the workers it starts after this
        inherit that core. Once per execution; a failing call leaves the thread as it was."""
        if self.thread is not None or not AVAILABLE:
            return
        saved = os.sched_getaffinity(0)
        cpu = current_cpu()
        cpu = cpu if cpu in saved else min(saved)
        try:
            os.sched_setaffinity(0, {cpu})
        except OSError:
            return
        self.thread, self.saved = threading.get_native_id(), saved

    def release(self) -> None:
        """Give the pinned thread back its cores (nothing when none was pinned, or the thread has ended)."""
        if self.thread is None:
            return
        thread, saved = self.thread, self.saved
        self.thread = self.saved = None
        try:
            os.sched_setaffinity(thread if thread != threading.get_native_id() else 0, saved)
        except OSError:  # the thread has ended
            pass
