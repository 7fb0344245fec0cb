"""Wall time of every analysis of the quarter car at its defaults (native runtime), as a user runs it:
one ``cosim`` process per run, median of ``--repeats``; then the Lyapunov steps in the compiled loop
against the same steps in Python (ratio measured in this run), and the machine's load.

usage: python benchmarks/quarter_car_analyses.py [--repeats N] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 60.0  # s, issue 18: every analysis of the quarter car at its defaults

COMMANDS = {
    "lyapunov 2 Hz": ["lyapunov", "quarter-car", "--set", "road.frequency=2", "--set", "road.amplitude=0.01"],
    "lyapunov 11 Hz": ["lyapunov", "quarter-car", "--set", "road.frequency=11"],
    "poincare 2 Hz": ["poincare", "quarter-car"],
    "poincare 11 Hz": ["poincare", "quarter-car", "--set", "road.frequency=11"],
    "bifurcation 2:12/1 Hz": ["bifurcation", "quarter-car", "--vary", "road.frequency=2:12/1", "--plot", "{tmp}/b.png"],
    "averaging 2 Hz": ["averaging", "quarter-car"],
    "averaging 11 Hz": ["averaging", "quarter-car", "--set", "road.frequency=11"],
    "modes": ["modes", "quarter-car"],
}


def cosim(args: list[str], tmp: str, runtime: bool = True) -> float:
    cmd = [sys.executable, "-m", "cosim.cli", *(a.format(tmp=tmp) for a in args)] + (
        ["--runtime", "native"] if runtime else [])
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {res.stderr.strip()[-500:]}")
    return wall


def compiled_ratio(periods: int = 40) -> tuple[float, float]:
    """(compiled, Python) wall time of the same Lyapunov run (2 Hz, H = 1e-4 s, ``periods`` periods)."""
    from cosim.analysis import nonlinear as nl

    out = []
    for compiled in (True, False):
        t0 = time.perf_counter()
        nl.lyapunov("quarter-car", {"road.frequency": 2.0}, periods=periods, transient_periods=5, windows=3,
                    align_time=0.5, runtime="native", compiled=compiled)
        out.append(time.perf_counter() - t0)
    return out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", nargs="+", choices=list(COMMANDS), metavar="NAME")
    a = ap.parse_args()
    names = a.only or list(COMMANDS)
    print(f"load before: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} (1/5/15 min), "
          f"{os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        cosim(["run", "quarter-car", "--stop-time", "0.01"], tmp)  # warm-up: native build, compiled loop, caches
        print(f"{'analysis (native, defaults)':28s} {'median [s]':>10s} {'runs [s]':>24s}  under {LIMIT:g} s")
        for name in names:
            walls = [cosim(COMMANDS[name], tmp) for _ in range(a.repeats)]
            med = statistics.median(walls)
            print(f"{name:28s} {med:10.1f} {' '.join(f'{w:.1f}' for w in walls):>24s}  "
                  f"{'yes' if med < LIMIT else 'NO'}", flush=True)
    c, p = compiled_ratio()
    print(f"Lyapunov 2 Hz, 40 periods at H = 1e-4 s: compiled loop {c:.2f} s, Python steps {p:.2f} s, "
          f"ratio {p / c:.1f}")
    print(f"load after: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")


if __name__ == "__main__":
    main()
