"""The math namespace ``m`` that unit functions are written over, the same object in both runtimes.

Called with floats (the Python runtime) each function computes with Python's float arithmetic and
:mod:`math` (which is the C library's libm). Called with traced values (:class:`cosim_units.trace.Sym`,
the native build) it records the operation; the generated C calls the same libm function, or, for
``min``/``max``/``where``, the same comparison. Both runtimes therefore perform identical IEEE
operations in the same order.

Functions: sin cos tan asin acos atan atan2 sinh cosh tanh exp log log10 sqrt abs floor ceil fmod,
min max clip (Python's semantics: ``min(a, b) = b if b < a else a``), where(cond, a, b),
logical_and/or/not, and the table primitives of :mod:`cosim_units.primitives` (interp1 ...).
Constants: pi, e.

To add a function: write its float version here (or in primitives.py for table functions), register it
in :data:`C_FUNCTIONS` with the name of the C function that computes the same thing (in libm or in
``src/cosim/build/native/runtime.h``). See docs/native.md.
"""

from __future__ import annotations

import math

from . import primitives
from .trace import Sym, TableSym, func, select, table_call

# Python name -> C function (libm or the native runtime); argument count is the Python function's.
C_FUNCTIONS = {
    "sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos", "atan": "atan",
    "atan2": "atan2", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "exp": "exp", "log": "log",
    "log10": "log10", "sqrt": "sqrt", "abs": "fabs", "floor": "floor", "ceil": "ceil", "fmod": "fmod",
}


def _traced(*args: object) -> bool:
    for a in args:
        if isinstance(a, Sym):
            return True
    return False


def _make(pyname: str, cname: str, pyfunc):
    def f(*args):
        if _traced(*args):
            return func(cname, *args)
        return pyfunc(*args)

    f.__name__ = pyname
    f.__doc__ = f"{pyname}(...): math.{pyname} on floats, C {cname}() when traced."
    return f


class MathNamespace:
    """The ``m`` argument of unit functions."""

    pi = math.pi
    e = math.e

    def __init__(self) -> None:
        for name, cname in C_FUNCTIONS.items():
            if name == "abs":
                py = abs
            elif name in ("floor", "ceil"):
                base = getattr(math, name)
                py = (lambda b: (lambda x: float(b(x))))(base)
            else:
                py = getattr(math, name)
            setattr(self, name, _make(name, cname, py))
        for name in primitives.TABLE_FUNCTIONS:
            setattr(self, name, self._table_function(name))

    @staticmethod
    def _table_function(name: str):
        py = getattr(primitives, name)

        def f(table, *args):
            if isinstance(table, TableSym):
                return table_call(f"cs_{name}", table, *args)
            return py(table, *args)

        f.__name__ = name
        f.__doc__ = py.__doc__
        return f

    @staticmethod
    def min(a, b):
        """Python's min(a, b): ``b if b < a else a``."""
        if _traced(a, b):
            sa, sb = _lift_pair(a, b)
            return select(sb < sa, b, a)
        return b if b < a else a

    @staticmethod
    def max(a, b):
        """Python's max(a, b): ``b if b > a else a``."""
        if _traced(a, b):
            sa, sb = _lift_pair(a, b)
            return select(sb > sa, b, a)
        return b if b > a else a

    def clip(self, x, lo, hi):
        """min(max(x, lo), hi)."""
        return self.min(self.max(x, lo), hi)

    @staticmethod
    def where(cond, a, b):
        """``a if cond else b`` (no Python branch on traced values). Traced, both branches are computed, unless
        ``cond`` depends only on choices and fixed parameters (then only the chosen one: cosim_units.pycode)."""
        if _traced(cond, a, b):
            return select(cond, a, b)
        return a if cond else b

    @staticmethod
    def logical_and(a, b):
        if _traced(a, b):
            return select(a, select(b, 1.0, 0.0), 0.0) > 0.5
        return bool(a) and bool(b)

    @staticmethod
    def logical_or(a, b):
        if _traced(a, b):
            return select(a, 1.0, select(b, 1.0, 0.0)) > 0.5
        return bool(a) or bool(b)

    @staticmethod
    def logical_not(a):
        if _traced(a):
            return select(a, 0.0, 1.0) > 0.5
        return not a


def _lift_pair(a, b):
    base = a if isinstance(a, Sym) else b
    return base._lift(a), base._lift(b)


m = MathNamespace()
