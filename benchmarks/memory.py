"""Peak memory of a run over T and over 10 T: delay buffers and the recorder must not grow with run length.

Scenario: the C oscillator ``coscillator`` with delayed feedback through the C gain ``cgain``
(``osc.x -> amp.u`` with a transport delay of 12.3 ms, not a multiple of the 1 ms step; ``amp.y -> osc.F``).
The in-memory Recorder is decimated so that both runs keep the same number of rows (``every`` = d for T,
10 d for 10 T); a second pair of runs keeps ``every`` fixed, which shows the only growth is the recorded
rows themselves (rows x columns x 8 bytes). A third pair runs without the delay (the compiled loop).

Each run is its own subprocess. Printed per run: the Python heap peak during ``run()`` and the heap still
held after it, both above the heap at its start (tracemalloc, which slows the Python loop down several
times); the process's peak RSS (``resource.getrusage``, whole process, includes loading); the delay line's
sample count at the end; the recorded rows.

Usage: ``python benchmarks/memory.py [--T 20]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

STEP = 1e-3


def one(fmus: str, stop: float, every: int, delay: float) -> dict:
    import resource
    import tracemalloc

    from cosim.describe.system import Component, Connection, Experiment, System
    from cosim.run.execution import Execution

    d = Path(fmus)
    comps = {"osc": Component("osc", str(d / "coscillator.fmu"), {"x0": 0.1}),
             "amp": Component("amp", str(d / "cgain.fmu"), {"k": -0.3})}
    conns = [Connection("osc.x", "amp.u", gain=2.0, delay=delay), Connection("amp.y", "osc.F", gain=3.0)]
    system = System("delayed-feedback", comps, conns, experiment=Experiment(stop_time=stop, step=STEP))
    with Execution(system) as ex:
        ex.recorder.every = every
        ex.initialize()
        from cosim.run import fastloop  # imported and compiled before tracing: only the run itself is measured

        fastloop.load()
        tracemalloc.start()
        base = tracemalloc.get_traced_memory()[0]
        ex.run()
        current, peak = tracemalloc.get_traced_memory()
        peak, kept = peak - base, current - base
        tracemalloc.stop()
        rows = len(ex.result())
        delay_samples = max((len(line) for line in ex.wiring.delays.values()), default=0)
    rss_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # kB on Linux
    return {"peak_kib": peak / 1024, "kept_kib": kept / 1024, "rss_mib": rss_kb / 1024, "rows": rows,
            "delay_samples": delay_samples}


def measure(fmus: Path, stop: float, every: int, delay: float) -> dict:
    cmd = [sys.executable, __file__, "--one", str(fmus), repr(stop), str(every), repr(delay)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"run failed: {proc.stderr.strip()[-500:]}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--T", type=float, default=5.0, help="short run length in seconds (the long run is 10 T)")
    ap.add_argument("--every", type=int, default=10, help="recorder decimation of the short run")
    ap.add_argument("--one", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        fmus, stop, every, delay = args.one
        print("RESULT " + json.dumps(one(fmus, float(stop), int(every), float(delay))), flush=True)
        return 0
    from cosim.build.cfmu import build_c_fmu

    T, d = args.T, args.every
    cases = [("delay, rows kept equal", 0.0123, d, 10 * d), ("delay, same decimation", 0.0123, d, d),
             ("no delay (compiled loop), rows kept equal", 0.0, d, 10 * d)]
    with tempfile.TemporaryDirectory(prefix="cosim_mem_") as tmp:
        for name in ("coscillator", "cgain"):
            build_c_fmu(name, Path(tmp))
        print(f"step {STEP} s, T = {T:g} s ({int(round(T / STEP))} steps), 10 T = {10 * T:g} s\n")
        head = ["case", "every T / 10T", "rows T / 10T", "delay samples T / 10T", "heap peak KiB T / 10T",
                "heap kept KiB T / 10T", "peak RSS MiB T / 10T"]
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for label, delay, e1, e10 in cases:
            a = measure(Path(tmp), T, e1, delay)
            b = measure(Path(tmp), 10 * T, e10, delay)
            cells = [label, f"{e1} / {e10}"] + [f"{a[key]:{spec}} / {b[key]:{spec}}" for key, spec in (
                ("rows", "d"), ("delay_samples", "d"), ("peak_kib", ".1f"), ("kept_kib", ".1f"), ("rss_mib", ".1f"))]
            print("| " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
