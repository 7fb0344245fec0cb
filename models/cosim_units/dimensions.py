"""Units of measure: parse unit strings into SI dimensions, for checks and for modelDescription.xml.

A unit string is a product/quotient of symbols with integer exponents, FMI style: ``m/s2``, ``kg.m2``,
``N.s/m``, ``1/(kg.m2)``, ``kg/m3``, ``Pa``, ``K``, ``W``, ``rad/s``. Symbols are the SI base units
(kg, m, s, K, A, mol, cd), ``rad`` and the derived units listed in :data:`DERIVED`, optionally with an SI
prefix (``mm``, ``kN``, ``MPa``, ``g``...). No table of whole unit strings: any combination works.

Two views of a unit:

* :func:`dimension`: the SI dimension as a tuple of exponents over :data:`BASE` (radian counts as
  dimensionless, so ``rad/s`` and ``1/s`` are compatible). Used by the equation dimension check.
* :func:`fmi_base_unit`: the ``BaseUnit`` attributes of modelDescription.xml (kg, m, s, K, A, mol,
  cd, rad exponents and factor).
"""

from __future__ import annotations

import re
from contextlib import contextmanager
from functools import cache

BASE = ("kg", "m", "s", "K", "A", "mol", "cd")
_FMI = BASE + ("rad",)

# symbol -> (factor to SI, exponents over _FMI)
DERIVED: dict[str, tuple[float, dict[str, int]]] = {
    "1": (1.0, {}),
    "kg": (1.0, {"kg": 1}),
    "g": (1e-3, {"kg": 1}),
    "m": (1.0, {"m": 1}),
    "s": (1.0, {"s": 1}),
    "min": (60.0, {"s": 1}),
    "h": (3600.0, {"s": 1}),
    "K": (1.0, {"K": 1}),
    "A": (1.0, {"A": 1}),
    "mol": (1.0, {"mol": 1}),
    "cd": (1.0, {"cd": 1}),
    "rad": (1.0, {"rad": 1}),
    "deg": (3.141592653589793 / 180.0, {"rad": 1}),
    "Hz": (1.0, {"s": -1}),
    "N": (1.0, {"kg": 1, "m": 1, "s": -2}),
    "Pa": (1.0, {"kg": 1, "m": -1, "s": -2}),
    "J": (1.0, {"kg": 1, "m": 2, "s": -2}),
    "W": (1.0, {"kg": 1, "m": 2, "s": -3}),
    "bar": (1e5, {"kg": 1, "m": -1, "s": -2}),
}
PREFIXES = {"n": 1e-9, "u": 1e-6, "m": 1e-3, "c": 1e-2, "k": 1e3, "M": 1e6, "G": 1e9}

_TOKEN = re.compile(r"\s*(?:(\()|(\))|([./])|([A-Za-z]+)(-?\d+)?|(1))")


class UnitError(ValueError):
    """A unit string that cannot be parsed."""


def _symbol(name: str) -> tuple[float, dict[str, int]]:
    if name in DERIVED:
        return DERIVED[name]
    if len(name) > 1 and name[0] in PREFIXES and name[1:] in DERIVED and name[1:] != "1":
        factor, exps = DERIVED[name[1:]]
        return PREFIXES[name[0]] * factor, exps
    raise UnitError(f"unknown unit symbol {name!r}")


@cache
def _parse(text: str) -> tuple[float, tuple[tuple[str, int], ...]]:
    tokens = []
    pos = 0
    text = text.strip()
    while pos < len(text):
        mt = _TOKEN.match(text, pos)
        if mt is None or mt.end() == pos:
            raise UnitError(f"cannot parse unit {text!r} at {text[pos:]!r}")
        tokens.append(mt.groups())
        pos = mt.end()
    index = 0

    def factor_() -> tuple[float, dict[str, int]]:
        nonlocal index
        if index >= len(tokens):
            raise UnitError(f"unit {text!r} ends early")
        lpar, _, _, sym, exp, one = tokens[index]
        index += 1
        if lpar:
            out = product()
            if index >= len(tokens) or not tokens[index][1]:
                raise UnitError(f"unit {text!r}: missing ')'")
            index += 1
            return out
        if one:
            return 1.0, {}
        if not sym:
            raise UnitError(f"unit {text!r}: unexpected token")
        f, e = _symbol(sym)
        n = int(exp) if exp else 1
        return f ** n, {k: v * n for k, v in e.items()}

    def product() -> tuple[float, dict[str, int]]:
        nonlocal index
        f, e = factor_()
        e = dict(e)
        while index < len(tokens) and tokens[index][2]:
            op = tokens[index][2]
            index += 1
            f2, e2 = factor_()
            sign = 1 if op == "." else -1
            f = f * f2 if sign > 0 else f / f2
            for k, v in e2.items():
                e[k] = e.get(k, 0) + sign * v
        return f, e

    f, e = product()
    if index != len(tokens):
        raise UnitError(f"cannot parse unit {text!r}")
    return f, tuple((k, v) for k, v in e.items() if v)


def dimension(unit: str) -> tuple[int, ...]:
    """SI dimension of ``unit`` as exponents over :data:`BASE` (radians are dimensionless)."""
    _, exps = _parse(unit)
    d = dict(exps)
    return tuple(d.get(b, 0) for b in BASE)


def fmi_base_unit(unit: str) -> dict[str, str]:
    """Attributes of the FMI 2.0 ``BaseUnit`` element of ``unit`` (non-zero exponents, factor if != 1)."""
    factor, exps = _parse(unit)
    attrs = {k: str(v) for k, v in exps}
    if factor != 1.0:
        attrs["factor"] = repr(factor)
    return attrs


def format_dimension(dim: tuple[int, ...]) -> str:
    """Readable form of a dimension tuple, e.g. ``kg.m/s2``."""
    num = [f"{b}{e if e != 1 else ''}" for b, e in zip(BASE, dim) if e > 0]
    den = [f"{b}{-e if e != -1 else ''}" for b, e in zip(BASE, dim) if e < 0]
    text = ".".join(num) or "1"
    return text + ("/" + ".".join(den) if den else "")


_NAMES: list[str] = []  # unit strings dimensions are named by in messages: the traced unit's declared units
COMMON = ("N", "N.m", "Pa", "J", "W")  # after them


@contextmanager
def named_by(units: list[str]):
    """Within the block, :func:`describe` names a dimension by the first of ``units`` (a unit's declared
    unit strings) that has it, else by one of :data:`COMMON`."""
    saved = list(_NAMES)
    _NAMES[:] = [u for u in dict.fromkeys(units) if u]
    try:
        yield
    finally:
        _NAMES[:] = saved


def describe(dim: tuple[int, ...]) -> str:
    """A dimension for a message, as the unit declares it with base SI beside it: ``N/m (kg/s2)``; base SI
    alone when no declared unit (nor N, N.m, Pa, J, W) has it, or when they read the same."""
    base = format_dimension(dim)
    for unit in [*_NAMES, *COMMON]:
        try:
            if any(dim) and dimension(unit) == tuple(dim):
                return base if unit == base else f"{unit} ({base})"
        except UnitError:
            continue
    return base
