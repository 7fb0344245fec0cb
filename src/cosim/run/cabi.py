"""The compiled loop's boundary read from its C header (``_fastloop.h``), the single definition of it.

:func:`read` parses the header's ``typedef struct { ... } name;`` declarations and ``enum { ... };`` constants
into ctypes Structures and a dict of ints, so no structure is mirrored by hand. The subset understood is
the one the header states: fields ``[const] type [*...]name`` (several per declaration, comma-separated),
``type`` one of ``int64_t`` or ``double``, or any pointer (a ``c_void_p``). Anything else is an error naming
the declaration, so a header change the parser does not understand cannot pass silently.
``tests/test_fastloop_abi.py`` compiles a C program against the header and checks every size and offset.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

HEADER = Path(__file__).with_name("_fastloop.h")

_SCALARS = {"int64_t": ctypes.c_int64, "double": ctypes.c_double}
_STRUCT = re.compile(r"typedef\s+struct\s*\{(?P<body>[^{}]*)\}\s*(?P<name>\w+)\s*;")
_ENUM = re.compile(r"\benum\s*\{(?P<body>[^{}]*)\}\s*;")


@dataclass(frozen=True)
class Abi:
    """The structures (in header order) and the enum constants of a header."""

    structs: dict[str, type[ctypes.Structure]]
    constants: dict[str, int]


def _strip_comments(text: str) -> str:
    return re.sub(r"/\*.*?\*/", " ", text, flags=re.S)


def _fields(name: str, body: str) -> list[tuple[str, type]]:
    """The ctypes fields of one struct body."""
    out: list[tuple[str, type]] = []
    for decl in (d.strip() for d in body.split(";")):
        if not decl:
            continue
        items = [re.sub(r"\bconst\b", " ", i).replace("*", " * ").split() for i in decl.split(",")]
        first = items[0]
        split = next((i for i, tok in enumerate(first) if tok == "*"), len(first) - 1)
        base, items[0] = " ".join(first[:split]), first[split:]
        for tokens in items:
            ident = [t for t in tokens if t != "*"]
            if not base or len(ident) != 1 or not ident[0].isidentifier():
                raise ValueError(f"{HEADER.name}: {name}: cannot read the field declaration '{decl}'")
            if "*" in tokens:
                out.append((ident[0], ctypes.c_void_p))
            elif base in _SCALARS:
                out.append((ident[0], _SCALARS[base]))
            else:
                raise ValueError(f"{HEADER.name}: {name}.{ident[0]}: type '{base}' is not int64_t, double or a "
                                 "pointer (extend cosim.run.cabi to read it)")
    return out


def parse(text: str) -> Abi:
    """The :class:`Abi` of header source ``text``."""
    text = _strip_comments(text)
    structs: dict[str, type[ctypes.Structure]] = {}
    for m in _STRUCT.finditer(text):
        structs[m["name"]] = type(m["name"], (ctypes.Structure,), {"_fields_": _fields(m["name"], m["body"])})
    constants: dict[str, int] = {}
    for m in _ENUM.finditer(text):
        for item in (i.strip() for i in m["body"].split(",")):
            if item:
                key, _, value = item.partition("=")
                constants[key.strip()] = int(value.strip(), 0)
    return Abi(structs, constants)


def read(header: Path = HEADER) -> Abi:
    """The :class:`Abi` of ``header`` (default: the compiled loop's)."""
    return parse(header.read_text())


def compile_library(source: Path, target: Path, flags: list[str], libs: tuple[str, ...] = ()) -> None:
    """Compile the C file ``source`` into the shared library ``target`` with ``$CC`` (else gcc, cc) and ``flags``,
    linking ``libs``; written atomically (concurrent processes never load a half-written file). RuntimeError with
    the command and the compiler's message when there is no compiler or the compile fails."""
    cc = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise RuntimeError("no C compiler (gcc) on PATH")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=target.parent)
    os.close(fd)
    cmd = [cc, *flags, "-o", tmp, str(source), *libs]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {proc.stderr.strip()[:500]}")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
