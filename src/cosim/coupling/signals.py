"""The signal-coupling component every fixed-step method uses (Jacobi, Gauss-Seidel, the hinge methods).

It owns the signal side of a macro step over a :class:`~cosim.algorithms.context.Context`:

* rate-input extrapolation of order 0-3 (:class:`~cosim.coupling.extrapolation.RateExtrapolator`) and
  the *start-up corrector*: while the history is shorter than ``order + 1`` samples, :meth:`passes`
  asks for one predictor pass whose values at t+H become the newest sample, so the corrector pass
  interpolates (without it the low-order first steps limit the global order to 2);
* the exchange at a communication point with its delay lines (the plan's ``delays``), followed by the
  history record;
* multirate sub-steps (a component with ``substeps`` N takes N sub-steps with its rate inputs, and any
  extra linear inputs such as hinge forces, evaluated along the step);
* the power-monitor hook (:meth:`Hooks.inputs_applied`) every time inputs are applied.

A method composes these calls; the compiled loop (:mod:`cosim.fastloop`) performs the same calls in the
same order. Call order of one Jacobi step: ``passes`` -> (``save`` -> [``apply`` -> ``step`` ->
``exchange``] -> ``restore``) per pass -> ``apply`` -> ``step`` -> ``exchange``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..errors import TerminateRequested
from .extrapolation import RateExtrapolator, moment_matched, shift

if TYPE_CHECKING:
    from ..algorithms.context import Context
    from ..unit import Unit


class LinearInputs(Protocol):
    """Inputs other than rate inputs that are linear in time within the step (hinge forces): set them
    for the sub-step starting at offset ``s`` of ``unit``."""

    def set_at(self, unit: str, s: float) -> None: ...


class SignalCoupling:
    """Signal side of a macro step: extrapolation with start-up corrector, delays, sub-steps, hooks."""

    def __init__(self, ctx: Context, order: int) -> None:
        self.ctx = ctx
        self.plan = ctx.plan
        self.extrapolation = RateExtrapolator(ctx.plan, order)
        self.extrapolation.record(ctx.clock.time)
        self.order = order
        self._entry_of = {e.unit.name: k for k, e in enumerate(self.extrapolation.entries)}
        self._failed: tuple[int, int, int] | None = None

    # ---------------------------------------------------------------- history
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
        substeps = self.ctx.substeps
        for j, unit in enumerate(units):
            try:
                if failed is not None:  # the compiled loop made this step's calls up to unit failed[0]
                    if j < failed[0]:
                        continue
                    if j == failed[0]:
                        unit.fmi_calls["doStep"] += 1
                        unit._step_failed(t, failed[1], failed[2])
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
        :mod:`cosim.algorithms.multirate`) and ``linear`` inputs are set for each sub-step."""
        ext = self.extrapolation
        entry = self._entry_of.get(unit.name)
        d = h / n
        coeffs = ext.polynomial(entry, t) if entry is not None else None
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

    # ---------------------------------------------------------------- compiled loop interface
    def resume_failed(self, unit_index: int, status: int, errors_before: int) -> None:
        """The compiled loop began the next step: the units before ``unit_index`` stepped, that unit's
        fmi2DoStep failed with ``status``. The next :meth:`step` raises its error as a Python step would
        and steps the remaining units."""
        self._failed = (int(unit_index), int(status), int(errors_before))

    def load_history(self, times: list[float], samples: list[list[np.ndarray]]) -> None:
        """Replace the extrapolation history (the compiled loop hands back its own)."""
        ext = self.extrapolation
        ext.times = list(times)
        ext.history = [list(s) for s in samples]
