"""Build the Python FMU units of ``models/`` with pythonfmu.

Every ``models/<system>/*.py`` script is one unit (scripts directly in ``models/`` are accepted too).
Each FMU bundles the support package ``models/cosim_units`` (never imports cosim) so it runs where cosim
is not installed, under a name derived from its content, ``cosim_units_<hash>``, with the script's imports
rewritten (:mod:`cosim.bundle`): FMUs built from different support code run side by side in one process.
FMUs are built with state save/restore and serialization enabled and ``needsExecutionTool=true`` (they
run inside a Python interpreter; the native build of the same units needs none: :mod:`cosim.native`).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path

from .bundle import BUNDLE_FORMAT, check, stage
from .errors import UserError

PROJECT_ROOT = Path(__file__).resolve().parents[2]
SUPPORT_PACKAGE = "cosim_units"


def models_dir() -> Path:
    """The unit sources: $COSIM_MODELS, else the project's ``models/``."""
    return Path(os.environ.get("COSIM_MODELS", PROJECT_ROOT / "models"))


def fmus_dir() -> Path:
    """Where built FMUs go and are looked up: $COSIM_FMUS, else the project's ``fmus/``."""
    return Path(os.environ.get("COSIM_FMUS", PROJECT_ROOT / "fmus"))


def unit_sources(src: Path | None = None) -> list[Path]:
    """All unit scripts (one FMU each) in ``src``."""
    src = src or models_dir()
    if not src.is_dir():
        raise UserError(f"{src}: models folder not found (set COSIM_MODELS or pass --models)")
    scripts = [*src.glob("*.py"), *(p for p in src.glob("*/*.py") if p.parent.name != SUPPORT_PACKAGE)]
    return sorted(p for p in scripts if not p.name.startswith("_"))


def support_package(script: Path) -> Path | None:
    """The ``cosim_units`` folder serving ``script``: beside it or one level up (``models/<system>/``)."""
    for folder in (script.parent, script.parent.parent):
        if (folder / SUPPORT_PACKAGE).is_dir():
            return folder / SUPPORT_PACKAGE
    return None


def _build_in_this_process(scripts: list[Path], out: Path, rollback: bool = True) -> list[Path]:
    import tempfile

    from pythonfmu import FmuBuilder

    out.mkdir(parents=True, exist_ok=True)
    built = []
    with tempfile.TemporaryDirectory(dir=out, prefix=".build-") as tmp:
        staging = Path(tmp) / "stage"
        staging.mkdir()
        sys.path.insert(0, str(staging))  # the staged script imports its renamed package at build time
        for script in scripts:
            staged, package = stage(script, support_package(script), staging)
            with contextlib.redirect_stdout(io.StringIO()):
                fmu = Path(FmuBuilder.build_FMU(
                    staged, dest=tmp, project_files=[package] if package is not None else [],
                    canGetAndSetFMUstate=rollback, canSerializeFMUstate=rollback, needsExecutionTool=True,
                ))
            os.replace(fmu, out / fmu.name)  # atomic: a reader never sees a half-written FMU
            built.append(out / fmu.name)
    return built


def _python_tool(rollback: bool) -> list[str | bytes]:
    """What else goes into a pythonfmu build: pythonfmu and Python versions, options, this module."""
    from importlib.metadata import version

    return ["pythonfmu", version("pythonfmu"), sys.version, f"rollback={rollback}", BUNDLE_FORMAT,
            Path(__file__).read_bytes(), (Path(__file__).parent / "bundle.py").read_bytes()]


def build_units(scripts: list[Path], out: Path, rollback: bool = True, force: bool = False,
                fresh: list[Path] | None = None) -> list[Path]:
    """Build unit scripts into ``out``; returns the FMU paths (named after the model classes).

    Incremental (:mod:`cosim.buildcache`): a unit whose script, support package and build tool are unchanged
    since it was built into ``out`` is not rebuilt (its FMU is appended to ``fresh`` if given); ``force``
    rebuilds all. pythonfmu imports each script to read its model description. That must not happen in a
    process that has FMUs loaded: their bundled copies of pythonfmu and of the scripts shadow the real ones,
    and a script module imported here is later corrupted by the FMU wrapper. So the build runs in a
    separate Python process. ``rollback=False`` builds without state save/restore (for fallback tests).
    """
    from .buildcache import BuildCache

    if not scripts:
        return []
    cache = BuildCache(out, "python", _python_tool(rollback))
    done: dict[Path, Path] = {}
    todo: list[tuple[Path, str]] = []
    for script in scripts:
        key = cache.key(script, support_package(script))
        stamp = None if force else cache.lookup(script, key)
        if stamp is not None:
            done[script] = out / stamp["fmu"]
            if fresh is not None:
                fresh.append(done[script])
        else:
            todo.append((script, key))
    checked: set[Path | None] = set()
    for script, _ in todo:  # what the bundle cannot rewrite: one line here, not a traceback from the child
        support = support_package(script)
        check(script, support if support not in checked else None)
        checked.add(support)
    if todo:
        code = ("import sys, json; from pathlib import Path; from cosim.build import _build_in_this_process as b; "
                "print(json.dumps([str(p) for p in b([Path(a) for a in sys.argv[3:]], Path(sys.argv[1]), "
                "sys.argv[2] == '1')]))")
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[1]),
                                                             os.environ.get("PYTHONPATH", "")])}
        res = subprocess.run([sys.executable, "-c", code, str(out), str(int(rollback)), *(str(s) for s, _ in todo)],
                             capture_output=True, text=True, env=env)
        if res.returncode != 0:
            raise UserError(f"building {', '.join(s.name for s, _ in todo)} failed:\n{res.stderr.strip()}")
        for (script, key), fmu in zip(todo, json.loads(res.stdout.strip().splitlines()[-1])):
            done[script] = Path(fmu)
            cache.store(script, key, Path(fmu))
    return [done[s] for s in scripts]


def build_unit(script: Path, out: Path) -> Path:
    """Build one unit script into ``out``; returns the FMU path."""
    return build_units([script], out)[0]


def build_all(out: Path | None = None, src: Path | None = None, force: bool = False,
              fresh: list[Path] | None = None) -> list[Path]:
    """Build every unit of ``src`` (default ``models/``) into ``out`` (default ``fmus/``); units up to date are
    not rebuilt unless ``force`` (and are appended to ``fresh``)."""
    return build_units(unit_sources(src), out or fmus_dir(), force=force, fresh=fresh)


RUNTIMES = ("python", "native", "native3")  # native3: the native units as FMI 3.0 Co-Simulation FMUs


def find_fmu(name: str, search: list[Path], runtime: str = "python") -> Path:
    """Locate ``name`` (an .fmu file name or path) in ``search`` then ``fmus/``; build it if missing.

    A missing FMU whose model class is in ``models/`` is built on demand, so a fresh checkout runs.
    ``runtime="native"`` takes the native build (``fmus/native/``, built on first use) of every FMU that
    is a unit of ``models/``; other FMUs (third-party, or bundled in an SSP) are used as they are.
    ``runtime="native3"`` does the same with the FMI 3.0 build of the native units (``fmus/native3/``).
    """
    if runtime not in RUNTIMES:
        raise UserError(f"runtime must be one of {', '.join(RUNTIMES)}, got {runtime!r}")
    candidate = Path(name)
    if runtime in ("native", "native3"):
        script = _unit_script(candidate.stem)
        if script is not None:
            from .native import build_native, native_dir

            fmi = 3 if runtime == "native3" else 2
            target = native_dir(fmi) / f"{candidate.stem}.fmu"
            if not target.exists():
                build_native([script], native_dir(fmi), fmi=fmi)
            return target
    if candidate.is_absolute() and candidate.exists():
        return candidate
    for folder in [*search, fmus_dir()]:
        if (folder / candidate).exists():
            return folder / candidate
    script = _unit_script(candidate.stem)
    if script is not None:
        return build_unit(script, fmus_dir())
    places = ", ".join(str(p) for p in [*search, fmus_dir()])
    raise UserError(f"FMU {name!r} not found in {places}; run `cosim build` or fix the path")


def _unit_script(model_name: str) -> Path | None:
    """The unit script of ``models/`` defining model class ``model_name``, if any."""
    try:
        scripts = unit_sources()
    except UserError:
        return None
    for script in scripts:
        if _class_name(script) == model_name:
            return script
    return None


_CLASS_NAMES: dict[tuple, str | None] = {}


def _class_name(script: Path) -> str | None:
    """The last class a unit script defines; parsed once per file version (finding the 12 FMUs of the tractor
    parses every script of models/ for each: 0.1 s a sweep or simulate call, now a stat per script)."""
    import ast

    st = script.stat()
    key = (str(script), st.st_mtime_ns, st.st_size)
    if key not in _CLASS_NAMES:
        tree = ast.parse(script.read_text())
        classes = [n.name for n in tree.body if isinstance(n, ast.ClassDef)]
        _CLASS_NAMES[key] = classes[-1] if classes else None
    return _CLASS_NAMES[key]
