"""Straight-line Python of a unit's traced equations: the fast path of the Python runtime.

The same expression graph the native build turns into C (:mod:`cosim_units.description`) is written as
Python source, one local assignment per traced operation, in the order Python evaluated the unit's
functions, and compiled once per class and process. Executing it performs exactly the operations of
the unit's own ``outputs``/``derivatives`` (same IEEE results, no dictionary building per call), so it is
a faster way to run the same functions, not a second implementation. A unit that cannot be traced (see
docs/native.md) keeps running its functions directly.

Specialisation (:func:`static_nodes`, :class:`Specialised`): a ``m.where`` whose condition depends only on
choices, fixed (non-tunable) parameters and numbers has the same outcome for a whole run. The Python runtime
compiles one variant of the equations per outcome of those conditions (its *key*), in which each such select
is replaced by its chosen operand, so the unused branch is not computed at all; the native build puts the
branches in if/else blocks (:func:`guards`). A select returns its chosen operand unchanged, so the variants
give exactly the numbers of the full equations.

Output groups (:func:`output_groups`, the grouping of both runtimes): the outputs that read no input (positions,
velocities: of the states and parameters only) and those that do. ``_outputs(r, x, t, C, T, groups)`` computes
the groups of the bit mask ``groups``, each as the straight-line code of its own outputs (as the native build's
``cs_outputs``), so an output has the same bits whichever groups are computed, and whenever. The Python runtime
(:class:`cosim_units.form.FormUnit`) computes a group only when one of its outputs is read and the group is out
of date: a set invalidates the groups reading what it sets, a step those reading the states or the time.
"""

from __future__ import annotations

import math
from typing import Any

from . import primitives

_BINARY = {"add": "+", "sub": "-", "mul": "*", "div": "/", "pow": "**"}
_COMPARE = {"lt": "<", "le": "<=", "gt": ">", "ge": ">=", "eq": "==", "ne": "!="}
# C name (as recorded by the tracer) -> Python expression of the float function
_FUNCS = {"fabs": "abs", "floor": "_floor", "ceil": "_ceil"}


def _literal(x: float) -> str:
    if math.isnan(x):
        return "_nan"
    if math.isinf(x):
        return "_inf" if x > 0 else "(-_inf)"
    return f"({x!r})"


def _expr(node: Any, ref) -> str:
    op, args = node.op, node.args
    if op == "const":
        return _literal(node.value)
    if op in ("p", "u"):
        return f"r[{node.value}]"
    if op == "x":
        return f"x[{node.value}]"
    if op == "c":
        return f"C[{node.value}]"
    if op == "t":
        return "t"
    if op in _BINARY:
        return f"{ref(args[0])} {_BINARY[op]} {ref(args[1])}"
    if op == "neg":
        return f"-{ref(args[0])}"
    if op in _COMPARE:
        return f"(1.0 if {ref(args[0])} {_COMPARE[op]} {ref(args[1])} else 0.0)"
    if op == "select":
        return f"({ref(args[1])} if {ref(args[0])} != 0.0 else {ref(args[2])})"
    if args and isinstance(args[0], tuple) and args[0][0] == "table":
        name = op[3:] if op.startswith("cs_") else op
        rest = ", ".join(ref(a) for a in args[1:])
        return f"_p.{name}(T[{args[0][1]}], {rest})"
    return f"{_FUNCS.get(op, '_m.' + op)}({', '.join(ref(a) for a in args)})"


def reachable(nodes: list[Any], roots: list[int]) -> list[int]:
    """Indices of the nodes ``roots`` depend on, in graph (evaluation) order (C twin generator too)."""
    seen: set[int] = set()
    stack = list(roots)
    while stack:
        i = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        stack.extend(a for a in nodes[i].args if isinstance(a, int))
    return sorted(seen)


def _is_table_call(node: Any) -> bool:
    return bool(node.args) and isinstance(node.args[0], tuple) and node.args[0][0] == "table"


def static_nodes(ug: Any) -> list[bool]:
    """Per node: its value depends only on numbers, choices and fixed (non-tunable) parameters, so it is the
    same from the end of initialization to the end of the run (table calls are not: they are not folded)."""
    reals = ug.spec.reals
    out: list[bool] = []
    for node in ug.graph.nodes:
        op = node.op
        if op in ("const", "c"):
            out.append(True)
        elif op == "p":
            out.append(not reals[node.value].tunable)
        elif op in ("u", "x", "t") or _is_table_call(node):
            out.append(False)
        else:
            out.append(all(out[a] for a in node.args))
    return out


def static_conditions(ug: Any, roots: list[int]) -> list[int]:
    """The static select conditions among the nodes ``roots`` depend on (graph order)."""
    nodes = ug.graph.nodes
    static = static_nodes(ug)
    return sorted({nodes[i].args[0] for i in reachable(nodes, roots)
                   if nodes[i].op == "select" and static[nodes[i].args[0]] and not static[i]})


def guards(ug: Any, roots: list[int]) -> dict[int, frozenset[tuple[int, bool]]]:
    """Under which outcomes of the static conditions each node reachable from ``roots`` is needed: node ->
    literals (condition node, outcome), all of which must hold (empty: always). A node needed under two
    guards gets the literals they share (computed in a few more cases than needed, never too few)."""
    nodes = ug.graph.nodes
    static = static_nodes(ug)
    need: dict[int, frozenset[tuple[int, bool]]] = {r: frozenset() for r in roots}
    for i in reversed(reachable(nodes, roots)):
        g = need.get(i)
        if g is None:
            continue
        node = nodes[i]
        cond = node.args[0] if node.op == "select" and static[node.args[0]] and not static[i] else None
        for k, a in enumerate(node.args):
            if not isinstance(a, int):
                continue
            ga = g
            if cond is not None and k > 0:
                ga = g | {(cond, k == 1)}
            old = need.get(a)
            need[a] = ga if old is None else old & ga
    return need


def _chosen(nodes: list[Any], static: list[bool], outcome: dict[int, bool], i: int) -> int:
    """Node ``i`` with every select on a static condition of known ``outcome`` replaced by its chosen operand."""
    while True:
        node = nodes[i]
        if node.op != "select" or node.args[0] not in outcome or static[i]:
            return i
        i = node.args[1] if outcome[node.args[0]] else node.args[2]


_LEAVES = ("const", "p", "u", "x", "c", "t")
_INLINE_DEPTH = 24  # nesting limit of an inlined expression (the parser allows about 200 parentheses)


def output_groups(ug: Any) -> tuple[list[list[int]], list[int], int]:
    """The output groups of a traced unit: (value references of each group's outputs, per real the bit mask
    of the groups whose equations read it, the mask of the groups a step changes: those reading a state or
    the time, and group 1, the states' own outputs, when the unit has states). Group 1 (bit 1) holds the
    outputs reading no input, group 2 (bit 2) the others; a unit with outputs of one kind only has one.
    Both runtimes group by this function (C: cosim.build.native.codegen, ``cs_out_group``/``cs_reads``/
    ``CS_STEP_GROUPS``; Python: :class:`cosim_units.form.FormUnit`)."""
    nodes = ug.graph.nodes
    reads_input: list[bool] = []  # per node: an input among the nodes it depends on (operands come first)
    for node in nodes:
        reads_input.append(node.op == "u" or any(reads_input[a] for a in node.args if isinstance(a, int)))
    free, driven = [], []
    for vr, idx in ug.outputs.items():
        (driven if reads_input[idx] else free).append(vr)
    groups = [g for g in (free, driven) if g] or [[]]
    reads = [0] * len(ug.spec.reals)
    step = 1 if ug.spec.states else 0
    for g, vrs in enumerate(groups):
        for i in reachable(nodes, [ug.outputs[v] for v in vrs]):
            if nodes[i].op in ("p", "u"):
                reads[nodes[i].value] |= 1 << g
            elif nodes[i].op in ("x", "t"):
                step |= 1 << g
    return groups, reads, step


def _specialised_body(nodes: list[Any], static: list[bool], outcome: dict[int, bool], roots: list[int],
                      lines: list[str], indent: str = "    ", stage: dict[int, int] | None = None) -> list[int]:
    """Assignments (appended to ``lines``) of the nodes the roots need under ``outcome``; the roots' nodes.

    A node used once (and a number, wherever used) is written into the expression that uses it instead of
    getting a local of its own: the same operations on the same operands, so the same IEEE results, with fewer
    stores and loads. The operands of a select on a run-time condition always get their local (both branches
    are computed, as the full equations compute them), and so does every root. ``stage`` (input position -> its
    rate's) reads those inputs at the stage time ``s``: ``(r[i] + r[k] * s)``, the arithmetic of cs_stage."""
    pick: dict[int, int] = {}

    def chosen(a: int) -> int:
        return pick.setdefault(a, _chosen(nodes, static, outcome, a))

    out = [chosen(r) for r in roots]
    seen: set[int] = set()
    stack = list(out)
    uses: dict[int, int] = {}
    while stack:
        i = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        for a in nodes[i].args:
            if isinstance(a, int):
                c = chosen(a)
                uses[c] = uses.get(c, 0) + 1
                stack.append(c)
    keep = set(out)
    for i in seen:
        if nodes[i].op == "select":
            keep.update(chosen(a) for a in nodes[i].args if isinstance(a, int))
    text: dict[int, str] = {}
    depth: dict[int, int] = {}

    def ref(a: int) -> str:
        return text.get(chosen(a), f"t{chosen(a)}")

    for i in sorted(seen):
        node = nodes[i]
        expr = _expr(node, ref)
        if stage and node.op == "u" and node.value in stage:
            expr = f"(r[{node.value}] + r[{stage[node.value]}] * s)"
        d = 1 + max((depth.get(chosen(a), 0) for a in node.args if isinstance(a, int)), default=0)
        inline = i not in keep and (node.op == "const" or (uses.get(i, 0) == 1 and d <= _INLINE_DEPTH))
        if inline:
            text[i] = expr if node.op in _LEAVES else f"({expr})"
            depth[i] = d
        else:
            lines.append(f"{indent}t{i} = {expr}")
    return out


def source(ug: Any, outcome: dict[int, bool] | None = None) -> str:
    """Python source of ``_outputs(r, x, t, C, T, groups=all)`` (writes the outputs of the groups of bit mask
    ``groups``, :func:`output_groups`, into r) and ``_derivs(r, x, t, C, T, s=0.0) -> list`` (the inputs with
    a rate at stage time s within the step, u + u_rate * s), specialised on ``outcome`` (static condition node
    -> its outcome; None or empty: the full equations)."""
    nodes = ug.graph.nodes
    static = static_nodes(ug)
    outcome = outcome or {}
    groups = output_groups(ug)[0]
    lines = [f"def _outputs(r, x, t, C, T, groups={(1 << len(groups)) - 1}):"]
    for g, vrs in enumerate(groups):
        lines.append(f"    if groups & {1 << g}:")
        outs = _specialised_body(nodes, static, outcome, [ug.outputs[v] for v in vrs], lines, " " * 8)
        lines.extend(f"        r[{vr}] = t{idx}" for vr, idx in zip(vrs, outs))
        if not vrs:
            lines.append("        pass")
    lines.append("    return None")
    lines.append("def _derivs(r, x, t, C, T, s=0.0):")
    reals = ug.spec.reals
    names = [v.name for v in reals]
    stage = {names.index(v.rate_of): k for k, v in enumerate(reals) if v.rate_of}
    ders = _specialised_body(nodes, static, outcome, list(ug.derivatives), lines, stage=stage)
    lines.append("    return [" + ", ".join(f"t{i}" for i in ders) + "]")
    return "\n".join(lines) + "\n"


def key_source(ug: Any, conditions: list[int]) -> str:
    """Python source of ``_key(r, C) -> tuple[bool, ...]``: the outcomes of the static ``conditions``."""
    nodes = ug.graph.nodes
    lines = ["def _key(r, C):"]
    for i in reachable(nodes, conditions):
        lines.append(f"    t{i} = {_expr(nodes[i], lambda a: f't{a}')}")
    lines.append("    return (" + "".join(f"t{i} != 0.0, " for i in conditions) + ")")
    return "\n".join(lines) + "\n"


def _namespace() -> dict[str, Any]:
    return {"_m": math, "_p": primitives, "_nan": math.nan, "_inf": math.inf, "_isfinite": math.isfinite,
            "_floor": lambda v: float(math.floor(v)), "_ceil": lambda v: float(math.ceil(v))}


def _compile(text: str, name: str, *names: str) -> tuple[Any, ...]:
    namespace = _namespace()
    exec(compile(text, f"<cosim unit {name}>", "exec"), namespace)  # noqa: S102 - our own code
    return tuple(namespace[n] for n in names)


_TERMS = 24  # products per statement of a propagation sum (a flat sum of thousands nests too deep to compile)


def _sums(rows: list[list[tuple[float, str]]], skip_zeros: bool, indent: str) -> list[str]:
    """Assignments ``o<i> = 0.0 + c v + ...`` of each row of (coefficient, operand) terms, left to right."""
    lines = []
    for i, row in enumerate(rows):
        terms = [f"{_literal(c)} * {v}" for c, v in row if not (skip_zeros and c == 0.0)]
        if not terms:
            lines.append(f"{indent}o{i} = 0.0")
        acc = "0.0"
        for k in range(0, len(terms), _TERMS):
            lines.append(f"{indent}o{i} = {acc} + {' + '.join(terms[k:k + _TERMS])}")
            acc = f"o{i}"
    return lines


def propagation(phi: list[list[float]], psi1: list[list[float]], psi2: list[list[float]]) -> Any:
    """The exact step y(h) = Phi y + Psi1 b0 + Psi2 (f1 - b0) of :class:`cosim_units.form.Exact` as one compiled
    function ``_advance(y, b0, f1) -> list`` with the propagators' entries as literals: per state the sum
    0.0 + Phi[i][0] y[0] + ... + Psi1[i][0] b0[0] + ... + Psi2[i][0] b1[0] + ..., left to right, the order
    of the loops of the C twin (cs_exact), so the same bits with no loop or list indexing per product.

    When every operand is finite (their sum is: a NaN or an infinity would make it NaN or infinite; an overflow
    takes the full sums too) the terms of the entries that are zero are left out: each is then a signed zero,
    and adding a signed zero to the partial sum changes nothing, as the partial sum, started at +0.0, is never
    -0.0 (in round-to-nearest x + y is -0.0 only if both are). Otherwise every term is summed (0 * inf is NaN)."""
    n = len(phi)
    lines = ["def _advance(y, b0, f1):"]
    ys, b0s, b1s = ([f"{c}{j}" for j in range(n)] for c in "yab")
    if n:
        lines.append(f"    {', '.join(ys)}, = y")
        lines.append(f"    {', '.join(b0s)}, = b0")
        lines.extend(f"    b{j} = f1[{j}] - a{j}" for j in range(n))
    rows = [list(zip(phi[i], ys)) + list(zip(psi1[i], b0s)) + list(zip(psi2[i], b1s)) for i in range(n)]
    out = "    return [" + ", ".join(f"o{i}" for i in range(n)) + "]"
    operands = ys + b0s + b1s
    if operands:
        check = [f"    c = {' + '.join(operands[:_TERMS])}"]
        check += [f"    c = c + {' + '.join(operands[k:k + _TERMS])}" for k in range(_TERMS, len(operands), _TERMS)]
        lines += check + ["    if _isfinite(c):"] + _sums(rows, True, " " * 8) + ["    " + out]
    lines += _sums(rows, False, "    ") + [out]
    return _compile("\n".join(lines) + "\n", f"exact step of {n} states", "_advance")[0]


class Specialised:
    """A unit's equations compiled once per key (the outcomes of its static conditions, :func:`key_source`).

    ``key(r, C)`` gives the key of the current parameters and choices, ``variant(key)`` the compiled
    ``(_outputs, _derivs)`` for it (compiled at the first use of that key, then cached for the class);
    ``groups``, ``reads``, ``step``: the unit's :func:`output_groups`."""

    def __init__(self, ug: Any) -> None:
        self.ug = ug
        self.conditions = static_conditions(ug, [*ug.outputs.values(), *ug.derivatives])
        self.groups, self.reads, self.step = output_groups(ug)
        (self.key,) = _compile(key_source(ug, self.conditions), f"{ug.spec.name} key", "_key")
        self._variants: dict[tuple[bool, ...], tuple[Any, Any]] = {}

    def variant(self, key: tuple[bool, ...]) -> tuple[Any, Any]:
        got = self._variants.get(key)
        if got is None:
            outcome = dict(zip(self.conditions, key))
            got = self._variants[key] = _compile(source(self.ug, outcome), f"{self.ug.spec.name} {key}",
                                                 "_outputs", "_derivs")
        return got


def compile_unit(ug: Any) -> Specialised:
    """The specialising compiler of traced unit ``ug`` (:class:`Specialised`)."""
    return Specialised(ug)
