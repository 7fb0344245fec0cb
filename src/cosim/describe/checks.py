"""Pre-run checks of a System: every problem at once, each naming component and variable.

:func:`check` reads only the model descriptions (:class:`~cosim.fmi.unit.ModelInfo`); no FMU is instantiated.
It reports: FMUs that cannot be found or have no FMI 2.0 or 3.0 Co-Simulation or Model Exchange interface
(or not the one the component's ``interface`` asks for), unknown parameter names and
values of the wrong type, connections whose ends do not exist, are not output -> input, differ in type
or in unit (without a converting gain), inputs with more than one source, bad delays, unknown recorded
outputs and equilibrium variables, a non-positive step or a stop time before the start; and, for
information, the inputs left unconnected (with the start values they keep) and the algebraic loops
(direct-feedthrough cycles, solved by fixed-point iteration at every exchange), spelled
``a.y -> b.u -> b.y -> a.u``. :class:`~cosim.run.execution.Execution` runs the same checks before loading.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from ..build import find_fmu
from ..errors import UserError, article, close_matches, did_you_mean
from ..fmi.unit import ModelInfo
from ..fmi.values import RECORDED, coerce
from ..io.inputs import InputSignal, resolve
from ..run.coupling.wiring import Link, feedthrough_cycles, resolve_links, split
from .ranges import range_problem
from .system import System


@dataclass
class UnconnectedInput:
    """An input no connection drives: it keeps ``start`` (its scenario value, else the FMU's start)."""

    name: str
    start: float | int | bool | str | None
    unit: str

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit and self.unit != "1" else ""
        return f"{self.name} = {self.start!r}{unit}"


@dataclass
class Report:
    """Result of :func:`check`: ``problems`` stop a run; ``unconnected`` and ``loops`` are information."""

    system: str
    source: str
    problems: list[str] = field(default_factory=list)
    unconnected: list[UnconnectedInput] = field(default_factory=list)
    loops: list[list[str]] = field(default_factory=list)
    links: list[Link] = field(default_factory=list)
    components: int = 0
    read: int | None = None  # components whose FMU was read (None: all)

    @property
    def ok(self) -> bool:
        return not self.problems

    def format(self) -> str:
        lines = [f"{self.system} ({self.source}): {self.components} components, {len(self.links)} signal connections"]
        if self.problems:
            lines.append(f"{len(self.problems)} problem(s):")
            lines += [f"  {p}" for p in self.problems]
        else:
            lines.append("no problems")
        for loop in self.loops:
            lines.append(f"algebraic loop {' -> '.join(loop)}: solved by fixed-point iteration at every exchange")
        if self.unconnected:
            lines.append(f"{len(self.unconnected)} unconnected input(s) keep their start values:")
            lines += [f"  {u}" for u in self.unconnected]
        elif self.read is not None and self.read < self.components:  # say what the claim covers
            lines.append(f"every input of the {self.read} of {self.components} components whose FMU was read "
                         "is connected")
        else:
            lines.append("every input is connected")
        return "\n".join(lines)


def read_infos(system: System, runtime: str = "python", read=ModelInfo.read
               ) -> tuple[dict[str, ModelInfo], list[str]]:
    """ModelInfo of every component whose FMU can be found and read (by ``read``, e.g. a cache); problems for
    the others. Every file is looked at once (:func:`cosim.build.cache.one_look`)."""
    from ..build.cache import one_look

    search = [system.base_dir] if system.base_dir else []
    infos: dict[str, ModelInfo] = {}
    problems: list[str] = []
    with one_look():
        for c in system.components.values():
            try:
                path = find_fmu(c.fmu, search, runtime)
                interface = getattr(c, "interface", None)
                infos[c.name] = read(path) if interface is None else read(path, interface)
            except UserError as exc:
                problems.append(f"component {c.name}: {exc}")
    return infos, problems


class Overrides(dict):
    """Parameter overrides ('comp.name' or alias -> value) that know where they came from (``origin``, e.g.
    ``--set``), for the messages of :func:`merge_parameters`; a plain dict is named ``parameters``."""

    def __init__(self, values: dict, origin: str) -> None:
        super().__init__(values)
        self.origin = origin


def merge_parameters(system: System, infos: dict[str, ModelInfo], overrides: dict | None = None,
                     ranges: bool = True) -> tuple[dict[str, float | int | bool | str], list[str]]:
    """Scenario parameters updated by ``overrides`` ('comp.name' -> value), each converted to its variable's
    declared type (:func:`cosim.fmi.values.coerce`: text such as '11', 'true' or an enumeration item name is
    accepted; a value that does not fit the type is a problem naming parameter, type and value), every
    numeric value checked against its variable's range (:mod:`cosim.describe.ranges`) unless ``ranges`` is false."""
    merged = {f"{c.name}.{k}": v for c in system.components.values() for k, v in c.parameters.items()}
    origin: dict[str, str] = {}  # of the overridden ones (the others: the scenario file's, named where needed)
    problems: list[str] = []
    aliases = system.aliases  # a user-facing name standing for one or more component parameters
    given = getattr(overrides, "origin", "parameters")
    expanded = {target: (name, value) for name, value in (overrides or {}).items()
                for target in aliases.get(name, [name])}
    for name, (alias, value) in expanded.items():
        comp, var = split(name)
        if comp not in infos:
            if comp in system.components:
                continue  # its FMU is missing: reported already
            hint = did_you_mean(close_matches(name, aliases) or close_matches(comp, system.components))
            problems.append(f"unknown component in parameter {name!r}{hint}")
            continue
        info = infos[comp]
        found = info.variables.get(var)
        if found is None or found.causality not in ("parameter", "input"):
            settable = [n for n, v in info.variables.items() if v.causality in ("parameter", "input")]
            hint = did_you_mean(close_matches(name, [f"{comp}.{c}" for c in settable] + list(aliases)))
            problems.append(f"{comp} ({info.path.name}) has no parameter {var!r}{hint}")
            continue
        merged[name] = value
        origin[name] = given if alias == name else f"{given} {alias}"
    for name, value in list(merged.items()):
        comp, var = split(name)
        if comp not in infos:
            continue
        v = infos[comp].variables.get(var)
        if v is None:
            hint = did_you_mean(close_matches(var, infos[comp].variables))
            problems.append(f"{system.source}: components.{comp}.parameters: {comp} has no variable {var!r}{hint}")
            continue
        try:
            merged[name] = coerce(v, value, f"parameter {name}")
        except UserError as exc:
            problems.append(str(exc))
            continue
        if ranges and v.type in ("Real", "Integer") and isinstance(merged[name], (int, float)):
            why = range_problem(float(merged[name]), v.min, v.max, var in infos[comp].positive)
            if why:
                unit = f" {v.unit}" if v.unit and v.unit != "1" else ""
                source = origin.get(name) or f"components.{comp}.parameters in {system.source}"
                problems.append(f"parameter {name} = {merged[name]!r}{unit} (from {source}): {why}, "
                                f"declared by {infos[comp].path.name}")
    return merged, problems


def hinge_driven(system: System, infos: dict[str, ModelInfo]) -> tuple[set[tuple[str, str]], list[str]]:
    """Inputs the master drives through hinges (force and force-rate inputs), and the hinges' problems."""
    if not getattr(system, "hinges", None):
        return set(), []
    from ..run.coupling.hinge import resolve_hinges

    loaded = [h for h in system.hinges if h.a.component in infos and h.b.component in infos]
    sides, problems = resolve_hinges(loaded, infos)
    driven = {(sd.component, n) for sd in sides for n in [*(sd.force or []), *(sd.force_rate or [])]}
    return driven, problems


def unconnected_inputs(infos: dict[str, ModelInfo], links: list[Link], parameters: dict,
                       driven: set[tuple[str, str]] = frozenset()) -> list[UnconnectedInput]:
    """Inputs driven by no link nor by ``driven`` (hinges); rate inputs of connected inputs are driven by the
    master (extrapolation) and not listed."""
    driven = {ln.dst for ln in links} | set(driven)
    out = []
    for comp, info in infos.items():
        rate_of = {rate: of for of, rate in info.rates.items()}
        for name in info.inputs():
            if (comp, name) in driven or (name in rate_of and (comp, rate_of[name]) in driven):
                continue
            v = info.variables[name]
            start: float | int | bool | str | None = parameters.get(f"{comp}.{name}", v.start)
            if isinstance(start, str) and v.type != "String":  # the FMU's start attribute, in the input's type
                try:
                    start = coerce(v, start)
                except UserError:
                    pass
            out.append(UnconnectedInput(f"{comp}.{name}", start, v.unit))
    return out


def array_elements(info: ModelInfo, name: str) -> list[str]:
    """The element names ``name[1]``, ``name[2]``, ... (row-major) of FMI 3.0 array variable ``name``, in order;
    empty when ``name`` is not an array variable of ``info``."""
    if name in info.variables:
        return []
    return [n for n, v in info.variables.items() if n.startswith(name + "[") and getattr(v, "size", 1) > 1
            and n[len(name)] == "[" and n.endswith("]") and "[" not in n[len(name) + 1:]]


def recorded(infos: dict[str, ModelInfo], names: list[str], extra: list[str] = (), problems: list[str] | None = None
             ) -> list[tuple[str, str]]:
    """The variables a run records: ``names`` then ``extra`` (any causality, any FMI type; a name given
    twice is recorded once), or, when both are empty, every output of every component. A name that is not
    a variable is a problem."""
    problems = [] if problems is None else problems
    if not names:  # FMI 3.0 Clock outputs are left out (Binary is recorded as bytes)
        out = [(c, o) for c, info in infos.items() for o in info.outputs() if info.variables[o].type in RECORDED]
        if not extra:
            return out
    else:
        out = []
    for name in [*names, *extra]:
        comp, var = split(name)
        info = infos.get(comp)
        elements = array_elements(info, var) if info is not None else []
        if elements:  # an FMI 3.0 array by its name: all of its elements, in order
            out += [(comp, e) for e in elements if (comp, e) not in out]
            continue
        if info is None or var not in info.variables:
            near = close_matches(name, [f"{c}.{v}" for c, i in infos.items() for v in i.variables])
            problems.append(f"recorded variable {name!r}: no such variable{did_you_mean(near)}")
        elif info.variables[var].type not in RECORDED:
            problems.append(f"recorded variable {name!r}: is {article(info.variables[var].type)}; recorded types are "
                            f"{', '.join(RECORDED)}")
        elif (comp, var) not in out:
            out.append((comp, var))
    return out


def input_signals(source: object, infos: dict[str, ModelInfo], links: list[Link], driven: set[tuple[str, str]],
                  problems: list[str]) -> list[InputSignal]:
    """The signals of the input table ``source`` (a CSV path or DataFrame; None: no table), checked: a column
    must be an input that no link drives (nor the rate companion the master sets for a linked input, nor a
    hinge: ``driven``). Problems are appended."""
    if source is None:
        return []
    linked = {ln.dst for ln in links}
    linked |= {(c, infos[c].rates[v]) for c, v in linked if c in infos and v in infos[c].rates}
    try:
        return resolve(source, infos, linked | set(driven), problems)
    except UserError as exc:  # the table itself cannot be read
        problems.append(str(exc))
        return []


def fed_by_missing(system: System, infos: dict[str, ModelInfo]) -> set[tuple[str, str]]:
    """Inputs of readable components that a connection, port or hinge would drive from a component whose FMU
    is missing: not "unconnected" (the missing FMU, reported already, is the cause)."""
    missing = set(system.components) - set(infos)
    out = {split(c.target) for c in system.connections if split(c.source)[0] in missing}
    for pc in system.ports:
        for here, there in ((pc.a, pc.b), (pc.b, pc.a)):
            comp, port = split(here)
            if split(there)[0] in missing and comp in infos and port in infos[comp].ports:
                out |= {(comp, v) for v in infos[comp].ports[port].variables.values()}
    for h in getattr(system, "hinges", []):
        for side, other in ((h.a, h.b), (h.b, h.a)):
            if other.component in missing and side.component in infos:
                info = infos[side.component]
                prefix = f"{side.point}." if side.point else None
                out |= {(side.component, n) for n in info.inputs()
                        if n in (side.force or []) + (side.force_rate or []) or (prefix and n.startswith(prefix))}
    return out


def check(system: System, parameters: dict | None = None, input: object = None) -> Report:
    """All problems of ``system`` (with ``parameters`` overrides and the input table ``input``, default the
    scenario's) found from the model descriptions."""
    report = Report(system.name, system.source, components=len(system.components))
    infos, problems = read_infos(system)
    exp = system.experiment
    if not (isinstance(exp.step, (int, float)) and math.isfinite(exp.step) and exp.step > 0):
        problems.append(f"experiment.step: must be a positive number of seconds, got {exp.step}")
    if not (math.isfinite(exp.stop_time) and exp.stop_time > exp.start_time):
        problems.append(f"experiment: stop time {exp.stop_time} s must be after start time {exp.start_time} s")
    merged, pproblems = merge_parameters(system, infos, parameters)
    problems += pproblems
    loaded = set(infos)
    sub = dataclasses.replace(
        system,
        connections=[c for c in system.connections if {split(c.source)[0], split(c.target)[0]} <= loaded
                     or not {split(c.source)[0], split(c.target)[0]} <= set(system.components)],
        ports=[p for p in system.ports if {split(p.a)[0], split(p.b)[0]} <= loaded
               or not {split(p.a)[0], split(p.b)[0]} <= set(system.components)],
    )
    names = {**system.constants, **{k: v for k, v in merged.items() if isinstance(v, (int, float))}}
    try:
        links, lproblems = resolve_links(sub, infos, names)
    except UserError as exc:  # a delay expression that cannot be evaluated
        links, lproblems = [], [str(exc)]
    problems += lproblems
    recorded(infos, system.outputs, (), problems)
    if system.equilibrium is not None:
        for name in [*system.equilibrium.unknowns, *system.equilibrium.residuals, *system.equilibrium.hold]:
            comp, var = split(name)
            if comp in infos and var not in infos[comp].variables:
                problems.append(f"equilibrium: {comp} has no variable '{var}'")
            elif comp not in system.components:
                problems.append(f"equilibrium: no component '{comp}' (in {name!r})")
    by_hinges, hproblems = hinge_driven(system, infos)
    problems += hproblems
    signals = input_signals(input if input is not None else system.input_path(), infos, links, by_hinges, problems)
    report.problems = problems
    report.links = links
    report.read = len(infos)
    driven = by_hinges | {(x.component, x.variable) for x in signals} | fed_by_missing(system, infos)
    report.unconnected = unconnected_inputs(infos, links, merged, driven)
    report.loops = feedthrough_cycles(infos, links)
    return report


def parameter_sources(system: System, overrides: dict | None = None) -> dict[str, str]:
    """Where each parameter value of a run came from, by ``component.variable``: ``"SSP"`` or ``"scenario"``
    (the system's file), the overrides' origin (``"--set"``, or ``"parameters"`` from Python; an alias is
    named: ``"--set vehicle.speed"``). A name absent here ran with its FMU's start value (``"default"``)."""
    kind = "SSP" if str(system.source).endswith(".ssp") else "scenario"
    out = {f"{c.name}.{k}": kind for c in system.components.values() for k in c.parameters}
    given = getattr(overrides, "origin", "parameters")
    for name in overrides or {}:
        for target in system.aliases.get(name, [name]):
            out[target] = given if target == name else f"{given} {name}"
    return out
