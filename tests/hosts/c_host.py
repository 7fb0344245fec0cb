"""The plain C host of ``fmi_host.c``: compile it, unpack FMUs for it and run it with several FMUs at once.

A non-Python host needs libpython preloaded (``LD_PRELOAD``: the wrapper of a pythonfmu FMU is not linked
to it) and numpy importable (``PYTHONPATH``): the README's recipe for other tools.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def compile_host(dest: Path) -> Path:
    """Build ``fmi_host`` into folder ``dest`` with gcc; returns the executable."""
    import fmpy

    host = dest / "fmi_host"
    subprocess.run(["gcc", "-O1", "-g", "-o", str(host), str(HERE / "fmi_host.c"),
                    "-I", str(Path(fmpy.__file__).parent / "c-code"), "-ldl"], check=True)
    return host


def libpython() -> Path:
    """The shared libpython of this interpreter (what a C host preloads)."""
    return Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")


def host_env() -> dict[str, str]:
    """Environment of a C host process running pythonfmu FMUs: libpython preloaded, numpy importable."""
    return {"PATH": os.environ.get("PATH", ""), "LD_PRELOAD": str(libpython()),
            "PYTHONPATH": str(Path(__import__("numpy").__file__).parents[1]), "PYTHONHOME": sys.base_prefix}


def host_arguments(fmus: list[tuple[Path, str]], folder: Path) -> list[str]:
    """``LIB GUID URI VR`` for each (FMU, output name), each FMU unpacked into its own subfolder of ``folder``."""
    from cosim.fmi.unit import ModelInfo

    args = []
    for k, (fmu, output) in enumerate(fmus):
        unzip = folder / f"{k}_{fmu.stem}"
        if not unzip.is_dir():
            with zipfile.ZipFile(fmu) as z:
                z.extractall(unzip)
        info = ModelInfo.read(fmu)
        lib = unzip / "binaries" / "linux64" / f"{info.model_identifier}.so"
        args += [str(lib), info.guid, (unzip / "resources").as_uri(), str(info.variables[output].vr)]
    return args


def run_host(host: Path, fmus: list[tuple[Path, str]], folder: Path, steps: int, h: float,
             reverse: bool = False, prefix: tuple[str, ...] = (), env: dict[str, str] | None = None,
             timeout: float = 120) -> subprocess.CompletedProcess:
    """Run the C host on ``fmus`` (unpacked under ``folder``) for ``steps`` steps of ``h`` s; ``prefix`` runs it
    under another program (valgrind). stdout: one line ``t y1 y2 ...`` per step."""
    cmd = [*prefix, str(host), *(["-r"] if reverse else []), *host_arguments(fmus, folder), str(steps), repr(h)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env or host_env())


def rows(stdout: str) -> list[tuple[float, ...]]:
    """The host's output lines as tuples of floats."""
    return [tuple(map(float, line.split())) for line in stdout.splitlines() if line.strip()]
