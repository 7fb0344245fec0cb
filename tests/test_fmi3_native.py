"""Native units built as FMI 3.0 Co-Simulation FMUs (``cosim build --native --fmi 3``, runtime ``native3``):
validated and simulated by fmpy, run back through cosim with the FMI 2.0 native build's results, alone and
mixed with FMI 2.0 units in one scenario. Real gcc builds, real FMUs."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

import cosim
from cosim.build import unit_sources
from cosim.build.native import build_native, native_dir
from cosim.cli import main
from cosim.describe.scenario import load
from cosim.fmi.unit import ModelInfo, UnitPool

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
QUARTER_CAR = ["QuarterCarRoad", "QuarterCarTire", "QuarterCarUnsprung", "QuarterCarSuspension", "QuarterCarSprung"]


@pytest.fixture(scope="module")
def builds() -> dict[int, dict[str, Path]]:
    """Fresh FMI 2.0 and FMI 3.0 native builds of the quarter-car units, where runtimes native / native3 look."""
    scripts = [p for p in unit_sources() if p.parent.name == "quarter_car"]
    out = {}
    for fmi in (2, 3):
        built, _ = build_native(scripts, native_dir(fmi), fmi=fmi)
        out[fmi] = {p.stem: p for p in built}
    assert sorted(out[3]) == sorted(QUARTER_CAR)
    return out


def test_fmpy_validates_and_simulates_native_fmi3(builds):
    """fmpy's FMI 3.0 validation finds no problem in any quarter-car unit, and fmpy simulates each: the FMI
    3.0 build's outputs equal the FMI 2.0 build's in fmpy (same generated arithmetic: exactly)."""
    for name, fmu in builds[3].items():
        assert validate_fmu(str(fmu)) == [], name
        md = fmpy.read_model_description(str(fmu))
        assert md.fmiVersion == "3.0" and md.coSimulation is not None and md.modelExchange is None
        r3 = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=0.2, output_interval=1e-3)
        r2 = fmpy.simulate_fmu(str(builds[2][name]), fmi_type="CoSimulation", stop_time=0.2, output_interval=1e-3)
        assert r3.dtype.names == r2.dtype.names and len(r3) == 201
        for var in r3.dtype.names:
            np.testing.assert_array_equal(r3[var], r2[var], err_msg=f"{name}.{var}")
    free_fall = fmpy.simulate_fmu(str(builds[3]["QuarterCarSprung"]), fmi_type="CoSimulation", stop_time=0.1,
                                  output_interval=0.01)
    assert free_fall["x"][-1] == pytest.approx(-0.5 * 9.81 * 0.1 ** 2, rel=1e-12)  # unconnected: falls under g


def test_native_fmi3_description(builds):
    """The FMI 3.0 description: binary in the FMI 3.0 platform folder, time independent, ports annotated."""
    fmu = builds[3]["QuarterCarTire"]
    with zipfile.ZipFile(fmu) as z:
        assert "binaries/x86_64-linux/QuarterCarTire.so" in z.namelist()
    info = ModelInfo.read(fmu)
    two = ModelInfo.read(builds[2]["QuarterCarTire"])
    assert info.fmi_version == "3.0" and info.variables["time"].causality == "independent"
    assert info.ports.keys() == two.ports.keys() and info.rates == two.rates
    assert info.depends == two.depends
    assert {n: (v.causality, v.unit, v.start) for n, v in info.variables.items() if n != "time"} == \
           {n: (v.causality, v.unit, v.start) for n, v in two.variables.items()}


def test_cosim_validate_native_fmi3(builds):
    """`cosim validate` (fmpy's static checks, units declared, instantiate/initialize/step, a bit-identical
    state save/restore round trip through fmi3Get/SetFMUState) passes every FMI 3.0 quarter-car unit."""
    from cosim.fmi.validate import validate

    for name, fmu in builds[3].items():
        report = validate(fmu)
        assert (report.errors, report.advice) == ([], []), name


def test_quarter_car_native3_matches_native(builds):
    """The quarter-car scenario on the FMI 3.0 native units gives the FMI 2.0 native build's results bit for
    bit (same generated C; the FMI 3.0 run goes through the Python loop, the FMI 2.0 one through the
    compiled loop, which is bit-identical to it)."""
    a = cosim.simulate("quarter-car", runtime="native", stop_time=0.5, progress=False)
    b = cosim.simulate("quarter-car", runtime="native3", stop_time=0.5, progress=False)
    assert b.attrs["runtime"] == "native3" and list(a.columns) == list(b.columns) and len(a) == 5001
    np.testing.assert_array_equal(a.index.to_numpy(), b.index.to_numpy())
    np.testing.assert_array_equal(a.to_numpy(), b.to_numpy())
    assert a.attrs["equilibrium"] == b.attrs["equilibrium"]


def test_mixed_fmi2_and_fmi3_units(builds):
    """One scenario with the road, unsprung mass and suspension as FMI 3.0 units and the tire and sprung mass
    as FMI 2.0 units: the same results as the all-FMI 2.0 run, bit for bit."""
    a = cosim.simulate("quarter-car", runtime="native", stop_time=0.5, progress=False)
    system = load("quarter-car")
    for name, comp in system.components.items():
        stem = Path(comp.fmu).stem
        comp.fmu = str(builds[3 if name in ("road", "unsprung", "suspension") else 2][stem])
    with cosim.Execution(system, stop_time=0.5) as ex:
        versions = {n: i.fmi_version for n, i in ex.infos.items()}
        ex.initialize()
        ex.run()
        b = ex.result()
    assert versions == {"road": "3.0", "tire": "2.0", "unsprung": "3.0", "suspension": "3.0", "sprung": "2.0"}
    np.testing.assert_array_equal(a.to_numpy(), b.to_numpy())


@pytest.mark.long
def test_every_builtin_scenario_native3_matches_native(native_fmus):
    """Every unit-form unit of models/ builds as FMI 3.0, and every built-in scenario runs on the FMI 3.0
    build with the FMI 2.0 build's results bit for bit (50 macro steps each; hinges, tables, strings)."""
    from cosim.describe.scenario import builtin_names

    built, _ = build_native(unit_sources(), native_dir(3), fmi=3)
    assert sorted(p.stem for p in built) == sorted(native_fmus)
    for name in builtin_names():
        exp = load(name).experiment
        stop = exp.start_time + 50 * exp.step
        a = cosim.simulate(name, runtime="native", stop_time=stop, progress=False)
        b = cosim.simulate(name, runtime="native3", stop_time=stop, progress=False)
        assert list(a.columns) == list(b.columns) and len(a) == 51, name
        np.testing.assert_array_equal(a.to_numpy(), b.to_numpy(), err_msg=name)


def test_pool_resets_fmi3_units(builds):
    """A sweep worker's UnitPool keeps FMI 3.0 native units between runs (fmi3Reset): the second run reuses all
    five and gives the first run's results bit for bit."""
    pool = UnitPool()
    runs = []
    try:
        for _ in range(2):
            with cosim.Execution(load("quarter-car"), stop_time=0.05, runtime="native3", pool=pool) as ex:
                ex.initialize()
                ex.run()
                runs.append(ex.result())
    finally:
        pool.close()
    assert (pool.created, pool.reused) == (5, 5)
    np.testing.assert_array_equal(runs[0].to_numpy(), runs[1].to_numpy())


def test_cli_build_and_run_fmi3(builds, tmp_path, capsys):
    """`cosim build --native --fmi 3` writes FMI 3.0 FMUs; `cosim run --runtime native --fmi 3` runs them;
    --fmi 3 without the native runtime is refused with one line (exit 2)."""
    qc = Path(unit_sources()[0]).parents[1] / "quarter_car"
    assert main(["build", "--native", "--fmi", "3", "--out", str(tmp_path / "n3"), "--models", str(qc)]) == 0
    built = sorted(p.stem for p in (tmp_path / "n3").glob("*.fmu"))
    assert built == sorted(QUARTER_CAR)
    assert all(ModelInfo.read(p).fmi_version == "3.0" for p in (tmp_path / "n3").glob("*.fmu"))
    out = tmp_path / "r.csv"
    assert main(["run", "quarter-car", "--runtime", "native", "--fmi", "3", "--stop-time", "0.05",
                 "--out", str(out)]) == 0
    assert "native3 runtime" in capsys.readouterr().err
    assert main(["run", "quarter-car", "--runtime", "python", "--fmi", "3"]) == 2
    assert "--fmi 3 needs --runtime native" in capsys.readouterr().err
    assert main(["build", "--fmi", "3"]) == 2
