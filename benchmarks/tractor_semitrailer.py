"""Tractor-semitrailer benchmark: 30 s drive on an ISO 8608 class C road at 20 m/s, both runtimes, in one run.

For each runtime (native C FMUs, pythonfmu FMUs) and macro step it prints the wall time of one
``cosim.simulate`` call (loading, initialization, stepping and the result table in memory; a warm-up call
builds the FMUs first), the real-time factor (simulated time / that wall time) and the error against the
monolithic reference on every result (tractor, trailer, axles, tyre forces): max |cosim - reference| /
max |reference| per column. The fixed cost of a call (a one-step run: loading, initialization with the road
unit's ISO road tabulated by FFT) is printed first; it is part of every row's wall time.

Reference ("truth"): the linear model (II-13) from rest, the same ISO 8608 road, no fade-in (both models start
at rest in the static position), discretized exactly at 1/40 of the finest macro step (first-order-hold error
about 1e-6 of the amplitudes; ``--dop853``: DOP853, rtol 1e-10, atol 1e-13, minutes with every harmonic).

"Physical limit": the fastest monolithic solution of this system we could write. The linear model
discretized exactly for the step (matrix exponential of the model augmented with the road input (g, g')
held piecewise linear over each step, i.e. first-order hold), x_{k+1} = Phi x_k + G0 u_k + G1 u_{k+1},
stepped in C (compiled with gcc at run time, called through ctypes). The road inputs at the steps come from
one inverse FFT of the harmonic coefficients per axle (the samples are uniform in road position when
L / (V h) is a whole number; otherwise the vectorized sum of sines). Its wall time counts the road, the
matrix exponential, the stepping and the outputs.

Streaming: the same call with ``out=`` a CSV and a Parquet file, in rounds of max(--repeats, 3): each round an
in-memory call, then one call per format; the median over the rounds of each format's extra wall time over the
round's in-memory call is compared with the stepping itself (the in-memory calls' median). A first call per format,
which also imports its writer (pyarrow), is made before and printed beside.

Targets (issue 9), at 1e-4 on every result: native units >= 100x faster than real time, pythonfmu units
>= 1x; streaming to CSV or Parquet costs no more than the stepping. Targets (issue 23), at the default 1 ms
step: native >= 400x real time in one call (its loading, initialization, stepping and result table), a fixed
cost (a one-step call) <= 15 ms, cosim within about 3x of the physical limit; pythonfmu >= 1.5x.

Usage: ``python benchmarks/tractor_semitrailer.py [--stop-time 30] [--native-steps 5e-4 1e-3 2e-3]
[--python-steps 1e-3 2e-3] [--n-waves 0] [--seed 1] [--fade-in 0] [--no-stream] [--repeats 1]`` (``--repeats N``:
N calls per row, max(N, 3) one-step calls and max(N, 3) physical-limit calls, medians reported (the fastest
beside them); the process CPU time and the load average are printed too, for a machine shared with other jobs).
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import cosim
from cosim.systems.tractor_semitrailer import reference as ref

ROOT = Path(__file__).resolve().parents[1]
SPEED = 20.0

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


def _road_fft(road, length: float, p, steps: int, step: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(g, g') at t = k step, k = 0..steps, for the three axles, by inverse FFT of the ISO 8608 harmonics
    (None when L / (V step) is not a whole number)."""
    n = length / (SPEED * step)
    if not hasattr(road, "table") or abs(n - round(n)) > 1e-9 or round(n) < 2 * 2900:
        return None
    n = int(round(n))
    d = np.asarray(road.table.data, float).reshape(road.table.rows, 4)
    a, w, phi = d[:, 0], d[:, 1], d[:, 2]
    k = np.rint(w * length / (2.0 * np.pi)).astype(int)
    g = np.empty((steps + 1, 3))
    gd = np.empty((steps + 1, 3))
    j = np.arange(steps + 1) % n
    for i, dist in enumerate(ref.axle_distances(p)):
        # h(s - dist) = Im sum_k a_k e^{i phi_k} e^{i k w1 (s - dist)}, s = j L / n
        c = np.zeros(n, complex)
        c[k] = a * np.exp(1j * (phi - w * dist))
        z = np.fft.ifft(c) * n
        cd = np.zeros(n, complex)
        cd[k] = a * w * np.exp(1j * (phi - w * dist))
        zd = np.fft.ifft(cd) * n
        g[:, i] = z.imag[j]
        gd[:, i] = SPEED * zd.real[j]
    return g, gd


def physical_limit(p, road, length: float, stop: float, step: float, lib):
    """The linear model stepped exactly (first-order hold of the road input) in C: (results, total wall s,
    stepping wall s, road method)."""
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
    fft = _road_fft(road, length, p, steps, step)
    g, gd = fft if fft is not None else ref.road_inputs(p, road, SPEED, t)
    u = np.ascontiguousarray(np.hstack([g, gd]))
    x = np.zeros((steps + 1, n))
    t1 = time.perf_counter()
    lib.lti_run(n, m, steps, phi.ctypes.data, g0.ctypes.data, g1.ctypes.data, u.ctypes.data, x.ctypes.data)
    stepping = time.perf_counter() - t1
    Cq, Cv, D0, D1 = ref.output_matrices(p)
    out = x[:, :6] @ Cq.T + x[:, 6:] @ Cv.T + g @ D0.T + gd @ D1.T
    df = pd.DataFrame(out, index=pd.Index(t, name="time"), columns=list(ref.RESULT_NAMES))
    return df, time.perf_counter() - t0, stepping, "inverse FFT" if fft is not None else "sum of sines"


def _errors(df, r_all, dt_ref: float) -> dict[str, float]:
    t = df.index.to_numpy()
    k = np.rint(t / dt_ref).astype(int)
    if k[-1] >= len(r_all) or not np.allclose(r_all.index.to_numpy()[k], t, rtol=0.0, atol=1e-9):
        raise SystemExit("the macro steps must be multiples of the finest step")
    r = r_all.iloc[k]
    return {c: float(np.max(np.abs(df[c].to_numpy() - r[c].to_numpy())) / np.max(np.abs(r[c].to_numpy())))
            for c in ref.RESULT_NAMES}


def _load() -> str:
    """The 1-minute load average (this machine is shared: numbers under load are slower)."""
    try:
        return f"{os.getloadavg()[0]:.2f}"
    except OSError:
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=30.0, help="simulated time [s]")
    ap.add_argument("--native-steps", type=float, nargs="*", default=[5e-4, 1e-3, 2e-3], help="macro steps [s]")
    ap.add_argument("--python-steps", type=float, nargs="*", default=[1e-3, 2e-3], help="macro steps [s]")
    ap.add_argument("--n-waves", type=int, default=0, help="ISO 8608 sinusoids (0: every harmonic of 1/length)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--length", type=float, default=1000.0, help="ISO 8608 road period [m]")
    ap.add_argument("--fade-in", type=float, default=0.0, help="road fade-in length [m] (0: none)")
    ap.add_argument("--dop853", action="store_true", help="reference by DOP853 (slow with every harmonic)")
    ap.add_argument("--no-stream", action="store_true", help="skip the CSV / Parquet streaming measurement")
    ap.add_argument("--repeats", type=int, default=1, help="calls per row (physical limit: at least 3); medians")
    args = ap.parse_args()
    stop = args.stop_time
    par = {"road.kind": "iso8608", "road.road_class": "C", "road.seed": float(args.seed),
           "road.n_waves": float(args.n_waves), "road.length": args.length, "vehicle.speed": SPEED,
           "road.fade_in": args.fade_in}
    roads = ref.roads_module()
    road = roads.ISO8608("C", seed=args.seed, length=args.length, n_waves=args.n_waves or None)
    iso = road
    if args.fade_in > 0.0:
        road = roads.FadeIn(road, args.fade_in)
    p = ref.TractorParams.from_json()
    print(f"tractor-semitrailer, ISO 8608 class C road ({args.n_waves or 'every harmonic:'} "
          f"{iso.table.rows} waves, seed {args.seed}, fade-in {args.fade_in:g} m), {SPEED:g} m/s, {stop:g} s "
          "simulated, one cosim.simulate call per row (warm-up call first)")
    steps_all = list(args.native_steps) + list(args.python_steps)
    dt_ref = min(steps_all)
    t_fine = np.arange(int(round(stop / dt_ref)) + 1) * dt_ref
    lib = _lti_lib()
    t0 = time.perf_counter()
    if args.dop853 or lib is None or road is not iso:
        r_all = ref.simulate_linear(p, road, SPEED, t_fine, x0=np.zeros(12))
        print(f"reference: linear (II-13), DOP853 rtol 1e-10 atol 1e-13, from rest: {time.perf_counter() - t0:.1f} s")
    else:  # the exact discretization at step dt_ref / 40: first-order-hold error ~1e-6 of the amplitudes
        r_fine = physical_limit(p, iso, args.length, stop, dt_ref / 40, lib)[0]
        r_all = r_fine.iloc[::40]
        print(f"reference: linear (II-13), exact discretization at {dt_ref / 40:g} s (first-order hold, road by "
              f"inverse FFT; --dop853 for DOP853 rtol 1e-10), from rest: {time.perf_counter() - t0:.1f} s")

    limit: dict[float, float] = {}
    print("\nphysical limit (exact discretization, first-order hold, stepped in C):")
    for step in sorted(set(steps_all)) if lib is not None else []:
        # the FFT road has no fade-in: a faded-in road is summed directly
        # as many calls as cosim's rows (at least 3): one call's wall time varies by 2x on this machine
        walls_x, steps_x = [], []
        for _ in range(max(args.repeats, 3)):
            df_x, wall_x, wall_step, how = physical_limit(p, road, args.length if road is iso else 0.0, stop, step,
                                                          lib)
            walls_x.append(wall_x)
            steps_x.append(wall_step)
        err = max(_errors(df_x, r_all, dt_ref).values())
        wall_x = limit[step] = statistics.median(walls_x)
        print(f"  step {step:g} s: {wall_x * 1e3:7.2f} ms wall, median of {len(walls_x)} (fastest "
              f"{min(walls_x) * 1e3:.2f}; {statistics.median(steps_x) * 1e3:.2f} ms stepping, road by {how}), "
              f"real-time factor {stop / wall_x:8.0f}, worst error {err:.2e}")
    if lib is None:
        print("  no C compiler: skipped")

    rows = []
    fixed_cost: dict[tuple[str, float], float] = {}
    for runtime, steps in (("native", args.native_steps), ("python", args.python_steps)):
        if not steps:
            continue
        cosim.simulate("tractor-semitrailer", stop_time=0.05, step=steps[0], parameters=par, runtime=runtime,
                       progress=False)  # warm-up: builds the FMUs if needed
        for step in steps:
            fixed = []
            for _ in range(max(args.repeats, 3)):
                t0 = time.perf_counter()
                cosim.simulate("tractor-semitrailer", stop_time=step, step=step, parameters=par, runtime=runtime,
                               progress=False)
                fixed.append(time.perf_counter() - t0)
            fixed_cost[(runtime, step)] = statistics.median(fixed)
            print(f"\n{runtime} units, step {step:g} s: fixed cost of a call (loading, initialization with the ISO "
                  f"road tabulated, one step), median of {len(fixed)}: {1e3 * statistics.median(fixed):.1f} ms "
                  f"(fastest {1e3 * min(fixed):.1f} ms)")
            walls, cpus = [], []
            for _ in range(args.repeats):
                t0, c0 = time.perf_counter(), time.process_time()
                df = cosim.simulate("tractor-semitrailer", stop_time=stop, step=step, parameters=par,
                                    runtime=runtime, progress=False)
                walls.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - c0)
            wall = statistics.median(walls)
            errs = _errors(df, r_all, dt_ref)
            worst = max(errs, key=errs.get)
            rows.append((runtime, step, wall, errs[worst], worst))
            vs = f", cosim / physical limit {wall / limit[step]:.1f}" if step in limit else ""
            tries = f" (median of {args.repeats}: {', '.join(f'{w:.3f}' for w in walls)})" if args.repeats > 1 else ""
            n = round(stop / step)
            per = 1e6 * wall / n
            marginal = 1e6 * (wall - fixed_cost[(runtime, step)]) / max(n - 1, 1)
            print(f"{runtime} units, step {step:g} s: {wall:.3f} s wall in one call{tries}, {per:.1f} us per macro "
                  f"step ({marginal:.1f} us beyond the fixed cost), real-time factor {stop / wall:.1f}{vs}; "
                  f"process CPU time {statistics.median(cpus):.3f} s; load average {_load()}")
            print("  " + "  ".join(f"{c} {errs[c]:.1e}" for c in ref.RESULT_NAMES))

    print("\nsummary (error = max |cosim - reference| / max |reference|, worst of every result):")
    print("| runtime | step s | wall s | fixed cost ms | us/step | real-time factor | cosim / physical limit | error "
          "| worst |")
    print("|---|---|---|---|---|---|---|---|---|")
    for runtime, step, wall, err, worst in rows:
        vs = f"{wall / limit[step]:.1f}" if step in limit else "-"
        print(f"| {runtime} | {step:g} | {wall:.3f} | {1e3 * fixed_cost[(runtime, step)]:.1f} | "
              f"{1e6 * wall / round(stop / step):.1f} | {stop / wall:.1f} | {vs} | {err:.1e} | {worst} |")
    print(f"\nissue 23 targets at the 1 ms step (medians, load average {_load()}):")
    for runtime, step, wall, _, _ in rows:
        if step != 1e-3:
            continue
        rtf = stop / wall
        if runtime == "native":
            fixed = fixed_cost[(runtime, step)]
            print(f"  native one call: {rtf:.1f}x real time (target >= 400: {'met' if rtf >= 400 else 'NOT met'}); "
                  f"fixed cost {1e3 * fixed:.1f} ms (target <= 15 ms: {'met' if fixed <= 0.015 else 'NOT met'})")
            if step in limit:
                ratio = wall / limit[step]
                ok = "met" if ratio <= 3.0 else "NOT met"
                print(f"  native / physical limit: {ratio:.1f} (target about 3: {ok})")
        else:
            print(f"  pythonfmu one call: {rtf:.2f}x real time (target >= 1.5: {'met' if rtf >= 1.5 else 'NOT met'})")
    for runtime, target in (("native", 100.0), ("python", 1.0)):
        ok = [row for row in rows if row[0] == runtime and row[3] <= 1e-4]
        if ok:
            best = min(ok, key=lambda row: row[2])
            rtf = stop / best[2]
            print(f"{runtime}: fastest step meeting 1e-4: {best[1]:g} s, real-time factor {rtf:.1f} (target >= "
                  f"{target:g}: {'met' if rtf >= target else 'NOT met'})")
        elif any(row[0] == runtime for row in rows):
            print(f"{runtime}: no step met 1e-4")

    if args.no_stream:
        return
    print("\nstreaming (extra wall time of out=FILE over the in-memory call made just before it, vs that call):")
    tmp = Path(tempfile.mkdtemp(prefix="cosim_stream_"))
    for runtime in ("native", "python"):
        ok = [row for row in rows if row[0] == runtime and row[3] <= 1e-4] or [r for r in rows if r[0] == runtime]
        if not ok:
            continue
        step = min(ok, key=lambda row: row[2])[1]

        def timed(out: Path | None, runtime: str = runtime, step: float = step) -> float:
            t0 = time.perf_counter()
            cosim.simulate("tractor-semitrailer", stop_time=stop, step=step, parameters=par, runtime=runtime,
                           progress=False, out=out)
            return time.perf_counter() - t0

        first = {ext: timed(tmp / f"run.{ext}") for ext in ("csv", "parquet")}  # imports its writer (pyarrow)
        # each round: the in-memory call, then each format: the machine's speed moves by up to 1.5x from one call to
        # the next, so the extra is taken against the in-memory call of the same round
        memory, extra = [], {"csv": [], "parquet": []}
        for _ in range(max(args.repeats, 3)):
            memory.append(timed(None))
            for ext in extra:
                extra[ext].append(timed(tmp / f"run.{ext}") - memory[-1])
        base = statistics.median(memory)
        for ext, diffs in extra.items():
            more = statistics.median(diffs)
            size = (tmp / f"run.{ext}").stat().st_size
            print(f"  {runtime} step {step:g} s, {ext:7s}: streaming {more:+.3f} s over the in-memory call "
                  f"({base:.3f} s), median of {len(diffs)} rounds = {more / base:.2f} x the stepping (first call "
                  f"{first[ext]:.3f} s, {size / 2**20:.1f} MiB) [target <= 1: {'met' if more <= base else 'NOT met'}]")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
