"""The CSV result file's numbers are exact: every float written by :class:`~cosim.io.observers.CsvWriter` reads
back (``float()``, ``pandas.read_csv``) to the same double, bit for bit, on each of its writer paths (the first
row as ``repr``, finite blocks through orjson, blocks with NaN or infinities through ``repr``, typed tables
row by row), and a real run's file reads back equal to its in-memory table."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.io.observers import CsvWriter, csv_lines

SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072009e-308, 2.2250738585072014e-308, 1.7976931348623157e308,
           -1.7976931348623157e308, 1.0, -1.0, 2.0 ** 53, 2.0 ** 53 + 2, 9007199254740993.0, 12345.0, 1e15, 1e16,
           1e17, 1e21, 1e22, 1e23, 1e-4, 1e-5, 9.999999999999999e-5, 1e-7, 0.1, 1 / 3, 4.35e-7, 123456789.125,
           1e300, 1e-300, 2.0 ** -1074 * 3, 0.30000000000000004]


def random_doubles(n: int, seed: int) -> np.ndarray:
    """``n`` finite doubles of uniformly random bit patterns (every exponent, subnormals included)."""
    bits = np.random.default_rng(seed).integers(0, 2 ** 64, size=4 * n, dtype=np.uint64)
    values = bits.view(np.float64)
    return values[np.isfinite(values)][:n]


def read_exact(path, **kw) -> pd.DataFrame:
    """``pandas.read_csv`` with its exact parser: the default from pandas 3 (``float_precision`` deprecated),
    ``float_precision="round_trip"`` before (pandas 2's default parser may be 1 ulp off)."""
    if int(pd.__version__.split(".")[0]) < 3:
        kw["float_precision"] = "round_trip"
    return pd.read_csv(path, **kw)


def bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.int64)


def written(tmp_path, rows: np.ndarray, flush_every: int = 64, meta: dict | None = None) -> tuple[list, str]:
    """Write ``rows`` ``[t, values...]`` through a CsvWriter (first row by ``record``, the rest in two
    ``record_block`` calls); the file's lines and its path."""
    out = tmp_path / "r.csv"
    w = CsvWriter(out, flush_every=flush_every)
    w.start([f"c{j}" for j in range(1, rows.shape[1])], {}, meta or {})
    w.record(float(rows[0, 0]), rows[0, 1:])
    half = len(rows) // 2
    w.record_block(rows[1:half])
    w.record_block(rows[half:])
    w.finish()
    return out.read_text().splitlines(), str(out)


def test_random_and_special_doubles_read_back_bit_for_bit(tmp_path):
    values = np.concatenate([SPECIAL, random_doubles(20_000, seed=23)])
    cols = 8
    values = np.resize(values, (len(values) // cols + 1) * cols).reshape(-1, cols)
    lines, out = written(tmp_path, values)
    assert lines[0] == ",".join(["time", *(f"c{j}" for j in range(1, cols))])
    back = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    assert back.shape == values.shape and np.array_equal(bits(back), bits(values))  # -0.0 and subnormals too
    exact = read_exact(out)
    assert (exact.dtypes == np.float64).all() and np.array_equal(bits(exact.to_numpy()), bits(values))


def test_text_differs_from_repr_only_in_the_exponent_form():
    """Users' scripts see Python's spelling except for exponents: ``1e-7`` (repr ``1e-07``), ``0.00001``
    (repr ``1e-05``); integers stay ``12345.0``, never ``12345``."""
    values = np.array(SPECIAL + list(random_doubles(4000, seed=5)))
    texts = csv_lines(values.reshape(-1, 1)).decode().splitlines()
    assert len(texts) == len(values)
    for v, text in zip(values.tolist(), texts):
        assert float(text) == v and np.signbit(float(text)) == np.signbit(v)
        assert text == repr(v) or "e" in text or "e" in repr(v), (text, repr(v))
        assert "." in text or "e" in text, text  # reads back as a float, not an integer column
    assert csv_lines(np.array([[1e-7, 1e-5, 12345.0, -0.0, 1e16]])) == b"1e-7,0.00001,12345.0,-0.0,1e+16\n"
    assert csv_lines(np.empty((0, 3))) == b""


def test_non_finite_blocks_are_written_as_repr_and_their_finite_rows_alike(tmp_path):
    values = np.resize(random_doubles(3000, seed=7), (300, 10))
    special = values.copy()
    special[150, 3], special[151, 4], special[152, 5] = np.nan, np.inf, -np.inf  # one block only
    lines, out = written(tmp_path, special)
    assert lines[150 + 1].split(",")[3] == "nan" and lines[151 + 1].split(",")[4] == "inf"
    assert lines[152 + 1].split(",")[5] == "-inf"
    back = read_exact(out).to_numpy()
    finite = np.isfinite(special)
    assert np.array_equal(back[~finite], special[~finite], equal_nan=True)
    assert np.array_equal(bits(back[finite]), bits(special[finite]))
    other, _ = written(tmp_path, values)  # the same block's other rows through orjson: the same doubles
    for i in (149, 153, 200):
        assert [float(x) for x in other[i + 1].split(",")] == [float(x) for x in lines[i + 1].split(",")]


def test_typed_table_row_by_row_gives_the_same_doubles(tmp_path):
    """A table with an Integer column is written row by row (``csv_text``: ``repr`` for Real): its Real columns
    read back to the doubles of the all-Real path."""
    values = np.resize(random_doubles(2000, seed=11), (400, 5))
    real_lines, _ = written(tmp_path, values)
    values_typed = values.copy()
    values_typed[:, 4] = np.arange(400)
    typed_lines, _ = written(tmp_path, values_typed, meta={"types": {"c4": "Integer"}})
    assert typed_lines[0] == real_lines[0]
    for a, b in zip(real_lines[1:], typed_lines[1:]):
        ra, rb = a.split(","), b.split(",")
        assert bits([float(x) for x in ra[:4]]).tolist() == bits([float(x) for x in rb[:4]]).tolist()
        assert rb[4].isdigit()


@pytest.mark.parametrize("runtime, step, every", [("native", 1e-4, 1), ("native", 2e-4, 3), ("python", 1e-3, 1)])
def test_a_run_written_to_csv_reads_back_equal_to_its_table(tmp_path, runtime, step, every):
    out = tmp_path / "q.csv"
    stop = 1.0 if runtime == "native" else 0.2
    df = cosim.simulate("quarter-car", stop_time=stop, step=step, out=out, every=every, runtime=runtime,
                        progress=False)
    lines = out.read_text().splitlines()
    assert lines[0] == ",".join(["time", *df.columns])
    back = read_exact(out, index_col="time")
    assert len(back) == len(df) == int(round(stop / step)) // every + 1
    assert list(back.columns) == list(df.columns) and (back.dtypes == np.float64).all()
    assert np.array_equal(bits(back.index), bits(df.index))
    assert np.array_equal(bits(back.to_numpy()), bits(df.to_numpy()))
    as_float = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    assert np.array_equal(bits(as_float), bits(df.reset_index().to_numpy()))
