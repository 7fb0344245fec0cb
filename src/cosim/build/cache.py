"""Incremental builds: a unit is rebuilt only when something that goes into its FMU changed.

The key of a unit is a SHA-256 over the unit script, every file of the support package ``cosim_units``
(names and bytes), and the build tool: for pythonfmu builds the pythonfmu version, the Python version, the
build options and ``cosim/build/__init__.py`` itself; for native builds the C compiler's ``--version`` line, its flags,
the FMI version, fmpy's version (FMI headers) and every file of the generator ``cosim/build/native/``. The key and
the SHA-256 of the FMU written are kept in ``OUT/.cosim-build/<kind>/<system>--<script>.json``; a unit whose
key matches and whose FMU is still the one written is "up to date" and not rebuilt (``cosim build --force``
rebuilds everything). Modification times play no part in that decision.

Within one process, what is derived from a file's content (a digest, a parsed model description) may be
kept under the file's :func:`file_key` (device, inode, size, modification and status-change times in ns):
rewriting, replacing or touching the file changes the key. A file changed less than :data:`RACY_S` ago has
no key (it could change again within one tick of the file system's clock and keep its stat, git's "racy"
case): what is derived from it is computed anew on every use until it has settled.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
import time
from pathlib import Path
from stat import S_ISDIR, S_ISREG

STAMPS = ".cosim-build"
RACY_S = 2.0  # s: a file changed more recently has no file_key (timestamp ticks are coarse, ~4 ms on Linux)


_LOOK: list[dict] = []  # the stats of the current one_look(), innermost last
_SEEN: list[set[str]] = []  # the paths stat'ed or listed within the current recorded(), innermost last


@contextlib.contextmanager
def one_look():
    """Within it, every file and folder is looked at (stat) once: one pre-run check of 12 components asked
    for the same ~70 source files' stats 12 times. A change made meanwhile is seen by the next look, as if
    made just after this one."""
    _LOOK.append(_LOOK[-1] if _LOOK else {})
    try:
        yield
    finally:
        _LOOK.pop()


@contextlib.contextmanager
def recorded():
    """A fresh :func:`one_look` (nothing taken from an enclosing one) that yields the set of the paths it stats or
    lists, for a result derived from them alone to be kept under their :func:`signatures`."""
    seen: set[str] = set()
    _LOOK.append({})
    _SEEN.append(seen)
    try:
        yield seen
    finally:
        _SEEN.pop()
        _LOOK.pop()


def signatures(paths) -> tuple | None:
    """Per path (in the order given) its stat as :func:`file_key` has it (mode too), or None for a path that does
    not exist; once per path within a :func:`one_look` (a 12-FMU check asks ~460). None when any of them changed
    less than :data:`RACY_S` ago."""
    memo = _LOOK[-1] if _LOOK else {}
    known = memo.get("signatures")
    if known is None:
        known = memo["signatures"] = {}
    seen = _SEEN[-1] if _SEEN else None
    now = time.time_ns()  # taken before the stats: a path is "racy" at least as often as with its own clock
    out = []
    for name in paths:  # one loop, no call per path but the stat (3 against 5 us a path; 108 for the tractor)
        sig = known.get(name)
        if sig is None:
            if seen is not None:
                seen.add(name)
            try:
                st = os.stat(name)
            except OSError:
                sig = (name, None)
            else:
                mtime, ctime = st.st_mtime_ns, st.st_ctime_ns
                sig = (False if now - (mtime if mtime > ctime else ctime) < RACY_S * 1e9 else
                       (name, st.st_mode, st.st_dev, st.st_ino, st.st_size, mtime, ctime))
            known[name] = sig
        if sig is False:
            return None
        out.append(sig)
    return tuple(out)


def looked(key: tuple, compute):
    """``compute()`` once within the current :func:`one_look` (a file changed less than :data:`RACY_S` ago, which has
    no :func:`file_key`, is then still read once per look); anew on every call outside one."""
    if not _LOOK:
        return compute()
    memo = _LOOK[-1]
    if ("looked", key) not in memo:
        memo["looked", key] = compute()
    return memo["looked", key]


def file_key(path: str | os.PathLike) -> tuple | None:
    """The stat of a file that changes whenever its content may have (path, device, inode, size, mtime and
    ctime in ns), or None when it cannot be read or changed less than :data:`RACY_S` ago."""
    if _LOOK:
        memo = _LOOK[-1]
        name = os.fspath(path)
        if name not in memo:
            sig = memo.get("signatures", {}).get(name)  # stat'ed in this look already (find_fmu's answer)
            memo[name] = _file_key(name) if sig is None else _sig_key(sig)
        return memo[name]
    return _file_key(path)


def _sig_key(sig: tuple | bool) -> tuple | None:
    """:func:`file_key` from a path's entry of :func:`signatures` (False: changed less than :data:`RACY_S` ago
    before the look's clock; a path that does not exist: ``(name, None)``)."""
    if sig is False or sig[1] is None:
        return None
    name, _mode, *key = sig
    return (name, *key)


def stat(path: str | os.PathLike) -> os.stat_result | None:
    """``os.stat(path)``, None when it fails; once per path within the current :func:`one_look` (the existence
    checks and the :func:`file_key` of one path share one system call)."""
    return looked(("stat", os.fspath(path)), lambda: _stat(path))


def _stat(path: str | os.PathLike) -> os.stat_result | None:
    if _SEEN:
        _SEEN[-1].add(os.fspath(path))
    try:
        return os.stat(path)
    except OSError:
        return None


def is_dir(path: str | os.PathLike) -> bool:
    """``Path(path).is_dir()`` through :func:`stat`."""
    st = stat(path)
    return st is not None and S_ISDIR(st.st_mode)


def is_file(path: str | os.PathLike) -> bool:
    """``Path(path).is_file()`` through :func:`stat`."""
    st = stat(path)
    return st is not None and S_ISREG(st.st_mode)


def exists(path: str | os.PathLike) -> bool:
    """``Path(path).exists()`` through :func:`stat`."""
    return stat(path) is not None


def listing(folder: str | os.PathLike) -> frozenset[str]:
    """The names in ``folder`` (empty when it cannot be listed); once per folder within the current
    :func:`one_look`, so a name not in it is looked for without a stat of its own."""
    return looked(("listing", os.fspath(folder)), lambda: _listing(folder))


def _listing(folder: str | os.PathLike) -> frozenset[str]:
    if _SEEN:  # an entry added or removed changes the folder's stat
        _SEEN[-1].add(os.fspath(folder))
    try:
        return frozenset(os.listdir(folder))
    except OSError:
        return frozenset()


def _file_key(path: str | os.PathLike) -> tuple | None:
    st = stat(path)
    if st is None:
        return None
    if time.time_ns() - max(st.st_mtime_ns, st.st_ctime_ns) < RACY_S * 1e9:
        return None
    return os.fspath(path), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns


def tree_key(folder: str | os.PathLike | None) -> tuple | None:
    """:func:`file_key` of every build file under ``folder`` (as :func:`tree_files` lists them) and of every
    folder (an entry added or removed changes its folder's times), or None when any of them has none; ``()``
    for no folder."""
    if folder is None:
        return ()
    if _LOOK:
        memo = _LOOK[-1]
        name = ("tree", os.fspath(folder))
        if name not in memo:
            memo[name] = _tree_key(folder)
        return memo[name]
    return _tree_key(folder)


def _tree_key(folder: str | os.PathLike) -> tuple | None:
    keys = []
    todo = [os.fspath(folder)]
    while todo:
        here = todo.pop()
        key = file_key(here)
        if key is None:
            return None
        keys.append(key)
        try:
            entries = sorted(os.scandir(here), key=lambda e: e.name)
        except OSError:
            return None
        for e in entries:
            if e.is_dir():
                if e.name != "__pycache__":
                    todo.append(e.path)
            elif not e.name.endswith(".pyc"):
                key = file_key(e.path)
                if key is None:
                    return None
                keys.append(key)
    return tuple(keys)


def tree_files(folder: Path) -> list[Path]:
    """Every file under ``folder`` that is part of a build (no ``__pycache__``, no ``.pyc``), sorted."""
    return sorted(p for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                  and p.suffix != ".pyc")


def digest(parts: list[str | bytes]) -> str:
    """SHA-256 of a sequence of strings and byte strings, each length-prefixed (no ambiguous joins)."""
    h = hashlib.sha256()
    for part in parts:
        data = part.encode() if isinstance(part, str) else part
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


def folder_parts(folder: Path | None) -> list[str | bytes]:
    """Names (relative) and contents of the build files of ``folder`` (nothing for None)."""
    if folder is None:
        return []
    out: list[str | bytes] = []
    for f in tree_files(folder):
        out += [f.relative_to(folder).as_posix(), f.read_bytes()]
    return out


def _file_sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class BuildCache:
    """The stamps of one output folder and kind of build (``python``, ``native2``, ``native3``)."""

    def __init__(self, out: Path, kind: str, tool: list[str | bytes]) -> None:
        self.out = Path(out)
        self.kind = kind
        self.tool = digest(tool)
        self.folder = self.out / STAMPS / kind

    def key(self, script: Path, support: Path | None) -> str:
        """The content key of ``script`` built with ``support`` by this tool."""
        return digest([self.kind, self.tool, script.name, script.read_bytes(), *folder_parts(support)])

    def _stamp(self, script: Path) -> Path:
        return self.folder / f"{script.parent.name}--{script.stem}.json"

    def lookup(self, script: Path, key: str) -> dict | None:
        """The stamp of ``script`` if it is up to date for ``key`` (``{"fmu": name}`` with that FMU unchanged
        in the output folder, or ``{"skip": why}`` for a unit this kind of build does not make), else None."""
        try:
            stamp = json.loads(self._stamp(script).read_text())
        except (OSError, ValueError):
            return None
        if stamp.get("key") != key:
            return None
        if "skip" in stamp:
            return stamp
        fmu = self.out / stamp.get("fmu", "")
        try:
            return stamp if fmu.is_file() and _file_sha(fmu) == stamp.get("fmu_sha256") else None
        except OSError:
            return None

    @contextlib.contextmanager
    def exclusive(self):
        """Hold this folder's build lock (``flock``, released when the process dies): concurrent builds of one
        folder (two test workers, two ``cosim build`` commands) run one after the other, so that the second
        finds the first's units up to date instead of compiling them again."""
        import fcntl

        self.folder.mkdir(parents=True, exist_ok=True)
        with open(self.folder / "lock", "w") as f:
            fcntl.flock(f, fcntl.LOCK_EX)
            yield

    def store(self, script: Path, key: str, fmu: Path | None = None, skip: str | None = None) -> None:
        """Record that ``script`` was built into ``fmu`` (or skipped, saying why) for ``key``; files changed:
        the current :func:`one_look` looks again."""
        if _LOOK:
            _LOOK[-1].clear()
        stamp: dict = {"key": key, "script": str(script)}
        if fmu is not None:
            stamp.update(fmu=fmu.name, fmu_sha256=_file_sha(fmu))
        else:
            stamp["skip"] = skip or ""
        self.folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.folder, suffix=".part")  # concurrent builds never share a file
        with os.fdopen(fd, "w") as f:
            json.dump(stamp, f)
        os.replace(tmp, self._stamp(script))
