"""Tractor-semitrailer benchmark: 30 s drive on an ISO 8608 class C road at 20 m/s, in one run.

Prints the real-time factor of the co-simulation (simulated time / wall time of ``Execution.run``), its
error against the linear monolithic reference (max |cosim - reference| / max |reference| per
coordinate), the wall time of the monolithic reference and the ratio of the wall times.
Target of the issue: >= 10x faster than real time on one core at 1e-4 accuracy.

Usage: ``python benchmarks/tractor_semitrailer.py [--stop-time 30] [--step 1e-3] [--n-waves 200]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path

import numpy as np

from cosim.execution import Execution
from cosim.reference import tractor_semitrailer as ref
from cosim.scenario import load

ROOT = Path(__file__).resolve().parents[1]


def _roads():
    spec = importlib.util.spec_from_file_location("_bench_roads", ROOT / "models" / "cosim_units" / "roads.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=30.0, help="simulated time [s]")
    ap.add_argument("--step", type=float, default=1e-3, help="macro step [s]")
    ap.add_argument("--n-waves", type=int, default=200, help="sinusoids of the ISO 8608 road")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    par = {"road.kind": "iso8608", "road.road_class": "C", "road.seed": float(args.seed),
           "road.n_waves": float(args.n_waves), "road.speed": 20.0}
    ex = Execution(load("tractor-semitrailer"), stop_time=args.stop_time, step=args.step, parameters=par)
    with ex:
        ex.initialize()
        t0 = time.perf_counter()
        ex.run()
        wall = time.perf_counter() - t0
        df = ex.result()
    p = ref.TractorParams.from_json()
    road = _roads().ISO8608("C", seed=args.seed, length=1000.0, n_waves=args.n_waves)
    t0 = time.perf_counter()
    r = ref.simulate_linear(p, road, 20.0, df.index.to_numpy(), x0=np.zeros(12))
    wall_ref = time.perf_counter() - t0
    print(f"co-simulation: {args.stop_time:g} s in {wall:.2f} s wall, real-time factor {args.stop_time / wall:.3f} "
          f"(step {args.step:g} s, {df.attrs.get('method')})")
    print(f"monolithic linear reference (DOP853, rtol 1e-10): {wall_ref:.2f} s wall; "
          f"wall-time ratio cosim / reference = {wall / wall_ref:.2f}")
    worst = 0.0
    for c in ref.RESULT_NAMES:
        a, b = df[c].to_numpy(), r[c].to_numpy()
        err = float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
        worst = max(worst, err)
        print(f"  {c:20s} amplitude {np.max(np.abs(b)):10.4e}  relative error {err:9.2e}")
    print(f"largest relative error {worst:.2e}; target: real-time factor >= 10 at 1e-4")


if __name__ == "__main__":
    main()
