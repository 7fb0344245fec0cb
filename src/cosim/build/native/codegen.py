"""C code of a native unit: the traced equations (:mod:`cosim_units.description`) inside the FMI template.

The generated ``model.c`` holds the unit's variable tables (names, kinds, starts, ranges, rate pairs,
states, tables), its equations as straight-line C (one ``const double`` per traced operation, in the
order Python evaluated them: nothing simplified, reordered or contracted) and the integrator choice,
followed by ``template.c`` (the FMI functions, written once) and ``runtime.h`` (table primitives).

A ``m.where`` on a condition of choices and fixed parameters only (``cosim_units.pycode.guards``) computes
only its chosen branch: the static conditions are computed first, and the nodes only one outcome needs are
in an ``if`` block on it (the Python runtime compiles the same specialisation per key; a select returns its
chosen operand unchanged, so both give the numbers of the full equations). A block on several outcomes tests
one flag, ``Model.hg``: their conjunction, computed with the hoisted terms (``cs_hoist``: where the fixed
parameters or choices change), not in every call (the road unit's 60 blocks of up to 6 outcomes).

The outputs are computed in at most two groups (``cosim_units.pycode.output_groups``, shared with the Python
runtime): those that read no input (positions, velocities, W blocks: of the states and parameters only) and
those that do. A group is computed when one of its outputs is read and it is not valid; a set input
invalidates only the groups that read it, and only if its bits change; a step only the groups that read the
states or the time. Each group is the straight-line code of its own outputs, so an output has the same bits
whichever groups are computed, and whenever.
"""

from __future__ import annotations

import heapq
import math
from pathlib import Path
from typing import Any

from ..units_support import units_module

# Generation runs in the build's child process beside the unit, where ``cosim_units`` is the copy the unit came
# with: for the native build of the source bundled in a pythonfmu FMU, that of the cosim that built the FMU,
# which may lack newer graph helpers (``output_groups`` came on 2026-12-24). The helpers read only the traced
# graph (nodes of plain values), so this cosim's own copy, loaded under its private name, reads any bundle's trace.
_PYCODE = units_module("pycode")
guards, output_groups, reachable = _PYCODE.guards, _PYCODE.output_groups, _PYCODE.reachable
static_nodes = _PYCODE.static_nodes
_LEAVES = ("const", "p", "u", "x", "c", "t")

HERE = Path(__file__).resolve().parent
TEMPLATE = HERE / "template.c"
TEMPLATE3 = HERE / "template3.c"  # the FMI 3.0 API over template.c's core (``generate(..., fmi=3)``)
API2_MARKER = "/* ==== FMI 2.0 API ==== */"
API3_MARKER = "/* ==== FMI 3.0 API ==== */"
RUNTIME = HERE / "runtime.h"
DIRECT = HERE / "cosim_direct.h"  # the compiled loop's direct path (template.c), written into model.c
MARKER = "/* ==== GENERATED FUNCTIONS ==== */"
FILE_BUILDERS = frozenset({"csv", "road_table"})  # table builders reading a file below the resources

_BINARY = {"add": "+", "sub": "-", "mul": "*", "div": "/"}
_COMPARE = {"lt": "<", "le": "<=", "gt": ">", "ge": ">=", "eq": "==", "ne": "!="}
_INTEGRATOR_CODE = {"none": 0, "exact": 1, "rk4": 2}


def c_string(text: str) -> str:
    """A C string literal (escapes quotes, backslashes and non-printable bytes)."""
    out = []
    for ch in text.encode("utf-8"):
        c = chr(ch)
        if c in '"\\':
            out.append("\\" + c)
        elif 32 <= ch < 127 and c != "?":
            out.append(c)
        else:
            out.append(f"\\{ch:03o}")
    return '"' + "".join(out) + '"'


def c_double(x: float) -> str:
    """A C literal that parses to exactly ``x``."""
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "(-INFINITY)"
    text = repr(float(x))
    return f"({text})" if text.startswith("-") else text


def _array(ctype: str, name: str, values: list[str], size: int | None = None) -> str:
    n = size if size is not None else max(1, len(values))
    body = ", ".join(values) if values else "0"
    return f"static const {ctype} {name}[{n}] = {{{body}}};\n"


def _expr(node: Any, ref) -> str:
    op, args = node.op, node.args
    if op == "const":
        return c_double(node.value)
    if op in ("p", "u"):
        return f"r[{node.value}]"
    if op == "x":
        return f"x[{node.value}]"
    if op == "c":
        return f"((double)M->choice[{node.value}])"
    if op == "t":
        return "t"
    if op in _BINARY:
        return f"{ref(args[0])} {_BINARY[op]} {ref(args[1])}"
    if op == "pow":
        return f"pow({ref(args[0])}, {ref(args[1])})"
    if op == "neg":
        return f"-{ref(args[0])}"
    if op in _COMPARE:
        return f"({ref(args[0])} {_COMPARE[op]} {ref(args[1])}) ? 1.0 : 0.0"
    if op == "select":
        return f"({ref(args[0])} != 0.0) ? {ref(args[1])} : {ref(args[2])}"
    if args and isinstance(args[0], tuple) and args[0][0] == "table":
        rest = ", ".join(ref(a) for a in args[1:])
        return f"{op}(&M->tables[{args[0][1]}], {rest})"
    return f"{op}({', '.join(ref(a) for a in args)})"


def _condition(literals: frozenset[tuple[int, bool]]) -> str:
    return " && ".join(f"t{c} != 0.0" if outcome else f"t{c} == 0.0" for c, outcome in sorted(literals))


def _grouped(nodes: list[Any], rest: list[int], need: dict[int, frozenset]) -> list[int]:
    """``rest`` (graph order) reordered so that nodes of one guard follow each other wherever their operands
    allow: each node still comes after its operands (the same operations on the same values, so the same
    bits), but a guard's nodes form a few long ``if`` blocks instead of hundreds of short ones, and the code a
    parameter set runs is contiguous (the road unit's outputs: 428 blocks in 60 kB of code before)."""
    index = set(rest)
    users: dict[int, list[int]] = {i: [] for i in rest}
    waiting = {}
    for i in rest:
        args = {a for a in nodes[i].args if isinstance(a, int) and a in index}
        waiting[i] = len(args)
        for a in args:
            users[a].append(i)
    ready: dict[frozenset, list[int]] = {}
    for i in rest:
        if not waiting[i]:
            heapq.heappush(ready.setdefault(need[i], []), i)
    order: list[int] = []
    current: frozenset | None = None
    while len(order) < len(rest):
        if not ready.get(current):  # the guard whose earliest ready node comes first in graph order
            current = min((g for g in ready if ready[g]), key=lambda g: ready[g][0])
        i = heapq.heappop(ready[current])
        order.append(i)
        for u in users[i]:
            waiting[u] -= 1
            if not waiting[u]:
                heapq.heappush(ready.setdefault(need[u], []), u)
    return order


def static_at_rest(ug: Any, static: list[bool]) -> list[bool]:
    """Per node: static (``static_nodes``: numbers, choices, fixed parameters) or a function of those and the
    states only, which the exact integrator's derivatives read at zero (``cs_exact``): with x = 0 such a node
    has one value from the end of initialization on."""
    out: list[bool] = []
    for i, node in enumerate(ug.graph.nodes):
        if node.op == "x":
            out.append(True)
        elif node.op in _LEAVES or not all(isinstance(a, int) for a in node.args):
            out.append(static[i])
        else:
            out.append(all(out[a] for a in node.args))
    return out


def _split(nodes: list[Any], roots: list[int], hoist: list[bool]) -> tuple[set[int], set[int]]:
    """The nodes a call computes from ``roots`` (and the static conditions among them) and the hoisted nodes
    it reads: a hoisted node (``hoist``, not a leaf) is read from ``Model.hv`` and what it reads is not
    visited."""
    live: set[int] = set()
    kept: set[int] = set()
    stack = list(roots)
    while stack:
        i = stack.pop()
        if i in live or i in kept:
            continue
        if hoist[i] and nodes[i].op not in _LEAVES:
            kept.add(i)
            continue
        live.add(i)
        stack.extend(a for a in nodes[i].args if isinstance(a, int))
    return live, kept


def _body(ug: Any, roots: list[int], hoist: list[bool], slot: dict[int, int], flag: dict[frozenset, int]
          ) -> list[str]:
    """Straight-line C of the nodes ``roots`` need: first the hoisted nodes (``Model.hv``, computed by
    ``cs_hoist`` where the parameters change) and the static conditions, then the other nodes, grouped by
    guard (:func:`_grouped`), each run of nodes with the same guard in one ``if`` block (on its flag
    ``Model.hg[flag[guard]]`` for a guard of several outcomes, :func:`_flags`)."""
    nodes = ug.graph.nodes
    need = guards(ug, roots)
    conditions = sorted({c for g in need.values() for c, _ in g})
    live, kept = _split(nodes, list(roots) + conditions, hoist)
    lines = [f"    const double t{i} = M->hv[{slot[i]}];" for i in sorted(kept)]
    first = set(reachable(nodes, [c for c in conditions if c in live])) & live
    lines += [f"    const double t{i} = {_expr(nodes[i], lambda a: f't{a}')};" for i in sorted(first)]
    rest = _grouped(nodes, [i for i in sorted(live) if i not in first], need)
    guarded = [f"t{i}" for i in rest if need[i]]
    if guarded:
        lines.append(f"    double {', '.join(guarded)};")
    open_guard: frozenset = frozenset()
    for i in rest:
        g = need[i]
        if g != open_guard:
            if open_guard:
                lines.append("    }")
            if g in flag:
                lines.append(f"    if (M->hg[{flag[g]}]) {{  /* {_condition(g)} */")
            elif g:
                lines.append(f"    if ({_condition(g)}) {{")
            open_guard = g
        if g:
            lines.append(f"        t{i} = {_expr(nodes[i], lambda a: f't{a}')};")
        else:
            lines.append(f"    const double t{i} = {_expr(nodes[i], lambda a: f't{a}')};")
    if open_guard:
        lines.append("    }")
    return lines


def _hoisted(ug: Any, bodies: list[tuple[list[int], list[bool]]]
             ) -> tuple[dict[int, int], dict[frozenset, int], list[str], list[int]]:
    """The slots in ``Model.hv`` of the hoisted nodes the ``bodies`` (roots, hoist flags) read, the index in
    ``Model.hg`` of each guard of several outcomes of their blocks (one outcome stays a test of its condition,
    which the compiler relates to the selects on it), the C of ``cs_hoist`` (each node computed unconditionally,
    in graph order, with the states at zero: the same operations on the same values as in the call, so the same
    bits; each flag from its static conditions) and the fixed parameters they read."""
    nodes = ug.graph.nodes
    kept: set[int] = set()
    used: set[frozenset] = set()
    for roots, hoist in bodies:
        need = guards(ug, roots)
        conditions = sorted({c for g in need.values() for c, _ in g})
        live, hoisted = _split(nodes, list(roots) + conditions, hoist)
        kept |= hoisted
        used |= {need[i] for i in live if len(need.get(i, ())) > 1}
    slot = {i: k for k, i in enumerate(sorted(kept))}
    flag = {g: k for k, g in enumerate(sorted(used, key=sorted))}
    conditions = {c for g in used for c, _ in g}
    order = reachable(nodes, sorted(kept | conditions))
    lines = [f"    const double t{i} = {_expr(nodes[i], lambda a: f't{a}')};" for i in order]
    lines += [f"    M->hv[{k}] = t{i};" for i, k in slot.items()]
    lines += [f"    M->hg[{k}] = {_condition(g)};" for g, k in flag.items()]
    params = sorted({nodes[i].value for i in order if nodes[i].op == "p"})
    return slot, flag, lines, params


def generate(ug: Any, guid: str, fmi: int = 2) -> str:
    """The complete C source of the native FMU of traced unit ``ug`` (a UnitGraph); ``fmi`` 2 (template.c)
    or 3 (template3.c's prelude and API around template.c's core, same equations and integrators);
    ``guid`` is the GUID (FMI 2.0) or instantiation token (FMI 3.0)."""
    spec = ug.spec
    reals, strings, states, tables = spec.reals, spec.strings, spec.states, spec.tables
    names = [v.name for v in reals]
    kinds = {"parameter": "0", "input": "1", "output": "2"}
    rated = sorted((names.index(v.rate_of), i) for i, v in enumerate(reals) if v.rate_of)  # (input, its rate)
    groups, reads, step = output_groups(ug)
    group_of = [0] * len(reals)
    for g, vrs in enumerate(groups):
        for vr in vrs:
            group_of[vr] = 1 << g
    for i, v in enumerate(reals):
        if v.state:
            group_of[i] = 1  # copied from the states with group 1 (cs_update_outputs)
    # parameter-only terms and choice tests hoisted out of the calls (cs_hoist); the exact integrator's
    # derivatives at x = 0 (cs_derivs0) hoist what reads the states too
    static = static_nodes(ug)
    at_rest = static_at_rest(ug, static)
    out_roots = [[ug.outputs[v] for v in vrs] for vrs in groups]
    bodies = [(roots, static) for roots in out_roots] + [(list(ug.derivatives), static)]
    if states:
        bodies.append((list(ug.derivatives), at_rest))
    slot, flag, hoist_lines, hoist_params = _hoisted(ug, bodies)
    out: list[str] = [
        f"/* Generated by cosim from unit {spec.name}: do not edit (src/cosim/build/native/codegen.py). */",
        "#include <stdarg.h>", "#include <stddef.h>", '#include "runtime.h"', "",
        f"#define CS_MODEL_NAME {c_string(spec.name)}", f"#define CS_GUID {c_string(guid)}",
        f"#define CS_NR {len(reals)}", f"#define CS_NS {len(strings)}", f"#define CS_NX {len(states)}",
        f"#define CS_NT {len(tables)}", f"#define CS_NRATE {len(rated)}", f"#define CS_NGROUP {len(groups)}",
        f"#define CS_STEP_GROUPS {step}", f"#define CS_NH {len(slot)}", f"#define CS_NG {len(flag)}",
        f"#define CS_NHP {len(hoist_params)}", ""]
    arr = out.append
    arr(_array("char *const", "cs_real_names", [c_string(n) for n in names]))
    arr(_array("char *const", "cs_real_unit", [c_string(v.unit) for v in reals]))
    arr(_array("signed char", "cs_real_kind", [kinds[v.kind] for v in reals]))
    arr(_array("signed char", "cs_real_set", ["0" if v.kind == "output" else "2" if v.kind == "parameter" and not
                                              v.tunable else "1" for v in reals]))
    arr(_array("signed char", "cs_real_positive", ["1" if v.positive else "0" for v in reals]))
    arr(_array("signed char", "cs_real_has_min", ["1" if v.min is not None else "0" for v in reals]))
    arr(_array("double", "cs_real_min", [c_double(v.min or 0.0) for v in reals]))
    arr(_array("signed char", "cs_real_has_max", ["1" if v.max is not None else "0" for v in reals]))
    arr(_array("double", "cs_real_max", [c_double(v.max or 0.0) for v in reals]))
    arr(_array("double", "cs_real_start", [c_double(v.start if v.kind != "output" else 0.0) for v in reals]))
    arr(_array("int", "cs_rated", [str(i) for i, _ in rated]))
    arr(_array("int", "cs_rate_of", [str(k) for _, k in rated]))
    arr(_array("signed char", "cs_out_group", [str(g) for g in group_of]))
    arr(_array("signed char", "cs_reads", [str(m) for m in reads]))
    arr(_array("int", "cs_hoist_p", [str(i) for i in hoist_params]))
    # strings
    arr(_array("char *const", "cs_string_names", [c_string(v.name) for v in strings]))
    arr(_array("signed char", "cs_string_kind", ["1" if v.kind == "choice" else "2" for v in strings]))
    arr(_array("char *const", "cs_string_start", [c_string(str(v.start)) for v in strings]))
    arr(_array("int", "cs_string_start_choice",
               [str(v.choices.index(v.start)) if v.kind == "choice" else "0" for v in strings]))
    arr(_array("int", "cs_string_nchoices", [str(len(v.choices)) for v in strings]))
    width = max([1] + [len(v.choices) for v in strings])
    rows = ["{" + ", ".join([c_string(c) for c in v.choices] + ["NULL"] * (width - len(v.choices))) + "}"
            for v in strings] or ["{NULL}"]
    arr(f"static const char *const cs_choice_names[{max(1, len(strings))}][{width}] = {{{', '.join(rows)}}};\n")
    arr(_array("char *const", "cs_choice_list", [c_string(", ".join(v.choices)) for v in strings]))
    # states
    sindex = {v.name: j for j, v in enumerate(strings)}
    arr(_array("char *const", "cs_state_names", [c_string(s.name) for s in states]))
    arr(_array("int", "cs_state_start_vr", [str(names.index(s.start)) if isinstance(s.start, str) else "-1"
                                             for s in states]))
    arr(_array("double", "cs_state_start", [c_double(0.0 if isinstance(s.start, str) else s.start)
                                             for s in states]))
    arr(_array("signed char", "cs_state_has_init_mode", ["0" if s.init_mode is None else "1" for s in states]))
    arr(_array("double", "cs_state_init_mode", [c_double(s.init_mode or 0.0) for s in states]))
    state_out = {v.state: i for i, v in enumerate(reals) if v.state}
    arr(_array("int", "cs_state_out_vr", [str(state_out.get(s.name, -1)) for s in states]))
    # tables: argument kinds (0 real vr, 1 string index) and indices
    arr(_array("int", "cs_table_nargs", [str(len(t.args)) for t in tables]))
    # builders that read no file (their table a function of the arguments alone): kept process-wide
    arr(_array("signed char", "cs_table_pure", ["0" if t.builder in FILE_BUILDERS else "1" for t in tables]))
    used = {a for t in tables for a in t.args}  # parameters whose change rebuilds the tables
    arr(_array("signed char", "cs_real_table_arg", ["1" if v.name in used else "0" for v in reals]))
    arr(_array("signed char", "cs_string_table_arg", ["1" if v.name in used else "0" for v in strings]))
    kinds_rows, index_rows = [], []
    for t in tables:
        ks, ix = [], []
        for a in t.args:
            if a in sindex:
                ks.append("1")
                ix.append(str(sindex[a]))
            else:
                ks.append("0")
                ix.append(str(names.index(a)))
        kinds_rows.append("{" + ", ".join(ks + ["0"] * (16 - len(ks))) + "}")
        index_rows.append("{" + ", ".join(ix + ["0"] * (16 - len(ix))) + "}")
    nt = max(1, len(tables))
    arr(f"static const int cs_table_arg_kind[{nt}][16] = {{{', '.join(kinds_rows) or '{0}'}}};\n")
    arr(f"static const int cs_table_arg_index[{nt}][16] = {{{', '.join(index_rows) or '{0}'}}};\n")

    template = TEMPLATE.read_text()
    head, tail = template.split(MARKER)
    if fmi == 3:
        prelude, api3 = TEMPLATE3.read_text().split(API3_MARKER)
        head = "#define CS_FMI3 1\n" + prelude + head
        tail = tail.split(API2_MARKER)[0] + API3_MARKER + api3
    funcs = [head, MARKER]
    if states:
        funcs.append("static int cs_rk4_substeps(const Model *M, double h, int substeps_vr, int max_substep_vr, "
                     "int fixed);")
    funcs.append("static void cs_log(Model *M, fmi2Status status, const char *fmt, ...);")
    # table builders
    funcs.append("static int cs_table_build(int k, cs_table *out, const cs_arg *args, int nargs, "
                 "const char *res, char *err, size_t errlen) {")
    funcs.append("    switch (k) {")
    for k, t in enumerate(tables):
        funcs.append(f"    case {k}: return cs_build_{t.builder}(out, args, nargs, res, err, errlen);")
    funcs.append("    default: (void)out; (void)args; (void)nargs; (void)res; (void)err; (void)errlen; return 1;")
    funcs.append("    }\n}")
    # hoisted terms, outputs by group, derivatives (general, and at x = 0 for the exact integrator)
    funcs.append("static const double cs_zero[CS_MAXN];")
    funcs.append("static void cs_hoist_values(Model *M) {")
    funcs.append("    const double *r = M->r, *x = cs_zero;")
    funcs.append("    (void)r; (void)x;")
    funcs.extend(hoist_lines)
    funcs.append("}")
    funcs.append("static void cs_outputs(const Model *M, double *r, const double *x, double t, int groups) {")
    funcs.append("    (void)M; (void)x; (void)t; (void)r; (void)groups;")
    for g, (roots, vrs) in enumerate(zip(out_roots, groups)):
        funcs.append(f"    if (groups & {1 << g}) {{")
        funcs.extend("    " + line for line in _body(ug, roots, static, slot, flag))
        funcs.extend(f"        r[{vr}] = t{ug.outputs[vr]};" for vr in vrs)
        funcs.append("    }")
    funcs.append("}")
    derivs = [("cs_derivs", "const double *x, ", static)] + ([("cs_derivs0", "", at_rest)] if states else [])
    for name, xarg, hoist in derivs:
        funcs.append(f"static void {name}(const Model *M, const double *r, {xarg}double t, double *dx) {{")
        if not xarg:
            funcs.append("    const double *x = cs_zero;  /* the states at zero (cs_exact) */")
        funcs.append("    (void)M; (void)x; (void)t; (void)r; (void)dx;")
        funcs.extend(_body(ug, ug.derivatives, hoist, slot, flag))
        for k, idx in enumerate(ug.derivatives):
            funcs.append(f"    dx[{k}] = t{idx};")
        funcs.append("}")
    # integrator selection
    integ = spec.integrator

    def rk4_call(o: Any) -> str:
        sub = o.substeps
        svr = str(names.index(sub)) if isinstance(sub, str) else "-1"
        fixed = "1" if isinstance(sub, str) else str(int(sub))
        mvr = str(names.index(o.max_substep)) if o.max_substep else "-1"
        return f"cs_rk4_substeps(M, h, {svr}, {mvr}, {fixed})"

    funcs.append("static int cs_integrator_of(const Model *M) {")
    funcs.append("    (void)M;")
    if integ.kind == "select":
        j = sindex[integ.by]
        var = strings[j]
        funcs.append(f"    switch (M->choice[{j}]) {{")
        for ci, choice in enumerate(var.choices):
            funcs.append(f"    case {ci}: return {_INTEGRATOR_CODE[integ.options[choice].kind]};")
        funcs.append("    default: return 0;\n    }")
    else:
        funcs.append(f"    return {_INTEGRATOR_CODE[integ.kind]};")
    funcs.append("}")
    funcs.append("static int cs_rk4_n(const Model *M, double h) {")
    funcs.append("    (void)M; (void)h;")
    if integ.kind == "select":
        j = sindex[integ.by]
        for ci, choice in enumerate(strings[j].choices):
            o = integ.options[choice]
            if o.kind == "rk4":
                funcs.append(f"    if (M->choice[{j}] == {ci}) return {rk4_call(o)};")
    elif integ.kind == "rk4":
        funcs.append(f"    return {rk4_call(integ)};")
    funcs.append("    return 1;\n}")
    funcs.append(tail.replace('#include "cosim_direct.h"', DIRECT.read_text()))
    return "\n".join(out) + "\n" + "\n".join(funcs)
