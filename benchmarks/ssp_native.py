"""Quarter car exported as SSP with native FMUs: cosim's wall time against libcosim's, in one run.

``cosim export quarter-car --ssp F --runtime native`` packs the five native FMUs; the archive is then run
for 5 s at 1e-4 s (50 000 macro steps) by

* cosim: an ``Execution`` of F (the SSP's FMUs as they are: native; Jacobi with the scenario's rate-input
  extrapolation and its equilibrium solve, compiled loop) writing its result file, a CSV of every recorded
  output (``CsvWriter``, as ``cosim.simulate(F, out="r.csv")``);
* libcosim (libcosimpy): ``CosimExecution.from_ssp_file`` + ``simulate_until`` writing its result files
  (``CosimObserver.create_to_dir``: a CSV per FMU of every variable; its fixed-step algorithm: inputs held
  over the step, no equilibrium solve: less work).

Each master runs in its own process (Python bytecode cached, as installed: ``ENV``); both are timed around the
whole run (load, initialization, stepping)
and around the stepping alone, and their process CPU time (all threads; under load the wall times
stretch, the CPU times much less); medians over repeats. Target (issue 23): cosim's wall time at most 0.1x
libcosim's, each master writing its own result file (``--in-memory``: cosim's table in memory, libcosim a
last-value observer, the earlier measurement; target 0.5x).

Usage: ``python benchmarks/ssp_native.py [--repeats 3] [--in-memory]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

STOP, STEP = 5.0, 1e-4

COSIM = r"""
import json, sys, time
import cosim
from cosim.run.execution import Execution
from cosim.describe.scenario import load
from cosim.io.observers import CsvWriter
path, stop, step, out = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
c0, t0 = time.process_time(), time.perf_counter()
with Execution(load(path), stop_time=stop, step=step, observers=[CsvWriter(out)] if out else []) as ex:
    ex.initialize()
    t1 = time.perf_counter()
    ex.run()
    t2 = time.perf_counter()
    df = ex.result()
t3 = time.perf_counter()
print(json.dumps({"total": t3 - t0, "stepping": t2 - t1, "cpu": time.process_time() - c0, "rows": len(df)}))
"""

LIBCOSIM = r"""
import json, sys, time
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
stop, step, out = float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
c0, t0 = time.process_time(), time.perf_counter()
ex = CosimExecution.from_ssp_file(sys.argv[1], step_size=int(round(step * 1e9)))
ex.add_observer(CosimObserver.create_to_dir(out) if out else CosimObserver.create_last_value())
t1 = time.perf_counter()
ex.simulate_until(int(round(stop * 1e9)))
t2 = time.perf_counter()
print(json.dumps({"total": t2 - t0, "stepping": t2 - t1, "cpu": time.process_time() - c0,
                  "time": ex.status().current_time * 1e-9}))
"""


# Python's compiled bytecode allowed for both masters, as an installed package has it (pip compiles it at install;
# libcosimpy's and numpy's are there): an environment's PYTHONDONTWRITEBYTECODE would have every cosim process
# compile its modules anew (0.1-0.3 s of the run here), since the checkout's sources have no bytecode otherwise
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _run(code: str, ssp: Path, out: str, stop: float = STOP) -> dict:
    res = subprocess.run([sys.executable, "-c", code, str(ssp), repr(stop), repr(STEP), out], capture_output=True,
                         text=True, env=ENV)
    if res.returncode != 0:
        raise SystemExit(res.stderr.strip()[-2000:])
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--in-memory", action="store_true", help="no result files (the earlier measurement)")
    args = ap.parse_args()
    target = 0.5 if args.in_memory else 0.1
    with tempfile.TemporaryDirectory() as tmp:
        ssp = Path(tmp) / "quarter-car-native.ssp"
        subprocess.run([sys.executable, "-m", "cosim.cli", "export", "quarter-car", "--ssp", str(ssp),
                        "--runtime", "native"], check=True, capture_output=True)
        _run(COSIM, ssp, "", stop=10 * STEP)  # not timed: writes the bytecode of cosim's modules once
        results: dict[str, list[dict]] = {"cosim": [], "libcosim": []}
        for k in range(args.repeats):
            out = Path(tmp) / f"run{k}"
            out.mkdir()
            files = ("", "") if args.in_memory else (str(out / "cosim.csv"), str(out / "libcosim"))
            results["cosim"].append(_run(COSIM, ssp, files[0]))
            try:
                results["libcosim"].append(_run(LIBCOSIM, ssp, files[1]))
            except SystemExit as exc:
                print(f"libcosim: n/a ({exc})")
                results["libcosim"] = []
                break
    med = {m: {k: statistics.median(r[k] for r in rs) for k in ("total", "stepping", "cpu")}
           for m, rs in results.items() if rs}
    print(f"quarter car SSP, native FMUs, {STOP:g} s at {STEP:g} s ({int(STOP / STEP)} steps), median of "
          f"{args.repeats}, {'results in memory' if args.in_memory else 'each master writing its result file'}, "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"{'master':10s} {'total [s]':>10s} {'stepping [s]':>13s} {'us/step':>9s} {'CPU [s]':>8s}")
    for m, v in med.items():
        print(f"{m:10s} {v['total']:10.3f} {v['stepping']:13.3f} {v['stepping'] / (STOP / STEP) * 1e6:9.2f} "
              f"{v['cpu']:8.3f}")
    if "libcosim" in med:
        ratio = med["cosim"]["total"] / med["libcosim"]["total"]
        step_ratio = med["cosim"]["stepping"] / med["libcosim"]["stepping"]
        print(f"cosim / libcosim wall time: {ratio:.3f} (stepping alone {step_ratio:.3f}; process CPU time "
              f"{med['cosim']['cpu'] / med['libcosim']['cpu']:.3f}); target <= {target:g}: "
              f"{'met' if ratio <= target else 'NOT met'}")


if __name__ == "__main__":
    main()
