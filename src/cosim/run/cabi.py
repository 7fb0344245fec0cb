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
import re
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
