"""The stepping of an execution: the fixed-step grid (compiled loop where the run qualifies), the variable-step
loop, the discard retry (all units rolled back, the step halved down to ``min_step``) and termination (a unit
asking to stop ends the result at the time it reached).

:class:`Stepping` is a part of :class:`cosim.run.execution.Execution` (it reads the execution's clock, units,
algorithm, checkpointer and pacer); :meth:`Execution.run` calls :meth:`Stepping._run_fixed` or
:meth:`Stepping._run_variable`. The compiled loop (:mod:`cosim.run.fastloop`) reads :attr:`Stepping.saves_for_retry`
and calls the recording's ``observe`` and ``deliver``.
"""

from __future__ import annotations

import math

from ..errors import SimulationError, StepDiscarded, TerminateRequested
from ..fmi.unit import Unit
from .interrupt import check as check_interrupt
from .interrupt import requested
from .state import State


class Stepping:
    """Advancing an initialized execution from its start to its stop time (times in s)."""

    @property
    def saves_for_retry(self) -> bool:
        """The discard retry saves every unit's state every step (the compiled loop does not)."""
        return self._save_for_retry

    def _run_fixed(self) -> None:
        h = self.step_size
        n = int(round((self.stop_time - self.start_time) / h))
        if abs(self.start_time + n * h - self.stop_time) > 1e-9 * h:
            n = int(math.ceil((self.stop_time - self.start_time) / h))
        from .fastloop import runner

        fast = runner(self, n)  # the compiled loop, when the run qualifies (bit-identical results)
        ckpt, pacer = self.checkpoint, self.pacer
        if ckpt is not None:
            ckpt.restart_clock()
        k = self._resume_step
        if pacer is not None:
            pacer.begin("compiled" if fast is not None else "python", self.time)
        paced = k  # the steps since the last pacing point (cosim.run.realtime: one slice of wall-clock time)
        while k < n:
            self._stop_if_asked(k)
            if ckpt is not None and ckpt.due():
                ckpt.write(self, k)
            if fast is not None:
                # with checkpoints, in segments short enough to meet the interval; paced, one slice of wall-clock
                # time at a time: between them Python holds the whole state (segment boundaries change no result)
                until = k + ckpt.segment(fast.batch) if ckpt is not None else None
                if pacer is not None:
                    until = min(until if until is not None else n, paced + pacer.slice_steps)
                k0 = k
                k = fast.advance(k, until)  # steps done in C and observed; a step it could not finish goes below
                if ckpt is not None:
                    ckpt.advanced(k - k0)
                if pacer is not None:
                    pacer.compiled_steps += k - k0
                    if k > k0 and (k == until or k >= n):  # a slice done (or the run): wait for its deadline
                        pacer.pace(self.time, k - paced)
                        paced = k
                if k >= n:
                    break
                self._stop_if_asked(k)
                if until is not None and k == until:
                    continue
            t = self.start_time + k * h
            hk = min(h, self.stop_time - t)
            t_next = self.start_time + (k + 1) * h if k + 1 < n else self.stop_time
            if not self._macro_step(t, hk, t_next):
                return
            self.time = t_next
            self._observe(self.time)
            k += 1
            if pacer is not None and (k - paced >= pacer.slice_steps or k >= n):
                pacer.pace(self.time, k - paced)
                paced = k

    def _stop_if_asked(self, k: int) -> None:
        """Ctrl-C / SIGTERM received: a last checkpoint at step ``k`` (with ``--checkpoint``), then stop."""
        if requested() is not None:
            if self.checkpoint is not None:
                self.checkpoint.write(self, k)
            check_interrupt(self.time)

    def _run_variable(self) -> None:
        span = self.stop_time - self.start_time
        t = self.start_time
        h = self.algorithm.initial_step or self.step_size
        unpaced = 0  # steps since the last pacing point
        if self.pacer is not None:
            self.pacer.begin("python", t)
        while t < self.stop_time - 1e-12 * span:
            check_interrupt(t)
            h = min(h, self.stop_time - t)
            if self.stop_time - (t + h) < 1e-9 * h:  # land exactly on the stop time
                h = self.stop_time - t
            try:
                taken = self.algorithm.step(t, h)
            except TerminateRequested as exc:
                self._terminate(exc, t, h)
                return
            t = self.stop_time if abs(self.stop_time - (t + taken)) <= 1e-12 * span else t + taken
            self.time = t
            self._observe(t)
            if self.pacer is not None:
                unpaced += 1
                if self.pacer.due(t) or t >= self.stop_time:
                    self.pacer.pace(t, unpaced)
                    unpaced = 0
            h = self.algorithm.next_step

    def _save_states(self, t: float) -> None:
        for unit in self.units.values():
            unit.save_state()
        self._states_time = t

    def _restore_states(self) -> None:
        t = self._states_time
        for unit in self.units.values():
            unit.restore_state()
        self.algorithm.rollback(t)

    def _macro_step(self, t: float, h: float, t_next: float) -> bool:
        """Advance [t, t+h]; subdivides on discard. Returns False when a unit asked to terminate."""
        if self._save_for_retry:
            self._save_states(t)
        try:
            self.algorithm.step(t, h)
            return True
        except StepDiscarded as exc:
            if not self._save_for_retry:
                why = ("discard handling is 'fail'" if self.discard == "fail" else
                       "a retry takes shorter steps, but " + ", ".join(self._fixed_step_units)
                       + ' declares canHandleVariableCommunicationStepSize="false"' if self._fixed_step_units else
                       "not every unit can restore its FMU state: "
                       + ", ".join(n for n, u in self.units.items() if not u.can_rollback))
                raise SimulationError(f"{exc}; the step cannot be retried ({why})") from exc
            failed = exc
        except TerminateRequested as exc:
            self._terminate(exc, t, h)
            return False
        cur, sub = t, h / 2.0
        while t_next - cur > 1e-12 * h:
            self._restore_states()
            if sub < self.min_step * (1.0 - 1e-12):
                raise SimulationError(
                    f"unit '{failed.unit}' discarded the step at t={failed.time:.9g} s and the step cannot be made "
                    f"smaller: {sub:.3g} s is below min_step {self.min_step:.3g} s ({failed.log})") from failed
            hs = min(sub, t_next - cur)
            try:
                self.algorithm.step(cur, hs)
            except StepDiscarded as exc:
                failed = exc
                sub /= 2.0
                continue
            except TerminateRequested as exc:
                self._terminate(exc, cur, hs)
                return False
            self.retries += 1
            cur = t_next if t_next - (cur + hs) <= 1e-12 * h else cur + hs
            if t_next - cur > 1e-12 * h:
                self._save_states(cur)
        return True

    def _terminate(self, exc: TerminateRequested, t: float, h: float) -> None:
        """A unit asked to stop during [t, t+h]: end the result at the time it reached."""
        unit = self.units[exc.unit]
        reached = t + h
        last = unit.last_successful_time
        if last is not None:
            reached = min(max(last, t), t + h)
        if t + h - reached <= 1e-9 * h:  # all units completed the step together
            end = t + h
        elif self._save_for_retry and getattr(self, "_states_time", None) == t and reached > t:
            self._restore_states()  # step everybody to the time the unit reached
            try:
                self.algorithm.step(t, reached - t)
            except TerminateRequested:
                pass
            end = reached
        else:
            end = t  # the others went past; keep the last consistent point
        self.terminated = {"unit": exc.unit, "time": reached, "message": exc.log}
        self.terminated_by = str(exc)
        if end > self.time:
            self.time = end
            self._observe(end)

    def get_state(self) -> State:
        """The master's state between two macro steps as plain values (:mod:`cosim.run.state`): the time reached
        (s), the retry count, the wiring (slot values, delay lines, String texts), the coupling method's state
        and the power monitor's. The units' FMU states are not part of it (the checkpoint serializes them)."""
        return {"time": self.clock.time, "retries": self.retries, "wiring": self.wiring.get_state(),
                "algorithm": self.algorithm.get_state(),
                "monitor": None if self.monitor is None else self.monitor.get_state()}

    def set_state(self, state: State) -> None:
        """Put a state of :meth:`get_state` into this initialized execution of the same system and settings."""
        if (state["monitor"] is None) != (self.monitor is None):
            raise ValueError("power monitor: saved with power bonds " + ("off" if state["monitor"] is None else "on"))
        self.clock.time = float(state["time"])
        self.retries = int(state["retries"])
        self.wiring.set_state(state["wiring"])
        self.algorithm.set_state(state["algorithm"])
        if self.monitor is not None:
            self.monitor.set_state(state["monitor"])


def may_discard(unit: Unit) -> bool:
    """Whether ``unit`` may return fmi2Discard (not pythonfmu builds, whose doStep only knows ok/error, nor
    cosim's native units)."""
    return not unit.info.never_discards
