"""Exceptions of cosim. User errors (exit code 2) and simulation failures (exit code 1) are separate."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

from .fmi.fmi2 import STATUS_NAMES


def close_matches(word: str, candidates: Iterable[str]) -> list[str]:
    """Up to three candidates close to ``word`` (difflib), best first."""
    return difflib.get_close_matches(word, list(candidates), n=3)


def unprefixed(source: str, problems: list[str]) -> list[str]:
    """``problems`` without a leading ``source: `` of their own, for a message that names ``source`` once."""
    head = f"{source}: "
    return [p[len(head):] if p.startswith(head) else p for p in problems]


def article(word: str) -> str:
    """``word`` with its indefinite article: "an output", "an Integer", "a parameter", "a UInt8"."""
    return f"{'an' if word[:1] in 'aeioAEIOu' else 'a'} {word}"


def did_you_mean(close: list[str], parenthesized: bool = False) -> str:
    """The hint appended to an error message: '; did you mean a, b?' (or ' (did you mean a, b?)'), or ''."""
    if not close:
        return ""
    text = f"did you mean {', '.join(close)}?"
    return f" ({text})" if parenthesized else f"; {text}"


def notes_of(exc: BaseException) -> str:
    """The notes of ``exc`` (PEP 678: e.g. which observer failed on which row) in parentheses, or nothing."""
    notes = getattr(exc, "__notes__", None)
    return f" ({'; '.join(notes)})" if notes else ""


class CosimError(Exception):
    """Base of all cosim errors."""

    exit_code = 1


class UserError(CosimError):
    """Bad input from the user: scenario, option, parameter name or value. Exit code 2."""

    exit_code = 2


class ModelError(UserError):
    """An FMU file is missing, unreadable or not FMI 2.0 Co-Simulation."""


class SimulationError(CosimError):
    """A run failed; ``partial`` holds the rows computed so far (a DataFrame) when available."""

    def __init__(self, message: str, partial: object = None) -> None:
        super().__init__(message)
        self.partial = partial


class OutputError(CosimError):
    """A result file could not be written (disk full, file size limit, closed file); names the file and where
    the rows written before are. A run failure (exit code 1)."""


class FmuError(SimulationError):
    """An FMI call returned error or fatal (or an unrecoverable discard)."""

    def __init__(self, unit: str, time: float, call: str, status: int, log: str = "") -> None:
        self.unit, self.time, self.call, self.status, self.log = unit, time, call, status, log
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        msg = f"unit '{unit}' failed at t={time:.9g} s: {call} returned {label}"
        super().__init__(msg + (f" ({log})" if log else ""))


class StepDiscarded(FmuError):
    """fmi2DoStep returned discard: the master may retry with a smaller step."""


class TerminateRequested(CosimError):
    """A unit asked to end the simulation (fmi2Terminated); the run stops cleanly."""

    def __init__(self, unit: str, time: float, log: str = "") -> None:
        self.unit, self.time, self.log = unit, time, log
        super().__init__(f"unit '{unit}' asked to terminate at t={time:.9g} s" + (f" ({log})" if log else ""))


class WorkerFailure(FmuError):
    """An isolated unit's worker process died (a signal, an exit), gave no reply within the call deadline
    (it was killed) or exceeded its memory limit; ``cause`` says which. The master process goes on."""

    def __init__(self, unit: str, time: float, call: str, cause: str) -> None:
        self.unit, self.time, self.call, self.status, self.log, self.cause = unit, time, call, 4, "", cause
        SimulationError.__init__(self, f"unit '{unit}' failed at t={time:.9g} s: {call}: {cause}")
