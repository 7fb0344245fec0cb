"""Build the Python FMU units of ``models/`` with pythonfmu.

Every ``models/<system>/*.py`` script is one unit (scripts directly in ``models/`` are accepted too).
Each FMU bundles the support package ``models/cosim_units`` (never imports cosim) so it runs where cosim
is not installed, under a name derived from its content, ``cosim_units_<hash>``, with the script's imports
rewritten (:mod:`cosim.build.bundle`): FMUs built from different support code run side by side in one process.
FMUs are built with state save/restore and serialization enabled and ``needsExecutionTool=true`` (they
run inside a Python interpreter; the native build of the same units needs none: :mod:`cosim.build.native`).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from .. import paths
from ..errors import UserError
from .bundle import BUNDLE_FORMAT, bundled_package, check, stage, unstage_file, unstage_script

PROJECT_ROOT = paths.PACKAGE_DIR.parents[1]  # the checkout (docs/, models/); installed: not a project
SUPPORT_PACKAGE = "cosim_units"


def models_dir() -> Path:
    """The unit sources: $COSIM_MODELS, else the project's ``models/`` (installed: package data; cosim.paths)."""
    return paths.models_dir()


def fmus_dir() -> Path:
    """Where built FMUs go and are looked up: $COSIM_FMUS, else the project's ``fmus/`` (installed: the user
    cache; cosim.paths)."""
    return paths.fmus_dir()


def unit_sources(src: Path | None = None) -> list[Path]:
    """All unit scripts (one FMU each) in ``src``."""
    src = src or models_dir()
    if not src.is_dir():
        raise UserError(f"{src}: models folder not found (set COSIM_MODELS or pass --models)")
    scripts = [*src.glob("*.py"), *(p for p in src.glob("*/*.py") if p.parent.name != SUPPORT_PACKAGE)]
    return sorted(p for p in scripts if not p.name.startswith("_"))


def support_package(script: Path) -> Path | None:
    """The ``cosim_units`` folder serving ``script``: beside it or one level up (``models/<system>/``); looked
    for once per :func:`cosim.build.cache.one_look` and folder (a check of 12 FMUs asked 24 times)."""
    from .cache import _LOOK

    memo = _LOOK[-1] if _LOOK else None
    key = ("support", str(script.parent))
    if memo is not None and key in memo:
        return memo[key]
    from .cache import is_dir

    found = next((f / SUPPORT_PACKAGE for f in (script.parent, script.parent.parent)
                  if is_dir(f / SUPPORT_PACKAGE)), None)
    if memo is not None:
        memo[key] = found
    return found


def error_line(exc: BaseException, script: Path, staged: Path | None = None) -> str:
    """One line for an exception raised while building unit ``script`` (``staged``: its bundled copy), the
    same in both builds: the tracer's message as it is (an ``if`` on a traced value, a dimension error), else
    the exception's type and message and the last line of the unit's script it passed through."""
    import traceback

    if any(c.__name__ == "TranslationError" for c in type(exc).__mro__):
        text = str(exc)
    else:
        names = {script.name} | ({staged.name} if staged else set())  # pythonfmu imports a copy of the staged file
        frames = [f for f in traceback.extract_tb(exc.__traceback__) if Path(f.filename).name in names]
        where = ""
        if frames:  # the line as in the unit's own source (the staged copy keeps its line numbers)
            lines = script.read_text(encoding="utf-8").splitlines()
            n = frames[-1].lineno or 0
            where = f" at {script.name}:{n}: {lines[n - 1].strip() if 0 < n <= len(lines) else ''}"
        text = f"{type(exc).__name__}: {exc}{where}"
    return text.replace(staged.name, script.name) if staged else text


def _build_in_this_process(scripts: list[Path], out: Path, rollback: bool = True
                           ) -> list[tuple[Path, Path | None, str | None]]:
    """Build ``scripts`` here: per script (script, FMU, None), or (script, None, the tracer's one-line refusal)."""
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
            try:
                with contextlib.redirect_stdout(io.StringIO()):
                    fmu = Path(FmuBuilder.build_FMU(
                        staged, dest=tmp, project_files=[package] if package is not None else [],
                        canGetAndSetFMUstate=rollback, canSerializeFMUstate=rollback, needsExecutionTool=True,
                    ))
            except Exception as exc:  # noqa: BLE001 - a unit that does not build: one line, as the native build
                built.append((script, None, error_line(exc, script, staged)))
                continue
            os.replace(fmu, out / fmu.name)  # atomic: a reader never sees a half-written FMU
            built.append((script, out / fmu.name, None))
    return built


def _python_tool(rollback: bool) -> list[str | bytes]:
    """What else goes into a pythonfmu build: pythonfmu and Python versions, options, this module."""
    from importlib.metadata import version

    return ["pythonfmu", version("pythonfmu"), sys.version, f"rollback={rollback}", BUNDLE_FORMAT,
            Path(__file__).read_bytes(), (Path(__file__).parent / "bundle.py").read_bytes()]


def build_units(scripts: list[Path], out: Path, rollback: bool = True, force: bool = False,
                fresh: list[Path] | None = None) -> list[Path]:
    """Build unit scripts into ``out``; returns the FMU paths (named after the model classes).

    Incremental (:mod:`cosim.build.cache`): a unit whose script, support package and build tool are unchanged
    since it was built into ``out`` is not rebuilt (its FMU is appended to ``fresh`` if given); ``force``
    rebuilds all. pythonfmu imports each script to read its model description. That must not happen in a
    process that has FMUs loaded: their bundled copies of pythonfmu and of the scripts shadow the real ones,
    and a script module imported here is later corrupted by the FMU wrapper. So the build runs in a
    separate Python process. ``rollback=False`` builds without state save/restore (for fallback tests).
    """
    from .cache import BuildCache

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
                "print(json.dumps([[str(s), p and str(p), e] for s, p, e in b([Path(a) for a in sys.argv[3:]], "
                "Path(sys.argv[1]), sys.argv[2] == '1')]))")
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(paths.SOURCE_DIR),
                                                             os.environ.get("PYTHONPATH", "")])}
        res = subprocess.run([sys.executable, "-c", code, str(out), str(int(rollback)), *(str(s) for s, _ in todo)],
                             capture_output=True, text=True, env=env)
        if res.returncode != 0:
            raise UserError(f"building {', '.join(s.name for s, _ in todo)} failed:\n{res.stderr.strip()}")
        errors = []
        for (script, key), (_, fmu, error) in zip(todo, json.loads(res.stdout.strip().splitlines()[-1])):
            if error is not None:
                errors.append(f"{script.name}: {error}")
                continue
            done[script] = Path(fmu)
            cache.store(script, key, Path(fmu))
        if errors:  # the same lines as `cosim build --native` (cosim.build.native.build_native)
            raise UserError("cannot build with pythonfmu:\n  " + "\n  ".join(errors))
    return [done[s] for s in scripts]


def build_unit(script: Path, out: Path) -> Path:
    """Build one unit script into ``out``; returns the FMU path."""
    return build_units([script], out)[0]


def build_all(out: Path | None = None, src: Path | None = None, force: bool = False,
              fresh: list[Path] | None = None) -> list[Path]:
    """Build every unit of ``src`` (default ``models/``) into ``out`` (default ``fmus/``); units up to date are
    not rebuilt unless ``force`` (and are appended to ``fresh``)."""
    return build_units(unit_sources(src), out or fmus_dir(), force=force, fresh=fresh)


RUNTIMES = ("auto", "python", "native", "native3")  # native3: the native units as FMI 3.0 Co-Simulation FMUs
KINDS = ("native", "python", "third-party")  # what a component ran: attrs["runtimes"]


def have_compiler() -> bool:
    """True when the C compiler native builds use ($CC, default gcc) is on PATH (looked up once per
    :func:`cosim.build.cache.one_look` and value of $CC and $PATH: a pre-run check of 12 FMUs asked 14 times)."""
    import shlex
    import shutil

    from .cache import looked

    cc = os.environ.get("CC", "gcc")
    return looked(("compiler", cc, os.environ.get("PATH")),
                  lambda: shutil.which((shlex.split(cc) or ["gcc"])[0]) is not None)


def check_runtime(runtime: str) -> None:
    """UserError (one line) unless ``runtime`` is one of :data:`RUNTIMES`."""
    if runtime not in RUNTIMES:
        raise UserError(f"runtime must be one of {', '.join(RUNTIMES)}, got {runtime!r}")


def resolve_runtime(runtime: str) -> str:
    """``runtime`` checked; ``"auto"`` becomes ``"native"`` where a C compiler is found, else ``"python"``."""
    check_runtime(runtime)
    if runtime == "auto":
        return "native" if have_compiler() else "python"
    return runtime


_FOUND: dict[tuple, tuple[tuple[str, ...], tuple, Path]] = {}  # find_fmu's question -> (paths looked at, their
# signatures, answer)


def find_fmu(name: str, search: list[Path], runtime: str = "python") -> Path:
    """The FMU component text ``name`` stands for under ``runtime`` (lookup order: docs/user-guide.md).

    ``name`` (a path, or a bare file name) is looked up as it is when absolute, else in each folder of
    ``search`` (the scenario's folder), then in ``fmus/`` ($COSIM_FMUS). A bare name found nowhere whose
    model class is a unit of ``models/`` ($COSIM_MODELS) is built on demand (pythonfmu, or natively under a
    native runtime), so a fresh checkout runs. ``runtime`` "python" uses the FMU found as it is.
    ``"native"``/``"native3"`` (``"auto"`` where a C compiler is found) replace an FMU only when its content
    shows that cosim built it from a unit source (a pythonfmu build bundling ``cosim_units`` and its unit
    script): the replacement is the native build of that very source (:func:`unit_source`), never a unit
    picked by file name. Other FMUs (third-party, native, or a unit the native build skips) are used as
    they are; :func:`runtime_kind` says afterwards what each one is.

    Within a process the answer is kept with the :func:`cosim.build.cache.signatures` of every path the look-up
    stat'ed or listed (the FMU found, the lookup folders, the unit script and its support package, the native
    build): given again while none of them changed, nor the environment that names the folders and the compiler,
    it is that answer (a 12-FMU look-up made about 116 stats through pathlib and digest bookkeeping: 3.7 ms).
    """
    from .cache import looked, recorded, signatures

    key = (name, tuple(map(str, search)), runtime, looked(("find_fmu environment",), _environment))
    kept = _FOUND.get(key)
    if kept is not None and signatures(kept[0]) == kept[1]:
        return kept[2]
    with recorded() as seen:
        found = _find_fmu(name, search, runtime)
        seen.add(os.fspath(found))  # the answer itself (a native build deleted is built again)
    looked_at = tuple(sorted(seen))
    sigs = signatures(looked_at)
    if sigs is not None:
        if len(_FOUND) > 512:  # questions of many scenario folders (a test session): start again
            _FOUND.clear()
        _FOUND[key] = (looked_at, sigs, found)
    return found


def _environment() -> tuple:
    """What names :func:`find_fmu`'s folders and compiler: the working folder and the variables (once per
    :func:`cosim.build.cache.one_look`: a 12-FMU check asked 12 times, 16 us each)."""
    env = os.environ
    return (os.getcwd(), env.get("COSIM_FMUS"), env.get("COSIM_MODELS"), env.get("COSIM_CACHE"),
            env.get("XDG_CACHE_HOME"), env.get("HOME"), env.get("CC"), env.get("PATH"))


def _find_fmu(name: str, search: list[Path], runtime: str) -> Path:
    """:func:`find_fmu` without the kept answers."""
    requested = runtime
    runtime = resolve_runtime(runtime)
    candidate = Path(name)
    found = _locate(candidate, search)
    fmi = 3 if runtime == "native3" else 2
    strict = requested in ("native", "native3")  # auto falls back to pythonfmu when a native build fails
    if found is None:
        bare = not candidate.is_absolute() and len(candidate.parts) == 1
        script = _unit_script(candidate.stem) if bare else None
        if script is None:  # no unit of models/ by that name: a third-party FMU or a typing error
            raise UserError(_not_found(candidate, name, search))
        if runtime != "python":
            native = _native_of_script(script, fmi, strict)
            if native is not None:
                return native
        return build_unit(script, fmus_dir())
    if runtime != "python":
        source = unit_source(found)
        if source is not None:
            native = _native_of_source(source, fmi, strict)
            if native is not None:
                return native
    return found


def lookup_folders(search: list[Path]) -> list[Path]:
    """Where a relative FMU name is looked up, in order: each folder of ``search`` (the scenario's), the
    ``fmus/`` beside it, then the project's ``fmus/`` ($COSIM_FMUS); once per :func:`cosim.build.cache.one_look`
    and value of ``search`` and $COSIM_FMUS (asked once per component)."""
    from .cache import looked

    folders = looked(("lookup folders", tuple(search), os.environ.get("COSIM_FMUS")),
                     lambda: tuple(dict.fromkeys([*search, *(f / "fmus" for f in search), fmus_dir()])))
    return list(folders)


def _locate(candidate: Path, search: list[Path]) -> Path | None:
    """The first of ``candidate`` or, relative, ``candidate`` in each lookup folder that exists (a folder's
    listing read once per :func:`cosim.build.cache.one_look`: 3 folders looked in for 12 FMUs were 36 stats)."""
    from .cache import exists, listing

    if candidate.is_absolute():
        return candidate if exists(candidate) else None
    for folder in lookup_folders(search):
        path = folder / candidate
        if path.name in listing(path.parent) and exists(path):
            return path
    return None


def _not_found(candidate: Path, name: str, search: list[Path]) -> str:
    """One line for an FMU found nowhere: where it was looked for and a "did you mean" over the FMUs there."""
    from ..errors import close_matches, did_you_mean

    folders = [candidate.parent] if candidate.is_absolute() else [f / candidate.parent for f in lookup_folders(search)]
    present = sorted({str(candidate.parent / p.name) for f in folders if f.is_dir() for p in f.glob("*.fmu")})
    hint = did_you_mean(close_matches(str(candidate), present)) or " (no FMU there has a similar name)"
    places = str(candidate.parent) if candidate.is_absolute() else ", ".join(str(f) for f in lookup_folders(search))
    return f"FMU {name!r} not found in {places}{hint}"


@dataclass(frozen=True)
class UnitSource:
    """The unit source a pythonfmu FMU built by cosim bundles: ``resources/<module>.py`` defining class
    ``model_name`` and the support package ``resources/cosim_units``; ``digest`` (SHA-256 over the script's
    name and bytes and every support file's name and bytes) identifies it by content."""

    fmu: Path
    model_name: str
    module: str
    digest: str
    package: str = SUPPORT_PACKAGE  # its folder in resources/: cosim_units_<hash> (cosim.build.bundle)


def _source_digest(script_name: str, script: bytes, support: list[tuple[str, bytes]]) -> str:
    from .cache import digest

    parts: list[str | bytes] = ["cosim unit source", script_name, script]
    for rel, data in sorted(support, key=lambda x: tuple(x[0].split("/"))):
        parts += [rel, data]
    return digest(parts)


def _build_file(rel: str) -> bool:
    return "__pycache__" not in rel.split("/") and not rel.endswith(".pyc") and not rel.endswith("/")


_DIGESTS: dict[tuple, str] = {}


def script_digest(script: Path) -> str:
    """The content digest of a unit script of ``models/`` with its support package (as :class:`UnitSource`);
    kept per :func:`cosim.build.cache.file_key` of the script and every support file (a change to any of them
    is a new digest)."""
    from .cache import file_key, tree_key

    support = support_package(script)
    script_key, support_key = file_key(script), tree_key(support)
    key = None if script_key is None or support_key is None else (script_key, support_key)
    if key in _DIGESTS:
        return _DIGESTS[key]
    files = [] if support is None else [
        (f.relative_to(support).as_posix(), f.read_bytes()) for f in sorted(support.rglob("*"))
        if f.is_file() and _build_file(f.relative_to(support).as_posix())]
    found = _source_digest(script.name, script.read_bytes(), files)
    if key is not None:
        _DIGESTS[key] = found
    return found


_SOURCES: dict[tuple, UnitSource | None] = {}
_UNSTAGED: dict[tuple[str, str, bytes], bytes] = {}  # (package, file, bundled bytes) -> bytes as in models/


def _unstaged_file(rel: str, data: bytes, package: str) -> bytes:
    """:func:`cosim.build.bundle.unstage_file`, once per content in a process (the FMUs of one build share one
    support package: tokenizing it for each took seconds)."""
    key = (package, rel, data)
    if key not in _UNSTAGED:
        _UNSTAGED[key] = unstage_file(rel, data, package)
    return _UNSTAGED[key]


def unit_source(fmu: Path) -> UnitSource | None:
    """The unit source bundled in ``fmu`` if its content shows cosim built it with pythonfmu and its default
    options (state save/restore and serialization, which the native build always has), else None (read
    once per :func:`cosim.build.cache.file_key`). A build without rollback is a different FMU and is never
    replaced."""
    from ..fmi.archive import check_zip, open_zip, parse_xml, read_member
    from ..fmi.unit import ModelInfo
    from .cache import file_key, is_file

    if not is_file(fmu):
        return None
    key = file_key(fmu)
    if key is not None and key in _SOURCES:
        return _SOURCES[key]
    found = None
    try:
        # a hostile or broken FMU is never identified: run as it is, it reports its problem; nor is one whose
        # generationTool is not pythonfmu's (the archive is not opened again)
        if not ModelInfo.read(fmu).pythonfmu:
            raise UserError("not a pythonfmu build")
        with open_zip(fmu, "FMU") as z:
            names = {i.filename for i in check_zip(z, fmu)}
            root = parse_xml(read_member(z, fmu, "modelDescription.xml"), f"{fmu}: modelDescription.xml")
            tool = root.get("generationTool") or ""
            module = (read_member(z, fmu, "resources/slavemodule.txt").decode().strip()
                      if "resources/slavemodule.txt" in names else "")
            package = bundled_package(names) or SUPPORT_PACKAGE
            prefix = f"resources/{package}/"
            script = f"resources/{module}.py"
            cs = root.find("CoSimulation")
            # built with cosim's default options (state save/restore and serialization, as the native build)
            default_build = cs is not None and all(cs.get(a) == "true" for a in ("canGetAndSetFMUstate",
                                                                                 "canSerializeFMUstate"))
            if (tool.startswith("PythonFMU") or tool.endswith("(python runtime)")) and default_build \
                    and module and script in names:
                support = [(n[len(prefix):], _unstaged_file(n[len(prefix):], read_member(z, fmu, n), package))
                           for n in sorted(names) if n.startswith(prefix) and _build_file(n[len(prefix):])]
                if support:  # digest of the source as written in models/ (the bundle's renaming undone)
                    name, text = unstage_script(module, read_member(z, fmu, script).decode("utf-8"), package)
                    found = UnitSource(fmu, root.get("modelName") or "", module,
                                       _source_digest(name, text.encode("utf-8"), support), package)
    except (UserError, UnicodeDecodeError):
        found = None
    if key is not None:
        _SOURCES[key] = found
    return found


def runtime_kind(info) -> str:
    """What a loaded FMU is (:data:`KINDS`): "native" (a cosim native build), "python" (a pythonfmu build of a
    cosim unit, :func:`unit_source`) or "third-party" (anything else), judged by its content."""
    tool = info.generation_tool
    if tool.startswith("cosim ") and tool.endswith("(native runtime)"):
        return "native"
    if info.pythonfmu and (tool.endswith("(python runtime)") or unit_source(Path(info.path)) is not None):
        return "python"
    return "third-party"


def summarize_runtimes(runtimes: dict[str, str], fmi3: set[str] = frozenset()) -> str:
    """``attrs["runtime"]``: the one kind every cosim unit ran ("native", "native3" when those are all FMI 3.0
    builds ``fmi3``, "python"), "mixed" when they differ, "third-party" when no component is a cosim unit."""
    own = {c: k for c, k in runtimes.items() if k != "third-party"}
    kinds = set(own.values())
    if not kinds:
        return "third-party"
    if len(kinds) > 1:
        return "mixed"
    kind = kinds.pop()
    return "native3" if kind == "native" and set(own) <= set(fmi3) else kind


def describe_runtimes(runtimes: dict[str, str], summary: str) -> str:
    """The CLI header's words for what ran: "native runtime", or per kind the components that ran it."""
    groups: dict[str, list[str]] = {}
    for comp, kind in runtimes.items():
        groups.setdefault(kind, []).append(comp)
    if len(groups) == 1:
        return "third-party FMUs" if summary == "third-party" else f"{summary} runtime"
    label = {"native": "native runtime", "python": "python runtime", "third-party": "third-party FMUs"}
    return "; ".join(f"{label[k]}: {', '.join(groups[k])}" for k in KINDS if k in groups)


def native_note(info) -> str | None:
    """Why the pythonfmu build of a cosim unit ran under a native runtime (skipped or, under auto, not
    translatable), if this process tried its native build."""
    source = unit_source(Path(info.path))
    script = _unit_script(info.model_name)
    keys = [k for k in (source.digest if source else None, str(script) if script else None) if k]
    return next((NATIVE_NOTES[k] for k in keys if k in NATIVE_NOTES), None)


NATIVE_NOTES: dict[str, str] = {}  # unit source digest or script -> why no native build is used (runtime auto)
_NATIVE: dict[tuple, Path | None] = {}


def _native_of_script(script: Path, fmi: int, strict: bool, out: Path | None = None) -> Path | None:
    """The native build (into ``out``, default ``fmus/native``; incremental) of a unit script; None when the
    build skips it (a Python-only unit) or, unless ``strict``, cannot translate it (the reason in
    NATIVE_NOTES)."""
    from .cache import exists, file_key, tree_key
    from .native import build_native, native_dir

    out = out or native_dir(fmi)
    script_key, support_key = file_key(script), tree_key(support_package(script))
    key = None if script_key is None or support_key is None else (script_key, support_key, fmi, str(out))
    hit = _NATIVE.get(key, False)
    if hit is not False and (hit is None or exists(hit)):
        return hit
    try:
        built, notes = build_native([script], out, fmi=fmi)
    except UserError as exc:
        if strict:
            raise
        NATIVE_NOTES[str(script)] = str(exc).splitlines()[1].strip() if "\n" in str(exc) else str(exc)
        built, notes = [], []
    if notes:
        NATIVE_NOTES[str(script)] = notes[0]
    found = built[0] if built else None
    if key is not None:
        _NATIVE[key] = found
    return found


def _unstage_folder(resources: Path, source: UnitSource) -> Path:
    """Turn an extracted bundle back into the source as written in ``models/`` (script ``<stem>.py``, support
    package ``cosim_units``); returns the script."""
    bundled = resources / f"{source.module}.py"
    name, text = unstage_script(source.module, bundled.read_text(encoding="utf-8"), source.package)
    bundled.unlink()
    (resources / name).write_text(text, encoding="utf-8")
    if source.package != SUPPORT_PACKAGE:
        package = resources / source.package
        for f in package.rglob("*"):
            if f.is_file():
                f.write_bytes(unstage_file(f.relative_to(package).as_posix(), f.read_bytes(), source.package))
        package.rename(resources / SUPPORT_PACKAGE)
    return resources / name


def _native_of_source(source: UnitSource, fmi: int, strict: bool) -> Path | None:
    """The native build of the unit source bundled in a pythonfmu FMU: the ``models/`` script when its content
    is that source, else a build of the bundled source itself into ``fmus/native/sources/<digest>/``."""
    import tempfile

    from ..fmi.archive import extract_to, open_zip
    from .cache import exists, is_file
    from .native import native_dir

    for guess in (True, False):  # the script found last time, else models/ listed anew (its ~60 stats)
        script = _unit_script(source.model_name, guess)
        if script is not None and is_file(script) and script_digest(script) == source.digest:
            return _native_of_script(script, fmi, strict)  # the very source: a stale guess never passes
    folder = native_dir(fmi) / "sources" / source.digest[:24]
    target = folder / f"{source.model_name}.fmu"
    if exists(target):
        return target
    if source.digest in NATIVE_NOTES and not strict:
        return None
    def keep(n: str) -> bool:
        return n == f"resources/{source.module}.py" or (n.startswith(f"resources/{source.package}/")
                                                        and _build_file(n[len("resources/"):]))

    with tempfile.TemporaryDirectory(prefix="cosim-unit-source-") as tmp:
        with open_zip(source.fmu, "FMU") as z:
            extract_to(z, source.fmu, Path(tmp), keep)
        script = _unstage_folder(Path(tmp) / "resources", source)
        built = _native_of_script(script, fmi, strict, out=folder)
        if built is None:
            NATIVE_NOTES[source.digest] = NATIVE_NOTES.get(str(script), "no native build")
            return None
    return built


def _unit_script(model_name: str, guess: bool = False) -> Path | None:
    """The unit script of ``models/`` defining model class ``model_name``, if any; ``guess``: the one found by
    the last listing of ``models/`` in this process, unchecked (for a caller that checks the script's content)."""
    last = _LAST_SCRIPTS.get(str(models_dir())) if guess else None
    if last is not None:
        return last.get(model_name)
    try:
        return _unit_scripts().get(model_name)
    except UserError:
        return None


_SCRIPTS: dict[tuple, dict[str, Path]] = {}
_LAST_SCRIPTS: dict[str, dict[str, Path]] = {}  # models/ -> what _unit_scripts found there last


def _unit_scripts() -> dict[str, Path]:
    """Model class name -> the first unit script of ``models/`` (:func:`unit_sources` order) defining it;
    kept per :func:`cosim.build.cache.file_key` of ``models/``, its folders and their scripts (finding the 12
    FMUs of the tractor listed and parsed models/ for each: now a stat per script)."""
    from .cache import _LOOK

    src = models_dir()
    memo = _LOOK[-1] if _LOOK else {}
    if ("unit scripts", str(src)) in memo:  # within one look: not the key of ~100 file stats hashed per FMU
        return memo[("unit scripts", str(src))]
    key = _scripts_key(src)
    if key is not None and key in _SCRIPTS:
        found = _SCRIPTS[key]
    else:
        found = {}
        for script in unit_sources(src):
            name = _class_name(script)
            if name is not None:
                found.setdefault(name, script)
        if key is not None:
            _SCRIPTS[key] = found
    memo[("unit scripts", str(src))] = _LAST_SCRIPTS[str(src)] = found
    return found


def _scripts_key(src: Path) -> tuple | None:
    """File keys of ``src``, its folders (but the support package) and the ``.py`` files of both."""
    from .cache import _LOOK, file_key

    memo = _LOOK[-1] if _LOOK else None
    if memo is not None and ("scripts", str(src)) in memo:
        return memo[("scripts", str(src))]
    keys = [file_key(src)]
    try:
        for e in sorted(os.scandir(src), key=lambda e: e.name):
            if e.is_dir() and e.name != SUPPORT_PACKAGE:
                keys.append(file_key(e.path))
                keys += [file_key(f.path) for f in sorted(os.scandir(e.path), key=lambda f: f.name)
                         if f.name.endswith(".py")]
            elif e.name.endswith(".py"):
                keys.append(file_key(e.path))
    except OSError:
        keys = [None]
    found = None if None in keys else tuple(keys)
    if memo is not None:
        memo[("scripts", str(src))] = found
    return found


_CLASS_NAMES: dict[tuple, str | None] = {}


def _class_name(script: Path) -> str | None:
    """The last class a unit script defines; parsed once per :func:`cosim.build.cache.file_key`."""
    import ast

    from .cache import file_key

    key = file_key(script)
    if key is not None and key in _CLASS_NAMES:
        return _CLASS_NAMES[key]
    tree = ast.parse(script.read_text())
    classes = [n.name for n in tree.body if isinstance(n, ast.ClassDef)]
    found = classes[-1] if classes else None
    if key is not None:
        _CLASS_NAMES[key] = found
    return found
