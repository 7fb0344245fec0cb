"""Real-time runs: macro steps paced to the wall clock (``cosim run SCENARIO --real-time [FACTOR]``), and the
live status line (``--live VAR ...``).

Pacing (:class:`Pacer`): the step that reaches simulated time t completes no earlier than the wall-clock time
``w0 + (t - t0) / FACTOR`` (w0: the wall clock when the first macro step starts, after initialization and the
equilibrium solve; t0: the start time). FACTOR 1 is real time, 2 twice as fast, 0.5 half as fast. The deadlines
are absolute, so sleeping late never accumulates drift, and a run that fell behind catches up when it can.

The clock is checked at the end of every *slice*: ``slice_steps = max(1, floor(SLICE * FACTOR / H))`` macro steps
(H the macro step), i.e. about :data:`SLICE` of wall-clock time. A step slower than the slice is paced on its
own; shorter steps are paced in groups, so a step inside a slice runs ahead of the clock by at most one slice.
This is what lets the compiled loop (:mod:`cosim.run.fastloop`) run paced: it runs one slice per call, and segment
boundaries change no result, so a paced run is bit-identical to an unpaced one. Variable-step methods are
paced after the first step that ends a slice of simulated time ``SLICE * FACTOR``.

A slice that completes after its deadline has fallen behind: it is counted (``late_slices``, and its steps in
``late_steps``), the worst lag (completion minus deadline, s) is kept, and the run goes on without waiting.
"""

from __future__ import annotations

import math
import sys
import time as _time
from typing import TextIO

import numpy as np

from ..errors import UserError
from ..io.observers import Observer

SLICE = 0.01
"""Wall-clock time between two checks of the clock [s]."""


def check_factor(factor: float) -> float:
    """The real-time factor as a positive finite float; UserError otherwise."""
    try:
        value = float(factor)
    except (TypeError, ValueError):
        raise UserError(f"--real-time: FACTOR must be a number (1 = real time, 2 = twice as fast), "
                        f"got {factor!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise UserError(f"--real-time: FACTOR must be a positive number (1 = real time, 2 = twice as fast), "
                        f"got {factor!r}")
    return value


class Pacer:
    """Paces one execution's macro steps to the wall clock; times in seconds."""

    def __init__(self, factor: float, start_time: float, step: float, variable_step: bool = False) -> None:
        self.factor = check_factor(factor)
        self.start_time = float(start_time)
        # floor, robust to rounding (0.01 / 1e-3 is 9.999999999999998 in binary)
        self.slice_steps = max(1, math.floor(SLICE * self.factor / step + 1e-9)) if not variable_step else 0
        self._slice_sim = SLICE * self.factor  # variable step: simulated time between checks [s]
        self._next_check = self.start_time
        self.loop = "python"
        self.w0: float | None = None
        self.t_end = self.start_time
        self.w_end: float | None = None
        self.checks = self.late_slices = self.late_steps = self.compiled_steps = 0
        self.max_lag = 0.0
        self.slept = 0.0

    def begin(self, loop: str, t: float) -> None:
        """The first macro step starts now, at simulated time ``t`` (a resumed run: where it goes on); ``loop``
        ("compiled" or "python") is what runs the steps."""
        self.loop = loop
        self.start_time = self.t_end = self._next_check = float(t)
        self.w0 = self.w_end = _time.perf_counter()

    def due(self, t: float) -> bool:
        """Variable-step runs: whether the step that reached ``t`` ends a slice (then call :meth:`pace`)."""
        return t >= self._next_check

    def pace(self, t: float, steps: int) -> None:
        """``steps`` macro steps were completed, reaching ``t``: wait for the deadline of ``t``, or count a lag."""
        if self.w0 is None:
            raise RuntimeError("Pacer.pace before Pacer.begin")
        deadline = self.w0 + (t - self.start_time) / self.factor
        now = _time.perf_counter()
        self.checks += 1
        if now > deadline:
            lag = now - deadline
            self.late_slices += 1
            self.late_steps += steps
            self.max_lag = max(self.max_lag, lag)
        else:
            self.slept += deadline - now
            _time.sleep(deadline - now)
            now = _time.perf_counter()
        self.t_end, self.w_end = t, now
        self._next_check = t + self._slice_sim

    def report(self) -> dict:
        """``df.attrs["real_time"]``: requested and achieved factor, worst lag, late slices and steps."""
        wall = (self.w_end - self.w0) if self.w0 is not None and self.w_end is not None else 0.0
        span = self.t_end - self.start_time
        return {"factor": self.factor, "achieved_factor": span / wall if wall > 0 else math.nan,
                "wall_time": wall, "simulated_time": span, "max_lag": self.max_lag,
                "late_slices": self.late_slices, "late_steps": self.late_steps, "slices": self.checks,
                "slice": SLICE, "slice_steps": self.slice_steps, "loop": self.loop,
                "compiled_steps": self.compiled_steps, "slept": self.slept,
                "units": {"wall_time": "s", "simulated_time": "s", "max_lag": "s", "slice": "s", "slept": "s",
                          "factor": "1", "achieved_factor": "1"},
                "paced": "first macro step to the last; initialization and equilibrium not paced"}


def summary(report: dict) -> str:
    """One line for the CLI: requested and achieved factor, wall time, worst lag, late slices."""
    late = (f"{report['late_slices']} of {report['slices']} slices ({report['late_steps']} steps) behind the clock"
            if report["late_slices"] else "no step behind the clock")
    return (f"real time: factor {report['factor']:g} requested, {report['achieved_factor']:.4f} achieved, "
            f"{report['simulated_time']:g} s in {report['wall_time']:.3f} s wall, worst lag "
            f"{1e3 * report['max_lag']:.3f} ms, {late} (slices of {report['slice_steps']} steps, "
            f"{report['loop']} loop)")


class LiveView(Observer):
    """A status line on ``stream`` about every ``period`` s of wall time: simulated time, the real-time factor
    over the last line's interval, and the values of ``names`` (recorded columns) with their units."""

    def __init__(self, names: list[str], stream: TextIO | None = None, period: float = 1.0) -> None:
        super().__init__(1)
        self.names, self.period = list(names), float(period)
        self.stream = stream if stream is not None else sys.stderr
        self.lines = 0
        self._last: tuple[float, float] | None = None
        self._row: tuple[float, np.ndarray] | None = None

    def start(self, columns: list[str], units: dict[str, str], meta: dict) -> None:
        missing = [n for n in self.names if n not in columns]
        if missing:
            raise UserError(f"--live: {', '.join(missing)} not recorded (record it with --record COMPONENT.VARIABLE)")
        self._idx = [columns.index(n) for n in self.names]
        self._units = [units.get(n, "") for n in self.names]

    def record(self, t: float, values: np.ndarray) -> None:
        now = _time.perf_counter()
        if self._last is None:
            self._last = (now, t)
            return
        self._row = (t, values)
        if now - self._last[0] >= self.period:
            self._print(now, t, values)

    def record_block(self, rows: np.ndarray) -> None:
        if len(rows):  # the compiled loop reuses its row buffer: keep a copy
            self.record(float(rows[-1, 0]), rows[-1, 1:].copy())

    def _print(self, now: float, t: float, values: np.ndarray) -> None:
        w_prev, t_prev = self._last
        rt = (t - t_prev) / (now - w_prev) if now > w_prev else math.nan
        parts = [f"t = {t:.6g} s", f"RT {rt:.3f}"]
        for name, i, unit in zip(self.names, self._idx, self._units):
            parts.append(f"{name} = {float(values[i]):.6g}{' ' + unit if unit else ''}")
        self.stream.write("  ".join(parts) + "\n")
        self.stream.flush()
        self.lines += 1
        self._last = (now, t)

    def finish(self) -> None:
        """A last line at the end of the run (unless one was just printed)."""
        if self._row is not None and self._last is not None and self._row[0] > self._last[1]:
            self._print(_time.perf_counter(), *self._row)
