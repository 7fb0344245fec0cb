"""Ranges of parameter values on the command line: one spelling per meaning, in every command (``cosim sweep
--grid``, ``cosim bifurcation --vary``).

* ``START:STOP:N``: N values evenly spaced from START to STOP, both included (``numpy.linspace``);
* ``START:STOP/STEP``: START, START + STEP, ... up to STOP (STOP included when it is a whole number of steps
  away, within 1e-9 of a step).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import UserError

FORMS = "START:STOP:N (N values) or START:STOP/STEP"


def _float(text: str, what: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UserError(f"{where}: {what} must be a number, got {text.strip()!r}") from None
    if not math.isfinite(value):
        raise UserError(f"{where}: {what} must be finite, got {text.strip()!r}")
    return value


def is_span(text: str) -> bool:
    """True when ``text`` is written as a range (it holds a ``:``)."""
    return ":" in text


def by_step(start: float, stop: float, step: float, where: str) -> list[float]:
    """START, START + STEP, ... <= STOP (>= for a negative step)."""
    if step == 0 or (stop - start) / step < 0:
        raise UserError(f"{where}: STEP must be non-zero and lead from START to STOP")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    return [float(v) for v in start + step * np.arange(count)]


def span(text: str, where: str) -> list[float]:
    """The values of ``START:STOP:N`` or ``START:STOP/STEP``; one line naming ``where`` (e.g. ``--grid x=...``)
    for anything else."""
    head, slash, step = text.partition("/")
    parts = head.split(":")
    if len(parts) != (2 if slash else 3):
        raise UserError(f"{where}: expected {FORMS}")
    start, stop = (_float(p, w, where) for p, w in zip(parts, ("START", "STOP")))
    if slash:
        return by_step(start, stop, _float(step, "STEP", where), where)
    try:
        n = int(parts[2])
    except ValueError:
        raise UserError(f"{where}: N in START:STOP:N is a count of values and must be a whole number, got "
                        f"{parts[2].strip()!r} (a step is written START:STOP/STEP)") from None
    if n < 1:
        raise UserError(f"{where}: empty range (N = {n})")
    return [float(v) for v in np.linspace(start, stop, n)]
