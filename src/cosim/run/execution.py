"""An execution ties a System, its loaded units, a coupling method and observers together: its lifecycle.

Order of calls: ``Execution(system, config)`` (checks, nothing loaded) -> :meth:`Execution.initialize` (load,
instantiate, set parameters, equilibrium solve, initial exchange, observers start) -> :meth:`Execution.run`
(steps until stop time; observers told after each step; always finished, also on failure) ->
:meth:`Execution.close` (terminate and free the units).

The run's options are one :class:`cosim.run.config.RunConfig` (``config``, or keywords naming its fields), kept as
:attr:`Execution.config`. The parts live beside this module: the stepping, discard retry and termination in
:mod:`cosim.run.stepping`, the equilibrium solve in :mod:`cosim.run.equilibrium`, the recorded columns, result
metadata and non-finite check in :mod:`cosim.run.recording`, the construction checks in :mod:`cosim.run.preflight`,
the result file, progress, live view and checkpoints in :mod:`cosim.run.session` (docs/architecture.md).

``pool=``: a :class:`cosim.fmi.unit.UnitPool` whose units are taken in ``initialize`` (reset by fmi2Reset when one is
idle, instantiated otherwise) and given back in ``close`` (reset and kept where valid, freed otherwise), and
whose cached model descriptions are used: runs after the first skip reading, loading and instantiation.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from ..describe.system import System
from ..errors import CosimError, ModelError, SimulationError, UserError, notes_of
from ..fmi.protocol import UnitProtocol
from ..fmi.unit import UnitPool
from ..io.observers import ProgressBar, Recorder
from . import equilibrium, session
from .algorithms import make_method
from .algorithms.context import Clock, Context, Hooks
from .config import RunConfig, build
from .coupling.wiring import split
from .interrupt import Interrupted
from .preflight import Preflight, check_substeps, forward_options, isolated
from .recording import Recording
from .stepping import Stepping, may_discard

log = logging.getLogger("cosim.run.execution")


class Execution(Preflight, Stepping, Recording):
    """One run of a System with the options of ``config`` (a RunConfig; ``options``: its fields by name, over it).
    Times in seconds."""

    def __init__(self, system: System, config: RunConfig | None = None, *, pool: UnitPool | None = None,
                 **options: Any) -> None:
        config, self.resumed = session.resumed(build(config, **options))  # resume: the checkpointed settings
        self.config = config
        observers, record = session.observers(config)  # the result file is checked before anything is loaded
        self.checkpoint = session.checkpointer(config)  # cosim.io.checkpoint: states written between macro steps
        exp = system.experiment
        self.pool = pool
        self.isolated = isolated(system, config.isolate)
        self.isolated_once: list[str] = []  # isolated because their FMU allows one instance per process
        self.call_timeout, self.memory_limit = config.call_timeout, config.memory_limit  # None: isolation's defaults
        self.isolate_shared = config.isolate_shared
        self.pin = None  # cosim.fmi.isolation.cores.Pin: the core the master's thread and its workers run on
        if self.isolate_shared and not self.isolated:
            raise UserError("isolate_shared (--isolate-shared): no unit is isolated; set isolate (--isolate) or "
                            "isolate = true on the components to share a worker")
        self.system = system
        self.start_time = float(exp.start_time if config.start_time is None else config.start_time)
        self.stop_time = float(exp.stop_time if config.stop_time is None else config.stop_time)
        self.step_size = float(exp.step if config.step is None else config.step)
        self.extrapolation = int(exp.extrapolation if config.extrapolation is None else config.extrapolation)
        if not math.isfinite(self.step_size) or self.step_size <= 0:
            raise UserError(f"step must be a positive number of seconds, got {self.step_size}")
        if not math.isfinite(self.stop_time) or self.stop_time <= self.start_time:
            raise UserError(f"stop time {self.stop_time} s must be after start time {self.start_time} s")
        self.algorithm = make_method(config.method or exp.method)
        if system.hinges and not self.algorithm.capabilities.hinges:
            raise UserError(f"{system.source}: the system has hinges; method {self.algorithm.name!r} cannot couple "
                            "them (use constraint, baumgarte or penalty)")
        forward_options(self.algorithm, rtol=config.rtol, atol=config.atol, min_step=config.min_step,
                        max_step=config.max_step, control=config.control,
                        on_residual=config.on_residual if config.on_residual is not None else exp.on_residual)
        caps = self.capabilities = self.algorithm.capabilities  # options may change what it needs
        self.discard = config.discard  # "retry": roll back all units and subdivide the step; "fail": stop
        self.min_step = float(config.min_step) if config.min_step is not None else self.step_size / 1024.0
        self.substeps = check_substeps(system, config.substeps)
        self.power = config.power or caps.needs_power
        self.recorder = Recorder(config.every)
        self.observers = [self.recorder, *observers]
        self._resolve(system, config, record)
        self.units: dict[str, UnitProtocol] = {}
        self.clock = Clock(self.start_time, self.stop_time, self.step_size, self.start_time)
        self.equilibrium: dict[str, float] = {}
        self.terminated: dict | None = None
        self.retries = 0
        self.monitor = None
        self.pacer = None  # cosim.run.realtime: macro steps paced to the wall clock
        if config.real_time is not None:
            from .realtime import Pacer

            self.pacer = Pacer(config.real_time, self.start_time, self.step_size, caps.variable_step)
        self._resume_step = 0
        if self.checkpoint is not None:
            self.checkpoint.check(self)
        if session.shows_progress(config):
            self.observers.append(ProgressBar(self.stop_time))

    @property
    def time(self) -> float:
        """The last communication point reached (s); the algorithms' context clock shows the same."""
        return self.clock.time

    @time.setter
    def time(self, value: float) -> None:
        self.clock.time = value

    def initialize(self, resume: dict | None = None) -> None:
        """Load and initialize every unit, solve the static equilibrium, exchange initial values.

        ``resume``: a checkpoint (:func:`cosim.io.checkpoint.read`; default: the one of ``config.resume``) whose state
        the execution then takes, to go on from its macro step (:func:`cosim.io.checkpoint.restore`). A failure once
        the observers have started finishes them (result files closed and renamed into place) before it is raised,
        and frees the units (their unpacked folders go with them), as :meth:`close` does: a failed execution holds
        nothing."""
        try:
            self._initialize(resume if resume is not None else self.resumed)
        except BaseException:
            self.close()
            raise

    def _initialize(self, resume: dict | None) -> None:
        if resume is not None:
            from ..io.checkpoint import verify

            verify(self, resume)  # same scenario, same FMU files: before anything is loaded or written
        for name, info in self.infos.items():
            # logging on: FMU messages reach unit.messages (named in errors); pythonfmu also needs it to
            # report a failed step as fmi2Error (with logging off it answers discard + "terminated")
            try:
                self.units[name] = self._new_unit(name, info)  # isolated workers start side by side
            except ModelError as exc:  # a binary or model script that cannot be loaded: one line, exit 2
                raise ModelError(f"component {name}: {exc}") from None
        for name, unit in self.units.items():
            try:
                unit.setup(self.start_time, self.stop_time, getattr(self.system.components[name], "tolerance", None))
            except ModelError as exc:  # an isolated unit reports a failed load at its first call
                raise ModelError(f"component {name}: {exc}") from None
        for name, value in self.parameters.items():
            comp, var = split(name)
            self.units[comp].set_value(var, value)
        for unit in self.units.values():
            unit.enter_initialization()
        self.wiring = self._new_wiring()  # with a pool: the last run's plan over the same units, renewed
        self.wiring.exchange(self.start_time)
        if self.system.equilibrium is not None:
            self.equilibrium, self.equilibrium_solve = equilibrium.solve(self)
        for unit in self.units.values():
            unit.exit_initialization()
        self.wiring.exchange(self.start_time)
        if self.power or self.system.ports:  # the power-bond check runs with every result (cosim.run.invariants)
            from .coupling.power import PowerMonitor

            self.monitor = PowerMonitor(self.system.ports, self.infos, self.units, self.wiring.plan, kept=self._plans)
        self.context = Context(units=self.units, plan=self.wiring.plan, exchange=self.wiring.exchange,
                               clock=self.clock, hooks=Hooks(self.monitor), extrapolation=self.extrapolation,
                               substeps=dict(self.substeps), hinges=list(self.system.hinges), kept=self._plans)
        self.algorithm.setup(self.context)
        fixed_step = [n for n, i in self.infos.items() if not i.can_handle_variable_step]  # retry halves steps
        self._save_for_retry = (self.discard == "retry" and all(u.can_rollback for u in self.units.values())
                                and any(may_discard(u) for u in self.units.values()) and not fixed_step)
        self._fixed_step_units = fixed_step
        self._start_observers()
        try:
            if resume is not None:
                from ..io.checkpoint import restore

                self._resume_step = restore(self, resume)
            else:
                self._observe(self.start_time)
        except Exception as exc:
            if isinstance(exc, UserError):
                self._finish_observers(exc)
                raise
            message = str(exc) if isinstance(exc, CosimError) else f"{type(exc).__name__}: {exc}"
            error = SimulationError(message, partial=self.result())
            error.__cause__ = exc
            self._finish_observers(error)
            raise error from exc

    def run(self) -> None:
        """Step to the stop time; on any failure observers are finished and partial rows are kept.

        Fixed-step methods advance on the grid t0 + k H; variable-step methods (``algorithm.variable``)
        take the steps they choose. A discarded step (fmi2Discard) is retried from t with halved steps
        (all units rolled back) down to ``min_step``; a unit asking to terminate ends the run cleanly at
        the time it reached (``result().attrs["terminated"]``). Every observer is finished, each on its own
        (one failing does not keep the others from renaming their files); the first observer failure is raised
        after all finished, as a SimulationError with the rows so far, chained to the run's own error if any.
        """
        error: BaseException | None = None
        try:
            # non-finite values are reported by _observe as a run failure naming the unit and output;
            # numpy's warnings about them (0 * inf in the finiteness probe) would only leak as noise
            with np.errstate(invalid="ignore", over="ignore"):
                if self.capabilities.variable_step:
                    self._run_variable()
                else:
                    self._run_fixed()
        except Interrupted as exc:  # Ctrl-C / SIGTERM between steps: the rows so far
            exc.partial = self.result()
            error = exc
        except CosimError as exc:
            error = SimulationError(str(exc) + notes_of(exc), partial=self.result())
            error.__cause__ = exc
        except Exception as exc:  # noqa: BLE001 - anything else still keeps the rows
            error = SimulationError(f"run failed at t={self.time:.9g} s: {type(exc).__name__}: {exc}{notes_of(exc)}",
                                    partial=self.result())
            error.__cause__ = exc
        except BaseException as exc:  # KeyboardInterrupt outside the handlers: files still finished
            error = exc
        self._finish_observers(error)
        if error is not None:
            raise error

    def close(self) -> None:
        """Terminate and free every unit (or give it back to the pool). A unit whose fmi2Terminate fails is
        freed all the same; the failure is logged (logger ``cosim.run.execution``, level INFO) and kept in
        :attr:`close_failures`, never raised over the run's own result or error."""
        self.close_failures: list[str] = getattr(self, "close_failures", [])
        self._me_reports()
        for name, unit in self.units.items():
            if self.pool is not None and not getattr(unit, "isolated", False):
                self.pool.give(unit)  # never raises: reset and kept, or freed
                continue
            try:
                unit.terminate()
            except Exception as exc:  # noqa: BLE001 - closing must not mask the run's own error
                log.info("component %s: fmi2Terminate failed while closing (%s); the unit is freed", name, exc)
                self.close_failures.append(f"component {name}: terminate failed: {exc}")
            try:
                unit.free()
            except Exception as exc:  # noqa: BLE001
                log.info("component %s: freeing the unit failed (%s)", name, exc)
                self.close_failures.append(f"component {name}: free failed: {exc}")
        self.units.clear()
        if self.pin is not None:
            self.pin.release()

    def __enter__(self) -> Execution:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
