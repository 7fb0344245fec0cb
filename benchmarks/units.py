"""Cost per FMU-step of each unit kind in both runtimes (pythonfmu and native C), from cosim's compiled loop.

For each unit kind (spring/tire, mass, body, road, oscillator, gain) a system of N instances of the unit's
FMU is run by cosim's master (:class:`cosim.run.execution.Execution`, fixed-step Jacobi) for S macro steps of
1 ms, with the compiled inner loop (``cosim.run.fastloop``; the script checks that it drives the run and says
so otherwise). Every step does each instance's ``fmi2DoStep`` and reads all its outputs (the recorder
records every output of every instance); the gain instances form a chain ``g0.y -> g1.u -> ...`` so each
step also sets an input through the exchange plan. Only ``Execution.run`` is timed, after a warm-up run;
each (kind, runtime) runs in its own process (pythonfmu keeps per-process state). Printed: the median over
repeats of wall time / (S * N) in microseconds per FMU-step, and the ratio python / native (target >= 50).

Usage: ``python benchmarks/units.py [--repeats 5] [--instances 10]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STEP = 1e-3
KINDS = {  # kind: (model, what it is)
    "spring/tire": ("QuarterCarTire", "cubic tire spring-damper, feedthrough element"),
    "mass": ("QuarterCarSprung", "1-D mass, exact propagation"),
    "body": ("HingeChainMid", "3-D point body with hinge points"),
    "road": ("QuarterCarRoad", "sine road profile"),
    "oscillator": ("SignalSpringMass", "signal oscillator, RK4 sub-steps"),
    "gain": ("BenchGain", "static gain y = k u (chained)"),
}
WORK = {"python": 10_000, "native": 500_000}  # FMU-steps per timed run


def child(model: str, runtime: str, n: int, repeats: int) -> dict:
    from cosim.build import find_fmu
    from cosim.describe.system import Component, Connection, Experiment, System
    from cosim.fmi.unit import ModelInfo
    from cosim.run import fastloop
    from cosim.run.execution import Execution

    info = ModelInfo.read(find_fmu(f"{model}.fmu", [], runtime))
    outs = [v for v in info.outputs() if info.variables[v].type == "Real"]
    comps = {f"u{i}": Component(f"u{i}", f"{model}.fmu", {}) for i in range(n)}
    conns = [Connection(f"u{i - 1}.y", f"u{i}.u") for i in range(1, n)] if model == "BenchGain" else []
    steps = max(200, WORK[runtime] // n)
    system = System("bench", comps, conns, experiment=Experiment(stop_time=steps * STEP, step=STEP),
                    outputs=[f"u{i}.{o}" for i in range(n) for o in outs])
    times, loop = [], None
    for _ in range(repeats + 1):  # the first run warms up (extraction, compilation of the loop)
        with Execution(system, runtime=runtime, discard="fail") as ex:
            ex.initialize()
            reason = fastloop.why_not(ex) if fastloop.load() is not None else f"not loadable: {fastloop.load_error()}"
            loop = "compiled loop" if reason is None else f"Python loop ({reason})"
            t0 = time.perf_counter()
            ex.run()
            times.append(time.perf_counter() - t0)
    per = [t / (steps * n) * 1e6 for t in times[1:]]
    return {"us": statistics.median(per), "spread": [min(per), max(per)], "loop": loop, "steps": steps}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--instances", type=int, default=10)
    ap.add_argument("--child", nargs=2, metavar=("MODEL", "RUNTIME"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child[0], args.child[1], args.instances, args.repeats)))
        return
    from cosim.build import _unit_script, build_units, fmus_dir
    from cosim.build.native import build_native, native_dir

    scripts = [_unit_script(model) for model, _ in KINDS.values()]
    build_units(scripts, fmus_dir())  # fresh builds of both runtimes: the numbers are for the current sources
    build_native(scripts, native_dir())
    print(f"cost per FMU-step [us], median of {args.repeats} runs, {args.instances} instances per system, "
          f"step {STEP} s")
    print(f"{'kind':<12} {'model':<18} {'python':>9} {'native':>9} {'ratio':>8}  loop")
    worst = None
    for kind, (model, _what) in KINDS.items():
        r = {}
        for runtime in ("python", "native"):
            res = subprocess.run([sys.executable, __file__, "--child", model, runtime, "--repeats", str(args.repeats),
                                  "--instances", str(args.instances)], capture_output=True, text=True)
            if res.returncode != 0:
                r[runtime] = {"us": float("nan"), "loop": "failed: " + res.stderr.strip().splitlines()[-1][:120]}
            else:
                r[runtime] = json.loads(res.stdout.strip().splitlines()[-1])
        ratio = r["python"]["us"] / r["native"]["us"]
        worst = ratio if worst is None or ratio < worst else worst
        loops = r["python"]["loop"] if r["python"]["loop"] == r["native"]["loop"] else \
            f"python: {r['python']['loop']}; native: {r['native']['loop']}"
        print(f"{kind:<12} {model:<18} {r['python']['us']:9.3f} {r['native']['us']:9.3f} {ratio:7.0f}x  {loops}",
              flush=True)
    verdict = "met" if worst is not None and worst >= 50 else "NOT met"
    print(f"smallest ratio {worst:.0f}x: target native >= 50x cheaper than pythonfmu {verdict}")


if __name__ == "__main__":
    main()
