"""Sweep throughput: runs per minute of tractor-semitrailer 10 s drives (default sine road, 1 ms step) at 1 and
2 workers, local process pool and a dask.distributed LocalCluster (2 worker processes, 1 thread each), both
runtimes, and the scaling ratio (2 workers / 1 worker; target >= 1.8).

Each configuration runs a fresh sweep (new output folder) over ``--runs`` speeds; the time is the whole
``cosim.sweep`` call (pool start, FMU extraction per worker, runs, Parquet writes, summary), the cluster's
own start excluded. "busy" is the sum of the runs' own wall times over workers x elapsed: how well the
sweep keeps its workers fed (other load on the machine slows the runs themselves, not this). Also printed:
what one run costs beyond its steps (Execution construction, initialize, close) against its stepping time,
in this process: the most that reusing FMU instances across runs (fmi2Reset or a saved post-initialization
state) could save.

    .venv/bin/python benchmarks/sweep.py [--runs-native 40] [--runs-python 4] [--stop-time 10]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import cosim

SCENARIO = "tractor-semitrailer"


def overhead(runtime: str, stop_time: float) -> tuple[float, float]:
    """(setup + close, stepping) in s of one run as a sweep worker makes it (FMU paths resolved once)."""
    from cosim.checks import read_infos
    from cosim.execution import Execution
    from cosim.scenario import load

    system = load(SCENARIO)
    for comp, info in read_infos(system, runtime)[0].items():
        system.components[comp].fmu = str(Path(info.path).resolve())
    cosim.simulate(system, stop_time=0.05, progress=False)  # extraction, imports: once per worker
    t0 = time.perf_counter()
    ex = Execution(system, stop_time=stop_time)
    with ex:
        ex.initialize()
        t1 = time.perf_counter()
        ex.run()
        t2 = time.perf_counter()
        ex.result()
    t3 = time.perf_counter()
    return (t1 - t0) + (t3 - t2), t2 - t1


def measure(runtime: str, runs: int, workers: int, client, stop_time: float) -> tuple[float, float]:
    """(runs per minute, busy fraction = sum of the runs' own wall times / (workers x elapsed))."""
    speeds = [10.0 + 15.0 * i / max(1, runs - 1) for i in range(runs)]
    with tempfile.TemporaryDirectory(prefix="cosim-bench-sweep-") as out:
        t0 = time.perf_counter()
        s = cosim.sweep(SCENARIO, grid={"vehicle.speed": speeds}, metrics=["dlc.rear"], workers=workers,
                        client=client, out=Path(out), stop_time=stop_time, runtime=runtime, progress=False)
        elapsed = time.perf_counter() - t0
    if not (s["status"] == "ok").all():
        raise SystemExit(f"benchmark runs failed: {s.loc[s.status != 'ok', 'error'].tolist()}")
    return runs / elapsed * 60.0, float(s["wall_time_s"].sum()) / (workers * elapsed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs-native", type=int, default=40)
    ap.add_argument("--runs-python", type=int, default=4)
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--runtimes", nargs="+", default=["native", "python"])
    args = ap.parse_args()
    from distributed import Client, LocalCluster

    print(f"sweep benchmark: {SCENARIO}, {args.stop_time:g} s drives, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f} at start")
    for runtime in args.runtimes:
        setup, stepping = overhead(runtime, args.stop_time)
        print(f"  {runtime}: one run in process: setup + close {setup * 1e3:.1f} ms, stepping {stepping:.2f} s "
              f"({100 * setup / (setup + stepping):.2f} % of the run: the bound on FMU reuse)")
    rows = []
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        for runtime in args.runtimes:
            runs = args.runs_native if runtime == "native" else args.runs_python
            for backend in ("local", "dask"):
                rpm, busy = {}, {}
                for w in (1, 2):
                    if backend == "dask":  # 1 worker: retire one of the two, then bring it back
                        cluster.scale(w)
                        client.wait_for_workers(w)
                        while len(client.scheduler_info()["workers"]) != w:
                            time.sleep(0.1)
                    rpm[w], busy[w] = measure(runtime, runs, w, client if backend == "dask" else None,
                                              args.stop_time)
                rows.append((runtime, backend, runs, rpm[1], rpm[2], rpm[2] / rpm[1]))
                print(f"  {runtime:6s} {backend:5s} {runs} runs: 1 worker {rpm[1]:7.2f} runs/min, 2 workers "
                      f"{rpm[2]:7.2f} runs/min, scaling {rpm[2] / rpm[1]:.2f}x; workers busy {busy[1]:.0%} / "
                      f"{busy[2]:.0%} of the time", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end (other processes on the machine share the cores)")
    worst = min(r[-1] for r in rows)
    print(f"scaling 2 workers / 1 worker: min {worst:.2f}x (target >= 1.8x): {'met' if worst >= 1.8 else 'NOT met'}")


if __name__ == "__main__":
    main()
