"""HTML run report of a long run: file size and render time in headless Chromium (issue 20: < 10 MB, < 3 s).

Runs the tractor-semitrailer scenario (30 s at its 1 ms macro step: 30 001 rows of every recorded variable),
writes its report with :func:`cosim.report_html` (min/max envelope of 1000 buckets per variable) and opens it
``--repeat`` times in a fresh page of the system Chromium (tests/browser.py's launch flags). The render time is
``window.cosimAllDrawn`` after ``window.cosimDrawAll()``: ms from the start of navigation until every figure is
drawn (plotly.js parsed and run, the figures decoded and laid out; the page itself draws a figure only as it
comes near the screen, and the first screen's time, ``window.cosimRendered``, is printed too); the median is
reported with min and max, and the machine's load average, since other load slows the browser as much as the
page does. Beside it: the CPU time the browser's
processes spent per load (user + system, from /proc), which other load does not inflate.

    .venv/bin/python benchmarks/html_report.py [--stop-time 30] [--repeat 5] [--out results/tractor.html]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import cosim

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from browser import ARGS, chromium_path, skip_reason  # noqa: E402 - the tests' own browser settings

SIZE_MB, RENDER_S = 10.0, 3.0  # the bounds


def browser_cpu_s() -> float:
    """CPU seconds (user + system) used so far by this process's descendants that still run (the browser's
    processes): a measure of the page's cost that other load on the machine does not inflate."""
    tick = os.sysconf("SC_CLK_TCK")
    children: dict[int, list[int]] = {}
    cpu: dict[int, float] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        children.setdefault(int(fields[1]), []).append(int(entry))
        cpu[int(entry)] = (int(fields[11]) + int(fields[12])) / tick
    total, todo = 0.0, list(children.get(os.getpid(), []))
    while todo:
        pid = todo.pop()
        total += cpu.get(pid, 0.0)
        todo += children.get(pid, [])
    return total


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "results" / "tractor-semitrailer-report.html"))
    args = ap.parse_args()
    began = time.perf_counter()
    df = cosim.simulate("tractor-semitrailer", stop_time=args.stop_time, progress=False)
    run_s = time.perf_counter() - began
    began = time.perf_counter()
    path = cosim.report_html(df, args.out)
    write_s = time.perf_counter() - began
    size_mb = path.stat().st_size / 1e6
    print(f"tractor-semitrailer {args.stop_time:g} s at {df.attrs['step']:g} s: {len(df)} rows x {len(df.columns)} "
          f"variables, run {run_s:.1f} s; report written in {write_s:.2f} s: {size_mb:.2f} MB {path}")
    reason = skip_reason()
    if reason:
        print(f"render time: not measured: {reason}")
        return 0 if size_mb < SIZE_MB else 1
    from playwright.sync_api import sync_playwright

    times, cpus, firsts = [], [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium_path(), args=ARGS)
        for _ in range(args.repeat):
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.set_default_timeout(180_000)
            before = browser_cpu_s()
            page.goto(path.resolve().as_uri())
            page.wait_for_function("window.cosimRendered !== undefined")
            firsts.append(page.evaluate("window.cosimRendered") / 1e3)
            page.evaluate("window.cosimDrawAll()")
            cpus.append(browser_cpu_s() - before)
            times.append(page.evaluate("window.cosimAllDrawn") / 1e3)
            page.close()
        browser.close()
    med = statistics.median(times)
    load = os.getloadavg()[0]
    print(f"first screen drawn: median {statistics.median(firsts):.2f} s; every figure drawn (cosimDrawAll):")
    print(f"render in Chromium: median {med:.2f} s (min {min(times):.2f}, max {max(times):.2f}, {len(times)} loads; "
          f"load average {load:.1f} on {os.cpu_count()} cores); browser CPU time per load: median "
          f"{statistics.median(cpus):.2f} s (what the render costs without the other load)")
    ok = size_mb < SIZE_MB and med < RENDER_S
    print(f"bounds: size < {SIZE_MB:g} MB {'met' if size_mb < SIZE_MB else 'NOT met'}, render < {RENDER_S:g} s "
          f"{'met' if med < RENDER_S else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
