"""The FMU Compliance Checker (fmuCheck.linux64) for the tests: where it is, how to run it on an FMU and read
its counts. The checker exits 0 even when it cannot load an FMU, so its summary is parsed; no summary is
reported as a failure by :func:`check`."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _fmucheck() -> Path:
    """$COSIM_FMUCHECK, else ../shared/tools beside the checkout."""
    if os.environ.get("COSIM_FMUCHECK"):
        return Path(os.environ["COSIM_FMUCHECK"])
    for base in (ROOT.parent / "shared",):
        if (base / "tools" / "fmuCheck.linux64").exists():
            return base / "tools" / "fmuCheck.linux64"
    return ROOT.parent / "shared" / "tools" / "fmuCheck.linux64"


FMUCHECK = _fmucheck()
SUMMARY = re.compile(r"FMU check summary:.*?Checker reported:\s*(\d+) Warning\(s\)\s*(\d+) Error\(s\)", re.S)
FMU_REPORTED = re.compile(r"FMU reported:\s*(\d+) warning\(s\) and error\(s\)")


def python_host_env() -> dict[str, str]:
    """Environment for a non-Python host running pythonfmu FMUs: this interpreter's libpython preloaded, its
    home and the site-packages with numpy on the path (the README's recipe)."""
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    site = Path(__import__("numpy").__file__).parents[1]
    return {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "LD_PRELOAD": str(libpython),
            "PYTHONHOME": sys.base_prefix, "PYTHONPATH": str(site)}


def check(fmu: Path, work: Path, env: dict[str, str] | None = None) -> tuple[tuple[int, int, int], str]:
    """Run ``fmuCheck.linux64 -k cs`` (default experiment) on ``fmu`` in folder ``work``.

    Returns ((checker warnings, checker errors, FMU-reported warnings and errors), problem) where problem is
    '' when the checker printed its summary, no fatal error and a result file with rows; otherwise the
    counts are (-1, -1, -1) or as parsed, and problem says what went wrong with the end of the output."""
    work.mkdir(parents=True, exist_ok=True)
    res = subprocess.run([str(FMUCHECK), "-k", "cs", "-t", str(work), "-o", str(work / "out.csv"), str(fmu)],
                         capture_output=True, text=True, timeout=300, cwd=work, env=env)
    text = res.stdout + res.stderr
    m = SUMMARY.search(text)
    if m is None:
        return (-1, -1, -1), "no 'FMU check summary:' in the output: " + text[-800:]
    reported = FMU_REPORTED.search(text)
    counts = (int(m.group(1)), int(m.group(2)), int(reported.group(1)) if reported else -1)
    if "FATAL" in text or "Fatal" in text[m.start():]:
        return counts, "fatal error: " + text[-800:]
    if not (work / "out.csv").exists() or (work / "out.csv").read_text().count("\n") <= 2:
        return counts, "no results written: " + text[-800:]
    return counts, "" if counts == (0, 0, 0) else text[-800:]
