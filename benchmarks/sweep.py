"""Sweep throughput: runs per minute of tractor-semitrailer 10 s drives (default sine road, 1 ms step) at 1 and
2 workers, local process pool and a dask.distributed LocalCluster (2 worker processes, 1 thread each), both
runtimes, and the scaling ratio (2 workers / 1 worker; target >= 1.8).

Each configuration runs ``--sweeps`` fresh sweeps (new output folder each) over ``--runs-*`` speeds (144
native runs by default: the size of the issue's example, 8 road classes x 6 speeds x 3 payloads), medians
reported. The time is the whole ``cosim.sweep`` call (pool start, FMU extraction per worker, runs, Parquet
writes, summary), the cluster's own start excluded. "busy" is the sum of the runs' own wall times over
workers x elapsed: how well the sweep keeps its workers fed (other load on the machine slows the runs
themselves, not this). Also printed: what one run costs beyond its steps (Execution construction,
initialize, result, close) against its stepping time, in this process, with fresh instances and with the
units kept in a UnitPool (fmi2Reset, model descriptions read once), as the sweep workers run them; medians
of ``--repeat`` runs; and a pooled run's fixed cost in all (the target, at most 2 ms): the setup, result and close
with the fixed part of ``Execution.run`` itself (:func:`fixed_part`), and directly, pooled runs of 10 steps by phase
(:func:`short_runs`), back to back and each after a 20 ms pause: what the same Python costs when the caches are as
a sweep's drives leave them (the pause touches nothing of cosim's).

    .venv/bin/python benchmarks/sweep.py [--runs-native 144] [--runs-python 4] [--stop-time 10] [--sweeps 3]
        [--no-reuse]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import cosim

SCENARIO = "tractor-semitrailer"


def overhead(runtime: str, stop_time: float, reuse: bool, repeat: int = 5) -> tuple[float, float]:
    """Medians of (setup + result + close, stepping) in s of one run as a sweep worker makes it (FMU paths
    resolved once; ``reuse``: units from a UnitPool, reset between runs, as ``cosim.sweep`` does)."""
    from cosim.fmi.unit import UnitPool

    system = _resolved(runtime)
    pool = UnitPool() if reuse else None
    setup, stepping = [], []
    for k in range(repeat + 1):  # the first: extraction, imports, first instances (once per worker)
        new, init, run, result, close = _phases(system, pool, runtime, time.perf_counter,
                                                stop_time=stop_time if k else 0.05, speed=15.0 + k)
        if k:
            setup.append(new + init + result + close)
            stepping.append(run)
    if pool is not None:
        pool.close()
    return statistics.median(setup), statistics.median(stepping)


def _resolved(runtime: str):
    """The scenario with its FMU paths resolved for ``runtime`` once, as a sweep worker holds it."""
    from cosim.describe.checks import read_infos
    from cosim.describe.scenario import load

    system = load(SCENARIO)
    for comp, info in read_infos(system, runtime)[0].items():
        system.components[comp].fmu = str(Path(info.path).resolve())
    return system


def _phases(system, pool, runtime: str, clock, stop_time: float, speed: float, **options) -> tuple[float, ...]:
    """One run of ``system`` (on ``pool``'s units, if given) as a sweep worker makes it, timed by ``clock`` (s):
    ``Execution()``, ``initialize``, ``run``, ``result``, ``close``."""
    from cosim.run.execution import Execution

    t0 = clock()
    ex = Execution(system, stop_time=stop_time, pool=pool, progress=False, runtime=runtime,
                   parameters={"vehicle.speed": speed}, **options)
    t1 = clock()
    with ex:
        ex.initialize()
        t2 = clock()
        ex.run()
        t3 = clock()
        ex.result()
        t4 = clock()
    t5 = clock()
    return t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4


def fixed_part(runtime: str, stop_time: float, repeat: int = 15, clock=time.perf_counter
               ) -> tuple[float, float, float]:
    """What a pooled run of ``stop_time`` costs beyond its steps, all of it (s): (setup + result + close, the run's
    own fixed part, both together). ``Execution.run`` has a fixed part too (the compiled loop's tables, the steps of the
    hinge's start-up window made in Python), which :func:`overhead` counts in the stepping: here it is the intercept
    of the stepping time against the drive's length, from pooled runs of ``stop_time`` and ``stop_time / 10``
    alternating in one pool (fixed = (10 s_short - s_long) / 9 over the medians). Each phase of the setup + result +
    close is taken where a sweep of ``stop_time`` drives has it, right after such a drive: ``Execution()`` and
    ``initialize`` of the short runs (each follows a long drive), ``result`` and ``close`` of the long ones.
    ``clock``: wall time, or ``time.thread_time`` for the CPU time of this thread (less moved by other processes on
    the cores)."""
    from cosim.fmi.unit import UnitPool

    system = _resolved(runtime)
    pool = UnitPool()
    before: list[float] = []  # Execution() + initialize right after a long drive
    after: list[float] = []  # result + close of a long drive
    stepping: dict[float, list[float]] = {stop_time: [], stop_time / 10: []}
    for k in range(2 * repeat + 1):  # the first: extraction, imports, first instances
        length = stop_time if k % 2 else stop_time / 10
        new, init, run, result, close = _phases(system, pool, runtime, clock, length, 15.0 + k % 7)
        if k:
            (after if length == stop_time else before).append(result + close if length == stop_time else new + init)
            stepping[length].append(run)
    pool.close()
    s_long, s_short = (statistics.median(stepping[t]) for t in (stop_time, stop_time / 10))
    fixed = (10 * s_short - s_long) / 9
    around = statistics.median(before) + statistics.median(after)
    return around, fixed, around + fixed


def short_runs(runtime: str, steps: int = 10, repeat: int = 60, clock=time.thread_time, pause: float = 0.0
               ) -> dict[str, float]:
    """Medians (s) of the phases of pooled runs of ``steps`` steps (1 ms), the whole run as ``all``: a pooled run's
    fixed cost measured directly, besides :func:`fixed_part`'s intercept (whose stepping medians of long drives carry
    the machine's noise into it); the steps themselves are about 3 us each (native). ``clock``: CPU time of this
    thread by default. ``pause`` (s): this thread spins (Python, on the clock alone) that long before each run, as a
    long drive keeps a sweep worker from the runs' Python code: the same runs with the caches as a sweep leaves them."""
    from cosim.fmi.unit import UnitPool

    system = _resolved(runtime)
    pool = UnitPool()
    phases: dict[str, list[float]] = {k: [] for k in ("Execution()", "initialize", "run", "result", "close", "all")}
    for k in range(repeat + 5):  # the first five: extraction, imports, first instances, kept tables
        if pause:
            _spin(pause)
        parts = _phases(system, pool, runtime, clock, steps * 1e-3, 15.0 + k % 7, step=1e-3)
        if k >= 5:
            for name, v in zip(phases, (*parts, sum(parts))):
                phases[name].append(v)
    pool.close()
    return {name: statistics.median(v) for name, v in phases.items()}


def _spin(seconds: float) -> None:
    """Busy for ``seconds`` on the clock alone (touching no cosim code or data)."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        pass


def measure(runtime: str, runs: int, workers: int, client, stop_time: float, reuse: bool = True
            ) -> tuple[float, float, float]:
    """(runs per minute, busy fraction = sum of the runs' own wall times / (workers x elapsed), cores used =
    CPU seconds of this process and its finished children / elapsed: local pool only, NaN on the cluster)."""
    speeds = [10.0 + 15.0 * i / max(1, runs - 1) for i in range(runs)]
    with tempfile.TemporaryDirectory(prefix="cosim-bench-sweep-") as out:
        cpu0 = _cpu()
        t0 = time.perf_counter()
        s = cosim.sweep(SCENARIO, grid={"vehicle.speed": speeds}, metrics=["dlc.rear"], workers=workers,
                        client=client, out=Path(out), stop_time=stop_time, runtime=runtime, progress=False,
                        reuse=reuse)
        elapsed = time.perf_counter() - t0
        cores = (_cpu() - cpu0) / elapsed if client is None else float("nan")
    if not (s["status"] == "ok").all():
        raise SystemExit(f"benchmark runs failed: {s.loc[s.status != 'ok', 'error'].tolist()}")
    return runs / elapsed * 60.0, float(s["wall_time_s"].sum()) / (workers * elapsed), cores


def _cpu() -> float:
    import resource

    return sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),
                                                 resource.getrusage(resource.RUSAGE_CHILDREN)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs-native", type=int, default=144, help="the issue's example sweep: 8 x 6 x 3 runs")
    ap.add_argument("--runs-python", type=int, default=4)
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--runtimes", nargs="+", default=["native", "python"])
    ap.add_argument("--backends", nargs="+", default=["local", "dask"])
    ap.add_argument("--no-reuse", action="store_true", help="instantiate every unit for every run")
    ap.add_argument("--repeat", type=int, default=5, help="runs of the in-process overhead measurement")
    ap.add_argument("--sweeps", type=int, default=3, help="timed sweeps per configuration (medians reported)")
    args = ap.parse_args()

    print(f"sweep benchmark: {SCENARIO}, {args.stop_time:g} s drives, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f} at start")
    for runtime in args.runtimes:
        for reuse in (False, True):
            setup, stepping = overhead(runtime, args.stop_time, reuse, args.repeat if runtime == "native" else 2)
            print(f"  {runtime}: one run in process, {'units reset (UnitPool)' if reuse else 'fresh instances'}: "
                  f"setup + result + close {setup * 1e3:.1f} ms, stepping {stepping:.3f} s "
                  f"({100 * setup / (setup + stepping):.1f} % of the run)", flush=True)
    around, fixed, total = fixed_part("native", args.stop_time, 3 * args.repeat)
    print(f"  native: a pooled run's fixed cost in all: {total * 1e3:.2f} ms (target <= 2 ms: "
          f"{'met' if total <= 2e-3 else 'NOT met'}) = setup + result + close {around * 1e3:.2f} ms (each phase right "
          f"after a {args.stop_time:g} s drive) + the run's own {fixed * 1e3:.2f} ms (the compiled loop's set-up and "
          f"start-up steps: the intercept of the stepping time over {args.stop_time:g} s and {args.stop_time / 10:g} s "
          f"drives, medians of {3 * args.repeat} each)", flush=True)
    n_short = 12 * args.repeat
    for pause in (0.0, 0.02):
        short = short_runs("native", 10, n_short, pause=pause)
        when = "back to back" if not pause else f"each after a {pause * 1e3:g} ms pause (this thread spinning)"
        print(f"  native: a pooled run of 10 steps in all, {when}: {short['all'] * 1e3:.2f} ms CPU (" + ", ".join(
            f"{k} {v * 1e3:.2f}" for k, v in short.items() if k != "all") + f"; medians of {n_short})", flush=True)
    rows = []

    def configuration(runtime: str, backend: str, client=None, cluster=None) -> None:
        runs = args.runs_native if runtime == "native" else args.runs_python
        rpm, busy, cores = {}, {}, {}
        for w in (1, 2):
            if cluster is not None:  # 1 worker: retire one of the two, then bring it back (a new process)
                cluster.scale(w)
                client.wait_for_workers(w)
                while len(client.scheduler_info()["workers"]) != w:
                    time.sleep(0.1)
            # warm-up, not timed: one-time imports (fn.prepare) here and in every (new) cluster worker, as in a
            # long-lived cluster; the local pool forks from this warm process
            measure(runtime, w, w, client, 1.1)
            timed = [measure(runtime, runs, w, client, args.stop_time, reuse=not args.no_reuse)
                     for _ in range(args.sweeps)]
            rpm[w], busy[w], cores[w] = (statistics.median(m[i] for m in timed) for i in range(3))
        rows.append((runtime, backend, runs, rpm[1], rpm[2], rpm[2] / rpm[1]))
        print(f"  {runtime:6s} {backend:5s} {runs} runs (medians of {args.sweeps} sweeps): 1 worker {rpm[1]:7.2f} "
              f"runs/min, 2 workers "
              f"{rpm[2]:7.2f} runs/min, scaling {rpm[2] / rpm[1]:.2f}x; workers busy {busy[1]:.0%} / "
              f"{busy[2]:.0%} of the time; cores used {cores[1]:.2f} / {cores[2]:.2f}; load average "
              f"{os.getloadavg()[0]:.2f}", flush=True)

    # the local pool first, with no cluster in this process: its workers fork, as under `cosim sweep` (with the
    # client's threads running, cosim.sweep spawns them, and each spawned worker imports everything again)
    if "local" in args.backends:
        for runtime in args.runtimes:
            configuration(runtime, "local")
    if "dask" in args.backends:
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            for runtime in args.runtimes:
                configuration(runtime, "dask", client, cluster)
    print(f"load average {os.getloadavg()[0]:.2f} at the end (other processes on the machine share the cores)")
    worst = min(r[-1] for r in rows)
    print(f"scaling 2 workers / 1 worker: min {worst:.2f}x (target >= 1.8x): {'met' if worst >= 1.8 else 'NOT met'}")


if __name__ == "__main__":
    main()
