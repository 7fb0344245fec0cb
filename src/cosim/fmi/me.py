"""Model Exchange FMUs (FMI 2.0 and 3.0) as co-simulation units, integrated by CVODE between communication points.

A component whose FMU has only a Model Exchange interface, or whose scenario entry says ``interface = "me"``,
is read by :meth:`cosim.fmi.unit.ModelInfo.read` with ``interface="me"`` and instantiated by ``Unit(...)`` as a
:class:`MeUnit2` (FMI 2.0) or :class:`MeUnit3` (FMI 3.0): the same interface the master uses for
Co-Simulation units (values, blocks, ``do_step``, state save/restore), so every coupling method runs them.

One communication step [t, t+h] (:meth:`MeStepper.do_step`), inputs held at the values the master set at t:

0. a unit with discrete inputs (settable in event mode only) waited in event mode since the last step: their
   event iteration runs first;
1. the event indicators are evaluated with the new inputs; a sign change against their values at the end of
   the previous step is an event at t (an input-driven state event), handled before integrating;
2. CVODE (:mod:`cosim.fmi.solver`) continues its integration when nothing changed at t; it restarts at t from the
   FMU's continuous states when a continuous input changed (a discontinuous right-hand side), after an event,
   after a state restore or on the first step; it steps, one internal step at a time, to the earliest of t+h
   and the next time event, never past it;
3. after every accepted internal step ``fmi2CompletedIntegratorStep`` is called when the FMU needs it; a
   step event (enterEventMode) is handled at that step's end;
4. a root of an event indicator (state event, CVODE root finding) is handled at the root's time; a time
   event at its time; the event iteration (``fmi2NewDiscreteStates`` / ``fmi3UpdateDiscreteStates`` until no
   new discrete states are needed) runs in event mode, then CVODE restarts from the states the FMU reports;
5. at t+h the FMU holds time t+h and the integrated states, so the master reads the outputs there; a time
   event falling on t+h (within 1e-12 relative) is handled before returning, so outputs are post-event.

The solver's tolerance: ``rtol`` (the component's ``tolerance``, else the FMU's DefaultExperiment tolerance,
else :data:`DEFAULT_RTOL`), ``atol_i = rtol * nominal_i`` (the FMU's state nominals), CVODE's local error
test. The global error is a multiple of rtol that grows with the interval and the restarts: measured in
tests/test_model_exchange.py at rtol 1e-10, 18 rtol for Dahlquist over 10 s, 330 rtol for VanDerPol over 20 s,
58 rtol (s) for BouncingBall's 11th bounce time.

State save/restore (hinge, iterative and retrying methods) is the FMU's own ``fmi2GetFMUstate`` plus this
unit's event bookkeeping (indicator values at the last communication point, next time event, event mode,
last inputs), kept per saved state. CVODE's multistep history is not saved: a restored unit restarts the
solver at the saved point, so a redone step agrees with the first run within the solver tolerance and every
further redo bit for bit. An FMU that does not declare ``canGetAndSetFMUstate`` in its ModelExchange element
cannot roll back (``can_rollback`` False; the methods that need it say so). Checkpoints (FMU state
serialization) are not written for Model Exchange units.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
from ctypes import byref, c_bool, c_double, c_int, c_size_t, c_void_p
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FmuError, ModelError, TerminateRequested
from . import fmi2
from .solver import VERSION, Cvode, CvodeError
from .unit import ModelInfo, Unit, Unit2
from .unit3 import Unit3

DEFAULT_RTOL = 1e-10  # CVODE relative tolerance when neither the component nor the FMU gives one (docs/interop.md)
MAX_EVENT_ITERATIONS = 1000  # fmi2NewDiscreteStates calls in one event
MAX_EVENTS_PER_STEP = 10_000  # events in one communication step (more: chattering, refused)
MAX_STEPS_PER_STEP = 1_000_000  # CVODE steps in one communication step
INTERFACES = ("cs", "me")
SOLVER = f"CVODE ({VERSION}): BDF, variable order 1-5, dense direct linear solver, root finding"


@dataclass(frozen=True)
class MeDetails:
    """The Model Exchange facts the unit needs: numbers of continuous states and event indicators, the state
    names (from the derivatives' ``derivative`` attribute), whether fmi2CompletedIntegratorStep is needed."""

    n_states: int
    n_indicators: int
    states: tuple[str, ...]
    needs_completed_step: bool
    tolerance: float | None  # DefaultExperiment tolerance, if declared


def choose_interface(path: Path, md, interface: str | None) -> tuple[str, object]:
    """("cs" or "me", the fmpy interface element) for FMU ``path``: ``interface`` when given (ModelError when
    the FMU lacks it), else Co-Simulation when the FMU has it, else Model Exchange."""
    have = {"cs": md.coSimulation, "me": md.modelExchange}
    names = {"cs": "Co-Simulation", "me": "Model Exchange"}
    if interface is not None:
        if interface not in INTERFACES:
            raise ModelError(f"{path}: interface {interface!r}: expected \"cs\" or \"me\"")
        if have[interface] is None:
            others = [names[k] for k, v in have.items() if v is not None]
            raise ModelError(f"{path}: FMU has no {names[interface]} interface (interface = \"{interface}\"); it has "
                             f"{' and '.join(others) or 'neither Co-Simulation nor Model Exchange'}")
        return interface, have[interface]
    for kind in INTERFACES:
        if have[kind] is not None:
            return kind, have[kind]
    kinds = [k for k, x in (("Scheduled Execution", getattr(md, "scheduledExecution", None)),) if x is not None]
    raise ModelError(f"{path}: FMI {md.fmiVersion} FMU without a Co-Simulation or Model Exchange interface "
                     f"({' and '.join(kinds) or 'none'}); cosim runs Co-Simulation and Model Exchange FMUs")


def details(md) -> MeDetails:
    """:class:`MeDetails` of an fmpy model description with a Model Exchange interface."""
    me = md.modelExchange
    states = tuple(d.variable.derivative.name if d.variable.derivative is not None else d.variable.name
                   for d in md.derivatives)
    needs = (bool(getattr(me, "needsCompletedIntegratorStep", False)) if md.fmiVersion.startswith("3.")
             else not bool(getattr(me, "completedIntegratorStepNotNeeded", False)))
    exp = md.defaultExperiment
    tol = float(exp.tolerance) if exp is not None and exp.tolerance is not None else None
    return MeDetails(len(md.derivatives), int(md.numberOfEventIndicators or 0), states, needs, tol)


def unit_class(info: ModelInfo) -> type[Unit]:
    """The unit class of an "me" ModelInfo: :class:`MeUnit3` for FMI 3.0, else :class:`MeUnit2`."""
    return MeUnit3 if info.fmi_version.startswith("3.") else MeUnit2


@dataclass
class _Bookkeeping:
    """What the unit knows beyond the FMU state: indicator values at the last communication point, the next
    time event (s, or None), whether the FMU asked to terminate, whether it waits in event mode for discrete
    inputs, the continuous inputs of the last step and whether the solver must restart at the next step."""

    z: np.ndarray
    next_event: float | None = None
    terminate: bool = False
    event_mode: bool = False
    inputs: np.ndarray | None = None
    restart: bool = True

    def copy(self) -> _Bookkeeping:
        return dataclasses.replace(self, z=self.z.copy(), inputs=None if self.inputs is None else self.inputs.copy())


class MeStepper:
    """The communication step of a Model Exchange unit (mixed into :class:`MeUnit2` and :class:`MeUnit3`),
    over a version's calls: ``_set_time``, ``_set_x``, ``_get_x``, ``_get_dx``, ``_get_z``, ``_nominals``,
    ``_completed_step``, ``_enter_event_mode``, ``_update_discrete`` and ``_enter_continuous``."""

    _interface = "me"  # ModelInfo.read's interface when a unit is made from a path alone

    def _me_init(self) -> None:
        d: MeDetails = self.info.me
        self.nx, self.nz = self._counts()
        self.rtol = d.tolerance or DEFAULT_RTOL
        self._x = np.zeros(max(self.nx, 1))
        self._dx = np.zeros(max(self.nx, 1))
        self._z = np.zeros(max(self.nz, 1))
        self._xp = self._x.ctypes.data_as(ctypes.POINTER(c_double))
        self._dxp = self._dx.ctypes.data_as(ctypes.POINTER(c_double))
        self._zp = self._z.ctypes.data_as(ctypes.POINTER(c_double))
        self._book = _Bookkeeping(np.zeros(self.nz))
        self._saved_books: dict[int, _Bookkeeping] = {}
        self._cvode: Cvode | None = None
        self._solver_time: float | None = None  # where the solver stopped (None: restart next step)
        inputs = [n for n, v in self.info.variables.items() if v.causality == "input"]
        continuous = [n for n in inputs if self.info.variables[n].type == "Real"
                      and self.info.variables[n].variability == "continuous"]
        self._discrete_inputs = len(continuous) < len(inputs)  # set in event mode only (FMI 2.0 3.2.3)
        self._inputs = self.block(continuous) if continuous else None
        self.events: list[tuple[float, str]] = []  # (time s, "time" | "state" | "step" | "input")
        self.solver_calls = {"steps": 0, "rhs": 0, "restarts": 0, "input_event_iterations": 0}

    def _counts(self) -> tuple[int, int]:
        """Numbers of continuous states and event indicators (from the model description)."""
        return self.info.me.n_states, self.info.me.n_indicators

    # -------------------------------------------------------------- lifecycle
    def setup(self, start_time: float, stop_time: float | None = None, tolerance: float | None = None) -> None:
        """As for Co-Simulation; ``tolerance`` (relative) is also CVODE's ``rtol``."""
        if tolerance is not None:
            if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and 0 < tolerance < 1):
                raise ModelError(f"{self.info.path}: component {self.name}: tolerance {tolerance!r}: expected a "
                                 "relative tolerance between 0 and 1")
            self.rtol = float(tolerance)
        if self._cvode is not None:  # set up again (after reset): a solver with this tolerance and nominals
            self._cvode.free()
            self._cvode = None
        super().setup(start_time, stop_time, self.rtol)

    def exit_initialization(self) -> None:
        """Leave initialization mode, run the event iteration of the initial event and enter continuous-time
        mode (a unit with discrete inputs stays in event mode: the iteration runs at the first step, after the
        master's last exchange); the event indicators at the start are remembered for the first step."""
        super().exit_initialization()
        if self._discrete_inputs:  # stays in event mode (the master sets inputs once more); iterated at step 1
            self._book.event_mode = True
        else:
            self._event_iteration(self.time, enter=False)
        self._book.z = self._indicators().copy()
        self._book.restart = True

    @property
    def last_successful_time(self) -> float:
        """The time the unit reached (s): t+h after a step, the event time when the FMU asked to terminate."""
        return self.time

    def terminated(self) -> bool:
        """The FMU asked to end the simulation (terminateSimulation in an event or integrator step)."""
        return self._book.terminate

    def free(self) -> None:
        if self._cvode is not None:
            self._cvode.free()
            self._cvode = None
        super().free()

    def reset(self) -> None:
        super().reset()
        self._book = _Bookkeeping(np.zeros(self.nz))
        self._solver_time = None
        self._saved_books.clear()
        self.events.clear()

    # -------------------------------------------------------------- the communication step
    def do_step(self, t: float, h: float) -> None:
        """Integrate [t, t+h] with the inputs set at t (module docstring); raises TerminateRequested when
        the FMU asks to stop (``last_successful_time`` is then the event time), FmuError on a failed FMI
        call or solver failure."""
        self.fmi_calls["doStep"] += 1
        if self._book.terminate:
            raise TerminateRequested(self.name, self.time, self._recent())
        t_end = t + h
        close = 1e-12 * max(1.0, abs(t_end))
        self.time = t
        book = self._book
        # the master's t (t0 + k h) and the last step's t + h may differ in the last bits: same point
        restart = book.restart or self._solver_time is None or abs(self._solver_time - t) > close
        if book.event_mode:  # discrete inputs were set at t in event mode: their event iteration
            book.event_mode = False
            self.solver_calls["input_event_iterations"] += 1
            self._event_iteration(t, enter=False)
            if book.terminate:
                raise TerminateRequested(self.name, t, self._recent())
            restart = True
        self._set_time(t)
        events = 0
        if self.nz:  # inputs changed at t: an indicator that changed sign is an event now
            z = self._indicators()
            if np.any(np.sign(z) != np.sign(book.z)):
                events += 1
                self._handle(t, "input")
                restart = True
        inputs = self._inputs.get().copy() if self._inputs is not None else None
        if inputs is not None and not np.array_equal(inputs, book.inputs):
            restart = True
        cv = self._restart(t) if restart else self._cvode
        steps = 0
        try:
            while t_end - self.time > close:
                nxt = self._book.next_event
                time_event = nxt is not None and nxt <= t_end + close
                if time_event and nxt <= self.time + close:  # due now (set by the last event)
                    t_now, root, reached = self.time, False, True
                else:
                    t_stop = t_end if not time_event or nxt >= t_end - close else nxt
                    t_now, root, reached = self._advance(cv, t_stop)
                    if reached:
                        t_now = t_stop
                    steps += 1
                    if steps > MAX_STEPS_PER_STEP:
                        raise FmuError(self.name, self.time, "CVode", fmi2.ERROR,
                                       f"more than {MAX_STEPS_PER_STEP} solver steps in [{t:.9g}, {t_end:.9g}] s")
                    self.time = t_now
                    self._set_time(t_now)
                    if self.nx:
                        self._x[:self.nx] = cv.y
                        self._set_x()
                kind = "state" if root else ("time" if reached and time_event else None)
                if kind is None and self.info.me.needs_completed_step:
                    enter, stop = self._completed_step()
                    if stop:
                        self._book.terminate = True
                        raise TerminateRequested(self.name, t_now, self._recent())
                    kind = "step" if enter else None
                if kind is None:
                    continue
                events += 1
                if events > MAX_EVENTS_PER_STEP:
                    raise FmuError(self.name, t_now, "event iteration", fmi2.ERROR,
                                   f"more than {MAX_EVENTS_PER_STEP} events in [{t:.9g}, {t_end:.9g}] s "
                                   "(chattering?)")
                self._handle(t_now, kind)
                cv = self._restart(t_now)
            nxt = self._book.next_event  # a time event on t_end (within rounding): handled now
            if nxt is not None and abs(nxt - t_end) <= close:
                self._handle(t_end, "time")
        except CvodeError as exc:
            raise FmuError(self.name, self.time, "CVode", fmi2.ERROR, f"{exc}; {self._recent()}".strip("; ")
                           ) from None
        finally:
            self._solver_time = None  # a failed step: the next one restarts
            if cv is not None:
                self.solver_calls["steps"] = cv.steps
                self.solver_calls["rhs"] = cv.rhs_evals
        self.time = self._solver_time = t_end
        book.restart = False
        book.inputs = inputs
        if self.nz:
            book.z = self._indicators().copy()
        if self._discrete_inputs:  # the master may set them now: allowed in event mode only
            self._enter_event_mode()
            book.event_mode = True

    def _restart(self, t: float) -> Cvode | None:
        """CVODE restarted at ``t`` (s) from the FMU's states; None for an FMU without states and indicators
        (nothing to integrate: time advances to the next stop)."""
        if not self.nx and not self.nz:
            return None
        cv = self._solver()
        if self.nx:
            self._get_x()
        cv.reinit(t, self._x[:self.nx] if self.nx else np.zeros(1))
        self.solver_calls["restarts"] += 1
        return cv

    def _advance(self, cv: Cvode | None, t_stop: float) -> tuple[float, bool, bool]:
        """One solver step towards ``t_stop``: (time reached, root found, ``t_stop`` reached)."""
        if cv is None:
            return t_stop, False, True
        return cv.step(t_stop)

    def _handle(self, t: float, kind: str) -> None:
        """An event at ``t`` (s): event mode, the event iteration, continuous-time mode again."""
        self.events.append((t, kind))
        self._event_iteration(t)
        if self._book.terminate:
            raise TerminateRequested(self.name, t, self._recent())

    def _event_iteration(self, t: float, enter: bool = True) -> None:
        """The event iteration at ``t`` (s), entering event mode first when ``enter``; then continuous-time
        mode unless the FMU asked to terminate."""
        if enter:
            self._enter_event_mode()
        for _ in range(MAX_EVENT_ITERATIONS):
            again, stop, nxt = self._update_discrete()
            self._book.next_event = nxt
            if stop:
                self._book.terminate = True
                break
            if not again:
                break
        else:
            raise FmuError(self.name, t, self._update_name, fmi2.ERROR,
                           f"new discrete states still needed after {MAX_EVENT_ITERATIONS} iterations")
        if not self._book.terminate:
            self._enter_continuous()

    def _indicators(self) -> np.ndarray:
        if not self.nz:
            return np.zeros(0)
        self._get_z()
        return self._z[:self.nz]

    def _solver(self) -> Cvode:
        if self._cvode is None:
            n = max(self.nx, 1)
            atol = np.full(n, self.rtol)
            if self.nx:
                nominal = self._nominals()
                atol = self.rtol * np.where(np.isfinite(nominal) & (nominal > 0), nominal, 1.0)
            self._cvode = Cvode(n, self.nz, self._rhs, self._roots, self.rtol, atol)
        return self._cvode

    def _rhs(self, t: float, x: np.ndarray, dx: np.ndarray) -> int:
        if not self.nx:
            dx[:] = 0.0
            return 0
        self._set_time(t)
        self._x[:self.nx] = x
        self._set_x()
        self._get_dx()
        dx[:] = self._dx[:self.nx]
        return 0

    def _roots(self, t: float, x: np.ndarray, z: np.ndarray) -> int:
        self._set_time(t)
        if self.nx:
            self._x[:self.nx] = x
            self._set_x()
        self._get_z()
        z[:] = self._z[:self.nz]
        return 0

    # -------------------------------------------------------------- state
    def get_state(self, state: c_void_p | None = None) -> c_void_p:
        """The FMU state plus this unit's bookkeeping (the solver's history is not part of it: a restored unit
        restarts the solver, see :meth:`set_state`)."""
        state = super().get_state(state)
        self._saved_books[state.value] = self._book.copy()
        return state

    def set_state(self, state: c_void_p, time: float) -> None:
        """Restore a state saved at ``time`` (s); the next step restarts the solver there, so it may differ from
        the first run from that point within the solver's tolerance (CVODE's multistep history is not saved)."""
        super().set_state(state, time)
        self._book = self._saved_books[state.value].copy()
        self._solver_time = None

    def free_state(self, state: c_void_p) -> None:
        self._saved_books.pop(state.value, None)
        super().free_state(state)

    @property
    def can_serialize(self) -> bool:
        """False: a checkpoint would lose the event bookkeeping kept beside the FMU state."""
        return False

    def report(self) -> dict:
        """The solver, its tolerance and work, and the events handled, for result metadata."""
        return {"solver": SOLVER, "rtol": self.rtol, "atol": "rtol * nominal of each state",
                "states": list(self.info.me.states), "event_indicators": self.nz,
                "steps": self.solver_calls["steps"], "rhs_evaluations": self.solver_calls["rhs"],
                "restarts": self.solver_calls["restarts"],
                "discrete_input_event_iterations": self.solver_calls["input_event_iterations"],
                "events": {k: sum(1 for _, e in self.events if e == k) for k in ("time", "state", "step", "input")}}


class MeUnit2(MeStepper, Unit2):
    """An FMI 2.0 Model Exchange FMU as a unit (constructed by ``Unit(...)`` for an "me" ModelInfo)."""

    _update_name = "fmi2NewDiscreteStates"

    def __init__(self, path: str | Path, name: str, info: ModelInfo | None = None, logging: bool = True) -> None:
        super().__init__(path, name, info, logging)
        self._event_info = fmi2.fmi2EventInfo()
        self._enter, self._stop = c_int(0), c_int(0)
        self._me_init()

    def _set_time(self, t: float) -> None:
        self._call("fmi2SetTime", t)

    def _set_x(self) -> None:
        self._call("fmi2SetContinuousStates", self._xp, self.nx)

    def _get_x(self) -> None:
        self._call("fmi2GetContinuousStates", self._xp, self.nx)

    def _get_dx(self) -> None:
        self._call("fmi2GetDerivatives", self._dxp, self.nx)

    def _get_z(self) -> None:
        self._call("fmi2GetEventIndicators", self._zp, self.nz)

    def _nominals(self) -> np.ndarray:
        out = np.ones(self.nx)
        if self._lib.has("fmi2GetNominalsOfContinuousStates"):
            self._call("fmi2GetNominalsOfContinuousStates", out.ctypes.data_as(ctypes.POINTER(c_double)), self.nx)
        return out

    def _completed_step(self) -> tuple[bool, bool]:
        self._call("fmi2CompletedIntegratorStep", 0, byref(self._enter), byref(self._stop))
        return bool(self._enter.value), bool(self._stop.value)

    def _enter_event_mode(self) -> None:
        self._call("fmi2EnterEventMode")

    def _update_discrete(self) -> tuple[bool, bool, float | None]:
        ei = self._event_info
        ei.newDiscreteStatesNeeded = ei.terminateSimulation = ei.nextEventTimeDefined = 0
        self._call("fmi2NewDiscreteStates", byref(ei))
        return (bool(ei.newDiscreteStatesNeeded), bool(ei.terminateSimulation),
                float(ei.nextEventTime) if ei.nextEventTimeDefined else None)

    def _enter_continuous(self) -> None:
        self._call("fmi2EnterContinuousTimeMode")


class MeUnit3(MeStepper, Unit3):
    """An FMI 3.0 Model Exchange FMU as a unit (constructed by ``Unit(...)`` for an "me" ModelInfo)."""

    _update_name = "fmi3UpdateDiscreteStates"

    def __init__(self, path: str | Path, name: str, info: ModelInfo | None = None, logging: bool = True) -> None:
        super().__init__(path, name, info, logging)
        self._flags = [c_bool(False) for _ in range(5)]  # fmi3UpdateDiscreteStates' out-arguments
        self._next = c_double(0.0)
        self._enter, self._stop = c_bool(False), c_bool(False)
        self._me_init()

    def _counts(self) -> tuple[int, int]:
        """From the instance (fmi3GetNumberOf...): array states count element by element."""
        out = [c_size_t(0), c_size_t(0)]
        self._call("fmi3GetNumberOfContinuousStates", byref(out[0]))
        self._call("fmi3GetNumberOfEventIndicators", byref(out[1]))
        return out[0].value, out[1].value

    def _set_time(self, t: float) -> None:
        self._call("fmi3SetTime", t)

    def _set_x(self) -> None:
        self._call("fmi3SetContinuousStates", self._xp, c_size_t(self.nx))

    def _get_x(self) -> None:
        self._call("fmi3GetContinuousStates", self._xp, c_size_t(self.nx))

    def _get_dx(self) -> None:
        self._call("fmi3GetContinuousStateDerivatives", self._dxp, c_size_t(self.nx))

    def _get_z(self) -> None:
        self._call("fmi3GetEventIndicators", self._zp, c_size_t(self.nz))

    def _nominals(self) -> np.ndarray:
        out = np.ones(self.nx)
        if self._lib.has("fmi3GetNominalsOfContinuousStates"):
            self._call("fmi3GetNominalsOfContinuousStates", out.ctypes.data_as(ctypes.POINTER(c_double)),
                       c_size_t(self.nx))
        return out

    def _completed_step(self) -> tuple[bool, bool]:
        self._call("fmi3CompletedIntegratorStep", False, byref(self._enter), byref(self._stop))
        return bool(self._enter.value), bool(self._stop.value)

    def _enter_event_mode(self) -> None:
        self._call("fmi3EnterEventMode")

    def _update_discrete(self) -> tuple[bool, bool, float | None]:
        for f in self._flags:
            f.value = False
        self._call("fmi3UpdateDiscreteStates", *[byref(f) for f in self._flags], byref(self._next))
        again, stop, _, _, defined = (f.value for f in self._flags)
        return bool(again), bool(stop), float(self._next.value) if defined else None

    def _enter_continuous(self) -> None:
        self._call("fmi3EnterContinuousTimeMode")
