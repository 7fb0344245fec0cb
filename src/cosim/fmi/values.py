"""FMI 2.0 typed values: conversion of given values to a variable's declared type, result dtypes, CSV text.

The five FMI 2.0 types and how cosim carries them:

=============  ==========================  ===================  ==================================
FMI type       ``coerce`` accepts           result dtype          CSV text
=============  ==========================  ===================  ==================================
Real           numbers, numeric text        float64               ``repr(float)``
Integer        whole numbers (int32)        int64                 ``12``
Enumeration    item value or item name      int64 (item value)    ``2`` (names: ``attrs["enumerations"]``)
Boolean        true/false, 1/0, yes/no      bool                  ``true`` / ``false``
String         text                         string                ``"quoted"`` (``"`` doubled)
Binary (3.0)   bytes or hex text            object (bytes)        hex, as fmpy writes it (``666f6f``)
=============  ==========================  ===================  ==================================

In the exchange (:mod:`cosim.run.coupling.wiring`) every value sits in one float64 array: Integer, Enumeration
and Boolean values are exact there (int32 fits a double), String values are codes into a text table
(:class:`TextTable`) that observers decode.
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UserError

if TYPE_CHECKING:
    import pandas as pd

    from .unit import Variable

TYPES = ("Real", "Integer", "Enumeration", "Boolean", "String")
RECORDED = (*TYPES, "Binary")  # FMI 3.0 Binary values are recorded too (codes of the text table, like String)
# integer ranges by the variable's C type (FMI 2.0: Int32; FMI 3.0 variables name theirs in ``fmi_type``)
RANGES = {f"{u}Int{b}": ((0, 2 ** b - 1) if u else (-(2 ** (b - 1)), 2 ** (b - 1) - 1))
          for u in ("", "U") for b in (8, 16, 32, 64)}
_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


def coerce(var: Variable, value: object, where: str = "") -> float | int | bool | str:
    """``value`` as a value of ``var``'s declared type; :class:`UserError` naming ``where`` (e.g.
    'parameter road.kind') and the variable's type otherwise. Enumerations take an item value or name."""
    where = where or f"variable {var.name}"
    kind = var.type
    if kind not in TYPES:  # an FMI 3.0 Binary or Clock: the unit converts (cosim.fmi.unit3)
        return value
    if kind == "Real":
        if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
            return float(value)
        if isinstance(value, str):
            try:
                return float(value)
            except ValueError:
                pass
        raise UserError(f"{where}: expected a number, got {value!r} (the variable is Real)")
    if kind == "String":
        if isinstance(value, str):
            return value
        raise UserError(f"{where}: expected text, got {value!r} (the variable is String)")
    if kind == "Boolean":
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        if isinstance(value, numbers.Real) and value in (0, 1):
            return bool(value)
        if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
            return value.strip().lower() in _TRUE
        raise UserError(f"{where}: expected true or false, got {value!r} (the variable is Boolean)")
    items = dict(getattr(var, "items", ()) or ())
    if kind == "Enumeration" and isinstance(value, str) and value in items:
        return items[value]
    number = _whole(value)
    ctype = getattr(var, "fmi_type", "Int32")
    lo, hi = RANGES.get(ctype, RANGES["Int64"] if kind == "Enumeration" else RANGES["Int32"])
    if number is None or not lo <= number <= hi:
        names = f" or an item name ({', '.join(items)})" if items else ""
        rng = ctype.lower() if ctype in RANGES else "int32"
        raise UserError(f"{where}: expected a whole number in the {rng} range{names}, got {value!r} "
                        f"(the variable is {kind})")
    if kind == "Enumeration" and items and number not in items.values():
        raise UserError(f"{where}: {number} is not an item of the enumeration "
                        f"({', '.join(f'{k} = {v}' for k, v in items.items())})")
    return number


def _whole(value: object) -> int | None:
    """An integer from an int, an integral float or integer text; None otherwise (bools refused)."""
    if isinstance(value, (bool, np.bool_)):
        return None
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        value = float(value)
        return int(value) if math.isfinite(value) and value == int(value) else None
    if isinstance(value, str):
        try:
            return int(value.strip())
        except ValueError:
            try:
                return _whole(float(value))
            except ValueError:
                return None
    return None


def start_value(var: Variable) -> float | int | bool | str | None:
    """The declared start value of ``var`` in its type (None when it declares none)."""
    if var.start is None:
        return None
    if var.type == "String":
        return str(var.start)
    return coerce(var, var.start, f"start value of {var.name}")


class TextTable:
    """String (and FMI 3.0 Binary: bytes) values as float codes: :meth:`code` gives the code of a text (new
    texts appended), ``texts[code]`` gives it back. One table per execution, shared by the exchange and the
    observers."""

    def __init__(self) -> None:
        self.texts: list[str | bytes] = []
        self._codes: dict[str | bytes, int] = {}

    def code(self, text: str | bytes) -> float:
        code = self._codes.get(text)
        if code is None:
            code = self._codes[text] = len(self.texts)
            self.texts.append(text)
        return float(code)

    def text(self, code: float) -> str:
        return self.texts[int(code)]


def typed_column(values: np.ndarray, kind: str, texts: list[str]) -> np.ndarray | pd.api.extensions.ExtensionArray:
    """A recorded float64 column in its result dtype (see the module table)."""
    import pandas as pd

    if kind in ("Integer", "Enumeration"):
        return values.astype(np.int64)
    if kind == "Boolean":
        return values != 0.0
    if kind == "String":
        return pd.array([texts[int(c)] for c in values], dtype="string")
    if kind == "Binary":  # bytes objects, as fmpy gives them
        out = np.empty(len(values), dtype=object)
        out[:] = [texts[int(c)] for c in values]
        return out
    return values


def csv_text(value: float, kind: str, texts: list[str]) -> str:
    """One recorded value as CSV text (see the module table)."""
    if kind == "Real":
        return repr(float(value))
    if kind in ("Integer", "Enumeration"):
        return str(int(value))
    if kind == "Boolean":
        return "true" if value else "false"
    if kind == "Binary":  # hex text, as fmpy writes it
        return texts[int(value)].hex()
    return '"' + texts[int(value)].replace('"', '""') + '"'
