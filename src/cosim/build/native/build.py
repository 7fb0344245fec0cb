"""Build native FMUs: trace and generate in a child process, compile with the C compiler, zip."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ...errors import UserError
from ...paths import SOURCE_DIR

HERE = Path(__file__).resolve().parent
# -O3: the same operations as -O2 (-ffp-contract=off, no fast-math: no fused or reassociated arithmetic)
CFLAGS = ["-O3", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math", "-Wall",
          "-Wno-unused-function", "-Wno-unused-variable", "-Wno-unused-but-set-variable",
          "-Werror=implicit-function-declaration"]  # a primitive missing from runtime.h fails the build

# Child process: import each unit script, trace it, write model.c + modelDescription.xml into a folder.
_GENERATE = r"""
import importlib.util, inspect, json, shutil, sys, traceback
from pathlib import Path
from xml.etree import ElementTree as ET

out = Path(sys.argv[1]); fmi = int(sys.argv[2]); results = []
for script in map(Path, sys.argv[3:]):
    try:
        sys.path.insert(0, str(script.parent.parent)); sys.path.insert(0, str(script.parent))
        from cosim_units.form import FormUnit
        from cosim_units.description import trace_unit, check_exact, model_description
        from cosim_units.trace import TranslationError
        from cosim.build.native.codegen import generate, RUNTIME
        spec = importlib.util.spec_from_file_location(script.stem, script)
        module = importlib.util.module_from_spec(spec); sys.modules[script.stem] = module
        spec.loader.exec_module(module)
        classes = [c for _, c in inspect.getmembers(module, inspect.isclass) if c.__module__ == script.stem]
        units = [c for c in classes if issubclass(c, FormUnit)]
        if not units:
            results.append({"script": str(script), "skip": "not written in the unit form (Python runtime only)"})
            continue
        cls = units[-1]
        if getattr(cls, "native", True) is False:
            results.append({"script": str(script), "skip": f"{cls.__name__} is a Python-only unit (native = False)"})
            continue
        try:
            ug = trace_unit(cls); check_exact(ug)
        except TranslationError as exc:
            results.append({"script": str(script), "error": str(exc)}); continue
        if fmi == 3:
            from cosim.build.native.description3 import model_description3
            root = model_description3(cls); token = root.get("instantiationToken")
        else:
            root = model_description(cls, runtime="native"); token = root.get("guid")
        folder = out / cls.__name__; (folder / "sources").mkdir(parents=True, exist_ok=True)
        (folder / "sources" / "model.c").write_text(generate(ug, token, fmi))
        shutil.copy(RUNTIME, folder / "sources" / "runtime.h")
        ET.indent(root)
        ET.ElementTree(root).write(folder / "modelDescription.xml", encoding="UTF-8", xml_declaration=True)
        results.append({"script": str(script), "name": cls.__name__, "folder": str(folder)})
    except Exception as exc:
        from cosim.build import error_line
        results.append({"script": str(script), "error": error_line(exc, script), "trace": traceback.format_exc()})
print(json.dumps(results))
"""


def native_dir(fmi: int = 2) -> Path:
    """Default folder of native FMUs: ``$COSIM_FMUS/native`` (``fmus/native``); FMI 3.0 builds ``native3``."""
    from .. import fmus_dir

    return fmus_dir() / ("native3" if fmi == 3 else "native")


def compiler() -> list[str]:
    """The C compiler command ($CC, default gcc); UserError naming it when it is not found."""
    cc = shlex.split(os.environ.get("CC", "gcc")) or ["gcc"]
    if shutil.which(cc[0]) is None:
        raise UserError(f"no C compiler found ({cc[0]!r}; set CC or install gcc): native FMUs cannot be built")
    return cc


def _fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def _compile(cc: list[str], folder: Path, name: str, fmi: int = 2) -> Path:
    from ...fmi.fmi3 import platform_folder

    lib = folder / "binaries" / (platform_folder() if fmi == 3 else "linux64") / f"{name}.so"
    lib.parent.mkdir(parents=True, exist_ok=True)
    cmd = [*cc, *CFLAGS, f"-I{_fmi_headers()}", f"-I{folder / 'sources'}", str(folder / "sources" / "model.c"),
           "-o", str(lib), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise UserError(f"compiling the native FMU {name} failed ({' '.join(cmd[:1])}):\n{res.stderr.strip()[-3000:]}")
    return lib


def _check_schema(md: Path, name: str, fmi: int) -> None:
    """Refuse (UserError naming the unit and the first violations) a model description the FMI schema rejects:
    a cosim defect, never written into an FMU."""
    from lxml import etree

    from ...describe.schemas import model_description_schema, violations

    bad = violations(etree.parse(str(md)).getroot(), model_description_schema(fmi))
    if bad:
        raise UserError(f"native FMU {name}: its modelDescription.xml breaks the FMI {fmi}.0 schema "
                        f"({'; '.join(bad[:3])}); this is a cosim defect, please report it")


def _zip(folder: Path, target: Path) -> None:
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}-", suffix=".fmu.part")
    os.close(fd)  # a name of its own: concurrent builds of one unit (two test workers) never share the file
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(folder.rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(folder).as_posix())
            z.writestr("resources/", "")
        os.replace(tmp, target)  # atomic: a reader never sees a half-written FMU
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


_TOOLS: dict[tuple, list[str | bytes]] = {}


def _native_tool(cc: list[str], fmi: int) -> list[str | bytes]:
    """What else goes into a native build: the compiler's version line and flags, the FMI version, fmpy's
    version (its FMI headers) and every file of the generator (this package); found once per process and
    compiler (a run resolving many units asks for it per unit)."""
    from importlib.metadata import version

    from ..cache import folder_parts

    key = (*cc, fmi, os.environ.get("PATH", ""))
    if key not in _TOOLS:
        res = subprocess.run([*cc, "--version"], capture_output=True, text=True)
        first = (res.stdout or res.stderr).strip().splitlines()[:1]
        _TOOLS[key] = [*cc, *first, *CFLAGS, f"fmi={fmi}", version("fmpy"), *folder_parts(HERE)]
    return _TOOLS[key]


def build_native(scripts: list[Path], out: Path | None = None, fmi: int = 2, force: bool = False,
                 fresh: list[Path] | None = None) -> tuple[list[Path], list[str]]:
    """Build the native FMUs of ``scripts`` into ``out`` (default fmus/native; ``fmi=3``: FMI 3.0
    Co-Simulation FMUs, default fmus/native3). Returns (FMUs, notes on skipped scripts). Incremental
    (:mod:`cosim.build.cache`): units whose script, support package, generator and compiler are unchanged are
    not generated or compiled again (appended to ``fresh``), unless ``force``. Raises UserError (exit 2)
    naming the unit, construct and line of any unit that cannot be translated, after building all the
    others."""
    from .. import support_package
    from ..cache import BuildCache

    if fmi not in (2, 3):
        raise UserError(f"FMI version must be 2 or 3, got {fmi!r}")
    out = out or native_dir(fmi)
    cc = compiler()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{out}: cannot create the output folder ({exc.strerror})") from None
    cache = BuildCache(out, f"native{fmi}", _native_tool(cc, fmi))
    keys = {str(s): cache.key(s, support_package(s)) for s in scripts}
    done: dict[str, Path] = {}
    skipped: dict[str, str] = {}

    def stale(candidates: list[Path]) -> list[Path]:
        """The scripts of ``candidates`` without an up-to-date stamp; the others go to done/skipped/fresh."""
        todo = []
        for script in candidates:
            stamp = None if force else cache.lookup(script, keys[str(script)])
            if stamp is None:
                todo.append(script)
            elif "skip" in stamp:
                skipped[str(script)] = stamp["skip"]
            else:
                done[str(script)] = out / stamp["fmu"]
                if fresh is not None:
                    fresh.append(done[str(script)])
        return todo

    errors: list[str] = []
    todo = stale(scripts)
    if todo:
        with cache.exclusive():  # a concurrent build of this folder first; then only what it did not build
            todo = todo if force else stale(todo)
            if todo:
                errors = _generate_and_compile(todo, out, fmi, cc, cache, keys, done, skipped)
    if errors:
        raise UserError("cannot build natively:\n  " + "\n  ".join(errors))  # the pythonfmu build refuses them too
    notes = [f"{Path(s).name}: skipped, {why}" for s, why in skipped.items()]
    return [done[str(s)] for s in scripts if str(s) in done], notes


def _generate_and_compile(scripts: list[Path], out: Path, fmi: int, cc: list[str], cache, keys: dict[str, str],
                          done: dict[str, Path], skipped: dict[str, str]) -> list[str]:
    """Generate (child process), compile and zip ``scripts``; stamps, ``done`` and ``skipped`` filled in;
    returns the errors of units that cannot be translated."""
    src_dir = SOURCE_DIR
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src_dir), os.environ.get("PYTHONPATH", "")])}
    with tempfile.TemporaryDirectory(prefix="cosim-native-") as tmp:
        res = subprocess.run([sys.executable, "-c", _GENERATE, tmp, str(fmi), *map(str, scripts)], capture_output=True,
                             text=True, env=env)
        if res.returncode != 0:
            raise UserError(f"generating native code failed:\n{res.stderr.strip()[-3000:]}")
        results = json.loads(res.stdout.strip().splitlines()[-1])
        for r in results:
            if "skip" in r:
                skipped[r["script"]] = r["skip"]
                cache.store(Path(r["script"]), keys[r["script"]], skip=r["skip"])
        errors = [f"{Path(r['script']).name}: {r['error']}" for r in results if "error" in r]
        todo = [r for r in results if "name" in r]

        def one(r: dict) -> Path:
            folder = Path(r["folder"])
            _check_schema(folder / "modelDescription.xml", r["name"], fmi)
            _compile(cc, folder, r["name"], fmi)
            target = out / f"{r['name']}.fmu"
            _zip(folder, target)
            cache.store(Path(r["script"]), keys[r["script"]], target)
            return target

        with ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as pool:
            for r, target in zip(todo, pool.map(one, todo)):
                done[r["script"]] = target
    return errors
