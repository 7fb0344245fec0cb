"""Tractor-semitrailer benchmark: 30 s drive on an ISO 8608 class C road at 20 m/s, in one run.

Prints the real-time factor of the co-simulation (simulated time / wall time of ``Execution.run``), its
error against the linear monolithic reference (max |cosim - reference| / max |reference| per
coordinate), the wall time of the monolithic reference and the ratio of the wall times.
Target of the issue: >= 10x faster than real time on one core at 1e-4 accuracy.

Both models start at rest in the static position, the road fading in from flat over the first 10 m (road
``fade_in``), so the comparison has identical initial conditions and no start-up jolt. Several macro steps
in one run; the summary names the fastest step meeting 1e-4.

Usage: ``python benchmarks/tractor_semitrailer.py [--stop-time 30] [--steps 1e-3 2e-3 5e-3] [--n-waves 200]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cosim.execution import Execution
from cosim.scenario import load
from cosim.systems.tractor_semitrailer import reference as ref

ROOT = Path(__file__).resolve().parents[1]


def _roads():
    return ref.roads_module()


def _cosim(par: dict, stop: float, step: float) -> tuple[object, float]:
    ex = Execution(load("tractor-semitrailer"), stop_time=stop, step=step, parameters=par)
    with ex:
        ex.initialize()
        t0 = time.perf_counter()
        ex.run()
        wall = time.perf_counter() - t0
        return ex.result(), wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=30.0, help="simulated time [s]")
    ap.add_argument("--steps", type=float, nargs="+", default=[1e-3, 2e-3, 5e-3], help="macro steps [s]")
    ap.add_argument("--n-waves", type=int, default=200, help="sinusoids of the ISO 8608 road")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fade-in", type=float, default=10.0,
                    help="road fades in from flat over this length [m] (both models start at rest, no jolt)")
    args = ap.parse_args()
    par = {"road.kind": "iso8608", "road.road_class": "C", "road.seed": float(args.seed),
           "road.n_waves": float(args.n_waves), "vehicle.speed": 20.0, "road.fade_in": args.fade_in}
    roads = _roads()
    road = roads.ISO8608("C", seed=args.seed, length=1000.0, n_waves=args.n_waves)
    if args.fade_in > 0.0:
        road = roads.FadeIn(road, args.fade_in)
    p = ref.TractorParams.from_json()
    print(f"tractor-semitrailer, ISO 8608 class C road ({args.n_waves} waves, seed {args.seed}, fade-in "
          f"{args.fade_in:g} m), 20 m/s, {args.stop_time:g} s simulated; one core, Python FMUs (pythonfmu)")
    t_fine = np.arange(0.0, args.stop_time + 1e-9, min(args.steps))
    t0 = time.perf_counter()
    r_all = ref.simulate_linear(p, road, 20.0, t_fine, x0=np.zeros(12))
    wall_ref = time.perf_counter() - t0
    print(f"monolithic linear reference (solve_ivp DOP853, rtol 1e-10, atol 1e-13): {wall_ref:.2f} s wall, "
          f"real-time factor {args.stop_time / wall_ref:.2f}")
    rows = []
    for step in args.steps:
        df, wall = _cosim(par, args.stop_time, step)
        t = df.index.to_numpy()
        k = np.rint(t / t_fine[1]).astype(int)  # the co-simulation times are multiples of the finest step
        if k[-1] < len(t_fine) and np.allclose(t_fine[k], t, rtol=0.0, atol=1e-9):
            r = r_all.iloc[k]
        else:
            r = ref.simulate_linear(p, road, 20.0, t, x0=np.zeros(12))
        errs = {c: float(np.max(np.abs(df[c].to_numpy() - r[c].to_numpy())) / np.max(np.abs(r[c].to_numpy())))
                for c in ref.RESULT_NAMES}
        worst = max(errs, key=errs.get)
        rows.append((step, wall, errs[worst], worst))
        print(f"\nco-simulation step {step:g} s ({df.attrs.get('method')}): {wall:.2f} s wall, "
              f"{1e3 * wall / round(args.stop_time / step):.2f} ms per macro step, real-time factor "
              f"{args.stop_time / wall:.3f}; wall-time ratio cosim / reference {wall / wall_ref:.1f}")
        for c in ref.RESULT_NAMES:
            print(f"  {c:20s} amplitude {np.max(np.abs(r[c].to_numpy())):10.4e}  relative error {errs[c]:9.2e}")
    print("\nsummary (relative error = max |cosim - reference| / max |reference|, worst coordinate):")
    print(f"  {'step [s]':>9s} {'wall [s]':>9s} {'RTF':>7s} {'cosim/ref':>10s} {'error':>9s}  worst")
    for step, wall, err, worst in rows:
        print(f"  {step:9.3g} {wall:9.2f} {args.stop_time / wall:7.3f} {wall / wall_ref:10.1f} {err:9.2e}  {worst}")
    ok = [row for row in rows if row[2] <= 1e-4]
    if ok:
        best = min(ok, key=lambda row: row[1])
        print(f"fastest step meeting 1e-4: {best[0]:g} s, real-time factor {args.stop_time / best[1]:.3f} "
              f"(target >= 10: {'met' if args.stop_time / best[1] >= 10 else 'NOT met'})")
    else:
        print("no step met 1e-4")


if __name__ == "__main__":
    main()
