"""Every FMI 2.0 type through the master: typed connections, ``--set`` by declared type, recording any
variable (outputs, parameters, inputs), input tables (``--input``: linear for continuous Reals, held for
discrete variables) in the API and the CLI, typed result files, and the compiled loop kept for Real runs.

Typed connections and tables use the Reference FMU Feedthrough (outputs = inputs, every type, direct
feedthrough); recording uses cosim's own FMUs (oscillator-chain, quarter-car: they declare no locals; locals
are recorded from the Reference FMUs in tests/test_reference_fmus.py).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from shared import reference_fmu

import cosim
from cosim.describe.scenario import load
from cosim.errors import UserError
from cosim.run import fastloop
from cosim.run.execution import Execution

ROOT = Path(__file__).resolve().parents[1]
FEEDTHROUGH = next((p for p in (reference_fmu(2, "Feedthrough"),) if p.exists()), None)
needs_feedthrough = pytest.mark.skipif(FEEDTHROUGH is None, reason="Reference FMU Feedthrough not found in "
                                                                   "tests/data/reference-fmus")
OUT = ["Float64_continuous_output", "Float64_discrete_output", "Int32_output", "Boolean_output",
       "String_output", "Enumeration_output"]
TABLE = ('''time,a.Float64_continuous_input,a.Float64_discrete_input,a.Int32_input,a.Boolean_input,'''
         '''a.String_input,a.Enumeration_input
0,0,0,0,false,first,1
1,2,2,5,true,"say ""hi""",Option 2
1,4,4,7,1,third,1
2,0,0,1,0,fourth,2
''')


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


def two_feedthroughs(tmp_path: Path, connections: list[tuple[str, str]], extra: str = "",
                     step: float = 0.25) -> Path:
    lines = ['name = "typed"', extra, "[experiment]", "stop_time = 2.0", f"step = {step}",
             "[components.a]", f'fmu = "{FEEDTHROUGH}"', "[components.b]", f'fmu = "{FEEDTHROUGH}"']
    for src, dst in connections:
        lines += ["[[connections]]", f'from = "{src}"', f'to = "{dst}"']
    path = tmp_path / "typed.toml"
    path.write_text("\n".join(lines) + "\n")
    (tmp_path / "signals.csv").write_text(TABLE)
    return path


def expected_table(t: np.ndarray) -> dict[str, list]:
    """TABLE at times t: continuous input linear between rows (the later row at t = 1), the others held."""
    cont = np.where(t < 1, 2 * t, 4 - 4 * (t - 1))
    before, mid = t < 1, (t >= 1) & (t < 2)

    def held(a: object, b: object, c: object) -> list:
        return [a if x else b if y else c for x, y in zip(before, mid)]

    return {"Float64_continuous_output": cont.tolist(), "Float64_discrete_output": held(0.0, 4.0, 0.0),
            "Int32_output": held(0, 7, 1), "Boolean_output": held(False, True, False),
            "String_output": held("first", "third", "fourth"), "Enumeration_output": held(1, 1, 2)}


@needs_feedthrough
def test_input_table_linear_and_held_api(tmp_path):
    """simulate(input=...): the continuous Real input follows the table linearly, the discrete Real,
    Integer, Boolean, String and Enumeration inputs hold the last row (at t = 1, given twice, the later
    row); Feedthrough's outputs equal its inputs at the same communication point (exact)."""
    path = two_feedthroughs(tmp_path, [], extra='input = "signals.csv"')
    df = cosim.simulate(str(path), progress=False, outputs=[f"a.{c}" for c in OUT])
    t = df.index.values
    assert t.tolist() == [k * 0.25 for k in range(9)]
    for c, want in expected_table(t).items():
        assert df[f"a.{c}"].tolist() == want, c
    assert df.attrs["input"]["inputs"][0] == "a.Float64_continuous_input"
    assert "a.Int32_input" not in df.attrs["unconnected_inputs"] and "b.Int32_input" in df.attrs["unconnected_inputs"]


@needs_feedthrough
def test_input_table_agrees_with_fmpy(tmp_path):
    """fmpy's simulate_fmu(input=) on the same table: fmpy records the outputs after a step before setting
    the next inputs, so its row at t_k+1 shows the inputs set at t_k; cosim's row at t_k (inputs set, then
    outputs read) equals it for every numeric output fmpy records."""
    fmpy = pytest.importorskip("fmpy")
    sig = np.array([(0, 0, 0, 0, False), (1, 2, 2, 5, True), (1, 4, 4, 7, True), (2, 0, 0, 1, False)],
                   dtype=[("time", float), ("Float64_continuous_input", float), ("Float64_discrete_input", float),
                          ("Int32_input", np.int32), ("Boolean_input", bool)])
    res = fmpy.simulate_fmu(str(FEEDTHROUGH), input=sig, output_interval=0.25, stop_time=2.0,
                            output=["Float64_continuous_output", "Float64_discrete_output", "Int32_output",
                                    "Boolean_output"])
    table = pd.DataFrame({"time": sig["time"], **{f"a.{n}": sig[n] for n in sig.dtype.names[1:]}})
    path = two_feedthroughs(tmp_path, [])
    df = cosim.simulate(str(path), progress=False, input=table, outputs=[f"a.{c}" for c in OUT[:4]])
    for c in OUT[:4]:
        assert df[f"a.{c}"].tolist()[:-1] == res[c].tolist()[1:], c


@needs_feedthrough
def test_input_table_cli_linear_vs_held(tmp_path):
    """cosim run --input FILE.csv: the CSV holds the interpolated and held values, typed text."""
    path = two_feedthroughs(tmp_path, [])
    out = tmp_path / "r.csv"
    path.write_text(path.read_text().replace('name = "typed"', 'name = "typed"\noutputs = ["b.Int32_output"]'))
    r = cli("run", str(path), "--input", str(tmp_path / "signals.csv"), "--out", str(out),
            "--record", "a.Float64_continuous_output", "--record", "a.String_output", "--record", "a.Boolean_output")
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == "time,b.Int32_output,a.Float64_continuous_output,a.String_output,a.Boolean_output"
    assert all(line.split(",")[1] == "0" for line in lines[1:])  # b's unconnected input keeps its start 0
    tail = [line.split(",")[-3:] for line in lines[1:]]
    assert tail[1] == ["0.5", '"first"', "false"]  # t = 0.25: linear 2 t, held first row
    assert tail[4] == ["4.0", '"third"', "true"]  # t = 1: the later of the two rows at 1 s
    assert tail[6] == ["2.0", '"third"', "true"]  # t = 1.5: 4 - 4 (t - 1), held
    df = pd.read_csv(out, index_col="time")
    assert df["a.Boolean_output"].dtype == bool


@needs_feedthrough
def test_typed_connections_same_type_and_integer_to_real(tmp_path):
    """Integer, Boolean, String, Enumeration and Real connect to the same type, and Integer to Real (the
    integer as the exact float64); the Python exchange orders them by feedthrough, so b sees a's outputs
    of the same instant."""
    conns = [(f"a.{o}", f"b.{o.replace('output', 'input')}") for o in OUT if o != "Float64_discrete_output"]
    conns.append(("a.Int32_output", "b.Float64_discrete_input"))
    path = two_feedthroughs(tmp_path, conns, extra='input = "signals.csv"')
    with Execution(load(path), discard="fail") as ex:  # (discard retry alone would keep the Python loop)
        ex.initialize()
        kinds = {op.kind for op in ex.wiring.plan.ops}
        assert {"typed-get", "typed-set", "table", "get", "set"} <= kinds
        assert fastloop.why_not(ex) is not None  # typed ops and tables run in the Python exchange
        ex.run()
        df = ex.result()
    for o in OUT:
        if o != "Float64_discrete_output":
            assert df[f"b.{o}"].tolist() == df[f"a.{o}"].tolist(), o
            assert df[f"b.{o}"].dtype == df[f"a.{o}"].dtype
    assert df["b.Float64_discrete_output"].dtype == np.float64
    assert df["b.Float64_discrete_output"].tolist() == [float(v) for v in df["a.Int32_output"]]


@needs_feedthrough
@pytest.mark.parametrize("src, dst, gain, message", [
    ("a.Float64_continuous_output", "b.Int32_input", 1.0, "types differ (a.Float64_continuous_output is Real, "
                                                            "b.Int32_input is Integer)"),
    ("a.Boolean_output", "b.Float64_continuous_input", 1.0, "connect the same type, or Integer to Real"),
    ("a.Enumeration_output", "b.Int32_input", 1.0, "types differ"),
    ("a.Int32_output", "b.Int32_input", 2.0, "gain, offset and delay apply to Real connections; b.Int32_input "
                                             "is Integer"),
])
def test_refused_typed_connections(tmp_path, src, dst, gain, message):
    path = two_feedthroughs(tmp_path, [])
    path.write_text(path.read_text() + f'[[connections]]\nfrom = "{src}"\nto = "{dst}"\ngain = {gain}\n')
    with pytest.raises(UserError, match=None) as err:
        cosim.simulate(str(path), progress=False)
    assert message in str(err.value) and f"connection {src} -> {dst}" in str(err.value)


@needs_feedthrough
def test_set_by_declared_type_cli(tmp_path):
    """--set converts text to the variable's type: Integer, Boolean (true/false, 1/0), Enumeration (value
    or item name), String (kept as written, '5' stays '5'); wrong values: exit 2, one line per problem."""
    path = two_feedthroughs(tmp_path, [])
    out = tmp_path / "s.csv"
    r = cli("run", str(path), "--stop-time", "0.5", "--out", str(out), "--set", "a.Int32_input=-12",
            "--set", "a.Boolean_input=true", "--set", "a.Enumeration_input=Option 2", "--set", "a.String_input=5",
            "--set", "a.Float64_continuous_input=2.5")
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(out, index_col="time", dtype={"a.String_output": str})
    assert (df["a.Int32_output"] == -12).all() and df["a.Boolean_output"].all()
    assert (df["a.Enumeration_output"] == 2).all() and (df["a.String_output"] == "5").all()
    assert (df["a.Float64_continuous_output"] == 2.5).all()
    bad = cli("run", str(path), "--set", "a.Int32_input=1.5", "--set", "a.Boolean_input=maybe",
              "--set", "a.Enumeration_input=Option 3", "--set", "a.Int32_input=3000000000")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert "parameter a.Boolean_input: expected true or false, got 'maybe' (the variable is Boolean)" in bad.stderr
    assert ("parameter a.Enumeration_input: expected a whole number in the int32 range or an item name "
            "(Option 1, Option 2), got 'Option 3'") in bad.stderr
    assert "parameter a.Int32_input: expected a whole number in the int32 range, got '3000000000'" in bad.stderr


@needs_feedthrough
def test_parquet_keeps_the_types(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    path = two_feedthroughs(tmp_path, [], extra='input = "signals.csv"')
    out = tmp_path / "r.parquet"
    df = cosim.simulate(str(path), progress=False, out=out, outputs=[f"a.{c}" for c in OUT])
    schema = pq.read_schema(out)
    assert [str(schema.field(f"a.{c}").type) for c in OUT] == ["double", "double", "int64", "bool", "string",
                                                               "int64"]
    back = pd.read_parquet(out)
    for c in OUT:
        assert back[f"a.{c}"].tolist() == df[f"a.{c}"].tolist()
    # float columns are written plain (a dictionary of unique values only costs time), the integer, enumeration
    # and string ones by dictionary (Parquet has none for booleans)
    meta = pq.ParquetFile(out).metadata.row_group(0)
    encodings = {meta.column(j).path_in_schema: meta.column(j).encodings for j in range(meta.num_columns)}
    plain = [c for c, e in encodings.items() if not any("DICT" in x for x in e)]
    assert sorted(plain) == sorted(["time", "a.Float64_continuous_output", "a.Float64_discrete_output",
                                    "a.Boolean_output"]), encodings


def test_input_table_problems(tmp_path):
    """One line per bad column or value, naming the file; a connected input cannot be driven."""
    bad = tmp_path / "bad.csv"
    bad.write_text("time,mass1.f,mass2.v_in,mass1.k,mass1.nope,mass1.f_rate\n0,1,2,3,4,5\n")
    with pytest.raises(UserError) as err:
        cosim.simulate("oscillator-chain", progress=False, input=bad, stop_time=0.01)
    text = str(err.value)
    assert "column 'mass1.f': the input is already driven by a connection" in text
    assert "column 'mass1.k': is a parameter; a table drives inputs" in text
    assert "column 'mass1.nope': no such variable" in text
    assert "column 'mass1.f_rate': the input is already driven by a connection" in text


@needs_feedthrough
@pytest.mark.parametrize("table, message", [
    ("time,a.Int32_input\n0,1\n1,x\n", "column 'a.Int32_input', row 2: expected a whole number"),
    ("time,a.Boolean_input\n0,yes\n1,2\n", "column 'a.Boolean_input', row 2: expected true or false, got '2'"),
    ("time,a.Int32_input\n1,1\n0,1\n", "column time decreases at row 2 (1 s then 0 s)"),
    ("t,a.Int32_input\n1,1\n", "no column 'time'"),
])
def test_input_table_bad_values(tmp_path, table, message):
    path = two_feedthroughs(tmp_path, [])
    (tmp_path / "bad.csv").write_text(table)
    r = cli("run", str(path), "--input", str(tmp_path / "bad.csv"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert message in r.stderr and "bad.csv" in r.stderr


def test_record_inputs_and_parameters_keeps_the_compiled_loop():
    """Recording inputs and parameters of cosim's own FMUs (any Real variable) stays in the compiled loop,
    and leaves the other columns bit-identical: mass2.v_in equals mass1.v at every point (gain 1, set before
    it is read), the parameters hold their values."""
    names = ["mass1.x", "mass1.v", "mass2.x", "mass2.f"]
    extra = ["mass2.v_in", "mass1.f", "mass1.k", "mass2.kc"]
    with Execution(load("oscillator-chain"), stop_time=0.5, outputs=names, record=extra) as ex:
        ex.initialize()
        assert fastloop.why_not(ex) is None
        ex.run()
        df = ex.result()
    base = cosim.simulate("oscillator-chain", stop_time=0.5, outputs=names, progress=False)
    assert list(df.columns) == names + extra
    for c in names:
        assert df[c].tolist() == base[c].tolist()
    assert df["mass2.v_in"].tolist() == df["mass1.v"].tolist()
    assert df["mass1.f"].tolist() == df["mass2.f"].tolist()
    assert (df["mass1.k"] == 100.0).all() and (df["mass2.kc"] == 40.0).all()
    assert df.attrs["units"]["mass1.k"] == "N/m"


def test_record_string_parameter_of_cosim_unit_cli(tmp_path):
    """cosim run --record a String parameter: a quoted text column, the run's other columns unchanged."""
    out = tmp_path / "q.csv"
    r = cli("run", "quarter-car", "--stop-time", "0.01", "--out", str(out), "--record", "road.kind",
            "--record", "road.amplitude")
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(out, index_col="time")
    assert list(df.columns)[-2:] == ["road.kind", "road.amplitude"]
    assert (df["road.kind"] == "sine").all() and (df["road.amplitude"] == 0.01).all()
    assert '"sine"' in out.read_text().splitlines()[1]
    bad = cli("run", "quarter-car", "--stop-time", "0.01", "--record", "road.amplitud")
    assert bad.returncode == 2
    assert "recorded variable 'road.amplitud': no such variable; did you mean road.amplitude" in bad.stderr


@needs_feedthrough
def test_typed_connections_with_isolated_units(tmp_path):
    """The same typed run with both units in worker processes (--isolate), and in one shared worker (whose
    exchange, with typed transfers and an input table, the master runs op by op), gives the same table."""
    conns = [(f"a.{o}", f"b.{o.replace('output', 'input')}") for o in OUT]
    path = two_feedthroughs(tmp_path, conns, extra='input = "signals.csv"')
    base = cosim.simulate(str(path), progress=False)
    for shared in (False, True):
        iso = cosim.simulate(str(path), progress=False, isolate=True, isolate_shared=shared)
        assert list(iso.columns) == list(base.columns)
        for c in base.columns:
            assert iso[c].tolist() == base[c].tolist() and iso[c].dtype == base[c].dtype, c


@needs_feedthrough
@pytest.mark.parametrize("method", ["jacobi-pc", "gauss-seidel", "adaptive"])
def test_typed_connections_every_method(tmp_path, method):
    """Discrete values are held, never predicted: with predictor-corrector, Gauss-Seidel (whose predictions
    apply to Real slots only) and the adaptive method (error on Real slots), b still shows a's values."""
    conns = [(f"a.{o}", f"b.{o.replace('output', 'input')}") for o in OUT[2:]]
    path = two_feedthroughs(tmp_path, conns, extra='input = "signals.csv"')
    df = cosim.simulate(str(path), progress=False, method=method)
    for o in OUT[2:]:
        assert df[f"b.{o}"].tolist() == df[f"a.{o}"].tolist(), o


@needs_feedthrough
def test_check_reads_the_input_table(tmp_path):
    """cosim check lists table-driven inputs as driven, not unconnected, and reports a bad column."""
    path = two_feedthroughs(tmp_path, [], extra='input = "signals.csv"')
    r = cli("check", str(path))
    assert r.returncode == 0, r.stderr
    assert "a.Int32_input" not in r.stdout and "b.Int32_input = 0" in r.stdout and "b.Boolean_input = False" in r.stdout
    (tmp_path / "bad.csv").write_text("time,a.Int32_output\n0,1\n")
    r = cli("check", str(path), "--input", str(tmp_path / "bad.csv"))
    assert r.returncode == 2 and "column 'a.Int32_output': is an output; a table drives inputs" in r.stderr


@needs_feedthrough
def test_typed_run_checkpoint_and_resume(tmp_path):
    """A typed run (String, Integer, Boolean links, input table) crashes at 60 %; resumed from its last
    checkpoint it gives the uninterrupted table: same values, same dtypes, the same String texts."""
    from cosim.errors import SimulationError
    from cosim.io.checkpoint import read as read_checkpoint
    from cosim.io.observers import Observer

    class Crash(Observer):
        def record(self, t: float, values: np.ndarray) -> None:
            if t >= 1.25:
                raise RuntimeError("crash")

    conns = [(f"a.{o}", f"b.{o.replace('output', 'input')}") for o in OUT[2:]]
    path = two_feedthroughs(tmp_path, conns, extra='input = "signals.csv"', step=0.125)
    ref = cosim.simulate(str(path), progress=False)
    ck = tmp_path / "t.ck"
    with pytest.raises(SimulationError, match="crash"):
        cosim.simulate(str(path), progress=False, checkpoint=ck, checkpoint_every=1e-9, observers=[Crash()])
    assert read_checkpoint(ck)["step"] > 0
    res = cosim.simulate(str(path), progress=False, resume=ck)
    assert res.index.equals(ref.index) and list(res.columns) == list(ref.columns)
    for c in ref.columns:
        assert res[c].tolist() == ref[c].tolist() and res[c].dtype == ref[c].dtype, c
