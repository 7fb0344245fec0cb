"""Variable-step coupling: error-controlled steps with rejection (``adaptive``) and ECCO (``ecco``).

``adaptive`` (needs FMU rollback in every unit): each step [t, t+h] is taken twice from the same saved
states, first with the rate inputs *extrapolated* (predictor), then *interpolated* through the
predicted values at t+h (corrector, the result kept). Error estimate, ``control="outputs"`` (default):

    err = max_i |y_c,i - y_p,i| / (atol + rtol * s_i),   s_i = max(|y_c,i|, largest |y_i| seen so far)

over every transferred output; ``control="energy"``: err = sum over power bonds |dW| / (atol + rtol * W),
dW the corrector's residual work of the step (see :mod:`cosim.run.coupling.power`), W the work that went
through the bonds so far. err <= 1 accepts, otherwise all units are rolled back to t and the step is
retried smaller. Next step: h * clip(0.9 err^(-1/q), 0.2, 4) with q = extrapolation order + 2 (the
local order of the predictor-corrector difference), within [min_step, max_step].

``ecco`` (Sadjina et al. 2017, "Energy conservation and power bonds in co-simulations: non-iterative
adaptive step size control and error estimation"): one Jacobi step, no rollback; the residual work of
the power bonds controls the next step with a PI controller

    h_next = h * (1/err)^(kI/q) * (err_prev/err)^(kP/q),  kI = 0.3, kP = 0.2, factor in [0.2, 2].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import StepDiscarded, UserError
from .context import Capabilities, Context
from .fixed_step import Jacobi


@dataclass
class AdaptiveOptions:
    """Relative and absolute tolerance, step bounds (s; default H * 1e-6 and span / 10) and the error
    control: "outputs" (predictor-corrector difference) or "energy" (power-bond residual work)."""

    rtol: float = 1e-6
    atol: float = 1e-9
    min_step: float | None = None
    max_step: float | None = None
    control: str = "outputs"


@dataclass
class EccoOptions:
    """Relative and absolute tolerance of the residual work; step bounds (s; default H * 1e-3, span / 10)."""

    rtol: float = 1e-4
    atol: float = 1e-9
    min_step: float | None = None
    max_step: float | None = None


class Adaptive(Jacobi):
    """Predictor-corrector steps with an error estimate and rejection by FMU state rollback."""

    name = "adaptive"
    Options = AdaptiveOptions

    def __init__(self, options: AdaptiveOptions | None = None, **fields) -> None:
        super().__init__(options, **fields)
        self.rejected = 0
        self.accepted = 0

    def configure(self) -> None:
        self.iterations = 0

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(variable_step=True, needs_power=self.control == "energy")

    def setup(self, ctx: Context) -> None:
        super().setup(ctx)
        if self.control not in ("outputs", "energy"):
            raise UserError(f"control must be 'outputs' or 'energy', got {self.control!r}")
        if not self.can_rollback:
            bad = [u.name for u in self.units if not u.can_rollback]
            raise UserError(f"method adaptive rejects steps by FMU state rollback, which {', '.join(bad)} "
                            "cannot do; use method ecco or a fixed-step method")
        if self.control == "energy" and not ctx.hooks.power.bonds:
            raise UserError("control 'energy' needs port connections (power bonds); the scenario has none")
        clock = ctx.clock
        span = clock.stop - clock.start
        self.min_step = float(self.min_step) if self.min_step is not None else clock.step * 1e-6
        self.max_step = float(self.max_step) if self.max_step is not None else span / 10.0
        self.initial_step = min(max(clock.step, self.min_step), self.max_step)
        self.next_step = self.initial_step
        self.q = self.extrapolation.order + 2
        # the error is measured on Real slots (String slots hold codes; discrete types jump, not drift)
        real = [i for ref, i in ctx.plan.slots.items() if ctx.plan.types.get(ref, "Real") == "Real"]
        self._real = None if len(real) == len(ctx.plan.slots) else np.array(sorted(real), dtype=int)
        self.scale = np.abs(ctx.plan.values).copy()
        self.steps: list[float] = []

    def _restore(self, t: float) -> None:
        for unit in self.units:
            unit.restore_state()
        self.signals.exchange(t, record=False)

    def error(self, t1: float, predicted: np.ndarray) -> float:
        if self.control == "energy":
            mon = self.ctx.hooks.power
            work = float(np.sum(np.abs(mon.step_work(t1))))
            return work / (self.atol + self.rtol * mon.energy_scale(t1))
        values, scale0 = self.ctx.plan.values, self.scale
        if self._real is not None:
            values, predicted, scale0 = values[self._real], predicted[self._real], scale0[self._real]
        scale = np.maximum(np.abs(values), scale0)
        return float(np.max(np.abs(values - predicted) / (self.atol + self.rtol * scale), initial=0.0))

    def step(self, t: float, h: float) -> float:
        ext = self.extrapolation
        for unit in self.units:
            unit.save_state()
        while True:
            h = max(h, min(self.min_step, self.ctx.clock.stop - t))
            try:
                self._advance(t, h)  # predictor: extrapolation
                predicted = self.ctx.plan.values.copy()
                self._restore(t)  # keeps the predicted sample at t+h: the corrector interpolates
                self._advance(t, h)
            except StepDiscarded:
                if h <= self.min_step * (1 + 1e-12):
                    raise
                self._restore(t)
                ext.record(t)
                h = max(h / 2.0, self.min_step)
                self.rejected += 1
                continue
            err = self.error(t + h, predicted)
            if err <= 1.0 or h <= self.min_step * (1 + 1e-12):
                break
            self.rejected += 1
            self._restore(t)
            ext.record(t)  # forget the rejected sample at t+h
            h = max(h * max(0.2, 0.9 * err ** (-1.0 / self.q)), self.min_step)
        self.accepted += 1
        self.steps.append(h)
        np.maximum(self.scale, np.abs(self.ctx.plan.values), out=self.scale)
        factor = 4.0 if err == 0.0 else min(4.0, max(0.2, 0.9 * err ** (-1.0 / self.q)))
        self.next_step = min(self.max_step, max(self.min_step, h * factor))
        return h

    def describe(self) -> str:
        return (f"adaptive ({self.control}, rtol {self.rtol:g}, atol {self.atol:g}), predictor-corrector "
                f"order {self.extrapolation.order}")


class ECCO(Jacobi):
    """Non-iterative energy-conservation-based step control (needs port connections)."""

    name = "ecco"
    Options = EccoOptions

    def __init__(self, options: EccoOptions | None = None, **fields) -> None:
        super().__init__(options, **fields)
        self.kI, self.kP = 0.3, 0.2

    def configure(self) -> None:
        self.iterations = 0

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(variable_step=True, needs_power=True)

    def setup(self, ctx: Context) -> None:
        super().setup(ctx)
        if not ctx.hooks.power.bonds:
            raise UserError("method ecco controls the step by the energy residual of port connections "
                            "(power bonds); the scenario has none")
        clock = ctx.clock
        span = clock.stop - clock.start
        self.min_step = float(self.min_step) if self.min_step is not None else clock.step * 1e-3
        self.max_step = float(self.max_step) if self.max_step is not None else span / 10.0
        self.initial_step = min(max(clock.step, self.min_step), self.max_step)
        self.next_step = self.initial_step
        self.q = self.extrapolation.order + 2
        self._err_prev = 1.0
        self.steps: list[float] = []

    def step(self, t: float, h: float) -> float:
        h = super().step(t, h)
        mon = self.ctx.hooks.power
        work = float(np.sum(np.abs(mon.step_work(t + h))))
        err = max(work / (self.atol + self.rtol * mon.energy_scale(t + h)), 1e-10)
        factor = (1.0 / err) ** (self.kI / self.q) * (self._err_prev / err) ** (self.kP / self.q)
        self._err_prev = err
        self.steps.append(h)
        self.next_step = min(self.max_step, max(self.min_step, h * min(2.0, max(0.2, factor))))
        return h

    def describe(self) -> str:
        return f"ecco (energy residual PI control, rtol {self.rtol:g}), extrapolation order {self.extrapolation.order}"
