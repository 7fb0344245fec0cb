"""The six FMI 2.0 Co-Simulation Reference FMUs (Modelica Association) through ``cosim.simulate`` against their
published results (``<Model>_out.csv``), with fmpy 0.3.32 as the independent check.

Each FMU runs as a one-component scenario (and three of them also exported to SSP and run from the archive)
with its default experiment (modelDescription.xml): stop time and
step. Feedthrough and Resource declare no step; their published tables sample every 0.1 s and 1 s, which is
used as the step (fmpy: ``output_interval``). cosim's communication points are the published times exactly
(t0 + k H in floating point), and every published value of a column cosim records is reproduced exactly:
Reals bit for bit (BouncingBall's bounces, VanDerPol's 2000 steps), Stair's and Resource's Integers,
Feedthrough's Boolean, String and Enumeration. The published Feedthrough table is the FMI 3.0 model's (more
columns: Float32, Int8, Binary, ...); the columns the FMI 2.0 model also has are compared. Stair asks to
terminate at 9 s (fmi2Terminated), so its table ends there, as the published one does.

The FMUs and tables are vendored in ``tests/data/reference-fmus`` (BSD license beside them), else found in
``../shared/fmus/reference`` beside the checkout; the tests skip, saying so, when neither exists.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from shared import REFERENCE_FMUS

import cosim

ROOT = Path(__file__).resolve().parents[1]


REF = REFERENCE_FMUS if (REFERENCE_FMUS / "fmi2").is_dir() else None
pytestmark = pytest.mark.skipif(REF is None, reason="Reference FMUs not found in tests/data/reference-fmus "
                                                    "nor ../shared/fmus/reference")
# step of the published tables where the model declares none (Feedthrough: 0.1 s, Resource: 1 s)
TABLE_STEP = {"Feedthrough": 0.1, "Resource": 1.0}
MODELS = ["BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol"]


def experiment(name: str) -> tuple[float, float]:
    """(stop time, step) [s] of the model's DefaultExperiment (step: TABLE_STEP where none is declared)."""
    with zipfile.ZipFile(REF / "fmi2" / f"{name}.fmu") as z:
        exp = ET.fromstring(z.read("modelDescription.xml")).find("DefaultExperiment")
    step = exp.get("stepSize")
    return float(exp.get("stopTime")), float(step) if step is not None else TABLE_STEP[name]


def scenario(tmp_path: Path, name: str, extra: str = "") -> Path:
    stop, step = experiment(name)
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\n{extra}\n[experiment]\nstop_time = {stop!r}\nstep = {step!r}\n'
                    f'[components.m]\nfmu = "{REF / "fmi2" / f"{name}.fmu"}"\n')
    return path


def same(a: pd.Series | np.ndarray, b: pd.Series | np.ndarray) -> bool:
    """Equal element for element, in Python values (floats bit for bit, ints, bools, str)."""
    return len(a) == len(b) and np.asarray(a).tolist() == np.asarray(b).tolist()


@pytest.mark.parametrize("name", MODELS)
def test_reference_fmu_matches_published_results(tmp_path, name):
    df = cosim.simulate(str(scenario(tmp_path, name)), progress=False)
    ref = pd.read_csv(REF / f"{name}_out.csv")
    assert same(df.index.values, ref["time"].values), "output times differ from the published ones"
    compared = [c for c in ref.columns if f"m.{c}" in df.columns]
    if name == "Feedthrough":  # the FMI 3.0 table: the FMI 2.0 model's six outputs are compared
        assert compared == ["Float64_continuous_output", "Float64_discrete_output", "Int32_output",
                            "Boolean_output", "String_output", "Enumeration_output"]
    else:
        assert compared == [c for c in ref.columns if c != "time"]
    for c in compared:
        assert same(df[f"m.{c}"], ref[c]), f"{name}.{c} differs from the published table"
    if name == "Stair":
        assert df.attrs["terminated"]["time"] == 9.0


@pytest.mark.parametrize("name", MODELS)
def test_fmpy_agrees_value_for_value(tmp_path, name):
    """fmpy's simulate_fmu with the same output interval records the same times and values for every
    output it records (it leaves String outputs out)."""
    fmpy = pytest.importorskip("fmpy")
    stop, step = experiment(name)
    res = fmpy.simulate_fmu(str(REF / "fmi2" / f"{name}.fmu"), stop_time=stop, output_interval=step)
    df = cosim.simulate(str(scenario(tmp_path, name)), progress=False)
    assert same(df.index.values, res["time"])
    for c in res.dtype.names[1:]:
        assert same(df[f"m.{c}"], res[c]), c


def test_result_dtypes_and_csv_of_a_typed_table(tmp_path):
    """Feedthrough's outputs keep their types: float64, int64 (Integer, Enumeration), bool, string; the CSV
    writes ints as ints, booleans as true/false and quoted strings, and reads back to the same table."""
    out = tmp_path / "ft.csv"
    df = cosim.simulate(str(scenario(tmp_path, "Feedthrough")), progress=False, out=out)
    assert {c: str(t) for c, t in df.dtypes.items()} == {
        "m.Float64_continuous_output": "float64", "m.Float64_discrete_output": "float64",
        "m.Int32_output": "int64", "m.Boolean_output": "bool", "m.String_output": "string",
        "m.Enumeration_output": "int64"}
    assert df.attrs["types"]["m.Enumeration_output"] == "Enumeration"
    assert df.attrs["enumerations"] == {"m.Enumeration_output": {1: "Option 1", 2: "Option 2"}}
    assert df.attrs["units"]["m.Int32_output"] == ""
    lines = out.read_text().splitlines()
    assert lines[0] == ("time,m.Float64_continuous_output,m.Float64_discrete_output,m.Int32_output,"
                        "m.Boolean_output,m.String_output,m.Enumeration_output")
    assert lines[1] == '0.0,0.0,0.0,0,false,"Set me!",1'
    back = pd.read_csv(out, index_col="time")
    for c in df.columns:
        assert same(back[c], df[c]), c


@pytest.mark.parametrize("name, rows", [("Stair", ["0.0,1", "0.2,1", "1.0,2"]), ("Resource", ["0.0,97", "1.0,97"])])
def test_integer_outputs_written_as_integers(tmp_path, name, rows):
    """The Integer outputs of Stair and Resource are recorded and written (before: an empty table, rows
    '0.0,')."""
    out = tmp_path / f"{name}.csv"
    cosim.simulate(str(scenario(tmp_path, name)), progress=False, out=out)
    lines = out.read_text().splitlines()
    assert lines[0] == f"time,m.{'counter' if name == 'Stair' else 'y'}"
    assert all(r in lines for r in rows)


def test_locals_and_parameters_recorded(tmp_path):
    """Locals (der(x0), der(x1)) and a parameter (mu) of VanDerPol are recorded beside the outputs:
    der(x0) = x1 and der(x1) = mu (1 - x0^2) x1 - x0 at every point (the model's equations, exactly
    as the FMU evaluates them: to 1e-15 relative)."""
    path = scenario(tmp_path, "VanDerPol", 'outputs = ["m.x0", "m.x1", "m.der(x0)", "m.der(x1)", "m.mu"]')
    df = cosim.simulate(str(path), progress=False, stop_time=2.0)
    x0, x1, mu = df["m.x0"].values, df["m.x1"].values, df["m.mu"].values
    assert np.all(mu == 1.0)
    assert same(df["m.der(x0)"], x1)
    np.testing.assert_allclose(df["m.der(x1)"].values, mu * (1 - x0 * x0) * x1 - x0, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("name", ["BouncingBall", "Feedthrough", "Stair"])
def test_reference_fmu_through_ssp(tmp_path, name):
    """The one-component scenario exported as SSP (cosim export) and run back from the archive gives the
    published table as well: same times, same values (Feedthrough's Boolean, String and Enumeration outputs,
    Stair's Integer and termination, BouncingBall's events)."""
    import warnings

    from cosim.describe.scenario import load
    from cosim.describe.ssp import export_ssp

    ssp = tmp_path / f"{name}.ssp"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        export_ssp(load(scenario(tmp_path, name)), ssp)
    stop, step = experiment(name)
    df = cosim.simulate(str(ssp), stop_time=stop, step=step, progress=False)
    ref = pd.read_csv(REF / f"{name}_out.csv")
    assert same(df.index.values, ref["time"].values)
    cols = [c for c in ref.columns if f"m.{c}" in df.columns]
    assert cols
    for c in cols:
        assert same(df[f"m.{c}"], ref[c]), c
