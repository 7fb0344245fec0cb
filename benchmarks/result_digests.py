"""SHA-1 digests of results, to check that a change keeps them bit-identical: run it on two checkouts and diff.

Prints one line per run: the native results of every built-in scenario at its defaults, the 30 s tractor drive on
the ISO 8608 class C road at 20 m/s (the tractor benchmark's case), and two pythonfmu runs (quarter car, hinge
two-mass). A digest covers the column names and every value's bytes (float64).

    .venv/bin/python benchmarks/result_digests.py > a.txt   # then, on the other checkout, > b.txt; diff a.txt b.txt
"""

from __future__ import annotations

import hashlib
import warnings

import numpy as np

import cosim
from cosim.describe.scenario import builtin_names

ISO_DRIVE = {"road.kind": "iso8608", "road.road_class": "C", "road.seed": 1.0, "road.n_waves": 0.0,
             "road.length": 1000.0, "vehicle.speed": 20.0, "road.fade_in": 0.0}


def digest(df) -> str:
    h = hashlib.sha1()
    h.update(",".join(map(str, df.columns)).encode())
    h.update(np.ascontiguousarray(df.to_numpy(dtype=float)).tobytes())
    return h.hexdigest()[:16]


def main() -> None:
    warnings.simplefilter("ignore")
    for name in builtin_names():
        df = cosim.simulate(name, runtime="native", progress=False)
        print(name, df.shape, digest(df))
    df = cosim.simulate("tractor-semitrailer", stop_time=30, step=1e-3, parameters=ISO_DRIVE, runtime="native",
                        progress=False)
    print("tractor-iso-30s", df.shape, digest(df))
    for name in ("quarter-car", "hinge-two-mass"):
        df = cosim.simulate(name, runtime="python", progress=False)
        print(name, "python", df.shape, digest(df))


if __name__ == "__main__":
    main()
