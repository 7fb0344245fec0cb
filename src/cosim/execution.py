"""An execution ties a System, its loaded units, a coupling method and observers together.

Order of calls: ``Execution(system, ...)`` (checks, nothing loaded) -> :meth:`Execution.initialize` (load,
instantiate, set parameters, equilibrium solve, initial exchange, observers start) -> :meth:`Execution.run`
(steps until stop time; observers told after each step; always finished, also on failure) ->
:meth:`Execution.close` (terminate and free the units).

``pool=``: a :class:`cosim.unit.UnitPool` whose units are taken in ``initialize`` (reset by fmi2Reset when one is
idle, instantiated otherwise) and given back in ``close`` (reset and kept where valid, freed otherwise), and
whose cached model descriptions are used: runs after the first skip reading, loading and instantiation.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .algorithms import make_method
from .algorithms.context import Algorithm, Clock, Context, Hooks
from .checkpoint import Checkpointer
from .checks import (
    hinge_driven,
    input_signals,
    merge_parameters,
    parameter_sources,
    read_infos,
    recorded,
    unconnected_inputs,
)
from .coupling.wiring import Wiring, resolve_links, split
from .errors import (
    CosimError,
    ModelError,
    SimulationError,
    StepDiscarded,
    TerminateRequested,
    UserError,
    close_matches,
    did_you_mean,
    unprefixed,
)
from .interrupt import Interrupted, requested
from .interrupt import check as check_interrupt
from .observers import Observer, Recorder
from .state import State
from .system import System
from .unit import Unit, UnitPool, once_live
from .values import start_value

if TYPE_CHECKING:
    import pandas as pd

log = logging.getLogger("cosim.execution")


def _problems_message(source: str, problems: list[str]) -> str:
    """One line for one problem; otherwise a count and one indented line per problem."""
    problems = unprefixed(source, problems)  # the path once, not "FILE: FILE: ..."
    if len(problems) == 1:
        return f"{source}: {problems[0]}"
    return f"{source}: " + "\n  ".join([f"{len(problems)} problem(s):", *problems])


class Execution:
    """One run of a System. Times in seconds."""

    def __init__(
        self,
        system: System,
        *,
        stop_time: float | None = None,
        step: float | None = None,
        start_time: float | None = None,
        method: str | Algorithm | type[Algorithm] | None = None,
        extrapolation: int | None = None,
        parameters: dict[str, float | int | bool | str] | None = None,
        outputs: list[str] | None = None,
        record: list[str] | None = None,
        input: str | Path | pd.DataFrame | None = None,
        observers: list[Observer] = (),
        substeps: dict[str, int] | None = None,
        every: int = 1,
        min_step: float | None = None,
        max_step: float | None = None,
        rtol: float | None = None,
        atol: float | None = None,
        discard: str = "retry",
        power: bool = False,
        control: str | None = None,
        on_residual: str | None = None,
        runtime: str = "auto",
        pool: UnitPool | None = None,
        isolate: bool = False,
        call_timeout: float | None = None,
        memory_limit: float | None = None,
        checkpoint: Checkpointer | None = None,
        real_time: float | None = None,
    ) -> None:
        exp = system.experiment
        self.pool = pool
        self._isolation(system, isolate, call_timeout, memory_limit)
        self.system = system
        self.start_time = float(exp.start_time if start_time is None else start_time)
        self.stop_time = float(exp.stop_time if stop_time is None else stop_time)
        self.step_size = float(exp.step if step is None else step)
        self.extrapolation = int(exp.extrapolation if extrapolation is None else extrapolation)
        if not math.isfinite(self.step_size) or self.step_size <= 0:
            raise UserError(f"step must be a positive number of seconds, got {self.step_size}")
        if not math.isfinite(self.stop_time) or self.stop_time <= self.start_time:
            raise UserError(f"stop time {self.stop_time} s must be after start time {self.start_time} s")
        self.algorithm = make_method(method or exp.method)
        self.capabilities = caps = self.algorithm.capabilities
        if system.hinges and not caps.hinges:
            raise UserError(f"{system.source}: the system has hinges; method {self.algorithm.name!r} cannot couple "
                            "them (use constraint, baumgarte or penalty)")
        self._forward_options(rtol=rtol, atol=atol, min_step=min_step, max_step=max_step, control=control,
                              on_residual=on_residual if on_residual is not None else exp.on_residual)
        caps = self.capabilities = self.algorithm.capabilities  # options may change what it needs
        # discard handling: "retry" = roll back all units and subdivide the step, "fail" = stop
        if discard not in ("retry", "fail"):
            raise UserError(f"discard must be 'retry' or 'fail', got {discard!r}")
        self.discard = discard
        self.min_step = float(min_step) if min_step is not None else self.step_size / 1024.0
        self.substeps = self._check_substeps(substeps)
        self.power = power or caps.needs_power
        self.recorder = Recorder(every)
        self.observers = [self.recorder, *observers]
        # pre-run checks (cosim.checks): every problem at once, from the model descriptions only
        from .build import resolve_runtime, runtime_kind, summarize_runtimes

        self.runtime_requested = runtime
        resolve_runtime(runtime)  # an unknown runtime: one line
        self.infos, problems = (read_infos(system, runtime) if pool is None else
                                read_infos(system, runtime, read=pool.info))  # descriptions read once
        if problems:
            raise UserError(_problems_message(system.source, problems))
        self._check_step_capability()
        # what each component runs, judged by the content of the FMU loaded (cosim.build.runtime_kind)
        self.runtimes = {name: runtime_kind(info) for name, info in self.infos.items()}
        self.runtime = summarize_runtimes(self.runtimes, {n for n, i in self.infos.items() if i.fmi_version != "2.0"})
        self.runtime_notes: dict[str, str] = {}
        if resolve_runtime(runtime) != "python":
            from .build import native_note

            for name, kind in self.runtimes.items():
                note = native_note(self.infos[name]) if kind == "python" else None
                if note:
                    self.runtime_notes[name] = note
        self.parameters, problems = merge_parameters(system, self.infos, parameters or {})
        self.parameter_sources = parameter_sources(system, parameters)
        names = {**system.constants, **{k: v for k, v in self.parameters.items() if isinstance(v, (int, float))}}
        self.links, link_problems = resolve_links(system, self.infos, names)
        problems += link_problems
        self._extra_record = list(record or [])
        self.record = self._record_list(outputs if outputs is not None else system.outputs, problems)
        if problems:
            raise UserError(_problems_message(system.source, problems))
        self._checks_setup()
        by_hinges = hinge_driven(system, self.infos)[0]
        self.input = input if input is not None else system.input_path()
        self.input_signals = input_signals(self.input, self.infos, self.links, by_hinges, problems)
        if problems:
            raise UserError(_problems_message(system.source, problems))
        by_table = {(sig.component, sig.variable) for sig in self.input_signals}
        self.unconnected_inputs = {u.name: u.start for u in unconnected_inputs(
            self.infos, self.links, self.parameters, by_hinges | by_table)}
        self.units: dict[str, Unit] = {}
        self.clock = Clock(self.start_time, self.stop_time, self.step_size, self.start_time)
        self.equilibrium: dict[str, float] = {}
        self.terminated: dict | None = None
        self.retries = 0
        self.monitor = None
        self.checkpoint = checkpoint  # cosim.checkpoint: states written between macro steps
        self.pacer = None  # cosim.realtime: macro steps paced to the wall clock
        if real_time is not None:
            from .realtime import Pacer

            self.pacer = Pacer(real_time, self.start_time, self.step_size, caps.variable_step)
        self._resume_step = 0
        if checkpoint is not None:
            checkpoint.check(self)

    @property
    def time(self) -> float:
        """The last communication point reached (s); the algorithms' context clock shows the same."""
        return self.clock.time

    @time.setter
    def time(self, value: float) -> None:
        self.clock.time = value

    def _isolation(self, system: System, isolate: bool, call_timeout: float | None,
                   memory_limit: float | None) -> None:
        """Which components run in worker processes (``isolate`` True: all; else the scenario's ``isolate``
        fields), the per-call deadline (s) and the worker memory limit (MB, 0: none) (docs/isolation.md)."""
        from .isolation import DEFAULT_CALL_TIMEOUT, DEFAULT_MEMORY_LIMIT

        self.isolated = {n for n, c in system.components.items() if isolate is True or getattr(c, "isolate", False)}
        self.isolated_once: list[str] = []  # isolated because their FMU allows one instance per process
        self.call_timeout = DEFAULT_CALL_TIMEOUT if call_timeout is None else call_timeout
        self.memory_limit = DEFAULT_MEMORY_LIMIT if memory_limit is None else memory_limit
        for what, value in (("call timeout", self.call_timeout), ("memory limit", self.memory_limit)):
            memory = what == "memory limit"  # 0 MB: no limit (as IsolatedUnit takes it)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or not (value >= 0 if memory else value > 0):
                raise UserError(f"memory limit must be a number of MB >= 0 (0: no limit), got {value!r}" if memory
                                else f"call timeout must be a positive number of s, got {value!r}")

    def _new_unit(self, name: str, info) -> Unit:
        """The unit of component ``name``: in a worker process when isolated, else from the pool or new."""
        if name not in self.isolated and info.only_once and once_live(info) and not (
                self.pool is not None and self.pool.has_idle(name, info)):
            self.isolated.add(name)  # canBeInstantiatedOnlyOncePerProcess: one instance is live here already
            self.isolated_once.append(name)
        if name in self.isolated:
            from .isolation import IsolatedUnit

            return IsolatedUnit(info.path, name, info, logging=True, call_timeout=self.call_timeout,
                                memory_limit=self.memory_limit)
        if self.pool is not None:
            return self.pool.take(name, info)
        return Unit(info.path, name, info, logging=True)

    def _forward_options(self, **given: float | str | None) -> None:
        """``simulate``'s method keywords to the method's options (an option the method does not have is an
        error for rtol, atol and control; min_step and max_step also bound the discard retry)."""
        accepted = self.algorithm.option_names()
        forward = {}
        for key, value in given.items():
            if value is None:
                continue
            if key not in accepted:
                if key in ("rtol", "atol"):
                    raise UserError(f"option {key} applies to variable-step methods (adaptive, ecco), "
                                    f"not to {self.algorithm.name}")
                if key == "control":
                    raise UserError(f"option control applies to method 'adaptive', not to {self.algorithm.name}")
                if key == "on_residual":
                    raise UserError(f"option on_residual applies to the hinge methods (constraint), "
                                    f"not to {self.algorithm.name}")
                continue
            forward[key] = value if key in ("control", "on_residual") else float(value)
        if forward:
            self.algorithm.set_options(**forward)

    def _check_step_capability(self) -> None:
        """A variable-step method changes the communication step: refuse (one line) an FMU that declares
        canHandleVariableCommunicationStepSize="false", naming it and the fixed-step methods that can run it."""
        if not self.capabilities.variable_step:
            return
        fixed = [n for n, c in self.infos.items() if not c.can_handle_variable_step]
        if fixed:
            where = ", ".join(f"{n} ({Path(self.infos[n].path).name})" for n in fixed)
            raise UserError(f"{self.system.source}: method {self.algorithm.name!r} varies the communication step, "
                            f"but component {where} declares canHandleVariableCommunicationStepSize=\"false\"; use a "
                            "fixed-step method (jacobi, jacobi-pc, gauss-seidel)")

    def _check_substeps(self, given: dict[str, int] | None) -> dict[str, int]:
        """Per-component sub-step counts (scenario ``substeps`` overridden by ``given``); 1 is dropped."""
        merged = {c.name: getattr(c, "substeps", 1) for c in self.system.components.values()}
        for name, n in (given or {}).items():
            if name not in merged:
                raise UserError(f"substeps: unknown component {name!r}{did_you_mean(close_matches(name, merged))}")
            merged[name] = n
        for name, n in merged.items():
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise UserError(f"substeps of {name}: expected a whole number >= 1, got {n!r}")
        return {k: v for k, v in merged.items() if v > 1}

    # -------------------------------------------------------------- checks
    def _checks_setup(self) -> None:
        """What the result's plausibility checks need (:mod:`cosim.invariants`): the energy function and
        modelling limits the scenario's system registers, and the outputs they read that the run does not
        record (read as hidden columns)."""
        from .registry import checks_for

        found = checks_for(self.system.name)
        self._energy, self._limits = found["energy"], found["limits"]
        wanted = [*getattr(self._energy, "outputs", []),
                  *(c for fn in self._limits for c in getattr(fn, "outputs", []))]
        self._hidden: list[tuple[str, str]] = []
        self._check_outputs = list(wanted)
        for name in wanted:
            comp, var = split(name)
            if comp in self.infos and var in self.infos[comp].variables and (comp, var) not in self.record \
                    and (comp, var) not in self._hidden:
                self._hidden.append((comp, var))

    # -------------------------------------------------------------- what the compiled loop reads (cosim.fastloop)
    @property
    def saves_for_retry(self) -> bool:
        """The discard retry saves every unit's state every step (the compiled loop does not)."""
        return self._save_for_retry

    @property
    def record_slots(self) -> np.ndarray:
        """Slots of the exchange plan's values recorded per step, in column order (visible, then hidden)."""
        return self._record_idx

    def observe(self, t: float) -> None:
        """Check and record the communication point ``t`` (s) the values now hold."""
        self._observe(t)

    def deliver(self, rows: np.ndarray) -> None:
        """Check and record rows [t, recorded values...] of consecutive communication points."""
        self._deliver(rows)

    def _deliver(self, rows: np.ndarray) -> None:
        """Rows [t, values...] of consecutive communication points (compiled loop) to the checks in full and to
        the observers without the hidden columns."""
        from .fastloop import deliver

        self._checker.observe_block(rows)
        shown = rows if self._shown is None else rows[:, self._shown_rows]
        for obs in self.observers:
            deliver(obs, shown)

    def _record_list(self, outputs: list[str], problems: list[str]) -> list[tuple[str, str]]:
        """The recorded variables: ``outputs`` (any variable of any type, then ``record``), or every output."""
        return recorded(self.infos, outputs, self._extra_record, problems)

    # -------------------------------------------------------------- initialization
    def initialize(self, resume: dict | None = None) -> None:
        """Load and initialize every unit, solve the static equilibrium, exchange initial values.

        ``resume``: a checkpoint (:func:`cosim.checkpoint.read`) whose state the execution then takes, to go on
        from its macro step (:func:`cosim.checkpoint.restore`). A failure once the observers have started
        finishes them (result files closed and renamed into place) before it is raised, and frees the units
        (their unpacked folders go with them), as :meth:`close` does: a failed execution holds nothing."""
        try:
            self._initialize(resume)
        except BaseException:
            self.close()
            raise

    def _initialize(self, resume: dict | None) -> None:
        if resume is not None:
            from .checkpoint import verify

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
        self.wiring = Wiring(self.units, self.links, self.record + self._hidden, self.input_signals)
        self.wiring.exchange(self.start_time)
        if self.system.equilibrium is not None:
            self._solve_equilibrium()
        for unit in self.units.values():
            unit.exit_initialization()
        self.wiring.exchange(self.start_time)
        if self.power or self.system.ports:  # the power-bond check runs with every result (cosim.invariants)
            from .coupling.power import PowerMonitor

            self.monitor = PowerMonitor(self.system.ports, self.infos, self.units, self.wiring.plan)
        self.context = Context(units=self.units, plan=self.wiring.plan, exchange=self.wiring.exchange,
                               clock=self.clock, hooks=Hooks(self.monitor), extrapolation=self.extrapolation,
                               substeps=dict(self.substeps), hinges=list(self.system.hinges))
        self.algorithm.setup(self.context)
        fixed_step = [n for n, i in self.infos.items() if not i.can_handle_variable_step]  # retry halves steps
        self._save_for_retry = (self.discard == "retry" and all(u.can_rollback for u in self.units.values())
                                and any(_may_discard(u) for u in self.units.values()) and not fixed_step)
        self._fixed_step_units = fixed_step
        columns = [f"{u}.{v}" for u, v in self.record]
        units = {f"{u}.{v}": self.infos[u].variables[v].unit for u, v in self.record}
        types = {f"{u}.{v}": self.infos[u].variables[v].type for u, v in self.record}
        enums = {f"{u}.{v}": {value: name for name, value in self.infos[u].variables[v].items}
                 for u, v in self.record if self.infos[u].variables[v].type == "Enumeration"}
        self._record_idx = np.array([self.wiring.slots[r] for r in self.record + self._hidden], dtype=int)
        hidden = [f"{u}.{v}" for u, v in self._hidden]
        every = columns + hidden
        shown = list(range(len(columns)))
        if self.monitor is not None:
            if self.power:
                shown += range(len(every), len(every) + len(self.monitor.columns))
                columns += self.monitor.columns
                units.update(self.monitor.units)
            every += self.monitor.columns
        extra = self.algorithm.extra_columns()  # e.g. hinge power bonds (constraint.py)
        self._extra = bool(extra)
        shown += range(len(every), len(every) + len(extra))
        every += list(extra)
        columns += list(extra)
        units.update(extra)
        self._shown = None if len(shown) == len(every) else np.array(shown, dtype=int)
        self._shown_rows = None if self._shown is None else np.concatenate([[0], self._shown + 1])
        from .invariants import InvariantRecorder

        self._bond_names = [b.name for b in self.monitor.bonds] if self.monitor is not None else []
        self._checker = InvariantRecorder(
            [c for c in every if c.startswith(("hinge.", "bond.")) and c.endswith((".gap", ".power", ".residual"))]
            + self._check_outputs)
        self._checker.start(every, {}, {})
        meta = {"scenario": self.system.name, "method": self.algorithm.describe(), "step": self.step_size,
                "equilibrium": self.equilibrium, "parameters": dict(self.parameters),
                "parameter_sources": dict(self.parameter_sources), "source": str(self.system.source),
                "runtime": self.runtime, "runtimes": dict(self.runtimes), "runtime_requested": self.runtime_requested,
                "unconnected_inputs": dict(self.unconnected_inputs),
                "types": types, "strings": self.wiring.texts.texts}
        if enums:
            meta["enumerations"] = enums
        if getattr(self, "equilibrium_solve", None):
            meta["equilibrium_solve"] = dict(self.equilibrium_solve)
        if self.runtime_notes:  # why a cosim unit ran its pythonfmu build under a native runtime
            meta["runtime_notes"] = dict(self.runtime_notes)
        if self.input is not None:
            meta["input"] = {"table": str(self.input) if isinstance(self.input, (str, Path)) else "DataFrame",
                             "inputs": [f"{x.component}.{x.variable}" for x in self.input_signals]}
        meta.update(self.algorithm.extra_meta())
        for obs in self.observers:
            obs.start(columns, units, meta)
        try:
            if resume is not None:
                from .checkpoint import restore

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

    def _solve_equilibrium(self) -> None:
        """Newton's method (finite-difference Jacobian) on the equilibrium unknowns, in initialization mode."""
        eq = self.system.equilibrium
        unknowns = [split(u) for u in eq.unknowns]
        residuals = [split(r) for r in eq.residuals]
        for comp, var in unknowns + residuals:
            if comp not in self.units or var not in self.infos[comp].variables:
                raise UserError(f"{self.system.source}: equilibrium: no variable {comp}.{var}")
        for name, value in eq.hold.items():
            comp, var = split(name)
            self.units[comp].set_value(var, value)
        x = np.array(eq.guess if eq.guess is not None else [self.units[c].get_value(v) for c, v in unknowns], float)

        def residual(x: np.ndarray) -> np.ndarray:
            for (c, v), xi in zip(unknowns, x):
                self.units[c].set_value(v, float(xi))
            self.wiring.exchange(self.start_time)
            return np.array([self.units[c].get_value(v) for c, v in residuals])

        r = residual(x)
        iterations = 0
        for _ in range(60):
            iterations += 1
            jac = np.empty((len(r), len(x)))
            for j in range(len(x)):
                dx = 1e-7 * max(1e-3, abs(x[j]))
                xp = x.copy()
                xp[j] += dx
                jac[:, j] = (residual(xp) - r) / dx
            step = self._newton_step(jac, r, eq)
            x = x + step
            r = residual(x)
            if np.all(np.abs(step) <= 1e-15 * (1.0 + np.abs(x))) or np.max(np.abs(r)) <= eq.tolerance:
                break
        else:
            raise SimulationError(f"equilibrium solve did not converge: residuals {dict(zip(eq.residuals, r))}")
        self.equilibrium = {name: float(v) for name, v in zip(eq.unknowns, x)}
        worst = float(np.max(np.abs(r))) if len(r) else 0.0
        # how the solve ended: a step below round-off may stop it above its tolerance (said, not hidden)
        self.equilibrium_solve = {"method": "Newton, finite-difference Jacobian", "iterations": iterations,
                                  "max_residual": worst, "tolerance": eq.tolerance, "met": worst <= eq.tolerance,
                                  "residuals": {n: float(v) for n, v in zip(eq.residuals, r)}}
        for name in eq.hold:
            comp, var = split(name)
            if name in self.parameters:
                self.units[comp].set_value(var, self.parameters[name])
            else:
                self.units[comp].set_value(var, start_value(self.infos[comp].variables[var]))

    def _newton_step(self, jac: np.ndarray, r: np.ndarray, eq) -> np.ndarray:
        """The Newton step -J^-1 r of the equilibrium solve. A singular J (condition above 1e14 once its rows and
        columns are scaled to unit maximum), a non-square or non-finite one is a one-line UserError naming the
        unknowns that move no residual and the residuals no unknown moves (with their components), e.g. a free
        body without a spring to ground."""
        finite = bool(jac.size) and bool(np.all(np.isfinite(jac)))
        if finite:  # singularity judged on J with rows and columns scaled to unit max (scale-free)
            scaled = jac / np.maximum(np.max(np.abs(jac), axis=1, keepdims=True), 1e-300)
            scaled = scaled / np.maximum(np.max(np.abs(scaled), axis=0, keepdims=True), 1e-300)
        u, sv, vt = np.linalg.svd(scaled) if finite else (None, None, None)
        if sv is not None and jac.shape[0] == jac.shape[1] and sv[-1] > 1e-14 * sv[0]:
            return np.linalg.solve(jac, -r)
        where = f"{self.system.source}: [equilibrium]"
        if sv is None:
            raise UserError(f"{where}: the residuals are not finite at the guess "
                            f"{dict(zip(eq.unknowns, np.round(r, 12).tolist()))}; give a 'guess' where they are")
        if jac.shape[0] != jac.shape[1]:
            raise UserError(f"{where}: {len(eq.unknowns)} unknown(s) but {len(eq.residuals)} residual(s); give as many "
                            "of each")
        free = np.abs(vt[-1]) > 0.1 * np.max(np.abs(vt[-1]))
        stuck = np.abs(u[:, -1]) > 0.1 * np.max(np.abs(u[:, -1]))

        def named(names: list[str], mask: np.ndarray) -> str:
            picked = [n for n, m in zip(names, mask) if m]
            comps = sorted({split(n)[0] for n in picked})
            return f"{', '.join(picked)} (component{'s' if len(comps) > 1 else ''} {', '.join(comps)})"

        cond = f"{sv[0] / sv[-1]:.3g}" if sv[-1] > 0 else "infinite"
        raise UserError(f"{where}: the equilibrium is singular (Jacobian condition {cond}): "
                        f"a change of the unknowns {named(eq.unknowns, free)} moves no residual, and no unknown moves "
                        f"the residuals {named(eq.residuals, stuck)} (a free body without a spring to ground, or an "
                        "unknown that acts on nothing); choose unknowns that set those residuals")

    # -------------------------------------------------------------- stepping
    def _observe(self, t: float) -> None:
        values = self.wiring.values
        probe = self.__dict__.get("_zeros")
        if probe is None or probe.shape != values.shape:
            probe = self._zeros = np.zeros(values.shape)
        # values . 0 is NaN exactly when a value is not finite (0 * inf = NaN), one cheap call per step
        if not math.isfinite(values @ probe) and not np.all(np.isfinite(values)):
            bad = sorted(((u, v) for (u, v), i in self.wiring.slots.items() if not math.isfinite(values[i])),
                         key=lambda uv: self.wiring.level.get(uv, 0))
            u, v = bad[0]
            more = f"; then also {', '.join(f'{a}.{b}' for a, b in bad[1:5])}" if len(bad) > 1 else ""
            raise SimulationError(f"unit '{u}' returned {values[self.wiring.slots[(u, v)]]} for output '{v}' "
                                  f"at t={t:.9g} s{more}")
        rec = values[self._record_idx]
        if self.monitor is not None:
            rec = np.concatenate([rec, self.monitor.update(t)])
        if self._extra:
            rec = np.concatenate([rec, self.algorithm.extra_values()])
        self._checker.observe(t, rec)
        if self._shown is not None:
            rec = rec[self._shown]
        for obs in self.observers:
            obs.observe(t, rec)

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
            error = SimulationError(str(exc), partial=self.result())
            error.__cause__ = exc
        except Exception as exc:  # noqa: BLE001 - anything else still keeps the rows
            error = SimulationError(f"run failed at t={self.time:.9g} s: {type(exc).__name__}: {exc}",
                                    partial=self.result())
            error.__cause__ = exc
        except BaseException as exc:  # KeyboardInterrupt outside the handlers: files still finished
            error = exc
        self._finish_observers(error)
        if error is not None:
            raise error

    def _finish_observers(self, error: BaseException | None) -> None:
        """Finish every observer, each on its own; then raise the first failure (a SimulationError holding the
        rows so far, chained to ``error``, the run's own failure, whose message it adds) if there was one."""
        failures = []
        for obs in self.observers:
            try:
                obs.finish()
            except Exception as exc:  # noqa: BLE001 - the other observers are finished first
                failures.append(exc)
        if not failures:
            return
        first = failures[0]
        message = str(first) if isinstance(first, CosimError) else f"{type(first).__name__}: {first}"
        if len(failures) > 1:
            message += f" (and {len(failures) - 1} more result file failure(s))"
        if error is not None:
            message += f"; the run had failed before: {error}"
        raise SimulationError(message, partial=self.result()) from (error or first)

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
        paced = k  # the steps since the last pacing point (cosim.realtime: one slice of wall-clock time)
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

    # -------------------------------------------------------------- discard retry, termination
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
        """The master's state between two macro steps as plain values (:mod:`cosim.state`): the time reached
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

    def result(self):
        """The recorded DataFrame so far; ``attrs["terminated"]`` names the unit that ended the run early."""
        df = self.recorder.frame()
        checker = self.__dict__.get("_checker")
        if checker is not None:
            from .invariants import attach, evaluate

            attach(df.attrs, evaluate(checker.values(), df.attrs.get("hinges", {}), self._bond_names, self._energy,
                                      self._limits, dict(self.parameters)))
        if self.terminated is not None:
            df.attrs["terminated"] = dict(self.terminated)
        if self.retries:
            df.attrs["retried_steps"] = self.retries
        if self.isolated_once:  # canBeInstantiatedOnlyOncePerProcess: these ran in a worker process
            df.attrs["isolated_once"] = list(self.isolated_once)
        me = self._me_reports()
        if me:
            df.attrs["model_exchange"] = me
        if self.pacer is not None:
            df.attrs["real_time"] = self.pacer.report()
        return df

    def _me_reports(self) -> dict:
        """Solver, tolerance, work and events of every Model Exchange unit (cosim.me), kept after close."""
        live = {n: u.report() for n, u in self.units.items() if getattr(u.info, "interface", "cs") == "me"
                and u.alive}
        if live:
            self._me_saved = live
        return live or getattr(self, "_me_saved", {})

    def close(self) -> None:
        """Terminate and free every unit (or give it back to the pool). A unit whose fmi2Terminate fails is
        freed all the same; the failure is logged (logger ``cosim.execution``, level INFO) and kept in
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

    def __enter__(self) -> Execution:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _may_discard(unit: Unit) -> bool:
    """Whether ``unit`` may return fmi2Discard (not pythonfmu builds, whose doStep only knows ok/error, nor
    cosim's native units)."""
    return not unit.info.never_discards
