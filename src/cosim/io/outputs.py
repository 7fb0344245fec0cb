"""Output files: format from the suffix, folders checked writable before a run, atomic writes.

Every result file is written to a temporary name beside the target (``FILE.part``) and renamed into place
when complete (also after a failed or interrupted run: then it holds the rows so far), so a reader never sees a
half-written file. A CSV result's units go to a sidecar ``FILE.units.json`` (``r.csv`` -> ``r.units.json``:
``{"time": "s", "sprung.x": "m", ...}``); the CSV itself stays plain (one header line).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from ..errors import UserError

FORMATS = {".csv": "csv", ".parquet": "parquet"}


def result_format(path: str | Path, option: str = "--out") -> str:
    """``"csv"`` or ``"parquet"`` from the suffix of ``path``; UserError for any other suffix."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise UserError(f"{option} {path}: unknown result format {suffix or '(no suffix)'!r}; "
                        "name the file .csv or .parquet")
    return FORMATS[suffix]


def check_writable(path: str | Path, option: str, folder: bool = False) -> Path:
    """Create the folder of ``path`` (``path`` itself with ``folder=True``) and prove a file can be made there;
    one-line UserError naming the option and the folder otherwise. Returns the path."""
    path = Path(path)
    where = path if folder else path.parent
    if not folder and path.is_dir():
        raise UserError(f"{option} {path}: is a folder; give a file name")
    blocker = next((p for p in [where, *where.parents] if p.exists() and not p.is_dir()), None)
    if blocker is not None:
        raise UserError(f"{option} {path}: {blocker} is a file, not a folder; choose a writable folder")
    try:
        where.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=where, prefix=".cosim-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UserError(f"{option} {path}: cannot write into {where} ({exc.strerror or exc}); "
                        "choose a writable folder") from None
    return path


def part_name(path: str | Path) -> Path:
    """The temporary name beside ``path`` that a result is written to until complete: ``FILE.part``."""
    path = Path(path)
    return path.with_name(path.name + ".part")


def units_sidecar(path: str | Path) -> Path:
    """The units file of a CSV result: ``r.csv`` -> ``r.units.json``."""
    path = Path(path)
    return path.with_suffix(".units.json")


def read_units(path: str | Path) -> dict[str, str]:
    """The units of a CSV result (its sidecar), or of a Parquet result (schema metadata ``cosim.units``)."""
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        meta = pq.read_schema(path).metadata or {}
        return json.loads(meta.get(b"cosim.units", b"{}"))
    side = units_sidecar(path)
    return json.loads(side.read_text()) if side.exists() else {}


def dictionary_columns(schema) -> list[str]:
    """The columns of a result schema worth Parquet's dictionary encoding: every column but the float64 ones.
    A float column of a simulation result has almost no repeated values, so trying a dictionary first (pyarrow's
    default) only costs time: about 4x the plain write of a 8192-row block of 26 float columns."""
    import pyarrow as pa

    return [f.name for f in schema if not pa.types.is_floating(f.type)]


def merge_parquet_parts(folder: Path, target: Path, rows_per_group: int = 8192, schema=None) -> int:
    """Merge the row-group files of a Parquet writer's ``FILE.part`` folder (in name order) into ``target``
    (written beside it and renamed; row groups of ``rows_per_group`` rows) and remove the folder; returns the
    rows. An OSError (disk full) leaves the folder as it was."""
    import shutil

    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted(folder.glob("*.parquet"))
    tables = [pq.read_table(f) for f in files]
    if schema is None:
        if not tables:
            raise UserError(f"{folder}: no row groups to recover (no *.parquet files)")
        schema = tables[0].schema
    table = pa.concat_tables(tables) if tables else schema.empty_table()
    tmp = target.with_name(target.name + ".merge")
    try:
        pq.write_table(table, tmp, row_group_size=max(1, rows_per_group),
                       use_dictionary=dictionary_columns(table.schema))
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    shutil.rmtree(folder)
    return table.num_rows


def recover(part: str | Path) -> tuple[Path, int]:
    """``cosim recover FILE.part``: what a killed run left, made into ``FILE``. A Parquet ``FILE.part``
    folder: its complete row groups merged; a CSV ``FILE.part``: cut after its last complete line and renamed.
    Returns the file written and its rows (one-line UserError if ``part`` is not such a file)."""
    part = Path(part)
    if part.suffix != ".part" or not part.exists():
        raise UserError(f"recover {part}: expected the FILE.part a killed run left (not found)")
    target = part.with_suffix("")
    if part.is_dir():
        return target, merge_parquet_parts(part, target)
    data = part.read_bytes()
    end = data.rfind(b"\n") + 1
    if end == 0:
        raise UserError(f"recover {part}: not even a header line was written")
    with open(part, "r+b") as f:
        f.truncate(end)
    os.replace(part, target)
    return target, data[:end].count(b"\n") - 1


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file beside it."""
    tmp = part_name(path)
    tmp.write_text(text)
    os.replace(tmp, path)


def write_units(path: str | Path, units: dict[str, str]) -> Path:
    """Write the sidecar units file of CSV result ``path``; returns its path."""
    side = units_sidecar(path)
    write_text_atomic(side, json.dumps(units, indent=1) + "\n")
    return side


def write_frame(df, path: str | Path) -> None:
    """Write a result table (index ``time``) to ``path`` as CSV (+ units sidecar) or Parquet, atomically."""
    path = Path(path)
    fmt = result_format(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = part_name(path)
    units = {str(k): str(v) for k, v in df.attrs.get("units", {}).items()}
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(df, preserve_index=True)
        meta = {**(table.schema.metadata or {}), b"cosim.units": json.dumps(units).encode()}
        pq.write_table(table.replace_schema_metadata(meta), tmp, use_dictionary=dictionary_columns(table.schema))
    else:
        df.to_csv(tmp)
        write_units(path, units)
    os.replace(tmp, path)
