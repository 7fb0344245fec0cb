"""Parameter data files bundled with the units (``cosim_units/data/*.json``): each value has one source.

Units read their defaults here in ``declare``; cosim (the master side: references, reports) reads the
same files by path (``importlib.util.find_spec("cosim_units").submodule_search_locations``) without
importing this package.
"""

from __future__ import annotations

import json
import os
from functools import cache
from typing import Any

from . import folder


@cache
def load(name: str) -> dict[str, Any]:
    """The JSON data file ``data/<name>.json`` (e.g. ``tractor-semitrailer``), from the package's live folder
    (an FMU's copy may outlive its first unpack folder: :func:`cosim_units.folder`)."""
    with open(os.path.join(folder(), "data", f"{name}.json"), encoding="utf-8") as fh:
        return json.load(fh)


def quarter_car(key: str) -> float:
    """One value of Table I of the quarter-car paper (``data/quarter-car.json``, SI), e.g. ``"Ms"``."""
    return float(load("quarter-car")[key])


def tractor_semitrailer(key: str) -> float:
    """One parameter of the tractor-semitrailer data file (report nomenclature, SI units), e.g. ``"K1"``."""
    return float(load("tractor-semitrailer")[key])


def tractor_static_load(element: str, g: float = 9.81) -> float:
    """Static compression force (N) of a tractor-semitrailer tyre or suspension (``front_tire``,
    ``rear_suspension`` ...) of the data file's vehicle under gravity g (m/s2): the trailer weight shared by the
    kingpin (Q / (P + Q)) and its axle, the tractor axle loads from the moments about the tractor CG, a tyre
    carrying its axle set's weight too (the statics of cosim.systems.tractor_semitrailer.report.static_tyre_loads,
    tested equal)."""
    p = load("tractor-semitrailer")
    fa = p["M2"] * g * p["Q"] / (p["P"] + p["Q"])
    springs = {"front": (p["M1"] * g * p["N"] + fa * (p["N"] - p["R"])) / (p["L"] + p["N"]),
               "rear": (p["M1"] * g * p["L"] + fa * (p["L"] + p["R"])) / (p["L"] + p["N"]),
               "trailer": p["M2"] * g * p["P"] / (p["P"] + p["Q"])}
    axles = {"front": p["M3"], "rear": p["M4"], "trailer": p["M5"]}
    group, kind = element.split("_")
    return float(springs[group] + (axles[group] * g if kind == "tire" else 0.0))


class DataDefaults:
    """A unit declaration (the ``d`` of ``declare``) whose parameter defaults come from a data file:
    ``parameter(name, ...)`` takes the file's value of ``keys[name]`` as its start value."""

    def __init__(self, d: Any, file: str, keys: dict[str, str]) -> None:
        object.__setattr__(self, "_d", d)
        object.__setattr__(self, "_starts", {name: float(load(file)[key]) for name, key in keys.items()})

    def parameter(self, name: str, start: float, *args: Any, **kwargs: Any) -> None:
        self._d.parameter(name, self._starts.get(name, start), *args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._d, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._d, name, value)


def tractor_defaults(d: Any, **keys: str) -> DataDefaults:
    """``d`` with defaults from the tractor-semitrailer data file, e.g. ``tractor_defaults(d, k="K1")``."""
    return DataDefaults(d, "tractor-semitrailer", keys)
