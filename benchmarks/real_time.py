"""Real-time pacing (cosim run --real-time): the 5 s quarter car at factor 1 takes 5 s of wall time within 2 %
on an idle machine. Reports per repeat the wall time of the paced steps (df.attrs["real_time"]), the wall time
of the whole call (load, initialization and equilibrium included), the achieved factor, the worst lag and
the late slices; then the medians, and exits 1 when the median paced wall time is off by more than 2 %.

usage: python benchmarks/real_time.py [--repeats N] [--stop-time T] [--factor F] [--runtime native|python]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import cosim


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--stop-time", type=float, default=5.0)
    ap.add_argument("--factor", type=float, default=1.0)
    ap.add_argument("--runtime", default="native")
    a = ap.parse_args()
    cosim.simulate("quarter-car", stop_time=0.01, runtime=a.runtime, progress=False)  # warm-up (build, caches)
    target = a.stop_time / a.factor
    paced, whole, lags = [], [], []
    print(f"quarter car, {a.stop_time:g} s at real-time factor {a.factor:g} (target {target:.3f} s wall), "
          f"runtime {a.runtime}")
    for i in range(a.repeats):
        t0 = time.perf_counter()
        df = cosim.simulate("quarter-car", stop_time=a.stop_time, runtime=a.runtime, progress=False,
                            real_time=a.factor)
        whole.append(time.perf_counter() - t0)
        rt = df.attrs["real_time"]
        paced.append(rt["wall_time"])
        lags.append(rt["max_lag"])
        print(f"  run {i + 1}: paced {rt['wall_time']:.4f} s, whole call {whole[-1]:.4f} s, achieved factor "
              f"{rt['achieved_factor']:.5f}, worst lag {1e3 * rt['max_lag']:.3f} ms, late slices "
              f"{rt['late_slices']} of {rt['slices']} ({rt['slice_steps']} steps each, {rt['loop']} loop)")
    p = statistics.median(paced)
    err = (p - target) / target
    print(f"  median paced wall time {p:.4f} s ({100 * err:+.3f} % of {target:.3f} s), whole call "
          f"{statistics.median(whole):.4f} s, worst lag {1e3 * max(lags):.3f} ms")
    ok = abs(err) <= 0.02
    print("  within 2 %: " + ("yes" if ok else "NO"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
