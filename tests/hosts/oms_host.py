"""Run an SSP archive in OMSimulator 3.0 (its command-line tool, in a child process) and read its result.

OMSimulator is a third-party test tool (../shared/tools/omsimulator/, GPL v3 or OSMC-PL: never linked into or
shipped with cosim). :func:`unpack` extracts its tgz into a folder once; :func:`run_oms` runs
``OMSimulator ARCHIVE --resultFile=r.mat --stepSize=H --stopTime=T`` and returns the recorded variables at
each communication point. Results are read from the MAT v4 file (doubles; its CSV prints 12 digits). The tool
writes two rows per communication point (before and after its input update): the last one is kept. It sums
its time (t += H) and ends with a sliver step of about 1e-14 s, which is dropped.
"""

from __future__ import annotations

import os
import subprocess
import tarfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
TGZ_DIR = ROOT.parent / "shared" / "tools" / "omsimulator"


def tgz() -> Path | None:
    """The OMSimulator package beside the checkout, or None."""
    found = sorted(TGZ_DIR.glob("omsimulator-*-linux64.tgz")) if TGZ_DIR.is_dir() else []
    return found[-1] if found else None


def unpack(folder: Path) -> Path:
    """Extract the package into ``folder`` (once); returns the ``OMSimulator`` executable."""
    exe = folder / "omsinstall" / "bin" / "OMSimulator"
    if not exe.exists():
        with tarfile.open(tgz()) as t:
            t.extractall(folder, filter="tar")
    return exe


def run_oms(exe: Path, archive: Path, step: float, stop: float, names: list[str], work: Path,
            env: dict[str, str] | None = None) -> np.ndarray:
    """Rows ``[time, value of each of names]`` (cosim names 'component.variable') at every communication point
    0, H, ..., of OMSimulator's run of ``archive``; ``env`` for pythonfmu FMUs (libpython preloaded)."""
    import scipy.io

    work.mkdir(parents=True, exist_ok=True)
    mat = work / "r.mat"
    res = subprocess.run([str(exe), str(Path(archive).resolve()), f"--resultFile={mat}", f"--stepSize={step!r}",
                          f"--stopTime={stop!r}", f"--tempDir={work}"], capture_output=True, text=True,
                         timeout=600, cwd=work, env={**os.environ, **(env or {})})
    if res.returncode != 0 or not mat.exists() or "error:" in res.stdout + res.stderr:
        raise RuntimeError(f"OMSimulator failed (exit {res.returncode}):\n{(res.stdout + res.stderr)[-3000:]}")
    m = scipy.io.loadmat(mat, chars_as_strings=False)
    raw = m["name"]
    columns = [''.join(raw[:, j]).rstrip() for j in range(raw.shape[1])]
    info, data = m["dataInfo"], {1: m["data_1"], 2: m["data_2"]}

    def series(col: str) -> np.ndarray:
        j = columns.index(col)
        matrix, k = int(info[0, j]), int(info[1, j])
        values = data[2 if matrix == 0 else matrix][abs(k) - 1] * (1 if k > 0 else -1)
        return values if matrix != 1 else np.full(data[2].shape[1], values[0])

    t = series("time")
    rows = np.flatnonzero(np.append(np.diff(t) > 0, True))  # the last row of each time
    rows = rows[np.append(True, np.diff(t[rows]) > 1e-9)]  # ... without the closing sliver step
    prefix = next(c for c in columns if c != "time").split(".")[0]
    out = [t]
    for name in names:
        full = [c for c in columns if c.endswith("." + name) and c.startswith(prefix + ".")]
        if len(full) != 1:
            raise KeyError(f"{name}: not in OMSimulator's result ({len(full)} matches)")
        out.append(series(full[0]))
    return np.array(out).T[rows]
