"""Quarter-car speed: wall time per simulated second, microseconds per FMU per macro step, and the ratio
to the monolithic scipy solve, all measured in this run (median of several repeats).

usage: python benchmarks/quarter_car.py [--repeats N] [--stop-time T] [--step H]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import cosim
from cosim.systems.quarter_car.reference import QuarterCarParams, simulate_reference


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--stop-time", type=float, default=2.0)
    ap.add_argument("--step", type=float, default=1e-4)
    a = ap.parse_args()
    n_fmus, n_steps = 5, int(round(a.stop_time / a.step))
    cosim.simulate("quarter-car", stop_time=0.01, step=a.step, progress=False)  # warm-up (build, caches)
    co, ref_t, err = [], [], None
    t_eval = np.linspace(0.0, a.stop_time, n_steps + 1)
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        df = cosim.simulate("quarter-car", stop_time=a.stop_time, step=a.step, progress=False,
                            outputs=["sprung.x", "unsprung.x"])
        co.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref = simulate_reference(QuarterCarParams(), t_eval)
        ref_t.append(time.perf_counter() - t0)
        err = float(np.max(np.abs(df["sprung.x"].values - ref["sprung.x"].values)) / np.max(np.abs(ref["sprung.x"])))
    c, r = statistics.median(co), statistics.median(ref_t)
    print(f"quarter car, {n_fmus} FMUs, H = {a.step:g} s, {a.stop_time:g} s simulated, median of {a.repeats}")
    print(f"  co-simulation wall time        {c:9.3f} s   ({c / a.stop_time:.3f} s per simulated s)")
    print(f"  per FMU per macro step         {1e6 * c / (n_fmus * n_steps):9.2f} us")
    print(f"  monolithic scipy (DOP853 1e-12) {r:8.3f} s")
    print(f"  ratio co-simulation / monolithic {c / r:7.2f}")
    print(f"  max error vs reference          {err:9.2e} of the amplitude")


if __name__ == "__main__":
    main()
