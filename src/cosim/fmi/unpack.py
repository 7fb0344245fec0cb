"""FMUs unpacked into temporary folders that live exactly as long as a unit uses them.

:func:`acquire` unpacks an FMU (after the checks of :mod:`cosim.fmi.archive`) into a new folder
``$TMPDIR/cosim_<Name>.<owner>.XXXX`` and counts its users; :func:`release` removes the folder when the last user
is gone. A :class:`~cosim.fmi.unit.Unit` acquires in its constructor and releases in ``free``, so an execution
leaves no folder behind when it ends normally, on failure or on KeyboardInterrupt (``Execution.close``
frees every unit); a :class:`~cosim.fmi.unit.UnitPool` keeps its idle units and with them their folders until
``close``. Whatever is still unpacked when the process exits (units never freed) is removed at exit.

Units of the same FMU file (same content) share one folder while it lives. The FMU's shared library stays
loaded for the life of the process (FMI libraries are never unloaded: pythonfmu's cannot be), so a later
unpacking of the same FMU skips ``binaries/`` (and ``sources/``, ``documentation/``) and the unit reuses the
loaded library: the folder then holds the model description and the resources the FMU reads at
instantiation.

A forked child (a sweep worker) shares the folders its parent holds (:func:`acquire` before the fork keeps
them alive); a process removes only the folders it created. A process killed with SIGKILL cannot clean up:
its folders (named ``cosim_<Name>.<pid namespace>-<pid>.XXXX``) are removed by the next cosim process of
the same PID namespace that unpacks an FMU (:func:`remove_orphans`).
"""

from __future__ import annotations

import atexit
import hashlib
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import ModelError
from .archive import extract_to, open_zip


@dataclass
class _Folder:
    path: Path
    users: int
    pid: int
    python: bool  # a pythonfmu FMU: its folder holds Python modules the process imports


_FOLDERS: dict[str, _Folder] = {}  # content key -> live folder
_LOADED: set[str] = set()  # content keys whose shared library this process has loaded
_CLEANUP_PID: list[int] = [0]
_NOT_READ = ("binaries/", "sources/", "documentation/")  # an instance of a loaded library reads none of them


_CONTENT_KEYS: dict[tuple, str] = {}  # cosim.build.cache.file_key -> content_key


def content_key(path: Path) -> str:
    """The key of an FMU file by content (SHA-1 of its bytes; computed once per
    :func:`cosim.build.cache.file_key`)."""
    from ..build.cache import file_key

    stat = file_key(path)
    if stat is not None and stat in _CONTENT_KEYS:
        return _CONTENT_KEYS[stat]
    h = hashlib.sha1()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as exc:
        raise ModelError(f"{path}: cannot read the FMU ({exc.strerror or exc})") from None
    if stat is not None:
        _CONTENT_KEYS[stat] = h.hexdigest()
    return h.hexdigest()


def acquire(path: str | Path) -> tuple[str, Path]:
    """Unpack ``path`` (or share its live folder); returns (content key, folder). Pair with :func:`release`.

    A cosim native unit (template.c reads nothing beside its resources) whose archive has no resource file
    and whose library is loaded gets no folder at all: its "unpacked FMU" is the archive's own path, whose
    ``resources`` (a path below a file, which can never exist) holds nothing, as the archive has nothing
    there. Creating and removing a folder costs ``mkdir`` and ``rmdir`` (1-6 ms each on an ext4 disk
    mounted with ``discard``): 12 folders were a third of the tractor's fixed cost, and even one shared
    empty folder (made and removed per call) 7.5 ms of its 45 ms."""
    path = path if isinstance(path, Path) else Path(path)  # Path(a Path) took 10 us (once a component)
    key = content_key(path)
    entry = _FOLDERS.get(key)
    if entry is not None and entry.path.is_dir():
        entry.users += 1
        return key, entry.path
    _FOLDERS.pop(key, None)  # its folder is gone: a new one
    _register_cleanup()
    if key in _LOADED and key in _BARE:
        return key, path.absolute()  # no folder (docstring): release() finds no entry and does nothing
    folder = Path(tempfile.mkdtemp(prefix=f"cosim_{path.stem}.{_owner()}."))
    loaded = key in _LOADED  # only what an instance may read is unpacked again: no binaries, sources, docs
    try:
        with open_zip(path, "FMU") as z:
            names = [i.filename for i in z.infolist()]
            extract_to(z, path, folder, keep=lambda n: not (loaded and n.startswith(_NOT_READ)))
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    python = (folder / "resources" / "slavemodule.txt").is_file()
    if not any(n.startswith("resources/") and not n.endswith("/") for n in names) and _native_unit(folder):
        _BARE.add(key)
    _FOLDERS[key] = _Folder(folder, 1, os.getpid(), python)
    return key, folder


_BARE: set[str] = set()  # content keys of cosim native units without resource files


def _native_unit(folder: Path) -> bool:
    """True when the unpacked model description names cosim's native build as its generation tool."""
    from .archive import parse_xml

    md = folder / "modelDescription.xml"
    try:
        tool = parse_xml(md.read_bytes(), str(md)).get("generationTool") or ""
    except (OSError, ModelError):
        return False
    return tool.startswith("cosim ") and tool.endswith("(native runtime)")


def release(key: str) -> None:
    """One user fewer of the folder of ``key``; the last one removes it (if this process created it).

    Folders of pythonfmu FMUs go together, when the last unit of any of them is freed: their Python modules
    (the unit scripts, the bundled ``cosim_units``) are shared by every pythonfmu unit of the process and
    may import or read files lazily, so none is removed while a pythonfmu unit lives. Their modules are
    then dropped from ``sys.modules`` so that the next unit imports them again from its own folder."""
    entry = _FOLDERS.get(key)
    if entry is None:  # a bare native unit (no folder, :func:`acquire`)
        return
    entry.users = max(entry.users - 1, 0)
    if entry.users:
        return
    if not entry.python:  # no unit imported from it or put it on sys.path: no module scan (1-2 ms)
        del _FOLDERS[key]
        if entry.pid == os.getpid():
            shutil.rmtree(entry.path, ignore_errors=True)
    elif not any(e.users for e in _FOLDERS.values() if e.python):
        idle = [k for k, e in _FOLDERS.items() if e.python]
        _remove([_FOLDERS[k].path for k in idle if _FOLDERS[k].pid == os.getpid()])
        for k in idle:
            del _FOLDERS[k]


def _remove(folders: list[Path]) -> None:
    """Delete unpacked folders; forget their resources on ``sys.path`` (pythonfmu puts them there) and the
    modules imported from them."""
    import sys

    if not folders:
        return
    roots = [str(f) + os.sep for f in folders]
    resources = {str(f / "resources") for f in folders}
    sys.path[:] = [p for p in sys.path if p not in resources]
    for r in resources:
        sys.path_importer_cache.pop(r, None)
    for name, module in list(sys.modules.items()):
        where = getattr(module, "__file__", None) or ""
        if where.startswith(tuple(roots)):
            del sys.modules[name]
    for f in folders:
        shutil.rmtree(f, ignore_errors=True)


def mark_loaded(key: str) -> None:
    """Remember that the FMU's library is loaded (later unpackings skip ``binaries/``)."""
    _LOADED.add(key)


def _cleanup() -> None:
    for key, entry in list(_FOLDERS.items()):
        if entry.pid == os.getpid():
            shutil.rmtree(entry.path, ignore_errors=True)
            del _FOLDERS[key]


_OWNER = re.compile(r"^cosim_.*\.(\d+)-(\d+)\.[a-z0-9_]+$")


def _owner() -> str:
    """``<pid namespace>-<pid>`` of this process, written into its folders' names (0 for the namespace
    where /proc does not tell it)."""
    try:
        ns = os.stat("/proc/self/ns/pid").st_ino
    except OSError:
        ns = 0
    return f"{ns}-{os.getpid()}"


def remove_orphans(root: Path | None = None) -> list[Path]:
    """Remove the folders left by processes of this PID namespace that no longer run (killed with SIGKILL,
    which no exit hook survives); returns them. Folders of live processes, of other namespaces (containers
    sharing the folder) and of unknown owners are left alone."""
    ns, _ = _owner().split("-")
    removed = []
    if ns == "0":
        return removed
    try:
        entries = list(os.scandir(root or tempfile.gettempdir()))
    except OSError:
        return removed
    for entry in entries:
        m = _OWNER.match(entry.name)
        if m is None or m.group(1) != ns or not entry.is_dir(follow_symlinks=False):
            continue
        try:
            os.kill(int(m.group(2)), 0)
            continue  # alive (or a process reusing the number: left alone)
        except ProcessLookupError:
            pass
        except (PermissionError, OverflowError):
            continue
        shutil.rmtree(entry.path, ignore_errors=True)
        removed.append(Path(entry.path))
    return removed


def _register_cleanup() -> None:
    """Remove this process's folders at exit: atexit, and multiprocessing's exit hook for forked workers
    (which leave through os._exit, skipping atexit); and, once per process, the folders of killed ones."""
    if _CLEANUP_PID[0] == os.getpid():
        return
    _CLEANUP_PID[0] = os.getpid()
    remove_orphans()
    atexit.register(_cleanup)
    try:
        from multiprocessing import util

        util.Finalize(None, _cleanup, exitpriority=0)
    except ImportError:  # pragma: no cover - multiprocessing is part of the standard library
        pass
