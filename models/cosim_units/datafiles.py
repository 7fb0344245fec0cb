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

DATA_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")


@cache
def load(name: str) -> dict[str, Any]:
    """The JSON data file ``data/<name>.json`` (e.g. ``tractor-semitrailer``)."""
    with open(os.path.join(DATA_DIR, f"{name}.json"), encoding="utf-8") as fh:
        return json.load(fh)


def tractor_semitrailer(key: str) -> float:
    """One parameter of the tractor-semitrailer data file (report nomenclature, SI units), e.g. ``"K1"``."""
    return float(load("tractor-semitrailer")[key])
