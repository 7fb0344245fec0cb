"""The native runtime's kept tables (template.c ``cs_kept``): an instance built or reset with the arguments of a
table a pure builder already built in the process copies that table instead of building it anew. The copy must
have the bytes of a build: results equal a fresh process's, and other arguments give another table."""

from __future__ import annotations

import hashlib
import subprocess
import sys

import numpy as np

import cosim
from cosim.describe.scenario import load
from cosim.fmi.unit import UnitPool
from cosim.run.execution import Execution


def _iso(seed: float) -> dict:
    return {"road.kind": "iso8608", "road.road_class": "C", "road.seed": seed, "road.n_waves": 0.0,
            "road.length": 1000.0, "vehicle.speed": 20.0, "road.fade_in": 0.0}


def _digest(df) -> str:
    return hashlib.sha1(np.ascontiguousarray(df.to_numpy(dtype=np.float64)).tobytes()).hexdigest()


def _run(seed: float):
    return cosim.simulate("tractor-semitrailer", stop_time=0.05, step=1e-3, parameters=_iso(seed),
                          runtime="native", progress=False)


_FRESH = """
import hashlib, numpy as np, cosim
p = {p!r}
df = cosim.simulate("tractor-semitrailer", stop_time=0.05, step=1e-3, parameters=p, runtime="native",
                    progress=False)
print(hashlib.sha1(np.ascontiguousarray(df.to_numpy(dtype=np.float64)).tobytes()).hexdigest())
"""


def test_kept_iso_road_table_has_the_bits_of_a_build():
    a1, b, a2 = _run(1.0), _run(2.0), _run(1.0)  # built, built, built again (the kept one was seed 2)
    a3 = _run(1.0)  # now seed 1 is the kept table: copied
    road = [c for c in a1.columns if c.startswith("road.")]
    assert road and not np.array_equal(a1[road].to_numpy(), b[road].to_numpy())  # another seed, another road
    assert _digest(a1) == _digest(a2) == _digest(a3)
    fresh = subprocess.run([sys.executable, "-c", _FRESH.format(p=_iso(2.0))], capture_output=True, text=True,
                           check=True).stdout.split()[-1]
    assert fresh == _digest(b)  # seed 2's table built in a fresh process: the same bits
    fresh1 = subprocess.run([sys.executable, "-c", _FRESH.format(p=_iso(1.0))], capture_output=True, text=True,
                            check=True).stdout.split()[-1]
    assert fresh1 == _digest(a3)


def test_reset_unit_with_new_table_arguments_builds_its_table():
    """A pooled (fmi2Reset) road unit given another seed builds that seed's table, not the kept one."""
    system = load("tractor-semitrailer")
    pool = UnitPool()
    out = []
    for seed in (1.0, 2.0, 1.0):
        with Execution(system, stop_time=0.05, step=1e-3, runtime="native", pool=pool, parameters=_iso(seed),
                       progress=False) as ex:
            ex.initialize()
            ex.run()
            out.append(_digest(ex.result()))
    assert pool.reused > 0
    assert out[0] == out[2] != out[1]
    assert out[1] == _digest(_run(2.0))
