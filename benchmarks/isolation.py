"""Overhead of process isolation per FMU-step: the quarter car (5 units) in process and isolated.

For each runtime (native C units, pythonfmu units) the quarter-car scenario (1e-4 s steps, quadratic rate
extrapolation, static equilibrium) runs S macro steps in six configurations: in process with the compiled loop (the
default), in process with the Python loop (``COSIM_FASTLOOP=0``: what an isolated run executes, so the difference to
it is the isolation alone) and with every unit isolated (``isolate=True``: a worker process per unit; the workers
make each exchange among themselves, waiting for each other's outputs on futex words of a memory they share, so a
macro step is one frame per unit, written before the master rings one bell and waits once; block sets travel with
the unit's next frame, the read-back of inputs just set is answered by the master and checked by the worker; native
units' workers serve those frames in C, ``cosim.fmi.isolation.frameloop``), and isolated in one worker process
shared by the five units (``isolate_shared=True``: one process to wake instead of five, and the worker runs each
exchange whole, so a macro step is one write to it and one wait). Each isolated configuration runs twice: with
``isolate_cores`` at its default ``auto`` (here, with fewer cores than processes or a shared worker: the master's
thread and its workers on one core, :mod:`cosim.fmi.isolation.cores`) and at ``all`` (every core; a shared worker
and its master then poll their pipes before they sleep). Only ``Execution.run`` is timed (the workers' start-up is
in ``initialize``, printed separately); a fresh execution per repeat, after a warm-up. Printed: the median over
repeats (the configurations in turn) of wall time / (S * 5) in microseconds per FMU-step, the ratios isolated /
in-process, the CPU time per FMU-step of the isolated runs (master and its workers, from /proc: what the isolation
costs the machine whatever the load), the commands sent per macro step (frames) and the writes to the workers' pipes
per macro step (wakes: the frames of one write go together; with a worker per unit the five writes of a macro step
wake no one, the bell after them wakes the workers, which sleep on it between frames), the start-up of the five
workers and the round trip of one command (a one-value block get, one worker per unit). Each run's results are
checked bit-identical to the in-process compiled run. The load average is printed: on a machine shared with other
work the isolated wall times are mostly scheduling latency (each command the master waits for wakes a worker).

Target (issue 23, "Isolation"): isolated at most 3x the in-process cost per FMU-step. The in-process run it is
held against is the Python loop, which is what an isolated run executes (the compiled loop refuses isolated
units, :func:`cosim.run.fastloop.why_not`); the ratio to the compiled loop is printed beside it.

Usage: ``python benchmarks/isolation.py [--repeats 5] [--steps 2000]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from cosim.describe.scenario import load
from cosim.run.execution import Execution

UNITS = 5


TICK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pids: list[int]) -> float:
    """CPU time (user + system) of this process and the processes ``pids`` [s]."""
    total = time.process_time()
    for pid in pids:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        total += (int(fields[11]) + int(fields[12])) / TICK
    return total


def timed_run(runtime: str, steps: int, isolate: bool, fast: bool, shared: bool = False,
              cores: str = "auto") -> tuple[float, float, float, float, float, object]:
    """(seconds in initialize, seconds in run, CPU seconds in run, commands and writes to the workers per macro
    step, the result) of one quarter-car execution (``shared``: the isolated units in one worker; ``cores``:
    ``isolate_cores``)."""
    os.environ["COSIM_FASTLOOP"] = "1" if fast else "0"
    system = load("quarter-car")
    with Execution(system, stop_time=steps * 1e-4, step=1e-4, runtime=runtime, isolate=isolate,
                   isolate_shared=shared, isolate_cores=cores) as ex:
        t0 = time.perf_counter()
        ex.initialize()
        pids = sorted({u.pid for u in ex.units.values() if isolate})
        frames, writes = sum(getattr(u, "frames", 0) for u in ex.units.values()), _writes(ex)
        c1, t1 = cpu_seconds(pids), time.perf_counter()
        ex.run()
        t2, c2 = time.perf_counter(), cpu_seconds(pids)
        frames = sum(getattr(u, "frames", 0) for u in ex.units.values()) - frames
        return t1 - t0, t2 - t1, c2 - c1, frames / steps, (_writes(ex) - writes) / steps, ex.result()


def _writes(ex: Execution) -> int:
    """Writes to the workers' command pipes so far (one per worker: units sharing one count it once)."""
    return sum({u.pid: getattr(u, "writes", 0) for u in ex.units.values() if getattr(u, "isolated", False)}.values())


def round_trip(runtime: str, n: int = 2000) -> float:
    """Median seconds of one isolated one-value block get (command, FMI call in the worker, reply)."""
    with Execution(load("quarter-car"), stop_time=1e-3, step=1e-4, runtime=runtime, isolate=True) as ex:
        ex.initialize()
        block = ex.units["sprung"].block(["x"])
        times = []
        for _ in range(n):
            t0 = time.perf_counter()
            block.get()
            times.append(time.perf_counter() - t0)
        return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000, help="macro steps per timed run")
    args = ap.parse_args()
    print(f"quarter car, {UNITS} units, {args.steps} steps of 1e-4 s, median of {args.repeats} runs "
          f"[us per FMU-step]; {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    print(f"{'runtime':<8}{'workers':<14}{'compiled':>10}{'python loop':>13}{'isolated':>10}{'iso/compiled':>14}"
          f"{'iso/python':>12}{'iso CPU':>9}{'CPU/python':>12}{'frames/step':>13}{'wakes/step':>12}"
          f"{'worker start [s]':>18}"
          f"{'round trip [us]':>17}{'3x target':>11}")
    met = {}
    configs = (("compiled", False, True, False, "auto"), ("python", False, False, False, "auto"),
               ("per unit", True, False, False, "auto"), ("shared", True, False, True, "auto"),
               ("per unit, all", True, False, False, "all"), ("shared, all", True, False, True, "all"))
    for runtime in ("native", "python"):
        ref = None
        runs: dict[str, list[float]] = {c[0]: [] for c in configs}
        start, cpu, frames, wakes = ({c[0]: [] for c in configs[2:]} for _ in range(4))
        for _label, isolate, fast, shared, cores in configs:
            timed_run(runtime, min(args.steps, 200), isolate, fast, shared, cores)  # warm-up
        for _ in range(args.repeats):  # the configurations in turn: a change of the machine's load hits them all
            for label, isolate, fast, shared, cores in configs:
                init, run, used, sent, woke, df = timed_run(runtime, args.steps, isolate, fast, shared, cores)
                runs[label].append(run)
                if isolate:
                    start[label].append(init)
                    cpu[label].append(used)
                    frames[label].append(sent)
                    wakes[label].append(woke)
                if ref is None:
                    ref = df
                elif not np.array_equal(df.values, ref.values):
                    raise SystemExit(f"{runtime} {label}: results differ from the in-process run")
        cost = {label: statistics.median(r) / (args.steps * UNITS) * 1e6 for label, r in runs.items()}
        rt = round_trip(runtime) * 1e6
        for label in (c[0] for c in configs[2:]):
            ratio = cost[label] / cost["python"]
            cpu_cost = statistics.median(cpu[label]) / (args.steps * UNITS) * 1e6
            if label in ("per unit", "shared"):  # the defaults (isolate_cores auto); "all": beside them
                met[f"{runtime} {label}"] = ratio <= 3.0
            print(f"{runtime:<8}{label:<14}{cost['compiled']:>10.2f}{cost['python']:>13.2f}{cost[label]:>10.2f}"
                  f"{cost[label] / cost['compiled']:>14.1f}{ratio:>12.1f}{cpu_cost:>9.1f}"
                  f"{cpu_cost / cost['python']:>12.1f}{statistics.median(frames[label]):>13.1f}"
                  f"{statistics.median(wakes[label]):>12.1f}"
                  f"{statistics.median(start[label]):>18.2f}{rt:>17.1f}{'met' if ratio <= 3.0 else 'NOT met':>11}")
    os.environ.pop("COSIM_FASTLOOP", None)
    print(f"results of every run bit-identical to the in-process compiled run; load average {os.getloadavg()[0]:.1f}")
    print("target isolated <= 3x in process (Python loop) per FMU-step: "
          + ", ".join(f"{r} {'met' if ok else 'NOT met'}" for r, ok in met.items()))


if __name__ == "__main__":
    main()
