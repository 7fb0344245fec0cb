"""The compiled loop's boundary: the ctypes Structures cosim.run.cabi builds from _fastloop.h have the layout gcc gives
the header (every field's offset and size, every struct's size), and the engine reaches into no other module."""

from __future__ import annotations

import ast
import ctypes
import shutil
import subprocess
from pathlib import Path

import pytest

from cosim.run import cabi, fastloop

SRC = Path(cabi.__file__).parent
ENGINE_MODULES = [SRC / "fastloop.py", SRC / "cabi.py"]


def _c_program(abi: cabi.Abi) -> str:
    lines = ["#include <stdio.h>", "#include <stddef.h>", '#include "_fastloop.h"', "int main(void) {"]
    for name, st in abi.structs.items():
        lines.append(f'    printf("{name} - %zu 0\\n", sizeof({name}));')
        for field, _ in st._fields_:
            lines.append(f'    printf("{name} {field} %zu %zu\\n", offsetof({name}, {field}), '
                         f'sizeof((({name} *)0)->{field}));')
    for key in abi.constants:
        lines.append(f'    printf("enum {key} %d 0\\n", (int){key});')
    return "\n".join(lines + ["    return 0;", "}"])


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_every_offset_size_and_constant_matches_gcc(tmp_path):
    abi = cabi.read()
    assert len(abi.structs) >= 13 and "cosim_ctx" in abi.structs
    prog = tmp_path / "abi.c"
    prog.write_text(_c_program(abi))
    exe = tmp_path / "abi"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-I", str(SRC), "-o", str(exe), str(prog)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split("\n")
    seen, wrong = 0, []
    for line in filter(None, out):
        name, field, a, b = line.split()
        if name == "enum":
            got = (abi.constants[field],)
            want = (int(a),)
        elif field == "-":
            got, want = (ctypes.sizeof(abi.structs[name]),), (int(a),)
        else:
            desc = getattr(abi.structs[name], field)
            got, want = (desc.offset, desc.size), (int(a), int(b))
        seen += 1
        if got != want:
            wrong.append(f"{name}.{field}: Python {got}, gcc {want}")
    assert not wrong, wrong
    n_fields = sum(len(s._fields_) for s in abi.structs.values())
    assert seen == n_fields + len(abi.structs) + len(abi.constants)
    assert n_fields >= 149  # the header today: 14 structs, 149 fields


def test_the_engine_uses_the_header_structs():
    """fastloop's structures are the header's (no hand-written Structure subclass left) and each entry point
    takes the context and a handful of arguments."""
    abi = cabi.read()
    assert fastloop._CCtx.__name__ == "cosim_ctx"
    assert [f for f, _ in fastloop._CHinge._fields_] == [f for f, _ in abi.structs["cosim_hinge"]._fields_]
    tree = ast.parse((SRC / "fastloop.py").read_text())
    subclasses = [n.name for n in ast.walk(tree) if isinstance(n, ast.ClassDef)
                  and any(getattr(b, "attr", getattr(b, "id", "")) == "Structure" for b in n.bases)]
    assert subclasses == []
    lib = fastloop.load()
    if lib is not None:
        for entry in (lib.cosim_run, lib.cosim_exchange, lib.cosim_apply):  # the header's three entry points
            assert len(entry.argtypes) <= 4 and entry.argtypes[0] is ctypes.POINTER(fastloop._CCtx)


@pytest.mark.parametrize("body, word", [("float x;", "float"), ("int64_t a b;", "odd.b"),
                                        ("struct other inner;", "struct other")])
def test_a_field_the_parser_cannot_read_is_an_error(body, word):
    with pytest.raises(ValueError, match=word):
        cabi.parse(f"typedef struct {{ double ok; {body} }} odd;")


def test_parser_reads_several_declarators_and_pointers():
    abi = cabi.parse("/* c */ typedef struct { const double *a, *b; int64_t n; void *const *f; double x, y; } s;"
                     " enum { A = 0, B = 0x2 };")
    fields = [(n, t) for n, t in abi.structs["s"]._fields_]
    assert fields == [("a", ctypes.c_void_p), ("b", ctypes.c_void_p), ("n", ctypes.c_int64),
                      ("f", ctypes.c_void_p), ("x", ctypes.c_double), ("y", ctypes.c_double)]
    assert abi.constants == {"A": 0, "B": 2}


def _private_uses(path: Path) -> list[str]:
    """``x._name`` on anything but ``self`` (and private names imported from other modules) in ``path``."""
    tree = ast.parse(path.read_text())
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            if not (isinstance(node.value, ast.Name) and node.value.id == "self"):
                found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
        if isinstance(node, ast.ImportFrom):
            found += [f"{path.name}:{node.lineno}: import {a.name}" for a in node.names if a.name.startswith("_")]
    return found


def test_the_engine_reads_no_private_attribute_of_another_module():
    found = [use for p in ENGINE_MODULES for use in _private_uses(p)]
    assert found == [], "\n".join(found)


def test_the_engine_imports_no_algorithm_class():
    for p in ENGINE_MODULES:
        tree = ast.parse(p.read_text())
        imports = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module]
        assert not [m for m in imports if "algorithms" in m], (p.name, imports)


def test_the_private_use_check_can_fail(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from .x import _y\n\ndef f(u):\n    return u._lib, self_like._c\n")
    assert len(_private_uses(bad)) == 3
