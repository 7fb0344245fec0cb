"""Tractor-semitrailer benchmark: 30 s drive on an ISO 8608 class C road at 20 m/s, in one run.

Prints the real-time factor of the co-simulation (simulated time / wall time of ``Execution.run``), its
error against the linear monolithic reference (max |cosim - reference| / max |reference| per
coordinate), the wall time of the monolithic reference and the ratio of the wall times.
Target of the issue: >= 10x faster than real time on one core at 1e-4 accuracy.

Both models start at rest in the static position, the road fading in from flat over the first 10 m (road
``fade_in``), so the comparison has identical initial conditions and no start-up jolt. Several macro steps
in one run; the summary names the fastest step meeting 1e-4.

The "physical limit" row: the fastest monolithic solution of this system we can write, the linear model
(II-13) discretized exactly for the step (matrix exponential of the model augmented with a road input
(g, g') held piecewise linear over each step, i.e. first-order hold) and stepped in compiled C (a small
loop compiled with gcc at run time): x_{k+1} = Phi x_k + G0 u_k + G1 u_{k+1}. Its wall time counts the
road evaluation, the matrix exponential, the stepping and the outputs; its error against the DOP853
reference is printed too. ``--fade-in 0`` runs the road without fade-in (both models from rest).

Usage: ``python benchmarks/tractor_semitrailer.py [--stop-time 30] [--steps 1e-3 2e-3 5e-3] [--n-waves 200]
[--fade-in 10]``.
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


_LTI_C = r"""
#include <stdint.h>
void lti_run(int64_t n, int64_t m, int64_t steps, const double *phi, const double *g0, const double *g1,
             const double *u, double *x)
{   /* x: (steps + 1) x n, row 0 given; u: (steps + 1) x m */
    int64_t k, i, j;
    for (k = 0; k < steps; ++k) {
        const double *xk = x + k * n, *uk = u + k * m, *uk1 = uk + m;
        double *xn = x + (k + 1) * n;
        for (i = 0; i < n; ++i) {
            double s = 0.0;
            for (j = 0; j < n; ++j) s += phi[i * n + j] * xk[j];
            for (j = 0; j < m; ++j) s += g0[i * m + j] * uk[j] + g1[i * m + j] * uk1[j];
            xn[i] = s;
        }
    }
}
"""


def _lti_lib():
    import ctypes
    import shutil
    import subprocess
    import tempfile

    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None
    tmp = Path(tempfile.mkdtemp(prefix="cosim_lti_"))
    (tmp / "lti.c").write_text(_LTI_C)
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(tmp / "lti.so"), str(tmp / "lti.c")], check=True)
    lib = ctypes.CDLL(str(tmp / "lti.so"))
    lib.lti_run.restype = None
    lib.lti_run.argtypes = [ctypes.c_int64] * 3 + [ctypes.c_void_p] * 5
    return lib


def exact_discrete(p, road, speed: float, stop: float, step: float, lib) -> tuple[object, float, float]:
    """The linear model stepped exactly (first-order hold of the road input) in C; returns the results
    (DataFrame like ref.simulate_linear), the total wall time and the stepping's wall time (s)."""
    import pandas as pd
    from scipy.linalg import expm

    t0 = time.perf_counter()
    M, C, K, _ = ref.matrices(p)
    B0, B1 = ref.road_input_matrices(p)
    Minv = np.linalg.inv(M)
    n, m = 12, 6
    A = np.zeros((n, n))
    A[:6, 6:] = np.eye(6)
    A[6:, :6], A[6:, 6:] = -Minv @ K, -Minv @ C
    B = np.zeros((n, m))
    B[6:, :3], B[6:, 3:] = Minv @ B0, Minv @ B1
    aug = np.zeros((n + 2 * m, n + 2 * m))
    aug[:n, :n], aug[:n, n:n + m], aug[n:n + m, n + m:] = A * step, B * step, np.eye(m)
    F = expm(aug)
    phi, ga, gb = F[:n, :n], F[:n, n:n + m], F[:n, n + m:]
    g0, g1 = np.ascontiguousarray(ga - gb), np.ascontiguousarray(gb)
    phi = np.ascontiguousarray(phi)
    steps = int(round(stop / step))
    t = np.arange(steps + 1) * step
    g, gd = ref.road_inputs(p, road, speed, t)
    u = np.ascontiguousarray(np.hstack([g, gd]))
    x = np.zeros((steps + 1, n))
    t1 = time.perf_counter()
    lib.lti_run(n, m, steps, phi.ctypes.data, g0.ctypes.data, g1.ctypes.data, u.ctypes.data, x.ctypes.data)
    stepping = time.perf_counter() - t1
    Cq, Cv, D0, D1 = ref.output_matrices(p)
    out = x[:, :6] @ Cq.T + x[:, 6:] @ Cv.T + g @ D0.T + gd @ D1.T
    df = pd.DataFrame(out, index=pd.Index(t, name="time"), columns=list(ref.RESULT_NAMES))
    return df, time.perf_counter() - t0, stepping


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
    lib = _lti_lib()
    limit = {}
    if lib is None:
        print("physical limit: no C compiler, skipped")
    for step in args.steps if lib is not None else []:
        df_x, wall_x, wall_step = exact_discrete(p, road, 20.0, args.stop_time, step, lib)
        k = np.rint(df_x.index.to_numpy() / t_fine[1]).astype(int)
        r = r_all.iloc[k] if k[-1] < len(t_fine) else ref.simulate_linear(p, road, 20.0, df_x.index.to_numpy(),
                                                                            x0=np.zeros(12))
        err = max(float(np.max(np.abs(df_x[c].to_numpy() - r[c].to_numpy())) / np.max(np.abs(r[c].to_numpy())))
                  for c in ref.RESULT_NAMES)
        limit[step] = wall_x
        print(f"physical limit, step {step:g} s (exact discretization, first-order hold, stepped in C): "
              f"{wall_x * 1e3:.1f} ms wall ({wall_step * 1e3:.2f} ms stepping), real-time factor "
              f"{args.stop_time / wall_x:.0f}, worst error {err:.2e}")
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
        vs_limit = f", cosim / physical limit {wall / limit[step]:.0f}" if step in limit else ""
        print(f"\nco-simulation step {step:g} s ({df.attrs.get('method')}): {wall:.2f} s wall, "
              f"{1e3 * wall / round(args.stop_time / step):.2f} ms per macro step, real-time factor "
              f"{args.stop_time / wall:.3f}; wall-time ratio cosim / reference {wall / wall_ref:.1f}{vs_limit}")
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
