"""The signal-coupling component every fixed-step method uses (Jacobi, Gauss-Seidel, the hinge methods).

It owns the signal side of a macro step over a :class:`~cosim.run.algorithms.context.Context`:

* rate-input extrapolation of order 0-3 (:class:`~cosim.run.coupling.extrapolation.RateExtrapolator`) and
  the *start-up corrector* (:meth:`start_up`): at the first step the history holds one sample, so an
  extrapolation of order p is impossible for the first p steps. The method runs those p steps ahead
  (predictor, extrapolation of the growing history), rolls every unit back to t0, runs them again with
  the rate inputs *interpolated* through the predicted samples at t1..tp (a polynomial of order p over the
  whole window), rolls back again, and then takes the real steps with the second run's samples as the
  future nodes of the fit. Each run gains about one order in the predicted samples; two runs make the
  window's local error small enough for the global order p + 1 (a one-step corrector with a linear
  interpolation over the first step leaves an O(H^3) velocity error there, i.e. global order 3).
  Without rollback, or if a unit fails inside the window, the window is skipped and :meth:`passes`
  falls back to one corrector pass per start-up step;
* the exchange at a communication point with its delay lines (the plan's ``delays``), followed by the
  history record;
* multirate sub-steps (a component with ``substeps`` N takes N sub-steps with its rate inputs, and any
  extra linear inputs such as hinge forces, evaluated along the step);
* the power-monitor hook (:meth:`Hooks.inputs_applied`) every time inputs are applied.

A method composes these calls; the compiled loop (:mod:`cosim.run.fastloop`) performs the same calls in the
same order. Call order of one Jacobi step: ``passes`` -> (``save`` -> [``apply`` -> ``step`` ->
``exchange``] -> ``restore``) per pass -> ``apply`` -> ``step`` -> ``exchange``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from ...errors import CosimError, TerminateRequested
from ..state import State
from .extrapolation import RateExtrapolator, moment_matched, shift

if TYPE_CHECKING:
    from ...fmi.unit import Unit
    from ..algorithms.context import Context


class LinearInputs(Protocol):
    """Inputs other than rate inputs that are linear in time within the step (hinge forces): set them
    for the sub-step starting at offset ``s`` of ``unit``."""

    def set_at(self, unit: str, s: float) -> None: ...


class StartUpState(Protocol):
    """A method's own state, saved before and restored after the start-up window."""

    def save_start_up(self) -> object: ...

    def restore_start_up(self, memo: object, last: bool = False) -> None:
        """Put ``memo`` back (``last``: its last use, its values may be taken as they are)."""


class SignalCoupling:
    """Signal side of a macro step: extrapolation with start-up corrector, delays, sub-steps, hooks."""

    def __init__(self, ctx: Context, order: int) -> None:
        self.ctx = ctx
        self.plan = ctx.plan
        self.extrapolation = RateExtrapolator(ctx.plan, order, ctx.kept)
        self.extrapolation.record(ctx.clock.time)
        self.order = order
        self._entry_of = {e.unit.name: k for k, e in enumerate(self.extrapolation.entries)}
        self._failed: tuple[int, int, int, float | None] | None = None
        self._window_tried = False

    window_runs = 2  # runs of the start-up window (predictor, then interpolating corrector)

    # ---------------------------------------------------------------- history
    def start_up(self, t: float, h: float, units: list[Unit], advance, snapshot: StartUpState | None = None,
                 compiled=None) -> bool:
        """The start-up window (module docstring) at the first step [t, t+h]; ``advance(t, h)`` is one
        complete step of the method (inputs, unit steps, exchange at t+h), ``snapshot`` saves and restores
        the method's own state around the window. ``compiled(t0, h, p, states=None, runs=1)``, if given, makes
        window runs in C as ``advance`` and the rollback after each would
        (:meth:`cosim.run.fastloop.FastRunner.window`): first asked for all of them, with the units' states saved at
        t0, then for the first steps of each run left; it returns (the runs it made whole, the steps of the next run
        it made), and ``advance`` makes the rest.
        Returns True if the window ran."""
        ext = self.extrapolation
        if (self._window_tried or not ext.entries or ext.order == 0 or len(ext.times) != 1
                or ext.future_times or abs(t - ext.times[0]) > 1e-9 * h):
            return False
        self._window_tried = True
        if not all(u.can_rollback for u in units):
            return False
        t0, p = ext.times[0], ext.order
        states = []
        memo = snapshot.save_start_up() if snapshot is not None else None
        try:
            states = [u.get_state() for u in units]
            # the runs made in C with their rollbacks (the memo's arrays put back there: the method's state is the
            # memo's), then the steps made of the next run
            made, first = compiled(t0, h, p, states, self.window_runs) if compiled is not None else (0, 0)
            if made == self.window_runs and snapshot is not None:
                snapshot.restore_start_up(memo, last=True)
                return True
            for r in range(made, self.window_runs):
                if r > made:  # a run of its own
                    first = compiled(t0, h, p)[1] if compiled is not None else 0
                for j in range(first, p):
                    advance(t0 + j * h, h)
                times, samples = ext.times[1:], [s[1:] for s in ext.history]
                self._back_to(t0, units, states)
                ext.set_future(times, samples)
                if snapshot is not None:
                    snapshot.restore_start_up(memo)
            return True
        except CosimError:
            # a unit failed (discard, termination, error) inside the window: start as without it
            self._back_to(t0, units, states)
            ext.set_future([], [[] for _ in ext.entries])
            if snapshot is not None:
                snapshot.restore_start_up(memo)
            for u in units:
                u.save_state()  # the rollback point at t0 (the window's steps moved it)
            return False
        finally:
            for u, st in zip(units, states):
                u.free_state(st)

    def _back_to(self, t0: float, units: list[Unit], states: list) -> None:
        for u, st in zip(units, states):
            u.set_state(st, t0)
        self.exchange(t0)  # history back to the single sample at t0
    def passes(self, iterations: int, units: list[Unit]) -> int:
        """Predictor passes before the final one: ``iterations``, at least 1 during the start-up steps;
        0 if one of ``units`` cannot roll back."""
        passes = max(iterations, 1) if self.extrapolation.short else iterations
        return passes if passes and all(u.can_rollback for u in units) else 0

    def entries_of(self, unit: str) -> list[int]:
        k = self._entry_of.get(unit)
        return [] if k is None else [k]

    # ---------------------------------------------------------------- one step
    def apply(self, t: float, h: float, unit: str | None = None) -> None:
        """Set the rate inputs for [t, t+h] (all, or those of ``unit``), then tell the hooks."""
        self.extrapolation.apply(t, h, None if unit is None else self.entries_of(unit))
        self.ctx.hooks.inputs_applied(t, h, unit)

    def step(self, units: list[Unit], t: float, h: float, linear: LinearInputs | None = None
             ) -> TerminateRequested | None:
        """``do_step`` every unit over [t, t+h], sub-stepping components with ``substeps`` > 1. A
        termination request does not stop the others: it is returned after all units stepped, so the
        exchange at t+h can still be made."""
        term = None
        failed, self._failed = self._failed, None
        if failed is not None and failed[3] is None:
            failed = (*failed[:3], t)
        substeps = self.ctx.substeps
        for j, unit in enumerate(units):
            try:
                if failed is not None:  # the compiled loop made this step's calls up to unit failed[0]
                    if j < failed[0]:
                        continue
                    if j == failed[0]:
                        unit.fmi_calls["doStep"] += 1
                        unit.step_failed(failed[3], failed[1], failed[2])
                n = substeps.get(unit.name, 1) if substeps else 1
                if n > 1:
                    self.substep(unit, t, h, n, linear)
                else:
                    unit.do_step(t, h)
            except TerminateRequested as exc:
                term = term or exc
        return term

    def substep(self, unit: Unit, t: float, h: float, n: int, linear: LinearInputs | None = None) -> None:
        """Step ``unit`` over [t, t+h] in ``n`` equal sub-steps; its rate inputs follow the step's
        polynomial (re-expanded about each sub-step start, moment matched over the sub-step, see
        :mod:`cosim.run.algorithms.multirate`) and ``linear`` inputs are set for each sub-step."""
        ext = self.extrapolation
        entry = self._entry_of.get(unit.name)
        d = h / n
        coeffs = ext.polynomial(entry, t, h) if entry is not None else None
        for j in range(n):
            s = j * d
            if coeffs is not None:
                ext.entries[entry].block.set(np.concatenate(moment_matched(shift(coeffs, s), d)))
            if linear is not None and j:
                linear.set_at(unit.name, s)
            unit.do_step(t + s, d if j < n - 1 else h - s)

    def exchange(self, t: float, record: bool = True, hold: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """The exchange at ``t`` (delay lines fed), then the history sample at ``t`` unless ``record`` is
        False (a restart of a step after a rollback keeps the predicted sample at t+H)."""
        self.ctx.exchange(t, hold=hold)
        if record:
            self.extrapolation.record(t)

    def rollback(self, t: float) -> None:
        """Every unit was restored to ``t``: exchange and forget newer samples."""
        self.exchange(t)

    # ---------------------------------------------------------------- state (cosim.run.state)
    def get_state(self) -> State:
        """The extrapolation history, whether the start-up window was tried, a pending compiled-loop failure."""
        return {"extrapolation": self.extrapolation.get_state(), "window_tried": self._window_tried,
                "failed": None if self._failed is None else list(self._failed)}

    def set_state(self, state: State) -> None:
        self.extrapolation.set_state(state["extrapolation"])
        self._window_tried = bool(state["window_tried"])
        failed = state["failed"]
        self._failed = None if failed is None else (int(failed[0]), int(failed[1]), int(failed[2]), failed[3])

    # ---------------------------------------------------------------- compiled loop interface
    @property
    def resuming(self) -> bool:
        """True while the next :meth:`step` finishes a step the compiled loop began (:meth:`resume_failed`)."""
        return self._failed is not None

    def resume_failed(self, unit_index: int, status: int, errors_before: int, at: float | None = None) -> None:
        """The compiled loop began the next step: the units before ``unit_index`` stepped, that unit's
        fmi2DoStep from time ``at`` (the step start unless a later sub-step failed) failed with ``status``.
        The next :meth:`step` raises its error as a Python step would and steps the remaining units."""
        self._failed = (int(unit_index), int(status), int(errors_before), at)

    def load_history(self, times: list[float], samples: list[list[np.ndarray]], future_times: list[float] = (),
                     future: list[list[np.ndarray]] | None = None) -> None:
        """Replace the extrapolation history and the start-up window's predicted samples still ahead (the compiled
        loop hands back its own)."""
        ext = self.extrapolation
        ext.times = list(times)
        ext.history = [list(s) for s in samples]
        ext.future_times = list(future_times)
        ext.future = [list(f) for f in future] if future is not None else [[] for _ in ext.entries]
