"""Straight-line Python of a unit's traced equations: the fast path of the Python runtime.

The same expression graph the native build turns into C (:mod:`cosim_units.description`) is written as
Python source, one local assignment per traced operation, in the order Python evaluated the unit's
functions, and compiled once per class and process. Executing it performs exactly the operations of
the unit's own ``outputs``/``derivatives`` (same IEEE results, no dictionary building per call), so it is
a faster way to run the same functions, not a second implementation. A unit that cannot be traced (see
docs/native.md) keeps running its functions directly.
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


def source(ug: Any) -> str:
    """Python source of ``_outputs(r, x, t, C, T)`` (writes the outputs into r) and
    ``_derivs(r, x, t, C, T) -> list``."""
    nodes = ug.graph.nodes
    lines = ["def _outputs(r, x, t, C, T):"]
    for i in reachable(nodes, list(ug.outputs.values())):
        lines.append(f"    t{i} = {_expr(nodes[i], lambda a: f't{a}')}")
    for vr, idx in ug.outputs.items():
        lines.append(f"    r[{vr}] = t{idx}")
    lines.append("    return None")
    lines.append("def _derivs(r, x, t, C, T):")
    for i in reachable(nodes, ug.derivatives):
        lines.append(f"    t{i} = {_expr(nodes[i], lambda a: f't{a}')}")
    lines.append("    return [" + ", ".join(f"t{i}" for i in ug.derivatives) + "]")
    return "\n".join(lines) + "\n"


def compile_unit(ug: Any) -> tuple[Any, Any]:
    """The compiled ``(_outputs, _derivs)`` functions of traced unit ``ug``."""
    namespace: dict[str, Any] = {"_m": math, "_p": primitives, "_nan": math.nan, "_inf": math.inf,
                                 "_floor": lambda v: float(math.floor(v)), "_ceil": lambda v: float(math.ceil(v))}
    exec(compile(source(ug), f"<cosim unit {ug.spec.name}>", "exec"), namespace)  # noqa: S102 - our own code
    return namespace["_outputs"], namespace["_derivs"]
