"""Safe reading of FMU and SSP archives (zip) and of the XML inside them.

Every archive cosim opens goes through :func:`check_zip` before anything is extracted or parsed, and every
XML document through :func:`parse_xml`. Both raise :class:`~cosim.errors.ModelError` (a user error, exit
code 2) with one line naming the archive, the entry and the limit:

* entries whose names escape the extraction folder (absolute paths, drive letters, ``..``, NUL bytes) or
  that are symbolic links (zip entries with a Unix ``S_IFLNK`` mode) are refused;
* zip bombs: at most :data:`MAX_ENTRIES` entries, :data:`MAX_TOTAL_BYTES` uncompressed in total, and no
  entry larger than 1 MiB expanding more than :data:`MAX_RATIO` times (zipfile never inflates an entry
  beyond the size its header declares, so the declared sizes bound the extracted bytes);
* XML with a document type declaration (``<!DOCTYPE``: entity expansion, external entities) is refused;
  neither modelDescription.xml nor an SSD needs one. Documents larger than :data:`MAX_XML_BYTES` are
  refused before parsing.

The limits are generous for real FMUs (the largest of cosim's own is about 1 MB); change them for one
process with the environment variables ``COSIM_MAX_ARCHIVE_ENTRIES``, ``COSIM_MAX_ARCHIVE_BYTES`` and
``COSIM_MAX_XML_BYTES``.
"""

from __future__ import annotations

import os
import re
import shutil
import stat
import zipfile
from pathlib import Path

from lxml import etree

from ..errors import ModelError

MAX_ENTRIES = 20_000
MAX_TOTAL_BYTES = 2 * 1024 ** 3  # 2 GiB uncompressed
MAX_RATIO = 200  # uncompressed / compressed, for entries above 1 MiB
MAX_XML_BYTES = 256 * 1024 ** 2


def _limit(name: str, default: int) -> int:
    try:
        return int(os.environ.get(name, default))
    except ValueError:
        return default


def unsafe_name(name: str) -> str | None:
    """Why the zip entry name ``name`` must not be extracted, or None when it is safe."""
    if "\x00" in name:
        return "contains a NUL byte"
    posix = name.replace("\\", "/")
    if posix.startswith("/") or re.match(r"^[A-Za-z]:", posix):
        return "is an absolute path"
    if ".." in posix.split("/"):
        return "contains '..'"
    return None


def is_symlink(info: zipfile.ZipInfo) -> bool:
    """True when the entry carries a Unix symbolic-link mode (zip tools store links that way)."""
    return stat.S_ISLNK(info.external_attr >> 16)


def open_zip(path: Path, what: str = "archive") -> zipfile.ZipFile:
    """``path`` opened as a zip file; a :class:`ModelError` naming it when it is not one."""
    try:
        return zipfile.ZipFile(path)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError, NotImplementedError) as exc:
        raise ModelError(f"{path}: not a readable {what} (not a zip file: {exc})") from None


def check_zip(z: zipfile.ZipFile, path: Path) -> list[zipfile.ZipInfo]:
    """The entries of ``z`` after the safety checks of this module (one :class:`ModelError` per problem)."""
    infos = z.infolist()
    max_entries = _limit("COSIM_MAX_ARCHIVE_ENTRIES", MAX_ENTRIES)
    if len(infos) > max_entries:
        raise ModelError(f"{path}: {len(infos)} zip entries, more than the limit of {max_entries}; refused "
                         "(COSIM_MAX_ARCHIVE_ENTRIES raises it)")
    total = 0
    max_total = _limit("COSIM_MAX_ARCHIVE_BYTES", MAX_TOTAL_BYTES)
    for info in infos:
        if not info.filename:  # a damaged central directory (zipfile itself fails on it: is_dir, IndexError)
            raise ModelError(f"{path}: a zip entry has an empty name (a damaged archive?); refused, nothing extracted")
        why = unsafe_name(info.filename)
        if why:
            raise ModelError(f"{path}: zip entry {info.filename!r} {why} and would escape the extraction folder; "
                             "refused, nothing extracted")
        if is_symlink(info):
            raise ModelError(f"{path}: zip entry {info.filename!r} is a symbolic link; refused, nothing extracted")
        if info.flag_bits & 0x1:  # zipfile would ask for a password (RuntimeError) when the entry is read
            raise ModelError(f"{path}: zip entry {info.filename!r} is encrypted; refused, nothing extracted (FMU and "
                             "SSP archives are not encrypted)")
        total += info.file_size
        if total > max_total:
            raise ModelError(f"{path}: more than {max_total} bytes uncompressed (zip bomb?); refused "
                             "(COSIM_MAX_ARCHIVE_BYTES raises the limit)")
        if info.file_size > 1 << 20 and info.file_size > MAX_RATIO * max(info.compress_size, 1):
            raise ModelError(f"{path}: zip entry {info.filename!r} expands {info.file_size} bytes from "
                             f"{info.compress_size} (ratio above {MAX_RATIO}: zip bomb?); refused")
    return infos


def extract_to(z: zipfile.ZipFile, path: Path, target: Path, keep=lambda name: True) -> None:
    """Extract the checked entries of ``z`` (those with ``keep(name)``) into the folder ``target``."""
    root = target.resolve()
    for info in check_zip(z, path):
        if not keep(info.filename):
            continue
        dest = (root / info.filename).resolve()
        if not dest.is_relative_to(root):  # belt and braces after the name check
            raise ModelError(f"{path}: zip entry {info.filename!r} escapes the extraction folder; refused")
        if info.is_dir():
            dest.mkdir(parents=True, exist_ok=True)
            continue
        dest.parent.mkdir(parents=True, exist_ok=True)
        try:
            with z.open(info) as src, open(dest, "wb") as out:
                shutil.copyfileobj(src, out, 1 << 20)
        except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError, RuntimeError) as exc:
            raise ModelError(f"{path}: zip entry {info.filename!r} cannot be extracted ({exc})") from None


def read_member(z: zipfile.ZipFile, path: Path, name: str, limit: int | None = None) -> bytes:
    """The bytes of entry ``name`` (at most ``limit``, default :data:`MAX_XML_BYTES`)."""
    limit = limit if limit is not None else _limit("COSIM_MAX_XML_BYTES", MAX_XML_BYTES)
    try:
        info = z.getinfo(name)
    except KeyError:
        raise ModelError(f"{path}: no {name} in the archive") from None
    if info.file_size > limit:
        raise ModelError(f"{path}: {name} is {info.file_size} bytes, more than the limit of {limit}; refused "
                         "(COSIM_MAX_XML_BYTES raises it)")
    try:
        return z.read(info)
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError, RuntimeError) as exc:
        raise ModelError(f"{path}: {name} cannot be read from the archive ({exc})") from None


_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                          remove_comments=True)


def parse_xml(data: bytes, where: str) -> etree._Element:
    """Parse the XML document ``data`` (named ``where`` in errors) without DTDs or entity expansion."""
    limit = _limit("COSIM_MAX_XML_BYTES", MAX_XML_BYTES)
    if len(data) > limit:
        raise ModelError(f"{where}: {len(data)} bytes, more than the limit of {limit}; refused")
    head = data[:1 << 16].upper()
    if b"<!DOCTYPE" in head or b"<!ENTITY" in head:
        raise ModelError(f"{where}: XML with a document type declaration (<!DOCTYPE>, entities) is refused "
                         "(no FMI or SSP document needs one)")
    try:
        root = etree.fromstring(data, _PARSER)
    except etree.XMLSyntaxError as exc:
        line, col = exc.position
        raise ModelError(f"{where}: malformed XML at line {line}, column {col}: {exc.msg}") from None
    except ValueError as exc:  # e.g. an encoding lxml does not know
        raise ModelError(f"{where}: unreadable XML ({exc})") from None
    if root.getroottree().docinfo.doctype:
        raise ModelError(f"{where}: XML with a document type declaration is refused")
    return root
