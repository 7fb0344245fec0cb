"""Signal wiring: port expansion, checks, and the ordered value-transfer plan of one exchange.

An *exchange* at a communication point reads outputs and sets inputs in dependency order, so that
outputs with direct feedthrough (declared in each FMU's ModelStructure) see inputs of the same instant.
Order: variable-level graph (output -> connected inputs -> outputs depending on them); levels are
computed by longest path; within a level all gets run first, one batched call per unit, then all sets.
Algebraic loops (cycles of feedthrough) are reported and solved by fixed-point iteration of the plan.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...describe.system import Connection, System
from ...errors import UserError, article, close_matches, did_you_mean
from ...fmi.unit import ModelInfo, RealBlock, TypedBlock, Unit
from ...fmi.values import TextTable
from ...io.inputs import InputSignal
from ..state import State, put
from .delay import DelayLine

if TYPE_CHECKING:
    from ..fastloop import CompiledExchange


@dataclass
class Link:
    """A resolved signal connection; ``delay`` in seconds."""

    src: tuple[str, str]
    dst: tuple[str, str]
    gain: float = 1.0
    offset: float = 0.0
    delay: float = 0.0
    converts: bool = False  # the gain was given explicitly: a declared unit conversion (Connection.converts)


@dataclass(frozen=True)
class GetOp:
    """Read the outputs ``block`` (one fmi2GetReal) into ``values[slots]``."""

    block: RealBlock
    slots: np.ndarray
    kind = "get"

    @property
    def unit(self) -> Unit:
        return self.block.unit


@dataclass(frozen=True)
class SetOp:
    """Set the inputs ``block`` (one fmi2SetReal) to ``gains * values[slots] + offsets``; the entries
    ``(k, link)`` of ``delayed`` take ``values[slots[k]]`` through the delay line of link ``link``."""

    block: RealBlock
    slots: np.ndarray
    gains: np.ndarray
    offsets: np.ndarray
    delayed: tuple[tuple[int, int], ...] = ()
    kind = "set"

    @property
    def unit(self) -> Unit:
        return self.block.unit


@dataclass(frozen=True)
class TypedGetOp:
    """Read the Integer, Enumeration, Boolean or String outputs ``block`` (one FMI call) into
    ``values[slots]`` (String values as codes of ``ExchangePlan.texts``)."""

    block: TypedBlock
    slots: np.ndarray
    text: bool = False  # String values
    kind = "typed-get"

    @property
    def unit(self) -> Unit:
        return self.block.unit


@dataclass(frozen=True)
class TypedSetOp:
    """Set the Integer, Enumeration, Boolean or String inputs ``block`` (one FMI call) to ``values[slots]``
    (same type; no gain, offset or delay)."""

    block: TypedBlock
    slots: np.ndarray
    text: bool = False  # String values
    kind = "typed-set"

    @property
    def unit(self) -> Unit:
        return self.block.unit


@dataclass(frozen=True)
class TableOp:
    """Set the inputs ``block`` (one FMI call, one type) to the input-table signals ``signals`` at time t
    (:mod:`cosim.io.inputs`); runs first in every exchange."""

    block: RealBlock | TypedBlock
    signals: tuple[InputSignal, ...]
    kind = "table"

    @property
    def unit(self) -> Unit:
        return self.block.unit

    def apply(self, t: float) -> None:
        values = [s.at(t) for s in self.signals]
        self.block.set(values if self.signals[0].type == "String" else np.array(values, dtype=float))


@dataclass(frozen=True)
class RateInput:
    """The inputs of one unit that have a rate companion: ``block`` holds the n inputs, then their n
    rates; the delivered value of input i is ``gains[i] * values[slots[i]] + offsets[i]`` (links ``links``)."""

    block: RealBlock
    slots: np.ndarray
    gains: np.ndarray
    offsets: np.ndarray
    links: tuple[int, ...]

    @property
    def unit(self) -> Unit:
        return self.block.unit


@dataclass
class ExchangePlan:
    """Everything an exchange does, resolved once (public: coupling methods and the compiled loop read it).

    ``values`` holds the latest value of every slot (``slots`` maps (component, variable) to its index);
    ``ops`` is the ordered list of batched reads and writes of one exchange (dependency levels, see the
    module docstring); ``rate_inputs`` the inputs whose slope within the step the coupling sets;
    ``delays`` the delay line of every delayed link (by link index); ``loops`` the algebraic loops
    (solved by iterating ``ops``). ``types`` gives the FMI type of every slot; Integer, Enumeration and
    Boolean values are exact floats in ``values``, String values codes of ``texts``. Ops of kind "get" and
    "set" move Real values; "typed-get" and "typed-set" the others; "table" sets inputs from an input table
    (the compiled loop runs "get", "set" and the "table" ops of Real inputs).
    """

    slots: dict[tuple[str, str], int]
    values: np.ndarray
    ops: list[GetOp | SetOp | TypedGetOp | TypedSetOp | TableOp]
    links: list[Link]
    rate_inputs: list[RateInput] = field(default_factory=list)
    delays: dict[int, DelayLine] = field(default_factory=dict)
    loops: list[list[str]] = field(default_factory=list)
    types: dict[tuple[str, str], str] = field(default_factory=dict)
    texts: TextTable = field(default_factory=TextTable)

    def rate_input_of(self, unit: str) -> int | None:
        """Index in ``rate_inputs`` of the entry of ``unit``, or None."""
        for k, r in enumerate(self.rate_inputs):
            if r.unit.name == unit:
                return k
        return None


def split(name: str) -> tuple[str, str]:
    """'component.variable' -> (component, variable); the variable part may contain dots."""
    comp, _, var = name.partition(".")
    return comp, var


def expand_ports(system: System, infos: dict[str, ModelInfo], problems: list[str]) -> list[Connection]:
    """Turn each port pair into causal connections: x, v, a from the body side, f from the element side."""
    out: list[Connection] = []
    for pc in system.ports:
        ends = []
        for ref in (pc.a, pc.b):
            comp, port = split(ref)
            if comp not in infos:
                problems.append(f"port connection {pc.a} -- {pc.b}: no component '{comp}'")
                break
            info = infos[comp]
            if port not in info.ports:
                have = ", ".join(info.ports) or "none"
                problems.append(f"port connection {pc.a} -- {pc.b}: {comp} has no port '{port}' (ports: {have})")
                break
            ends.append((comp, info.ports[port]))
        if len(ends) != 2:
            continue
        kinds = {p.kind for _, p in ends}
        if kinds != {"body", "element"}:
            problems.append(f"port connection {pc.a} -- {pc.b}: ports are both '{ends[0][1].kind}'; "
                            "connect a body port to an element port (body-body joints are hinge constraints)")
            continue
        (bc, body), (ec, elem) = sorted(ends, key=lambda e: e[1].kind != "body")
        for q in ("x", "v", "a"):
            if q in elem.variables:
                if q not in body.variables:
                    problems.append(f"port {ec}.{elem.name} needs '{q}' but {bc}.{body.name} does not provide it")
                    continue
                out.append(Connection(f"{bc}.{body.variables[q]}", f"{ec}.{elem.variables[q]}"))
        if "f" in body.variables:
            if "f" not in elem.variables:
                problems.append(f"port {bc}.{body.name} takes a force but {ec}.{elem.name} gives none")
            else:
                out.append(Connection(f"{ec}.{elem.variables['f']}", f"{bc}.{body.variables['f']}"))
    return out


_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Pow: operator.pow, ast.USub: operator.neg, ast.UAdd: operator.pos}


def evaluate(expr: float | str, names: dict[str, float], where: str) -> float:
    """Evaluate a delay expression such as ``(L + N) / speed`` over ``names`` (arithmetic only)."""
    if isinstance(expr, (int, float)):
        return float(expr)

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.operand))
        if isinstance(node, (ast.Name, ast.Attribute)):
            key = ast.unparse(node)
            if key not in names:
                raise UserError(f"{where}: unknown name '{key}' in expression {expr!r}")
            return float(names[key])
        raise UserError(f"{where}: unsupported syntax in expression {expr!r} (use + - * / ** and names)")

    try:
        return ev(ast.parse(expr, mode="eval"))
    except SyntaxError as exc:
        raise UserError(f"{where}: cannot parse expression {expr!r}: {exc.msg}") from exc


# per structure (the model description objects, the ports and every connection's fields by repr, so bit for bit),
# the checked links of resolve_links that had no problem: (source, target, gain, offset, delay as given, converts)
_LINKS: dict[tuple, tuple] = {}


def resolve_links(system: System, infos: dict[str, ModelInfo], names: dict[str, float]) -> tuple[list[Link], list[str]]:
    """All links (ports expanded) checked against the model descriptions; returns (links, problems).

    A structure checked before without a problem in this process gives its links again (the delays evaluated
    and checked anew over ``names``; any problem there: everything checked anew, for the full list)."""
    key = (tuple((n, id(i)) for n, i in infos.items()), tuple((pc.a, pc.b) for pc in system.ports),
           tuple((c.source, c.target, repr(c.gain), repr(c.offset), repr(c.delay), getattr(c, "converts", False))
                 for c in system.connections))
    kept = _LINKS.get(key)
    if kept is not None and all(a is b for a, b in zip(kept[0], infos.values())):
        links = []
        for src, dst, gain, offset, expr, converts in kept[1]:
            delay = (float(expr) if isinstance(expr, (int, float)) else
                     evaluate(expr, names, f"connection {src[0]}.{src[1]} -> {dst[0]}.{dst[1]}: delay"))
            if delay < 0 or not math.isfinite(delay):
                break
            links.append(Link(src, dst, gain, offset, delay, converts))
        else:
            return links, []
    links, problems, delays = _resolve_links(system, infos, names)
    if not problems:
        if len(_LINKS) > 64:  # many structures in one process (a test session): start again
            _LINKS.clear()
        _LINKS[key] = (tuple(infos.values()), tuple((ln.src, ln.dst, ln.gain, ln.offset, d, ln.converts)
                                                    for ln, d in zip(links, delays)))
    return links, problems


def _resolve_links(system: System, infos: dict[str, ModelInfo], names: dict[str, float]
                   ) -> tuple[list[Link], list[str], list[float | str]]:
    """:func:`resolve_links` without the kept structures; the delays as given (number or expression) too."""
    problems: list[str] = []
    given: list[float | str] = []
    conns = expand_ports(system, infos, problems) + list(system.connections)
    links: list[Link] = []
    sources: dict[tuple[str, str], str] = {}
    for c in conns:
        ok = True
        ends = []
        for ref, want in ((c.source, "output"), (c.target, "input")):
            comp, var = split(ref)
            if comp not in infos:
                problems.append(f"connection {c.source} -> {c.target}: no component '{comp}'")
                ok = False
                continue
            v = infos[comp].variables.get(var)
            if v is None:
                hint = did_you_mean(close_matches(var, infos[comp].variables), parenthesized=True)
                problems.append(f"connection {c.source} -> {c.target}: {comp} has no variable '{var}'{hint}")
                ok = False
                continue
            allowed = ("output",) if want == "output" else ("input", "parameter")
            if v.causality not in allowed:
                problems.append(f"connection {c.source} -> {c.target}: {ref} is {article(v.causality)}, "
                                f"expected {article(want)}")
                ok = False
            ends.append(v)
        if len(ends) == 2:
            problem = _type_problem(c, ends[0].type, ends[1].type)
            if problem:
                problems.append(f"connection {c.source} -> {c.target}: {problem}")
                ok = False
        if not ok:
            continue
        src, dst = split(c.source), split(c.target)
        if ends[0].unit and ends[1].unit and ends[0].unit != ends[1].unit and not getattr(c, "converts", False):
            problems.append(f"connection {c.source} -> {c.target}: units differ ({c.source} is {ends[0].unit}, "
                            f"{c.target} is {ends[1].unit}); declare the conversion with an explicit gain "
                            "(gain = 1.0 where the numbers carry over as they are)")
        if dst in sources:
            problems.append(f"input {c.target} has two sources: {sources[dst]} and {c.source}")
            continue
        sources[dst] = c.source
        delay = evaluate(c.delay, names, f"connection {c.source} -> {c.target}: delay")
        if delay < 0 or not math.isfinite(delay):
            problems.append(f"connection {c.source} -> {c.target}: delay {delay} s must be finite and >= 0")
        links.append(Link(src, dst, c.gain, c.offset, delay, getattr(c, "converts", False)))
        given.append(c.delay)
    return links, problems, given


def _type_problem(c: Connection, src: str, dst: str) -> str:
    """Why a connection of an output of FMI type ``src`` to an input of type ``dst`` cannot be made ('' if it
    can): the same type, or Integer to Real (the integer as the exact float64, then gain and offset). Gain,
    offset and delay apply to Real targets only."""
    if src != dst and (src, dst) != ("Integer", "Real"):
        return (f"types differ ({c.source} is {src}, {c.target} is {dst}); connect the same type, "
                "or Integer to Real")
    if dst != "Real" and (c.gain != 1.0 or c.offset != 0.0 or c.delay not in (0, 0.0)):
        return f"gain, offset and delay apply to Real connections; {c.target} is {dst}"
    return ""


def feedthrough_cycles(infos: dict[str, ModelInfo], links: list[Link]) -> list[list[str]]:
    """Direct-feedthrough cycles (algebraic loops) of undelayed links, each spelled in signal-flow order
    output -> input -> output -> input, e.g. ``['a.y', 'b.u', 'b.y', 'a.u']`` (a.u feeds a.y again)."""
    edges: dict[tuple[str, str], list[tuple[tuple[str, str], tuple[str, str]]]] = {}
    for ln in links:
        if ln.delay != 0.0 or ln.dst[0] not in infos:
            continue
        for out in infos[ln.dst[0]].dependents(ln.dst[1]):
            edges.setdefault(ln.src, []).append((ln.dst, (ln.dst[0], out)))
    cycles: dict[tuple[str, ...], list[str]] = {}
    state: dict[tuple[str, str], int] = {}  # 1 on the stack, 2 done

    def visit(node: tuple[str, str], path: list[tuple[str, str]]) -> None:
        state[node] = 1
        path.append(node)
        for via, nxt in edges.get(node, []):
            if state.get(nxt) == 1:
                nodes = path[path.index(nxt):]
                spelled = []
                for k, n in enumerate(nodes):
                    spelled.append(f"{n[0]}.{n[1]}")
                    if k + 1 < len(nodes):
                        inp = next(v for v, m in edges[n] if m == nodes[k + 1])
                        spelled.append(f"{inp[0]}.{inp[1]}")
                spelled.append(f"{via[0]}.{via[1]}")
                key = min(tuple(spelled[i:] + spelled[:i]) for i in range(0, len(spelled), 2))
                cycles.setdefault(key, list(key))
            elif nxt not in state:
                visit(nxt, path)
        path.pop()
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    return list(cycles.values())


def requests_ahead(ops: list) -> dict[int, list]:
    """At the first of every run of consecutive gets in ``ops``, the ``request`` methods of its blocks that have
    one (isolated units, :meth:`cosim.fmi.isolation.proxy.IsolatedBlock.request`): asked all before the first
    get waits, the workers of one dependency level answer in parallel. Empty when no unit is isolated."""
    ahead: dict[int, list] = {}
    start = None
    for k, op in enumerate(ops):
        if op.kind not in ("get", "typed-get"):
            start = None
            continue
        start = k if start is None else start
        request = getattr(op.block, "request", None)
        if request is not None:
            ahead.setdefault(start, []).append(request)
    return {k: r for k, r in ahead.items() if len(r) > 1}


def worker_exchange(ops: list, n: int) -> Callable[[np.ndarray], None] | None:
    """The exchange ``ops`` over ``n`` slots run whole by the worker process serving all their units
    (``isolate_shared``: one round trip instead of one per dependency level), or None
    (:meth:`cosim.fmi.isolation.proxy.IsolatedBlock.worker_exchange`)."""
    make = getattr(ops[0].block, "worker_exchange", None) if ops else None
    return make(ops, n) if make is not None else None


# per structure (the units' names and model description objects, the links' ends and whether each is delayed, the
# slots in order), the levels and feedthrough cycles Wiring._levels derived: a function of the model descriptions
# (ModelInfo.read hands the same read-only object for an unchanged file) and of those, so kept per process
_LEVELS: dict[tuple, tuple] = {}


class Wiring:
    """The compiled exchange plan over loaded units; all transfers are batched per unit and level.

    ``values`` holds the latest value of every source or recorded output (slot per variable).
    """

    def __init__(self, units: dict[str, Unit], links: list[Link], record: list[tuple[str, str]],
                 inputs: list[InputSignal] = ()) -> None:
        self.units = units
        self.links = links
        self.inputs = list(inputs)
        slots: dict[tuple[str, str], int] = {}
        for ln in links:
            slots.setdefault(ln.src, len(slots))
        for r in record:
            slots.setdefault(r, len(slots))
        self.slots = slots
        self.types = {ref: self._type(ref) for ref in slots}
        self.texts = TextTable()
        self.values = np.zeros(len(slots))
        self.loops = self._levels()
        self.delays = {i: DelayLine(ln.delay) for i, ln in enumerate(links) if ln.delay > 0}
        self._compile()
        self._compiled: CompiledExchange | None | bool = None  # built at the first exchange (False: none)

    def renewed(self, units: dict[str, Unit]) -> Wiring:
        """This wiring for a new run over the very same unit objects (a pool's units, reset by fmi2Reset): the
        levels, loops and batched operations kept (their blocks belong to those units), the values zero and the
        delay lines and String texts new, as a wiring built anew has them."""
        new = object.__new__(Wiring)
        new.__dict__.update(self.__dict__)
        new.units = units
        new.texts = TextTable()
        new.values = np.zeros(len(self.slots))
        new.delays = {i: DelayLine(ln.delay) for i, ln in enumerate(self.links) if ln.delay > 0}
        new._compiled = self._compiled.over(new.values) if self._compiled else self._compiled  # same ops, new slots
        new.plan = ExchangePlan(slots=self.slots, values=new.values, ops=self.plan.ops, links=self.links,
                                rate_inputs=self.plan.rate_inputs, delays=new.delays, loops=self.loops,
                                types=self.types, texts=new.texts)
        return new

    def _levels(self) -> list[list[str]]:
        """Longest-path levels of the outputs; returns the feedthrough cycles (algebraic loops).

        Delayed links order the plan like undelayed ones (a delayed input is set after its source is
        read, so a delay shorter than the step interpolates the current sample); a cycle is only an
        algebraic loop if none of its links is delayed, and back edges just end the level recursion.
        """
        infos = tuple(u.info for u in self.units.values())
        key = (tuple(self.units), tuple(map(id, infos)), tuple((ln.src, ln.dst, ln.delay != 0.0) for ln in self.links),
               tuple(self.slots))
        kept = _LEVELS.get(key)
        if kept is not None and all(a is b for a, b in zip(kept[0], infos)):
            self.level = kept[1]
            return [list(c) for c in kept[2]]
        feeds: dict[tuple[str, str], Link] = {ln.dst: ln for ln in self.links}
        level: dict[tuple[str, str], int] = {}
        visiting: set[tuple[str, str]] = set()

        def out_level(node: tuple[str, str]) -> int:
            if node in level:
                return level[node]
            if node in visiting:
                return 0
            visiting.add(node)
            unit, var = node
            lv = 0
            for inp in self.units[unit].info.output_depends(var):
                ln = feeds.get((unit, inp))
                if ln is not None:
                    lv = max(lv, out_level(ln.src) + 1)
            visiting.discard(node)
            level[node] = lv
            return lv

        for node in self.slots:
            out_level(node)
        self.level = level
        loops = feedthrough_cycles({n: u.info for n, u in self.units.items()}, self.links)
        if len(_LEVELS) > 64:  # many structures in one process (a test session): start again
            _LEVELS.clear()
        _LEVELS[key] = (infos, level, [list(c) for c in loops])  # the infos held: their ids stay theirs
        return loops

    def _compile(self) -> None:
        n_levels = max(self.level.values(), default=0) + 1
        gets: list[dict[tuple[str, str], list[str]]] = [dict() for _ in range(n_levels)]
        sets: list[dict[tuple[str, str], list[int]]] = [dict() for _ in range(n_levels)]
        for (unit, var), lv in sorted(self.level.items(), key=lambda kv: kv[1]):
            gets[lv].setdefault((unit, self.types[(unit, var)]), []).append(var)
        for i, ln in enumerate(self.links):
            lv = self.level[ln.src]
            sets[lv].setdefault((ln.dst[0], self._type(ln.dst)), []).append(i)
        ops: list[GetOp | SetOp | TypedGetOp | TypedSetOp | TableOp] = []
        tables: dict[tuple[str, str], list[InputSignal]] = {}
        for sig in self.inputs:
            tables.setdefault((sig.component, sig.type), []).append(sig)
        for (unit, _), sigs in tables.items():
            ops.append(TableOp(self.units[unit].block([x.variable for x in sigs]), tuple(sigs)))
        for lv in range(n_levels):
            for (unit, kind), names in gets[lv].items():
                block = self.units[unit].block(names)
                slots = np.array([self.slots[(unit, n)] for n in names], dtype=int)
                ops.append(GetOp(block, slots) if kind == "Real" else
                           TypedGetOp(block, slots, kind in ("String", "Binary")))
            for (unit, kind), idx in sets[lv].items():
                block = self.units[unit].block([self.links[i].dst[1] for i in idx])
                src = np.array([self.slots[self.links[i].src] for i in idx], dtype=int)
                if kind != "Real":
                    ops.append(TypedSetOp(block, src, kind == "String"))
                    continue
                gain = np.array([self.links[i].gain for i in idx])
                off = np.array([self.links[i].offset for i in idx])
                delayed = tuple((k, i) for k, i in enumerate(idx) if self.links[i].delay > 0)
                ops.append(SetOp(block, src, gain, off, delayed))
        self.plan = ExchangePlan(slots=self.slots, values=self.values, ops=ops, links=self.links,
                                 rate_inputs=self._rate_inputs(), delays=self.delays, loops=self.loops,
                                 types=self.types, texts=self.texts)
        self.input_blocks = {op.unit.name: op for op in ops if isinstance(op, SetOp)}
        self._ahead = requests_ahead(ops)
        self._worker = worker_exchange(ops, len(self.values))


    def _type(self, ref: tuple[str, str]) -> str:
        return self.units[ref[0]].info.variables[ref[1]].type

    def _rate_inputs(self) -> list[RateInput]:
        """Per unit, the linked inputs that have a rate companion (declared in the unit's annotations). A delayed
        link is left out: the exchange delivers its delayed value, held over the step (rate input at its start
        value), since the extrapolation's history holds undelayed values."""
        groups: dict[str, list[int]] = {}
        for i, ln in enumerate(self.links):  # Integer sources are not extrapolated: held, as set at exchanges
            if (ln.dst[1] in self.units[ln.dst[0]].info.rates and ln.delay == 0
                    and self.types[ln.src] == "Real"):
                groups.setdefault(ln.dst[0], []).append(i)
        out = []
        for name, idx in groups.items():
            unit = self.units[name]
            inputs = [self.links[i].dst[1] for i in idx]
            block = unit.block(inputs + [unit.info.rates[x] for x in inputs])
            out.append(RateInput(block, np.array([self.slots[self.links[i].src] for i in idx], dtype=int),
                                 np.array([self.links[i].gain for i in idx]),
                                 np.array([self.links[i].offset for i in idx]), tuple(idx)))
        return out

    def exchange(self, t: float, tol: float = 1e-12, max_iter: int = 100,
                 hold: tuple[np.ndarray, np.ndarray] | None = None) -> int:
        """Transfer all values at time ``t``; returns iterations used (more than 1 only with loops).

        ``hold = (mask, guess)`` replaces the slots where ``mask`` is true by ``guess`` instead of the
        units' outputs (Gauss-Seidel: predictions for units not yet stepped).

        Without ``hold``, with the default tolerances, the plan runs in C where the compiled loop could run it
        (:class:`~cosim.run.fastloop.CompiledExchange`: same calls, same arithmetic), else in Python.
        """
        if hold is None and tol == 1e-12 and max_iter == 100:
            fast = self._compiled
            if fast is None:
                from ..fastloop import compiled_exchange

                fast = self._compiled = compiled_exchange(self) or False
            if fast:
                return fast(t)
        for it in range(1, max_iter + 1):
            before = self.values.copy() if self.loops else None
            self._run_plan(t, hold)
            if before is None:
                return 1
            if np.all(np.abs(self.values - before) <= tol * (1.0 + np.abs(self.values))):
                return it
        raise UserError(f"algebraic loop {' -> '.join(self.loops[0])} did not converge in {max_iter} iterations")

    def _run_plan(self, t: float, hold: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        values = self.values
        if hold is None and self._worker is not None:
            self._worker(values)
            return
        ahead = self._ahead
        for k, op in enumerate(self.plan.ops):
            if ahead and k in ahead:
                for request in ahead[k]:
                    request()
            kind = op.kind
            if kind == "get":
                idx = op.slots
                values[idx] = op.block.get()
                if hold is not None:
                    held = idx[hold[0][idx]]
                    values[held] = hold[1][held]
            elif kind == "set":
                gain, off, src = op.gains, op.offsets, op.slots
                out = gain * values[src] + off
                for k, i in op.delayed:
                    out[k] = gain[k] * self.delays[i].value(t, values[src[k]]) + off[k]
                op.block.set(out)
            elif kind == "table":
                op.apply(t)
            else:  # discrete values are never predicted (hold): a unit not stepped yet gives its value at t
                self._typed(op)

    def _typed(self, op: TypedGetOp | TypedSetOp) -> None:
        """One typed op: Integer, Enumeration and Boolean values as exact floats, String values as codes."""
        text = op.text
        if op.kind == "typed-get":
            got = op.block.get()
            self.values[op.slots] = [self.texts.code(v) for v in got] if text else got
        else:
            vals = self.values[op.slots]
            op.block.set([self.texts.text(v) for v in vals] if text else vals)

    def get_state(self) -> State:
        """The slot values, the delay lines' samples (per link index: times in s, values) and the String texts."""
        return {"values": self.values.copy(), "texts": list(self.texts.texts),
                "delays": {str(i): [np.array(d.t, dtype=float), np.array(d.u, dtype=float)]
                           for i, d in self.delays.items()}}

    def set_state(self, state: State) -> None:
        """In place: the plan, the compiled loop and the observers hold these objects."""
        put(self.values, state["values"], "wiring values")
        if set(state["delays"]) != {str(i) for i in self.delays}:
            raise ValueError(f"wiring: saved delay lines {sorted(state['delays'])}, expected {sorted(self.delays)}")
        for i, line in self.delays.items():
            t, u = state["delays"][str(i)]
            line.t.clear()
            line.u.clear()
            line.t.extend(float(x) for x in t)
            line.u.extend(float(x) for x in u)
        self.texts.texts[:] = []
        self.texts._codes.clear()
        for text in state["texts"]:
            self.texts.code(text)

    def input_value(self, link_index: int) -> float:
        """Current value delivered by link ``link_index`` (after gain and offset)."""
        ln = self.links[link_index]
        return ln.gain * self.values[self.slots[ln.src]] + ln.offset
