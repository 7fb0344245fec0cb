"""Symbolic tracing of a unit's functions: the expression graph behind the native (C) build.

A unit's ``derivatives`` and ``outputs`` functions are plain float arithmetic over a small math
namespace (:mod:`cosim_units.mathns`). Called with :class:`Sym` values instead of floats they record
every operation, in Python's evaluation order, into a :class:`Graph`. Nothing is simplified or
reordered: the generated C performs the same IEEE operations as the Python runtime, so both runtimes
give the same numbers.

While tracing, each node also carries:

* its SI dimension (``None`` for a plain number, which adapts to what it is combined with), so a unit
  whose equations are dimensionally inconsistent fails at build time with the variable named;
* the set of inputs it depends on, from which the outputs' direct feedthrough is derived;
* whether it is affine in the states and inputs and free of explicit time (what exact propagation needs).

What cannot be translated raises :class:`TranslationError` naming the construct and the source line: a
Python branch (``if``, ``while``, ``and``/``or``/``not``, ``bool()``) on a traced value, a conversion to
a Python number (``float()``, ``int()``, ``range(int(x))``: a data-dependent loop), or a numpy call.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field

_HERE = os.path.dirname(os.path.abspath(__file__))

DIMLESS = (0, 0, 0, 0, 0, 0, 0)


class TranslationError(Exception):
    """A construct of a unit function that cannot be generated as C (names the construct and line)."""


class DimensionError(TranslationError):
    """Dimensionally inconsistent arithmetic in a unit function."""


def user_line() -> str:
    """``file:line: source`` of the innermost stack frame outside the cosim_units support package."""
    frame = sys._getframe(1)
    while frame is not None:
        filename = frame.f_code.co_filename
        if os.path.dirname(os.path.abspath(filename)) != _HERE:
            import linecache

            text = linecache.getline(filename, frame.f_lineno).strip()
            return f"{os.path.basename(filename)}:{frame.f_lineno}: {text}"
        frame = frame.f_back
    return "<unknown line>"


@dataclass
class Node:
    """One operation of the graph. ``op``: const, p, x, u, t, c (choice index), or an operator name."""

    op: str
    args: tuple = ()
    value: float | int | None = None
    dim: tuple[int, ...] | None = None
    inputs: frozenset[int] = frozenset()
    degree: int = 0  # 0: no state/input, 1: affine in states and inputs, 2: nonlinear
    timed: bool = False  # depends on time explicitly
    index: int = 0


@dataclass
class Graph:
    """Nodes in creation order (a topological order); identical operations are shared."""

    nodes: list[Node] = field(default_factory=list)
    _keys: dict = field(default_factory=dict)

    def add(self, node: Node) -> Sym:
        key = (node.op, node.args, repr(node.value))  # repr: 0.0 and -0.0 (and NaN) stay distinct
        found = self._keys.get(key)
        if found is not None:
            return Sym(self, found)
        node.index = len(self.nodes)
        self.nodes.append(node)
        self._keys[key] = node.index
        return Sym(self, node.index)

    def const(self, value: float) -> Sym:
        return self.add(Node("const", value=float(value)))


_FUNCS_DIMLESS = {"sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "log10", "sinh", "cosh", "tanh"}


def _dim_mul(a: tuple | None, b: tuple | None, sign: int = 1) -> tuple | None:
    if a is None and b is None:
        return None
    a = a or DIMLESS
    b = b or DIMLESS
    return tuple(x + sign * y for x, y in zip(a, b))


def _same(a: tuple | None, b: tuple | None, what: str) -> tuple | None:
    if a is None:
        return b
    if b is None or a == b:
        return a
    from .dimensions import describe

    raise DimensionError(f"{what} of {describe(a)} and {describe(b)} at {user_line()}")


class Sym:
    """A traced value: a reference to a node of a :class:`Graph`. Behaves like a float in arithmetic."""

    __slots__ = ("graph", "index")
    __array_priority__ = 1000

    def __init__(self, graph: Graph, index: int) -> None:
        self.graph = graph
        self.index = index

    @property
    def node(self) -> Node:
        return self.graph.nodes[self.index]

    # -------------------------------------------------------------- helpers
    def _lift(self, other: object) -> Sym:
        if isinstance(other, Sym):
            return other
        if isinstance(other, bool):
            return self.graph.const(float(other))
        if isinstance(other, (int, float)):
            return self.graph.const(float(other))
        if isinstance(other, str):
            raise TranslationError(f"a string {other!r} in arithmetic at {user_line()}")
        raise TranslationError(f"a {type(other).__name__} value in arithmetic (only floats translate) at {user_line()}")

    def _binary(self, op: str, a: Sym, b: Sym) -> Sym:
        na, nb = a.node, b.node
        if op in ("add", "sub"):
            dim = _same(na.dim, nb.dim, "adding" if op == "add" else "subtracting")
            degree = max(na.degree, nb.degree)
        elif op == "mul":
            dim = _dim_mul(na.dim, nb.dim)
            degree = min(2, na.degree + nb.degree)
        elif op == "div":
            dim = _dim_mul(na.dim, nb.dim, -1)
            degree = na.degree if nb.degree == 0 else 2
        elif op == "pow":
            if nb.op == "const" and na.dim is not None:
                e = nb.value
                if e != int(e):
                    if any(na.dim):
                        raise DimensionError(f"a non-integer power of a dimensioned value at {user_line()}")
                    dim = na.dim
                else:
                    dim = tuple(int(d * e) for d in na.dim)
            else:
                if (na.dim and any(na.dim)) or (nb.dim and any(nb.dim)):
                    raise DimensionError(f"a power with a traced exponent of a dimensioned value at {user_line()}")
                dim = na.dim
            degree = 0 if na.degree == nb.degree == 0 else 2
        else:
            raise AssertionError(op)
        return self.graph.add(Node(op, (a.index, b.index), dim=dim, inputs=na.inputs | nb.inputs,
                                   degree=degree, timed=na.timed or nb.timed))

    def _cmp(self, op: str, other: object) -> Sym:
        b = self._lift(other)
        na, nb = self.node, b.node
        _same(na.dim, nb.dim, "comparing")
        deg = 0 if na.degree == nb.degree == 0 else 2
        return self.graph.add(Node(op, (self.index, b.index), dim=DIMLESS, inputs=na.inputs | nb.inputs,
                                   degree=deg, timed=na.timed or nb.timed))

    # -------------------------------------------------------------- arithmetic
    def __add__(self, o): return self._binary("add", self, self._lift(o))
    def __radd__(self, o): return self._binary("add", self._lift(o), self)
    def __sub__(self, o): return self._binary("sub", self, self._lift(o))
    def __rsub__(self, o): return self._binary("sub", self._lift(o), self)
    def __mul__(self, o): return self._binary("mul", self, self._lift(o))
    def __rmul__(self, o): return self._binary("mul", self._lift(o), self)
    def __truediv__(self, o): return self._binary("div", self, self._lift(o))
    def __rtruediv__(self, o): return self._binary("div", self._lift(o), self)
    def __pow__(self, o): return self._binary("pow", self, self._lift(o))
    def __rpow__(self, o): return self._binary("pow", self._lift(o), self)

    def __neg__(self):
        n = self.node
        return self.graph.add(Node("neg", (self.index,), dim=n.dim, inputs=n.inputs, degree=n.degree,
                                   timed=n.timed))

    def __pos__(self):
        return self

    def __abs__(self):
        return func("fabs", self)

    def __lt__(self, o): return self._cmp("lt", o)
    def __le__(self, o): return self._cmp("le", o)
    def __gt__(self, o): return self._cmp("gt", o)
    def __ge__(self, o): return self._cmp("ge", o)

    def __eq__(self, o):  # noqa: D105 - traced comparison, not identity
        return self._cmp("eq", o)

    def __ne__(self, o):
        return self._cmp("ne", o)

    __hash__ = None  # type: ignore[assignment]

    # -------------------------------------------------------------- what cannot be translated
    def __bool__(self):
        raise TranslationError(
            f"a Python branch (if/while/and/or/not/bool) on a traced value at {user_line()}; "
            "use m.where(condition, a, b)")

    def __float__(self):
        raise TranslationError(f"float() of a traced value at {user_line()}")

    def __int__(self):
        raise TranslationError(f"int() of a traced value (a data-dependent loop or index?) at {user_line()}")

    def __index__(self):
        raise TranslationError(f"a traced value used as an index or loop count at {user_line()}")

    def __floordiv__(self, o):
        raise TranslationError(f"floor division // at {user_line()}; use m.floor(a / b)")

    def __mod__(self, o):
        raise TranslationError(f"the % operator at {user_line()}; use m.fmod(a, b)")

    def __array_ufunc__(self, ufunc, method, *args, **kwargs):
        raise TranslationError(f"a numpy call (np.{ufunc.__name__}) at {user_line()}; use the math namespace m")

    def __array_function__(self, func_, types, args, kwargs):
        raise TranslationError(f"a numpy call (np.{func_.__name__}) at {user_line()}; use the math namespace m")

    def __array__(self, *args, **kwargs):
        raise TranslationError(f"a numpy array built from a traced value at {user_line()}")

    def __iter__(self):
        raise TranslationError(f"iterating over a traced value at {user_line()}")

    def __repr__(self) -> str:
        return f"Sym({self.node.op}#{self.index})"


class ChoiceSym(Sym):
    """A string parameter restricted to choices: traced as its choice index; compare it with a string."""

    __slots__ = ("choices", "name")

    def __init__(self, graph: Graph, index: int, name: str, choices: tuple[str, ...]) -> None:
        super().__init__(graph, index)
        self.choices = choices
        self.name = name

    def _lift(self, other: object) -> Sym:
        if isinstance(other, str):
            if other not in self.choices:
                raise TranslationError(f"{self.name} compared with {other!r}, not one of {self.choices} at "
                                       f"{user_line()}")
            return self.graph.const(float(self.choices.index(other)))
        return super()._lift(other)

    __hash__ = None  # type: ignore[assignment]


class TableSym:
    """A table (built at initialization) passed to a math-namespace primitive; ``index`` is its slot."""

    __slots__ = ("index", "name")

    def __init__(self, index: int, name: str) -> None:
        self.index = index
        self.name = name

    def __getattr__(self, item):
        raise TranslationError(f"table {self.name!r} used other than through a math-namespace primitive at "
                               f"{user_line()}")


def func(name: str, *args: object, dim: tuple | None | str = "auto") -> Sym:
    """Record a call of math function ``name`` (a C function of doubles) on traced arguments."""
    syms = [a for a in args if isinstance(a, Sym)]
    graph = syms[0].graph
    lifted = [a if isinstance(a, Sym) else syms[0]._lift(a) for a in args]
    nodes = [s.node for s in lifted]
    if dim == "auto":
        if name in _FUNCS_DIMLESS:
            for n in nodes:
                if n.dim is not None and any(n.dim):
                    from .dimensions import describe

                    raise DimensionError(f"{name}() of a value in {describe(n.dim)} at {user_line()}")
            dim = DIMLESS
        elif name == "sqrt":
            d = nodes[0].dim
            if d is not None and any(e % 2 for e in d):
                raise DimensionError(f"sqrt() of a value with odd exponents at {user_line()}")
            dim = None if d is None else tuple(e // 2 for e in d)
        elif name in ("fabs", "floor", "ceil"):
            dim = nodes[0].dim
        elif name in ("fmin", "fmax", "fmod", "atan2"):
            dim = _same(nodes[0].dim, nodes[1].dim, f"{name}()")
            if name == "atan2":
                dim = DIMLESS
        else:
            dim = None
    inputs = frozenset().union(*(n.inputs for n in nodes))
    deg = 0 if all(n.degree == 0 for n in nodes) else 2
    if name == "fabs" or name in ("fmin", "fmax"):
        deg = 0 if deg == 0 else 2
    return graph.add(Node(name, tuple(s.index for s in lifted), dim=dim, inputs=inputs, degree=deg,
                          timed=any(n.timed for n in nodes)))


def select(cond: Sym, a: object, b: object) -> Sym:
    """Traced ``a if cond else b`` (both branches are recorded; pycode specialises static conditions)."""
    base = cond if isinstance(cond, Sym) else (a if isinstance(a, Sym) else b)
    c = base._lift(cond)
    sa, sb = base._lift(a), base._lift(b)
    nc, na, nb = c.node, sa.node, sb.node
    dim = _same(na.dim, nb.dim, "where() branches")
    deg = 2 if nc.degree > 0 else max(na.degree, nb.degree)
    return base.graph.add(Node("select", (c.index, sa.index, sb.index), dim=dim,
                               inputs=nc.inputs | na.inputs | nb.inputs, degree=deg,
                               timed=nc.timed or na.timed or nb.timed))


def table_call(name: str, table: TableSym, *args: object, dim: tuple | None = None) -> Sym:
    """Record a call of table primitive ``name`` (C: ``name(const cs_table *, double...)``)."""
    syms = [a for a in args if isinstance(a, Sym)]
    if not syms:
        raise TranslationError(f"{name}() needs a traced argument at {user_line()}")
    graph = syms[0].graph
    lifted = [syms[0]._lift(a) for a in args]
    nodes = [s.node for s in lifted]
    return graph.add(Node(name, (("table", table.index), *(s.index for s in lifted)), dim=dim,
                          inputs=frozenset().union(*(n.inputs for n in nodes)),
                          degree=0 if all(n.degree == 0 for n in nodes) else 2,
                          timed=any(n.timed for n in nodes)))
