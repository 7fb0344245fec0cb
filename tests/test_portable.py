"""Tests that run anywhere: no test module names an absolute path of a machine (shared data is found relative
to the checkout, tests/shared.py), and the vendored Reference FMUs carry their license."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from shared import REFERENCE_FMUS

TESTS = Path(__file__).resolve().parent
# absolute paths a test may name: the operating system's own (not a machine's layout), and names meant not
# to exist or to be refused (/nonexistent/..., hostile archive entries under /tmp)
SYSTEM = ("/proc/", "/dev/", "/sys/", "/bin/", "/usr/bin/", "/etc/", "/tmp/", "/nonexistent/")
PATH = re.compile(r"^/[A-Za-z0-9_.-]+(/[A-Za-z0-9_.@*{}-]*)*$")


def absolute_paths(source: str) -> list[str]:
    """String constants of a module that are whole absolute paths (not the operating system's)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            text = node.value.strip()
            if PATH.match(text) and text.count("/") >= 2 and not text.startswith(SYSTEM):
                found.append(text)
    return found


def test_no_test_module_names_an_absolute_path_outside_the_checkout():
    offenders = {}
    for module in sorted(TESTS.rglob("*.py")):
        source = module.read_text()
        named = absolute_paths(source) + re.findall(r"/work/[A-Za-z]\w*", source)  # the workplace, even in prose
        if named and module.name != "test_portable.py":  # this module's strings are the check's own examples
            offenders[module.name] = sorted(set(named))
    assert offenders == {}


def test_the_check_finds_an_absolute_path():
    """The test above can fail: a module naming /work/shared/fmus or another machine's folder is found."""
    assert absolute_paths('FMU = "/work/shared/fmus"\nx = "/home/me/data/a.csv"\n') == ["/work/shared/fmus",
                                                                                    "/home/me/data/a.csv"]
    assert absolute_paths('p = "/proc/self/fd"\nq = "a/b"\n') == []
    assert re.findall(r"/work/[A-Za-z]\w*", "else /work/other") == ["/work/other"]


def test_vendored_reference_fmus_carry_their_bsd_license():
    license_text = (REFERENCE_FMUS / "LICENSE.txt").read_text()
    assert "BSD" in license_text or "Redistribution and use in source and binary forms" in license_text
    assert (REFERENCE_FMUS / "fmi2" / "Feedthrough.fmu").is_file() and (REFERENCE_FMUS / "fmi3").is_dir()
    assert REFERENCE_FMUS.is_relative_to(TESTS)  # a clean clone has them


def test_every_tomllib_import_has_the_python_3_10_fallback():
    """pyproject says Python >= 3.10; tomllib is 3.11+: each import falls back to tomli (a dependency on 3.10)."""
    root = TESTS.parent
    missing = []
    for module in sorted([*root.joinpath("src").rglob("*.py"), *TESTS.rglob("*.py")]):
        lines = module.read_text().splitlines()
        for i, line in enumerate(lines):
            if line.strip() == "import tomllib" and not any("import tomli as tomllib" in x for x in lines[i:i + 4]):
                missing.append(f"{module.relative_to(root)}:{i + 1}")
    assert missing == []
    assert "tomli>=2.0; python_version < '3.11'" in (root / "pyproject.toml").read_text()


def test_every_test_in_the_claims_table_exists():
    """docs/claims.md names, for every README claim, the tests asserting it: each ``tests/F.py::NAME`` exists."""
    table = (TESTS.parent / "docs" / "claims.md").read_text()
    ids = re.findall(r"`(tests/[\w/]+\.py)::(\w+)`", table)
    assert len(ids) >= 30
    missing = [f"{f}::{name}" for f, name in ids
               if not (TESTS.parent / f).is_file()
               or not re.search(rf"^\s*def {name}\(", (TESTS.parent / f).read_text(), re.M)]
    assert missing == []
