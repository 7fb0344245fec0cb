"""Master overhead per FMU per macro step: cosim against libcosim (libcosimpy) and Ecos (ecospy).

Scenario: a chain of N trivial gain FMUs ``g0 -> g1 -> ... -> g{N-1}`` (``y = k * u``, direct feedthrough,
k = 1, ``g0.u = 1``), either the C FMU ``cgain`` (tests/c_fmus) or the pythonfmu unit ``BenchGain``
(models/bench/bench_gain.py). Every master runs the same FMU files with the same step (1 ms) and records the same
two variables (``g0.y`` and ``g{N-1}.y``, every step: cosim's in-memory Recorder, libcosim's time-series
observer, Ecos' CSV writer).

Each (master, FMU kind, N) is measured in its own subprocess (pythonfmu keeps per-process module state, and
Ecos needs ``LD_LIBRARY_PATH`` for libtbb). Only the stepping is timed: cosim ``Execution.run`` over S steps
(a fresh execution per repeat; ``cosim-python`` is the same with the compiled loop switched off),
libcosim ``execution.step(S)`` and Ecos ``simulation.step(S)`` (repeated segments of one simulation after
a warm-up). The table gives the median over repeats of
wall time / (S * N) in microseconds, and the ratios cosim/libcosim and cosim/ecos.

A second table times cosim's built-in scenarios, whose steps carry what the gain chain lacks: rate inputs
(quarter-car: 5 pythonfmu units, extrapolation order 2, start-up window), a constraint hinge (hinge-two-mass:
2 units, predictor/corrector trials with FMU-state rollback) and both (tractor-semitrailer: 12 units, cubic
extrapolation, kingpin hinge). cosim with and without the compiled loop, and libcosim on the quarter car
exported as SSP (same FMUs and step; libcosim holds the force inputs constant over the step and applies the
static equilibrium bound in the SSP without solving it, so it does less work per step and its results are less
accurate: timing only). Figures:
wall time of ``Execution.run`` per macro step and per FMU-step, and the real-time factor.

Usage: ``python benchmarks/master_overhead.py [--sizes 2 20 100] [--kinds c py] [--repeats 5]
[--scenarios quarter-car hinge-two-mass tractor-semitrailer | --scenarios]``.
Needs the ``bench`` extra (``pip install -e '.[bench]'``: libcosimpy, ecospy, tbb); a missing master is
reported as n/a.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STEP = 1e-3
# FMU-steps per timed segment: C FMUs are cheap, pythonfmu FMUs cost ~10 us per FMU-step in any master.
WORK = {"c": 400_000, "py": 60_000}
MASTERS = ("cosim", "cosim-python", "libcosim", "ecos")  # cosim-python: COSIM_FASTLOOP=0 (no compiled loop)


def build_fmus(out: Path) -> dict[str, Path]:
    """The two trivial FMUs, built into ``out``."""
    from cosim.build import build_unit
    from cosim.build.cfmu import build_c_fmu

    return {"c": build_c_fmu("cgain", out), "py": build_unit(ROOT / "models" / "bench" / "bench_gain.py", out)}


def steps_for(kind: str, n: int) -> int:
    return max(200, WORK[kind] // n)


# ---------------------------------------------------------------------------------------------- masters
def run_cosim(fmu: Path, n: int, steps: int, repeats: int) -> tuple[list[float], float]:
    from cosim.describe.system import Component, Connection, Experiment, System
    from cosim.run.execution import Execution

    comps = {f"g{i}": Component(f"g{i}", str(fmu), {"u": 1.0} if i == 0 else {}) for i in range(n)}
    conns = [Connection(f"g{i - 1}.y", f"g{i}.u") for i in range(1, n)]
    system = System("chain", comps, conns, experiment=Experiment(stop_time=steps * STEP, step=STEP),
                    outputs=["g0.y", f"g{n - 1}.y"])
    times, last = [], float("nan")
    for _ in range(repeats + 1):  # the first run warms up (extraction, imports, compilation)
        with Execution(system) as ex:
            ex.initialize()
            t0 = time.perf_counter()
            ex.run()
            times.append(time.perf_counter() - t0)
            last = float(ex.result().iloc[-1, -1])
    return times[1:], last


def _timed(advance, steps: int, repeats: int) -> list[float]:
    """Wall times (s) of ``repeats`` calls ``advance(steps)`` after one warm-up call."""
    advance(steps)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        advance(steps)
        times.append(time.perf_counter() - t0)
    return times


def run_libcosim(fmu: Path, n: int, steps: int, repeats: int) -> tuple[list[float], float]:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(int(round(STEP * 1e9)))
    slaves = [CosimLocalSlave(fmu_path=str(fmu), instance_name=f"g{i}") for i in range(n)]
    idx = [ex.add_local_slave(s) for s in slaves]
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx[0])}
    for i in range(1, n):
        ex.connect_real_variables(idx[i - 1], vr["y"], idx[i], vr["u"])
    ex.real_initial_value(idx[0], vr["u"], 1.0)
    obs = CosimObserver.create_time_series()
    ex.add_observer(obs)
    for i in (idx[0], idx[-1]):
        obs.start_time_series(i, vr["y"], CosimVariableType.REAL)
    times = _timed(ex.step, steps, repeats)
    samples = obs.time_series_real_samples(idx[-1], vr["y"], from_step=(repeats + 1) * steps - 1, sample_count=1)[2]
    return times, float(samples[-1]) if samples else float("nan")


def run_ecos(fmu: Path, n: int, steps: int, repeats: int) -> tuple[list[float], float]:
    from ecospy import EcosSimulation, EcosSimulationStructure

    ss = EcosSimulationStructure()
    for i in range(n):
        ss.add_model(f"g{i}", str(fmu))
    for i in range(1, n):
        ss.make_real_connection(f"g{i - 1}::y", f"g{i}::u")
    ss.add_parameter_set("init", {"g0::u": 1.0})
    sim = EcosSimulation(structure=ss, step_size=STEP)
    with tempfile.TemporaryDirectory() as tmp:
        sim.add_csv_writer(str(Path(tmp) / "ecos.csv"), identifiers=["g0::y", f"g{n - 1}::y"])
        sim.init(parameter_set="init")
        times = _timed(sim.step, steps, repeats)
        last = sim.get_real(f"g{n - 1}::y")
        sim.terminate()
        sim.free()
    return times, float(last)


# built-in scenarios: (step s, simulated time s) per scenario
SCENARIOS = {"quarter-car": (1e-4, 1.0), "hinge-two-mass": (1e-3, 2.0), "tractor-semitrailer": (1e-3, 2.0)}


def run_scenario_cosim(name: str, repeats: int) -> tuple[list[float], int, int]:
    import warnings

    from cosim.describe.scenario import load
    from cosim.run.execution import Execution

    step, stop = SCENARIOS[name]
    times, units = [], 0
    for _ in range(repeats + 1):  # the first run warms up
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Execution(load(name), step=step, stop_time=stop) as ex:
                ex.initialize()
                t0 = time.perf_counter()
                ex.run()
                times.append(time.perf_counter() - t0)
                units = len(ex.units)
    return times[1:], units, int(round(stop / step))


def run_scenario_libcosim(name: str, repeats: int) -> tuple[list[float], int, int]:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    from cosim.describe.scenario import load
    from cosim.describe.ssp import export_ssp

    step, stop = SCENARIOS[name]
    steps = int(round(stop / step))
    log_output_level(CosimLogLevel.ERROR)
    with tempfile.TemporaryDirectory() as tmp:
        system = load(name)
        path = Path(tmp) / f"{name}.ssp"
        export_ssp(system, path)
        ex = CosimExecution.from_ssp_file(str(path), step_size=int(round(step * 1e9)))
        times = _timed(ex.step, steps, repeats)
    return times, len(system.components), steps


RUNNERS = {"cosim": run_cosim, "cosim-python": run_cosim, "libcosim": run_libcosim, "ecos": run_ecos}
SCENARIO_RUNNERS = {"cosim": run_scenario_cosim, "cosim-python": run_scenario_cosim, "libcosim": run_scenario_libcosim}


# ---------------------------------------------------------------------------------------------- driver
def one(master: str, fmu: str, n: int, steps: int, repeats: int) -> None:
    """Child process: measure one configuration and print a JSON line (``fmu`` = "scenario:NAME" times a
    built-in scenario)."""
    if fmu.startswith("scenario:"):
        times, units, steps = SCENARIO_RUNNERS[master](fmu.split(":", 1)[1], repeats)
        print("RESULT " + json.dumps({"times": times, "units": units, "steps": steps}), flush=True)
        return
    times, last = RUNNERS[master](Path(fmu), n, steps, repeats)
    print("RESULT " + json.dumps({"times": times, "last": last}), flush=True)


def measure(master: str, fmu: Path, n: int, steps: int, repeats: int) -> dict | None:
    env = dict(os.environ)
    venv_lib = str(Path(sysconfig.get_paths()["purelib"]).parents[1])  # <venv>/lib, holds libtbb.so.12
    env["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (venv_lib, env.get("LD_LIBRARY_PATH", "")) if p)
    env["COSIM_FASTLOOP"] = "0" if master == "cosim-python" else env.get("COSIM_FASTLOOP", "1")
    cmd = [sys.executable, __file__, "--one", master, str(fmu), str(n), str(steps), str(repeats)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tempfile.gettempdir())
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
    print(f"  {master} N={n}: failed ({tail[:160]})", file=sys.stderr)
    return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2, 20, 100])
    ap.add_argument("--kinds", nargs="+", choices=["c", "py"], default=["c", "py"])
    ap.add_argument("--masters", nargs="+", choices=MASTERS, default=list(MASTERS))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenarios", nargs="*", choices=list(SCENARIOS), default=None,
                    help="time these built-in scenarios instead of the gain chain (no names: all three)")
    ap.add_argument("--one", nargs=5, metavar=("MASTER", "FMU", "N", "STEPS", "REPEATS"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        master, fmu, n, steps, repeats = args.one
        one(master, fmu, int(n), int(steps), int(repeats))
        return 0
    if args.scenarios is not None:
        print(_scenario_table(args.scenarios or list(SCENARIOS), args.repeats))
        return 0
    with tempfile.TemporaryDirectory(prefix="cosim_bench_") as tmp:
        fmus = build_fmus(Path(tmp))
        rows = []
        for kind in args.kinds:
            for n in args.sizes:
                steps = steps_for(kind, n)
                row = {"kind": kind, "n": n, "steps": steps}
                for master in args.masters:
                    res = measure(master, fmus[kind], n, steps, args.repeats)
                    row[master] = None if res is None else statistics.median(res["times"]) / (steps * n) * 1e6
                    row[master + "_last"] = None if res is None else res["last"]
                rows.append(row)
                print(_line(row, args.masters), flush=True)
    print()
    print(_table(rows, args.masters))
    return 0


def _scenario_table(names: list[str], repeats: int) -> str:
    head = ["scenario", "units", "step s", "steps", "master", "us/step", "us/FMU-step", "real-time factor"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name in names:
        masters = ["cosim", "cosim-python"] + (["libcosim"] if name == "quarter-car" else [])
        for master in masters:
            res = measure(master, Path(f"scenario:{name}"), 0, 0, repeats)
            if res is None:
                lines.append(f"| {name} | | | | {master} | n/a | n/a | n/a |")
                continue
            wall = statistics.median(res["times"])
            step, _ = SCENARIOS[name]
            per = wall / res["steps"] * 1e6
            lines.append(f"| {name} | {res['units']} | {step:g} | {res['steps']} | {master} | {per:.1f} | "
                         f"{per / res['units']:.2f} | {res['steps'] * step / wall:.2f} |")
            print(lines[-1], flush=True)
    return "\n".join(lines)


def _fmt(x: float | None, spec: str = "8.3f") -> str:
    return format(x, spec) if x is not None else "n/a".rjust(len(format(0.0, spec)))


def _line(row: dict, masters: list[str]) -> str:
    vals = "  ".join(f"{m}={_fmt(row.get(m), '.3f')}" for m in masters)
    lasts = ", ".join(f"{m}:{row.get(m + '_last')}" for m in masters)
    return f"{row['kind']:>2} N={row['n']:<3} steps={row['steps']}: {vals} us/FMU-step (last output {lasts})"


def _table(rows: list[dict], masters: list[str]) -> str:
    head = ["FMU", "N", "steps", *[f"{m} us" for m in masters]]
    if "cosim" in masters:
        head += [f"cosim/{m}" for m in masters if m in ("libcosim", "ecos")]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = ["C cgain" if r["kind"] == "c" else "pythonfmu BenchGain", str(r["n"]), str(r["steps"])]
        cells += [_fmt(r.get(m)).strip() for m in masters]
        if "cosim" in masters:
            for m in masters:
                if m in ("libcosim", "ecos"):
                    ok = r.get("cosim") is not None and r.get(m)
                    cells.append(f"{r['cosim'] / r[m]:.3g}" if ok else "n/a")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
