"""The checks an execution runs when it is built, before any FMU is loaded: the model descriptions, runtimes,
parameters, links, recorded variables and input table (:class:`Preflight`, a part of
:class:`cosim.run.execution.Execution`), the method's options, its step against the FMUs' capabilities, the
sub-step counts, which components run isolated. Each failure is one line
naming the option, component or file and what to do (:class:`cosim.errors.UserError`)."""

from __future__ import annotations

from pathlib import Path

from ..build.cache import file_key
from ..describe.checks import (
    hinge_driven,
    input_signals,
    merge_parameters,
    parameter_sources,
    read_infos,
    unconnected_inputs,
)
from ..describe.system import System
from ..errors import UserError, close_matches, did_you_mean, unprefixed
from ..fmi.protocol import UnitProtocol
from ..fmi.unit import Unit, once_live
from .config import RunConfig
from .coupling.wiring import Wiring, resolve_links


def problems_message(source: str, problems: list[str]) -> str:
    """One line for one problem; otherwise a count and one indented line per problem."""
    problems = unprefixed(source, problems)  # the path once, not "FILE: FILE: ..."
    if len(problems) == 1:
        return f"{source}: {problems[0]}"
    return f"{source}: " + "\n  ".join([f"{len(problems)} problem(s):", *problems])


def forward_options(algorithm, **given: float | str | None) -> None:
    """The run's method options to ``algorithm`` (an option the method does not have is an error for rtol, atol,
    control and on_residual; min_step and max_step also bound the discard retry)."""
    accepted = algorithm.option_names()
    forward = {}
    for key, value in given.items():
        if value is None:
            continue
        if key not in accepted:
            if key in ("rtol", "atol"):
                raise UserError(f"option {key} applies to variable-step methods (adaptive, ecco), "
                                f"not to {algorithm.name}")
            if key == "control":
                raise UserError(f"option control applies to method 'adaptive', not to {algorithm.name}")
            if key == "on_residual":
                raise UserError(f"option on_residual applies to the hinge methods (constraint), "
                                f"not to {algorithm.name}")
            continue
        forward[key] = value if key in ("control", "on_residual") else float(value)
    if forward:
        algorithm.set_options(**forward)


def check_step_capability(system: System, algorithm, infos: dict) -> None:
    """A variable-step method changes the communication step: refuse (one line) an FMU that declares
    canHandleVariableCommunicationStepSize="false", naming it and the fixed-step methods that can run it."""
    if not algorithm.capabilities.variable_step:
        return
    fixed = [n for n, c in infos.items() if not c.can_handle_variable_step]
    if fixed:
        where = ", ".join(f"{n} ({Path(infos[n].path).name})" for n in fixed)
        raise UserError(f"{system.source}: method {algorithm.name!r} varies the communication step, "
                        f"but component {where} declares canHandleVariableCommunicationStepSize=\"false\"; use a "
                        "fixed-step method (jacobi, jacobi-pc, gauss-seidel)")


def check_substeps(system: System, given: dict[str, int] | None) -> dict[str, int]:
    """Per-component sub-step counts (scenario ``substeps`` overridden by ``given``); 1 is dropped."""
    merged = {c.name: getattr(c, "substeps", 1) for c in system.components.values()}
    for name, n in (given or {}).items():
        if name not in merged:
            raise UserError(f"substeps: unknown component {name!r}{did_you_mean(close_matches(name, merged))}")
        merged[name] = n
    for name, n in merged.items():
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise UserError(f"substeps of {name}: expected a whole number >= 1, got {n!r}")
    return {k: v for k, v in merged.items() if v > 1}


def isolated(system: System, isolate: bool) -> set[str]:
    """The components run in worker processes: all with ``isolate``, else the scenario's ``isolate`` fields."""
    return {n for n, c in system.components.items() if isolate is True or getattr(c, "isolate", False)}


# what the preflight derives from the System, the model descriptions and the names of the parameters set (not their
# values, unless a link delay is an expression of them): kept in a pool for the runs of one structure
_WIRED = ("links", "_extra_record", "record", "_energy", "_limits", "_hidden", "_check_outputs", "input",
          "input_signals", "unconnected_inputs")


def _wired_key(system: System, config: RunConfig, record: list[str] | None, runtime: str, parameters: dict,
               names: dict) -> tuple | None:
    """The pool key of what :data:`_WIRED` names, None where it cannot be kept (an input table given as data)."""
    table = config.input if config.input is not None else system.input_path()
    if table is not None and not isinstance(table, (str, Path)):
        return None
    if table is not None:
        table = file_key(table)
        if table is None:
            return None  # missing (the preflight names it) or just written: read anew
    dynamic = any(isinstance(c.delay, str) for c in system.connections)  # a delay naming parameters
    outputs = config.outputs if config.outputs is not None else system.outputs
    return ("wired", runtime, None if outputs is None else tuple(outputs), tuple(record or ()), table,
            tuple(sorted(parameters)), tuple(sorted(names.items())) if dynamic else None)


class Preflight:
    """What an execution resolves from the model descriptions alone, before loading anything."""

    _plans: dict | None = None

    @property
    def plans(self) -> dict | None:
        """What the pool keeps for runs of this run's structure (:meth:`cosim.fmi.unit.UnitPool.plans`: key ->
        values, added to by the parts of a run), or None without a pool."""
        return self._plans

    def _resolve(self, system: System, config: RunConfig, record: list[str] | None) -> None:
        """The pre-run checks (cosim.describe.checks): every problem at once, from the model descriptions only;
        then what each component runs, the parameters and their sources, the links, the recorded variables, the
        inputs. With a pool, what does not depend on the parameter values is computed once per structure and
        kept in the pool (:meth:`cosim.fmi.unit.UnitPool.plans`): later runs only merge their parameters."""
        from ..build import check_runtime

        self.runtime_requested = runtime = config.runtime
        check_runtime(runtime)  # an unknown runtime: one line (resolved with the model descriptions)
        plans = self._plans = self.pool.plans(system) if self.pool is not None else None
        described = plans.get(("described", runtime)) if plans is not None else None
        if described is None:
            described = self._described(system, runtime)
            if plans is not None:
                plans["described", runtime] = described
        self.__dict__.update(described)
        check_step_capability(system, self.algorithm, self.infos)
        self.parameters, problems = merge_parameters(system, self.infos, config.parameters or {})
        self.parameter_sources = parameter_sources(system, config.parameters)
        names = {**system.constants, **{k: v for k, v in self.parameters.items() if isinstance(v, (int, float))}}
        key = _wired_key(system, config, record, runtime, self.parameters, names) if plans is not None else None
        wired = plans.get(key) if key is not None else None
        if wired is not None:  # kept only when it had no problems
            if problems:
                raise UserError(problems_message(system.source, problems))
            self.__dict__.update(wired)
            self.record, self._hidden = list(self.record), list(self._hidden)  # the kept values stay as kept
            self.unconnected_inputs = dict(self.unconnected_inputs)
            return
        self.links, link_problems = resolve_links(system, self.infos, names)
        problems += link_problems
        self._extra_record = list(record or [])
        self.record = self._record_list(config.outputs if config.outputs is not None else system.outputs, problems)
        if problems:
            raise UserError(problems_message(system.source, problems))
        self._checks_setup()
        by_hinges = hinge_driven(system, self.infos)[0]
        self.input = config.input if config.input is not None else system.input_path()
        self.input_signals = input_signals(self.input, self.infos, self.links, by_hinges, problems)
        if problems:
            raise UserError(problems_message(system.source, problems))
        by_table = {(sig.component, sig.variable) for sig in self.input_signals}
        self.unconnected_inputs = {u.name: u.start for u in unconnected_inputs(
            self.infos, self.links, self.parameters, by_hinges | by_table)}
        if key is not None:
            plans[key] = {name: getattr(self, name) for name in _WIRED}

    def _new_wiring(self) -> Wiring:
        """The exchange plan over the loaded units; with a pool, the previous run's plan renewed
        (:meth:`Wiring.renewed`) when it ran over the very same unit objects, links, records and input signals."""
        record = self.record + self._hidden
        if self.pool is None:
            return Wiring(self.units, self.links, record, self.input_signals)
        kept = self._plans.get(("wiring",))
        units, inputs = tuple(self.units.values()), tuple(self.input_signals)
        if (kept is not None and kept["names"] == tuple(self.units) and len(kept["units"]) == len(units)
                and all(a is b for a, b in zip(kept["units"], units)) and kept["links"] == self.links
                and kept["record"] == record and len(kept["inputs"]) == len(inputs)
                and all(a is b for a, b in zip(kept["inputs"], inputs))):
            return kept["wiring"].renewed(self.units)
        wiring = Wiring(self.units, self.links, record, self.input_signals)
        self._plans["wiring",] = {"wiring": wiring, "names": tuple(self.units), "units": units,
                                  "links": list(self.links), "record": record, "inputs": inputs}
        return wiring

    def _described(self, system: System, runtime: str) -> dict:
        """The model descriptions (UserError naming every component whose FMU cannot be found or read) and what
        each component runs, judged by the content of the FMU loaded (cosim.build.runtime_kind)."""
        from ..build import native_note, resolve_runtime, runtime_kind, summarize_runtimes

        infos, problems = read_infos(system, runtime)  # ModelInfo.read: once per file (with a pool: per structure)
        if problems:
            raise UserError(problems_message(system.source, problems))
        runtimes = {name: runtime_kind(info) for name, info in infos.items()}
        notes: dict[str, str] = {}
        if resolve_runtime(runtime) != "python":
            for name, kind in runtimes.items():
                note = native_note(infos[name]) if kind == "python" else None
                if note:
                    notes[name] = note
        return {"infos": infos, "runtimes": runtimes, "runtime_notes": notes,
                "runtime": summarize_runtimes(runtimes, {n for n, i in infos.items() if i.fmi_version != "2.0"})}

    def _hold_core(self) -> None:
        """Before the first worker starts: pin the master's thread to one core when ``isolate_cores`` asks for it
        (:mod:`cosim.fmi.isolation.cores`; the workers inherit it, :meth:`Execution.close` gives the cores back)."""
        if self.pin is not None:
            return
        from ..fmi.isolation import cores

        self.pin = cores.Pin()
        workers = 1 if self.isolate_shared else len(self.isolated)
        if cores.one_core(self.config.isolate_cores, workers, self.isolate_shared):
            self.pin.hold()

    def _new_unit(self, name: str, info) -> UnitProtocol:
        """The unit of component ``name``: in a worker process when isolated, else from the pool or new."""
        if name not in self.isolated and info.only_once and once_live(info) and not (
                self.pool is not None and self.pool.has_idle(name, info)):
            self.isolated.add(name)  # canBeInstantiatedOnlyOncePerProcess: one instance is live here already
            self.isolated_once.append(name)
        if name in self.isolated:
            from ..fmi.isolation import DEFAULT_CALL_TIMEOUT, DEFAULT_MEMORY_LIMIT, IsolatedUnit

            self._hold_core()

            timeout, memory = self.call_timeout, self.memory_limit  # imported here only: isolation is rare
            shared = self.isolate_shared and name not in self.isolated_once  # one worker for the shared units
            share = next((u for u in self.units.values() if getattr(u, "shared", False) and u.alive), None)
            return IsolatedUnit(info.path, name, info, logging=True,
                                call_timeout=DEFAULT_CALL_TIMEOUT if timeout is None else timeout,
                                memory_limit=DEFAULT_MEMORY_LIMIT if memory is None else memory,
                                share=share if shared else None, shared=shared,
                                capacity=sum(len(self.infos[n].variables) for n in self.isolated) if shared else 0)
        if self.pool is not None:
            return self.pool.take(name, info)
        return Unit(info.path, name, info, logging=True)
