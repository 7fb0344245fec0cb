"""What a scenario lets the user set: :func:`parameters` (``cosim params SCENARIO``).

One row per settable name: each alias of the scenario (``[aliases]``, e.g. ``vehicle.speed``) with the
component parameters it stands for, then every parameter of every component and every input no connection
drives, as ``component.variable``. Columns: ``name``, ``target`` (an alias's component parameters, else
empty), ``causality``, ``type``, ``unit`` (SI), ``default`` (the scenario's value, else the FMU's start),
``min``, ``max`` (the model description's, NaN when unbounded), ``range`` (interval notation; ``(0, inf)``
for parameters declared positive), ``description``. Only model descriptions are read: no FMU is loaded.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from ..errors import UserError, unprefixed
from ..run.coupling.wiring import resolve_links, split
from .checks import hinge_driven, merge_parameters, read_infos, unconnected_inputs
from .ranges import format_range
from .scenario import load
from .system import System

COLUMNS = ["name", "target", "causality", "type", "unit", "default", "min", "max", "range", "description"]


def parameters(scenario: str | Path | System, runtime: str = "python") -> pd.DataFrame:
    """Every settable name of ``scenario`` (built-in name, .toml/.ssp path or System) with its unit, default,
    range and description (see the module docstring for the columns); for an ``.fmu`` path every variable of
    that FMU (:func:`fmu_variables`)."""
    if not isinstance(scenario, System) and str(scenario).endswith(".fmu"):
        return fmu_variables(scenario)
    system = scenario if isinstance(scenario, System) else load(scenario)
    infos, problems = read_infos(system, runtime)
    if problems:
        raise UserError(f"{system.source}: " + "; ".join(unprefixed(system.source, problems)))
    merged, problems = merge_parameters(system, infos)
    names = {**system.constants, **{k: v for k, v in merged.items() if isinstance(v, (int, float))}}
    links, link_problems = resolve_links(system, infos, names)
    if problems or link_problems:
        raise UserError(f"{system.source}: " + "; ".join(unprefixed(system.source, problems + link_problems)))
    free = {u.name for u in unconnected_inputs(infos, links, merged, hinge_driven(system, infos)[0])}
    solved = set(system.equilibrium.unknowns) if system.equilibrium is not None else set()

    def row(name: str, target: str, comp: str, var: str) -> dict:
        v = infos[comp].variables[var]
        positive = var in infos[comp].positive
        default = merged.get(f"{comp}.{var}", v.start)
        if v.type == "Real" and isinstance(default, str):
            try:
                default = float(default)
            except ValueError:
                pass
        text = v.description
        if f"{comp}.{var}" in solved and "equilibrium solve" not in text:
            text += " (set by the equilibrium solve)"
        numeric = v.type in ("Real", "Integer")
        return {"name": name, "target": target, "causality": v.causality, "type": v.type, "unit": v.unit,
                "default": default, "min": math.nan if v.min is None else v.min,
                "max": math.nan if v.max is None else v.max,
                "range": format_range(v.min, v.max, positive) if numeric else "", "description": text}

    rows = []
    for alias, targets in system.aliases.items():
        comp, var = split(targets[0])
        if comp in infos and var in infos[comp].variables:
            rows.append(row(alias, ", ".join(targets), comp, var))
    for comp, info in infos.items():
        for var, v in info.variables.items():
            if f"{comp}.{var}" in system.aliases:  # an alias by the same name stands for it (and others)
                continue
            if v.causality == "parameter" and v.variability != "constant" or f"{comp}.{var}" in free:
                rows.append(row(f"{comp}.{var}", "", comp, var))
    return pd.DataFrame(rows, columns=COLUMNS)


def fmu_variables(path: str | Path) -> pd.DataFrame:
    """Every variable of the FMU ``path`` (model description only, nothing loaded), in declaration order, in
    the columns of :func:`parameters` (``default``: the start value, ``target`` empty); attrs["fmu"]: path."""
    from ..fmi.unit import ModelInfo

    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: FMU file not found")
    info = ModelInfo.read(path)
    rows = []
    for name, v in info.variables.items():
        numeric = v.type in ("Real", "Integer")
        default = v.start
        if v.type == "Real" and isinstance(default, str):
            try:
                default = float(default)
            except ValueError:
                pass
        rows.append({"name": name, "target": "", "causality": v.causality, "type": v.type, "unit": v.unit,
                     "default": default, "min": math.nan if v.min is None else v.min,
                     "max": math.nan if v.max is None else v.max,
                     "range": format_range(v.min, v.max, name in info.positive) if numeric else "",
                     "description": v.description})
    df = pd.DataFrame(rows, columns=COLUMNS)
    df.attrs["fmu"] = str(path)
    return df


def format_table(df: pd.DataFrame) -> str:
    """The table ``cosim params`` prints: name (-> alias target), unit, default, range, description; for one
    FMU (:func:`fmu_variables`) also each variable's causality."""
    if df.attrs.get("fmu"):
        df = df.assign(name=[f"{n} ({c})" for n, c in zip(df["name"], df["causality"])])
    shown = [(r.name + (f" -> {r.target}" if r.target else ""), r.unit or "", _value(r.default), r.range,
              r.description) for r in df.itertuples()]
    head = ("name", "unit", "default", "range", "description")
    widths = [max([len(head[i])] + [len(s[i]) for s in shown]) for i in range(4)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head[:4], widths)) + "  " + head[4]]
    lines += ["  ".join(c.ljust(w) for c, w in zip(s[:4], widths)) + "  " + s[4] for s in shown]
    return "\n".join(lines)


def _value(x: object) -> str:
    if x is None or isinstance(x, float) and math.isnan(x):  # no start value (an output)
        return ""
    return f"{x:.6g}" if isinstance(x, float) else str(x)
