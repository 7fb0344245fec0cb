"""Physical ranges of parameters: what a model description declares, and the check before a run.

A variable's range is its modelDescription ``min``/``max`` (inclusive, FMI 2.0) and, for cosim's units, the
``positive`` flag of the unit form (masses, inertias, lengths: ``> 0``), written into the cosim vendor
annotation because FMI's ``min`` cannot say "exclusive" (the XML carries ``min="0"`` for other tools).
The master checks every value set on a Real or Integer variable (scenario file, SSP, ``--set`` /
``parameters=``) before any FMU is instantiated: non-finite Reals and values outside the range are user
errors naming the component.variable, the value, the range and where the value came from.
"""

from __future__ import annotations

import math


def format_range(lo: float | None, hi: float | None, positive: bool = False) -> str:
    """The range in interval notation: ``(0, inf)``, ``[0, 1]``, ``[0, inf)``, ``(-inf, inf)``."""
    low = "(0" if positive and (lo is None or lo <= 0) else ("(-inf" if lo is None else f"[{lo:g}")
    high = "inf)" if hi is None else f"{hi:g}]"
    return f"{low}, {high}"


def range_problem(value: float, lo: float | None, hi: float | None, positive: bool = False) -> str | None:
    """Why ``value`` is outside the range, or None when it is inside (non-finite values never are)."""
    if not math.isfinite(value):
        return "must be a finite number"
    if positive and not value > 0:
        return f"must be > 0 (range {format_range(lo, hi, positive)})"
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        return f"outside the range {format_range(lo, hi, positive)}"
    return None
