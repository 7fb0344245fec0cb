"""FMI 3.0 import: the Reference FMUs (fmi3/) through cosim against their published results and against fmpy.

The Reference FMUs and their published results are third-party data in ../shared/fmus/reference beside the
checkout (vendored in tests/data/reference-fmus); the tests skip where they are absent.
"""

from __future__ import annotations

from pathlib import Path

import fmpy
import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.describe.scenario import from_dict
from cosim.errors import ModelError
from cosim.fmi.unit import ModelInfo, Unit
from cosim.fmi.unit3 import Unit3
from cosim.run.execution import Execution

ROOT = Path(__file__).resolve().parents[1]
from shared import REFERENCE_FMUS  # noqa: E402 - tests/shared.py

REF = REFERENCE_FMUS  # tests/data/reference-fmus (vendored), else ../shared/fmus/reference
pytestmark = pytest.mark.skipif(not (REF / "fmi3").is_dir(), reason=f"Reference FMUs not found at {REF}")
# every Co-Simulation FMU of fmi3/ whose published result belongs to it (Roberts_out.csv is a copy of
# BouncingBall_out.csv in this release: columns h, v instead of y1, y2, y3; Roberts is checked against fmpy)
PUBLISHED = ["BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "StateSpace", "VanDerPol"]
COSIMULATION = [*PUBLISHED, "Roberts"]


def _system(name: str, start: float, stop: float, step: float, outputs: list[str] | None = None):
    data = {"name": name, "experiment": {"start_time": start, "stop_time": stop, "step": step},
            "components": {"m": {"fmu": str(REF / "fmi3" / f"{name}.fmu")}}}
    if outputs is not None:
        data["outputs"] = outputs
    return from_dict(data, REF / f"{name}.toml")


def _columns(df: pd.DataFrame, var: str) -> list[str]:
    """The recorded columns of ``var``: itself, or its elements ``var[1]``, ``var[2]``, ..."""
    return [c for c in df.columns if c == f"m.{var}" or c.startswith(f"m.{var}[")]


def _published(series: pd.Series) -> np.ndarray:
    """A published column (read as text) as floats: booleans as 0/1, arrays as rows of their values."""
    rows = [[{"true": 1.0, "false": 0.0}.get(x, None) if x in ("true", "false") else float(x) for x in s.split()]
            for s in series.astype(str)]
    return np.array(rows)


def test_fmi_version_dispatch_in_one_place():
    info = ModelInfo.read(REF / "fmi3" / "Dahlquist.fmu")
    assert info.fmi_version == "3.0" and info.guid.startswith("{")
    unit = Unit(info.path, "m", info)
    try:
        assert isinstance(unit, Unit3)
    finally:
        unit.free()


@pytest.mark.parametrize("name", PUBLISHED)
def test_reference_fmu_matches_published_result(name):
    """cosim.simulate on a one-component scenario recording every output (typed), at the published result's
    time grid: every numeric column (Float64/Float32, IntN, Boolean, Enumeration; StateSpace's array y
    element-wise) equals the published value to 1e-12 relative (same binary, same step sequence; the file
    prints 17 significant digits), String columns equal as text, Binary columns (bytes in the DataFrame) equal
    to the published hex text."""
    ref = pd.read_csv(REF / f"{name}_out.csv", dtype=str, keep_default_na=False)
    t = ref["time"].astype(float).to_numpy()
    df = cosim.simulate(_system(name, float(t[0]), float(t[-1]), float(t[1] - t[0])), progress=False)
    assert len(df) == len(t)
    np.testing.assert_allclose(df.index.to_numpy(), t, rtol=0, atol=1e-12)
    compared = 0
    for col in ref.columns[1:]:
        if col == "Binary_output":
            assert [b.hex() for b in df[f"m.{col}"]] == list(ref[col])
            compared += 1
            continue
        if col == "String_output":
            assert list(df[f"m.{col}"]) == list(ref[col])
            compared += 1
            continue
        cols = _columns(df, col)
        assert cols, f"{name}: published column {col} not recorded"
        got = df[cols].to_numpy()
        want = _published(ref[col]).reshape(got.shape)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-300, err_msg=f"{name}.{col}")
        compared += 1
    assert compared >= 1


@pytest.mark.parametrize("name", COSIMULATION)
def test_reference_fmu_matches_fmpy(name):
    """The same FMU in fmpy.simulate_fmu (an independent FMI 3.0 host): same output times and values.
    Exact except Roberts: its fixed 1e-6 s Euler step is compared with the communication point through a
    1e-5 s closeness test, so the last bit of t + h (cosim) vs t0 + (k+1) h (fmpy) can move one internal
    step across a communication point: 1e-6 s * |dy/dt| <= 4e-8 here; asserted <= 1e-7."""
    md = fmpy.read_model_description(str(REF / "fmi3" / f"{name}.fmu"))
    exp = md.defaultExperiment
    start = float(exp.startTime or 0.0)
    stop = 1.0 if name == "Roberts" else float(exp.stopTime)  # Roberts' default 1e8 s is 1e14 Euler steps
    step = float(exp.stepSize) if exp.stepSize else (stop - start) / 20
    df = cosim.simulate(_system(name, start, stop, step), progress=False)
    res = fmpy.simulate_fmu(str(REF / "fmi3" / f"{name}.fmu"), fmi_type="CoSimulation", start_time=start,
                            stop_time=stop, output_interval=step)
    assert len(df) == len(res)
    np.testing.assert_allclose(df.index.to_numpy(), res["time"], rtol=0, atol=1e-12)
    atol = 1e-7 if name == "Roberts" else 0.0
    for var in res.dtype.names[1:]:
        cols = _columns(df, var)
        assert cols, f"{name}: {var} not recorded"
        got = df[cols].to_numpy().reshape(res[var].shape)
        np.testing.assert_allclose(got, res[var].astype(float), rtol=0, atol=atol, err_msg=f"{name}.{var}")


def test_feedthrough_every_type():
    """Inputs of every FMI 3.0 type set as scenario parameters reach the outputs: recorded with their types
    (numbers equal to fmpy's run with the same start values; the Enumeration set by item name, the String as
    text), Binary read with get_value; an integer outside its FMI 3.0 type's range is refused in one line."""
    inputs = {"Float32_continuous_input": 0.5, "Float64_continuous_input": 1.25, "Float64_discrete_input": -2.5,
              "Int8_input": -7, "UInt8_input": 200, "Int16_input": -300, "UInt16_input": 60000,
              "Int32_input": -70000, "UInt32_input": 4000000000, "Int64_input": -(2 ** 40), "UInt64_input": 2 ** 50,
              "Boolean_input": True, "Enumeration_input": 2}
    system = _system("Feedthrough", 0.0, 1.0, 0.1)
    params = {f"m.{k}": v for k, v in inputs.items()}
    params.update({"m.String_input": "hello FMI 3", "m.Binary_input": "cafe00", "m.Enumeration_input": "Option 2"})
    with Execution(system, parameters=params) as ex:
        ex.initialize()
        ex.run()
        df = ex.result()
        unit = ex.units["m"]
        assert unit.get_value("String_output") == "hello FMI 3"
        strings = unit.block(["String_input", "String_output"])
        assert strings.get() == ["hello FMI 3", "hello FMI 3"]
        strings = unit.block(["String_input"])
        strings.set(["set in a block"])
        assert unit.get_value("String_input") == "set in a block"
        assert unit.get_value("Binary_output") == bytes.fromhex("cafe00")
        assert unit.get_value("UInt64_output") == 2 ** 50 and unit.get_value("Boolean_output") is True
    for name, value in inputs.items():
        out = name.replace("_input", "_output")
        assert (df[f"m.{out}"] == value).all(), out
    assert df["m.UInt64_output"].dtype == np.int64 and df["m.Boolean_output"].dtype == bool
    assert (df["m.String_output"] == "hello FMI 3").all()
    with pytest.raises(cosim.errors.UserError, match=r"m\.UInt8_input: expected a whole number in the uint8 range, "
                                                      r"got 300"):
        Execution(system, parameters={"m.UInt8_input": 300})
    res = fmpy.simulate_fmu(str(REF / "fmi3" / "Feedthrough.fmu"), fmi_type="CoSimulation", stop_time=1.0,
                            output_interval=0.1, start_values=inputs)
    for var in res.dtype.names[1:]:
        np.testing.assert_array_equal(df[f"m.{var}"].to_numpy(), res[var].astype(float), err_msg=var)


def test_statespace_array_elements():
    """Arrays appear element by element (row-major names); an input element set alone keeps the others."""
    info = ModelInfo.read(REF / "fmi3" / "StateSpace.fmu")
    assert [n for n in info.variables if n.startswith("A[")][:4] == ["A[1,1]", "A[1,2]", "A[1,3]", "A[2,1]"]
    assert info.output_depends("y[2]") == ["u[1]", "u[2]", "u[3]"]
    df = cosim.simulate(_system("StateSpace", 0.0, 2.0, 1.0), parameters={"m.u[2]": 4.0}, progress=False)
    # A = B = C = D = I, x0 = 0: y = x + u with x = (e^t - 1) u
    u = np.array([1.0, 4.0, 3.0])
    np.testing.assert_allclose(df.loc[0.0, ["m.y[1]", "m.y[2]", "m.y[3]"]].to_numpy(), u, rtol=1e-15)
    ratio = df.loc[2.0, ["m.y[1]", "m.y[2]", "m.y[3]"]].to_numpy() / u
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-14)
    unit = Unit(REF / "fmi3" / "StateSpace.fmu", "m")
    try:  # a block holding part of an array sets those elements and keeps the others
        block = unit.block(["u[3]", "u[1]"])
        block.set(np.array([30.0, 10.0]))
        assert [unit.get_value(f"u[{k}]") for k in (1, 2, 3)] == [10.0, 2.0, 30.0]
        np.testing.assert_array_equal(block.get(), [30.0, 10.0])
    finally:
        unit.free()


def test_clocks_is_not_cosimulation():
    """Clocks declares Scheduled Execution only: no Co-Simulation nor Model Exchange interface, refused with one
    line naming it."""
    with pytest.raises(ModelError, match=r"Clocks\.fmu: FMI 3.0 FMU without a Co-Simulation or Model Exchange "
                                         r"interface \(Scheduled Execution\)"):
        ModelInfo.read(REF / "fmi3" / "Clocks.fmu")


def test_state_save_restore_and_reset():
    """fmi3Get/SetFMUState roll back a step exactly; fmi3Reset gives a fresh run's values."""
    info = ModelInfo.read(REF / "fmi3" / "VanDerPol.fmu")
    unit = Unit(info.path, "m", info)
    try:
        assert unit.can_rollback
        for _ in range(2):
            unit.setup(0.0, 1.0)
            unit.enter_initialization()
            unit.exit_initialization()
            unit.do_step(0.0, 0.1)
            unit.save_state()
            unit.do_step(0.1, 0.1)
            first = unit.get_value("x0")
            unit.restore_state()
            unit.do_step(0.1, 0.1)
            assert unit.get_value("x0") == first and unit.time == pytest.approx(0.2, abs=1e-15)
            unit.terminate()
            unit.reset()
    finally:
        unit.free()


def test_fmu_error_is_reported():
    """An FMI 3.0 error status becomes FmuError naming the unit and call, with the FMU's own message."""
    info = ModelInfo.read(REF / "fmi3" / "Dahlquist.fmu")
    unit = Unit(info.path, "dq", info)
    try:
        unit.setup(0.0, 1.0)
        unit.enter_initialization()
        unit.exit_initialization()
        with pytest.raises(cosim.errors.FmuError, match=r"dq.*fmi3DoStep.*currentCommunicationPoint"):
            unit.do_step(0.5, 0.1)  # the FMU is at t = 0
    finally:
        unit.free()


def test_missing_platform_binary_is_one_line(tmp_path):
    """An FMI 3.0 FMU without a binary in this platform's FMI 3.0 folder is refused naming the missing file."""
    import zipfile

    src = REF / "fmi3" / "Dahlquist.fmu"
    bad = tmp_path / "Dahlquist.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item.filename))
    with pytest.raises(ModelError, match=r"no binary for this platform \(binaries/x86_64-linux/Dahlquist\.so is "
                                         r"missing\)"):
        ModelInfo.read(bad)


def test_mixed_fmi2_and_fmi3_reference_fmus(tmp_path):
    """A scenario file connecting an FMI 2.0 FMU to an FMI 3.0 FMU: the FMI 2.0 Reference Dahlquist's x drives
    the FMI 3.0 Feedthrough's Float64 input (direct feedthrough: same exchange), its output equals x at every
    communication point, and x equals the published Dahlquist result (exact)."""
    if not (REF / "fmi2" / "Dahlquist.fmu").is_file():
        pytest.skip("FMI 2.0 Reference FMUs not found")
    scenario = tmp_path / "mixed.toml"
    scenario.write_text(f"""
name = "mixed"
outputs = ["dq.x", "ft.Float64_continuous_output", "ft.Int32_output"]
[experiment]
stop_time = 10.0
step = 0.1
[components.dq]
fmu = "{REF / 'fmi2' / 'Dahlquist.fmu'}"
[components.ft]
fmu = "{REF / 'fmi3' / 'Feedthrough.fmu'}"
parameters = {{ Int32_input = 42 }}
[[connections]]
from = "dq.x"
to = "ft.Float64_continuous_input"
""")
    df = cosim.simulate(scenario, progress=False)
    assert {n: i.fmi_version for n, i in cosim.describe.checks.read_infos(cosim.load(scenario))[0].items()} == \
           {"dq": "2.0", "ft": "3.0"}
    np.testing.assert_array_equal(df["ft.Float64_continuous_output"].to_numpy(), df["dq.x"].to_numpy())
    assert (df["ft.Int32_output"] == 42).all()
    ref = pd.read_csv(REF / "Dahlquist_out.csv")
    np.testing.assert_allclose(df["dq.x"].to_numpy(), ref["x"].to_numpy(), rtol=1e-12, atol=0)


def test_isolated_fmi3_unit_is_bit_identical():
    """An FMI 3.0 unit in a worker process (isolate=True) gives the in-process results bit for bit."""
    system = _system("BouncingBall", 0.0, 3.0, 0.01)
    a = cosim.simulate(system, progress=False)
    b = cosim.simulate(_system("BouncingBall", 0.0, 3.0, 0.01), progress=False, isolate=True)
    assert len(a) == 301
    np.testing.assert_array_equal(a.to_numpy(), b.to_numpy())


@pytest.mark.parametrize("name", COSIMULATION)
def test_cosim_validate_reference_fmu(name):
    """`cosim validate` finds no error in the CS Reference FMUs (fmpy's FMI 3.0 static checks; instantiate,
    initialize, step; a bit-identical state save/restore round trip through fmi3Get/SetFMUState)."""
    from cosim.fmi.validate import validate

    report = validate(REF / "fmi3" / f"{name}.fmu")
    assert report.errors == []


@pytest.mark.parametrize("step", [0.2, 0.4])
def test_terminate_simulation_ends_the_run_where_the_fmu_stopped(step):
    """Stair asks to terminate (fmi3DoStep's terminateSimulation) when its counter reaches 10 at t = 9 s: the
    run ends there (its lastSuccessfulTime, also inside a step: H = 0.4 s steps from 8.8 s), named in
    attrs["terminated"]; the rows before equal fmpy's (fmpy stamps its last row with the step's end, 9.2 s)."""
    df = cosim.simulate(_system("Stair", 0.0, 10.0, step), progress=False)
    assert df.attrs["terminated"]["unit"] == "m" and df.attrs["terminated"]["time"] == pytest.approx(9.0, abs=1e-12)
    assert df.index[-1] == pytest.approx(9.0, abs=1e-12) and df["m.counter"].iloc[-1] == 10
    res = fmpy.simulate_fmu(str(REF / "fmi3" / "Stair.fmu"), fmi_type="CoSimulation", stop_time=10.0,
                            output_interval=step)
    assert len(df) == len(res)
    np.testing.assert_allclose(df.index.to_numpy()[:-1], res["time"][:-1], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(df["m.counter"].to_numpy(), res["counter"])


@pytest.mark.parametrize("name", PUBLISHED)
def test_cosim_run_matches_published_csv_with_its_column_names(tmp_path, name):
    """Acceptance (issue 22, section 3): ``cosim run`` of a one-component scenario (component ``m``, every output
    recorded by default) at the published result's time grid writes a CSV whose columns are the published ones
    with the component prefix (arrays element-wise: ``y`` as ``m.y[1]``, ``m.y[2]``, ...), in the published
    order (beside them only BouncingBall's alias h_ft, as fmpy records it), and every value equals the published
    one: numbers to 1e-12 relative, Boolean, String and Binary (hex, as fmpy writes it) as text."""
    import subprocess
    import sys

    ref = pd.read_csv(REF / f"{name}_out.csv", dtype=str, keep_default_na=False)
    t = ref["time"].astype(float).to_numpy()
    toml = tmp_path / f"{name}.toml"
    toml.write_text(f'name = "{name}"\n[experiment]\nstart_time = {float(t[0])!r}\nstop_time = {float(t[-1])!r}\n'
                    f'step = {float(t[1] - t[0])!r}\n[components.m]\nfmu = "{REF / "fmi3" / f"{name}.fmu"}"\n')
    out = tmp_path / "out.csv"
    res = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(toml), "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    got = pd.read_csv(out, dtype=str, keep_default_na=False)
    assert len(got) == len(ref)
    np.testing.assert_allclose(got["time"].astype(float), t, rtol=0, atol=1e-12)
    expected_cols = ["time"]
    for col in ref.columns[1:]:
        width = len(ref[col].iloc[0].split()) if col != "String_output" else 1
        names = [f"m.{col}"] if width == 1 else [f"m.{col}[{k}]" for k in range(1, width + 1)]
        expected_cols += names
        if col in ("String_output", "Binary_output") or ref[col].iloc[0] in ("true", "false"):
            assert list(got[names[0]]) == list(ref[col]), col
            continue
        want = np.array([[float(x) for x in row.split()] for row in ref[col]])
        np.testing.assert_allclose(got[names].astype(float).to_numpy(), want, rtol=1e-12, atol=1e-300, err_msg=col)
    extra = [c for c in got.columns if c not in expected_cols]  # BouncingBall's h_ft: an <Alias> of h, which
    assert [c for c in got.columns if c in expected_cols] == expected_cols  # fmpy records, the published file not
    assert extra == (["m.h_ft"] if name == "BouncingBall" else []), extra


def test_binary_output_as_bytes_in_parquet_and_dataframe(tmp_path):
    """Binary_output set through Binary_input (hex text) comes back as bytes in the DataFrame and in Parquet
    (arrow binary), as hex in CSV; beside it, the default start value b'foo'."""
    import pyarrow.parquet as pq

    system = _system("Feedthrough", 0.0, 0.2, 0.1, outputs=["m.Binary_output", "m.String_output"])
    for given, want in ((None, b"foo"), ("cafe00", bytes.fromhex("cafe00"))):
        params = {} if given is None else {"m.Binary_input": given}
        df = cosim.simulate(system, parameters=params, progress=False, out=tmp_path / "r.parquet")
        assert list(df["m.Binary_output"]) == [want] * 3
        table = pq.read_table(tmp_path / "r.parquet")
        assert str(table.schema.field("m.Binary_output").type) == "binary"
        assert table.column("m.Binary_output").to_pylist() == [want] * 3
        cosim.simulate(system, parameters=params, progress=False, out=tmp_path / "r.csv")
        assert pd.read_csv(tmp_path / "r.csv", dtype=str)["m.Binary_output"].tolist() == [want.hex()] * 3


def test_array_recorded_by_its_name_records_every_element_in_order():
    """``m.y`` (StateSpace's output array) records ``m.y[1]``, ``m.y[2]``, ``m.y[3]``; a 2-D parameter array by
    name records row-major; a single element and a name that is no variable behave as before."""
    df = cosim.simulate(_system("StateSpace", 0.0, 1.0, 1.0, outputs=["m.y", "m.A", "m.y[2]"]), progress=False)
    assert list(df.columns) == ["m.y[1]", "m.y[2]", "m.y[3]"] + [f"m.A[{i},{j}]" for i in (1, 2, 3) for j in (1, 2, 3)]
    np.testing.assert_array_equal(df.loc[0.0, ["m.y[1]", "m.y[2]", "m.y[3]"]].to_numpy(), [1.0, 2.0, 3.0])
    with pytest.raises(cosim.errors.UserError, match=r"recorded variable 'm\.yy': no such variable"):
        cosim.simulate(_system("StateSpace", 0.0, 1.0, 1.0, outputs=["m.yy"]), progress=False)
