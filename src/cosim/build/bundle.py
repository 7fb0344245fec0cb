"""The support package as a pythonfmu FMU carries it: under a name derived from its content.

A Python host process caches modules by name. Were every FMU to bundle its support package as
``cosim_units``, the first FMU's copy would serve all later FMUs of the process: with its unpack folder
removed by the host they fail (``No module named 'cosim_units.mechanics'``), and with the folder still
there an FMU built from other support code silently runs the first one's. So a build stages, for each
unit script:

* the package as ``cosim_units_<hash>``, ``<hash>`` = 12 hex digits of SHA-256 over its files (relative
  paths and bytes). FMUs with identical support code share one copy in a process, which is sound because
  the name fixes the content; FMUs with different code each import their own;
* the script as ``<stem>_<hash>.py`` (hash of its rewritten text), so that two builds of one unit from
  different support code are two modules;
* in both, every name token ``cosim_units`` rewritten to the hashed name (imports and their uses; strings
  and comments untouched; line and column positions of everything else unchanged);
* in the script, after its docstring and ``from __future__`` imports and on the same line (line numbers of
  tracebacks unchanged), a call that tells :mod:`cosim_units.wrapper_lifetime` where the script was first
  imported from (it identifies the wrapper library that started Python in a non-Python host).

The master and the native build import the package as ``cosim_units`` from ``models/``, never a staged copy.
"""

from __future__ import annotations

import ast
import hashlib
import io
import re
import shutil
import tokenize
from pathlib import Path

from ..errors import UserError

PACKAGE = "cosim_units"
BUNDLE_FORMAT = "hashed-name-1"  # part of the build cache key: FMUs bundled otherwise are rebuilt
_MODULE_STRING = re.compile(r"""^[rRuU]?(['"])cosim_units(\.[\w.]+)?\1$""")
_HASHED = re.compile(r"^cosim_units_[0-9a-f]{12}$")
_PRELUDE = "import {name}.wrapper_lifetime as _cosim_lifetime; _cosim_lifetime.note_script(__file__)"


def package_files(support: Path) -> list[Path]:
    """The files of the support package that a build bundles (no byte-code caches), sorted."""
    return sorted(p for p in support.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                  and p.suffix != ".pyc")


def package_name(support: Path) -> str:
    """``cosim_units_<12 hex digits of SHA-256 over the package's relative paths and bytes>``."""
    digest = hashlib.sha256(BUNDLE_FORMAT.encode())
    for f in package_files(support):
        digest.update(f.relative_to(support).as_posix().encode() + b"\0")
        digest.update(f.read_bytes() + b"\0")
    return f"{PACKAGE}_{digest.hexdigest()[:12]}"


def rename_imports(source: str, name: str, where: str, old: str = PACKAGE) -> str:
    """``source`` with every NAME token ``old`` (``cosim_units``) replaced by ``name``. A string literal that is
    a module path of the package (``"cosim_units.x"``, a dynamic import) raises :class:`UserError` naming
    ``where``."""
    lines = source.splitlines(keepends=True)
    hits: list[tuple[int, int]] = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.NAME and tok.string == old:
            hits.append(tok.start)
        elif tok.type == tokenize.STRING and old == PACKAGE and _MODULE_STRING.match(tok.string):
            raise UserError(f"{where}:{tok.start[0]}: the module path {tok.string} cannot be renamed for the FMU "
                            f"bundle; import it with an import statement (`from {PACKAGE}... import ...`)")
    for row, col in reversed(hits):
        line = lines[row - 1]
        lines[row - 1] = line[:col] + name + line[col + len(old):]
    return "".join(lines)


def add_prelude(source: str, statement: str) -> str:
    """``source`` with ``statement`` after the docstring and ``from __future__`` imports, on their last line
    (or before the first statement, on its line): no line number of the script changes."""
    body = ast.parse(source).body
    anchor = None
    for i, node in enumerate(body):
        docstring = i == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) \
            and isinstance(node.value.value, str)
        future = isinstance(node, ast.ImportFrom) and node.module == "__future__"
        if not (docstring or future):
            break
        anchor = node
    lines = source.splitlines(keepends=True)
    if anchor is not None:
        row, col = anchor.end_lineno - 1, anchor.end_col_offset
        lines[row] = lines[row][:col] + "; " + statement + lines[row][col:]
    elif body:
        row = body[0].lineno - 1
        lines[row] = statement + "; " + lines[row]
    else:
        lines.append(statement + "\n")
    return "".join(lines)


def check(script: Path, support: Path | None) -> None:
    """Raise :class:`UserError` (one line: file, line, what to do) for what :func:`stage` cannot rewrite, before
    a build starts."""
    for f in [script, *(p for p in package_files(support) if p.suffix == ".py")] if support else [script]:
        rename_imports(f.read_text(encoding="utf-8"), PACKAGE, str(f))


def stage(script: Path, support: Path | None, into: Path) -> tuple[Path, Path | None]:
    """Write the bundle of ``script`` into folder ``into``: the renamed package (once per content) and the
    rewritten script. Returns (staged script, staged package folder or None without a support package)."""
    text = script.read_text(encoding="utf-8")
    if support is None:
        return _write_script(script, text, into), None
    name = package_name(support)
    target = into / name
    if not target.is_dir():
        partial = into / f".{name}.partial"
        shutil.rmtree(partial, ignore_errors=True)
        for f in package_files(support):
            dest = partial / f.relative_to(support)
            dest.parent.mkdir(parents=True, exist_ok=True)
            if f.suffix == ".py":
                dest.write_text(rename_imports(f.read_text(encoding="utf-8"), name, str(f)), encoding="utf-8")
            else:
                shutil.copyfile(f, dest)
        partial.rename(target)
    text = rename_imports(text, name, str(script))
    text = add_prelude(text, _PRELUDE.format(name=name))
    return _write_script(script, text, into), target


def _write_script(script: Path, text: str, into: Path) -> Path:
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]
    staged = into / f"{script.stem}_{digest}.py"
    staged.write_text(text, encoding="utf-8")
    return staged


def bundled_package(names: set[str] | list[str]) -> str | None:
    """The support package folder name in an FMU's member ``names``: ``cosim_units_<hash>``, or ``cosim_units``
    for FMUs bundled before the hashed names; None without one."""
    for n in sorted(names):
        parts = n.split("/")
        if len(parts) == 3 and parts[0] == "resources" and parts[2] == "__init__.py" \
                and (parts[1] == PACKAGE or _HASHED.match(parts[1])):
            return parts[1]
    return None


def unstage_script(module: str, text: str, package: str) -> tuple[str, str]:
    """(file name, text) of the unit script as written in ``models/``, from the bundled ``module`` (its
    ``_<hash>`` suffix dropped) and ``text`` (prelude removed, ``package`` renamed back to cosim_units)."""
    if package == PACKAGE:
        return f"{module}.py", text
    stem = re.sub(r"_[0-9a-f]{12}$", "", module)
    prelude = _PRELUDE.format(name=package)
    text = text.replace("; " + prelude, "", 1) if "; " + prelude in text else text.replace(prelude + "; ", "", 1)
    return f"{stem}.py", rename_imports(text, PACKAGE, module, old=package)


def unstage_file(rel: str, data: bytes, package: str) -> bytes:
    """A bundled support file as in ``models/cosim_units`` (Python files renamed back)."""
    if package == PACKAGE or not rel.endswith(".py"):
        return data
    return rename_imports(data.decode("utf-8"), PACKAGE, rel, old=package).encode("utf-8")
