"""SSP 1.0 import/export (cosim.ssp) with real FMUs, real archives, and libcosim as an independent master.

* Round trip: the quarter car (ports, equilibrium) exported and re-imported runs bit-identically to the
  TOML scenario; a delay and a gain/offset survive exactly through the org.cosim annotation.
* Bad archives: malformed SSD (file and line named), missing FMU, zip-slip entries refused.
* libcosim (libcosimpy 0.0.6, run in a subprocess because pythonfmu 0.7 cannot re-instantiate an FMU in a
  process after its last instance was freed) loads the exported signal-only ``oscillator-chain`` and
  agrees with cosim at extrapolation order 0 (its fixed-step algorithm holds inputs constant) to 1e-12.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.errors import UserError
from cosim.scenario import load
from cosim.ssp import SspExportWarning, export_ssp, load_ssp


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_SSP_CACHE", str(tmp_path / "cache"))


def test_quarter_car_round_trip_is_bit_identical(tmp_path):
    path = tmp_path / "qc.ssp"
    with pytest.warns(SspExportWarning, match="equilibrium solve of suspension.delta, tire.delta"):
        export_ssp(load("quarter-car"), path)
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        ssd = z.read("SystemStructure.ssd").decode()
    assert {"SystemStructure.ssd", "resources/QuarterCarRoad.fmu", "resources/road.ssv"} <= names
    assert ssd.count("<ssd:Connection ") == 11  # 4 port pairs expanded into signal connections
    system = load_ssp(path)
    assert [(p.a, p.b) for p in system.ports] == [(p.a, p.b) for p in load("quarter-car").ports]
    assert system.connections == []  # the port-derived signals are re-created from the ports
    assert system.components["road"].parameters == {"kind": "sine", "amplitude": 0.01, "frequency": 2.0}
    ref = cosim.simulate("quarter-car", stop_time=0.2, progress=False)
    got = cosim.simulate(path, stop_time=0.2, progress=False)
    assert list(got.columns) == list(ref.columns) and len(got) == len(ref) == 2001
    np.testing.assert_array_equal(got.index.values, ref.index.values)
    np.testing.assert_array_equal(got.to_numpy(), ref.to_numpy())  # bit-identical
    assert got.attrs["equilibrium"] == ref.attrs["equilibrium"]
    assert got.attrs["method"] == ref.attrs["method"]


def test_delay_gain_offset_round_trip_exactly(tmp_path):
    toml = tmp_path / "d.toml"
    toml.write_text("""
name = "delayed"
[experiment]
stop_time = 0.05
step = 1e-3
extrapolation = 1
[constants]
L = 0.004
[components.mass1]
fmu = "SignalMass.fmu"
parameters = { v0 = 0.3 }
[components.mass2]
fmu = "SignalSpringMass.fmu"
substeps = 2
[[connections]]
from = "mass1.v"
to = "mass2.v_in"
delay = "L / 2"
[[connections]]
from = "mass2.f"
to = "mass1.f"
gain = 0.75
offset = 0.125
""")
    system = load(toml)
    path = tmp_path / "d.ssp"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        notes = export_ssp(system, path)
    assert notes == [str(w.message) for w in caught if w.category is SspExportWarning]
    assert len(notes) == 1 and "mass1.v -> mass2.v_in: transport delay 'L / 2' s cannot be expressed" in notes[0]
    with zipfile.ZipFile(path) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert '<ssc:LinearTransformation factor="0.75" offset="0.125"/>' in ssd
    back = load_ssp(path)
    assert [(c.source, c.target, c.gain, c.offset, c.delay) for c in back.connections] == \
        [(c.source, c.target, c.gain, c.offset, c.delay) for c in system.connections]
    assert back.constants == {"L": 0.004} and back.components["mass2"].substeps == 2
    assert (back.experiment.step, back.experiment.extrapolation, back.experiment.stop_time) == (1e-3, 1, 0.05)
    ref = cosim.simulate(system, progress=False)
    got = cosim.simulate(back, progress=False)
    np.testing.assert_array_equal(got.to_numpy(), ref.to_numpy())


def _archive(path: Path, ssd: str, extra: dict[str, bytes | str] | None = None) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        for name, data in (extra or {}).items():
            z.writestr(name, data)
    return path


HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"\n'
        '  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"\n'
        '  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="t">\n')


def test_malformed_ssd_names_file_line_and_element(tmp_path):
    bad = _archive(tmp_path / "bad.ssp", HEAD + '  <ssd:System name="t">\n    <ssd:Elements>\n'
                   '      <ssd:Component name="a" source="resources/A.fmu">\n    </ssd:Elements>\n'
                   '  </ssd:System>\n</ssd:SystemStructureDescription>\n')
    with pytest.raises(UserError) as err:
        load_ssp(bad)
    msg = str(err.value)
    assert str(bad) in msg and "SystemStructure.ssd: malformed XML at line 8" in msg and "Component" in msg
    # well-formed but incomplete: the element and its line are named
    fmu = (Path(cosim.__file__).parents[2] / "fmus" / "SignalMass.fmu")
    if not fmu.exists():
        cosim.simulate("oscillator-chain", stop_time=0.002, progress=False)  # builds it on demand
    incomplete = _archive(tmp_path / "inc.ssp", HEAD + '  <ssd:System name="t">\n    <ssd:Elements>\n'
                          '      <ssd:Component name="a" source="resources/A.fmu"/>\n    </ssd:Elements>\n'
                          '    <ssd:Connections>\n'
                          '      <ssd:Connection startElement="a" startConnector="x" endElement="a"/>\n'
                          '    </ssd:Connections>\n  </ssd:System>\n</ssd:SystemStructureDescription>\n',
                          {"resources/A.fmu": fmu.read_bytes()})
    with pytest.raises(UserError, match=r"inc\.ssp: SystemStructure\.ssd, line 10, element <ssd:Connection>: "
                                        r"missing attribute 'endConnector'"):
        load_ssp(incomplete)


def test_missing_fmu_in_archive(tmp_path):
    path = _archive(tmp_path / "nofmu.ssp", HEAD + '  <ssd:System name="t">\n    <ssd:Elements>\n'
                    '      <ssd:Component name="road" source="resources/Nope.fmu"/>\n'
                    '    </ssd:Elements>\n  </ssd:System>\n</ssd:SystemStructureDescription>\n')
    with pytest.raises(UserError, match=r"nofmu\.ssp: SystemStructure\.ssd, line 7, element <ssd:Component>: "
                                        r"component 'road': FMU 'resources/Nope\.fmu' not found in the archive"):
        load_ssp(path)
    result = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(path)], capture_output=True, text=True)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Nope.fmu" in result.stderr


@pytest.mark.parametrize("entry", ["../evil.txt", "resources/../../evil.txt", "/tmp/evil-abs.txt"])
def test_zip_slip_entry_refused(tmp_path, entry):
    path = tmp_path / "slip.ssp"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", HEAD + "</ssd:SystemStructureDescription>\n")
        info = zipfile.ZipInfo("placeholder")
        info.filename = entry  # ZipInfo() would normalise the name; set it raw like a hostile archive
        z.writestr(info, "owned")
    assert entry in zipfile.ZipFile(path).namelist()
    with pytest.raises(UserError) as err:
        load_ssp(path)
    assert str(path) in str(err.value) and repr(entry) in str(err.value) and "refused" in str(err.value)
    assert not (tmp_path / "evil.txt").exists() and not (tmp_path / "cache").exists()


def test_parameter_bindings_prefix_inline_and_types(tmp_path):
    """A hand-written SSP: one shared .ssv with a prefix, an inline set, Integer/Boolean/String values."""
    fmus = Path(cosim.__file__).parents[2] / "fmus"
    road = fmus / "QuarterCarRoad.fmu"
    if not road.exists():
        cosim.simulate("quarter-car", stop_time=1e-3, progress=False)
    ssv = ('<?xml version="1.0"?>\n<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
           'SystemStructureParameterValues" version="1.0" name="all"><ssv:Parameters>'
           '<ssv:Parameter name="road.amplitude"><ssv:Real value="0.02"/></ssv:Parameter>'
           '<ssv:Parameter name="road.kind"><ssv:String value="bump"/></ssv:Parameter>'
           '<ssv:Parameter name="other.x"><ssv:Integer value="3"/></ssv:Parameter>'
           '</ssv:Parameters></ssv:ParameterSet>\n')
    ssd = HEAD + f'''  <ssd:System name="t">
    <ssd:Elements>
      <ssd:Component name="road" source="{road.name}">
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="params/all.ssv" prefix="road."/>
          <ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="inline">
            <ssv:Parameters>
              <ssv:Parameter name="duration"><ssv:Real value="0.25"/></ssv:Parameter>
              <ssv:Parameter name="flag"><ssv:Boolean value="true"/></ssv:Parameter>
              <ssv:Parameter name="count"><ssv:Integer value="7"/></ssv:Parameter>
            </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.5" stopTime="1.5"/>
</ssd:SystemStructureDescription>
'''
    # the FMU is referenced by a path relative to the archive's folder (not inside the archive)
    (tmp_path / road.name).write_bytes(road.read_bytes())
    system = load_ssp(_archive(tmp_path / "p.ssp", ssd, {"params/all.ssv": ssv}))
    assert system.components["road"].parameters == {"amplitude": 0.02, "kind": "bump", "duration": 0.25,
                                                    "flag": True, "count": 7}
    assert Path(system.components["road"].fmu) == tmp_path / road.name
    assert (system.experiment.start_time, system.experiment.stop_time) == (0.5, 1.5)


LIBCOSIM_RUNNER = r"""
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

log_output_level(CosimLogLevel.ERROR)
path, step, n, names = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4:]
ex = CosimExecution.from_ssp_file(path, step_size=int(round(step * 1e9)))  # libcosim counts nanoseconds
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
refs = []
for name in names:
    comp, var = name.split(".", 1)
    idx = ex.slave_index_from_instance_name(comp)
    refs.append((idx, next(v.reference for v in ex.slave_variables(idx) if v.name.decode() == var)))
rows = []
for k in range(n):
    if not ex.step():
        raise SystemExit(f"libcosim step {k} failed")
    rows.append([ex.status().current_time * 1e-9] + [obs.last_real_values(i, [vr])[0] for i, vr in refs])
print(json.dumps(rows))
"""


def test_libcosim_runs_exported_signal_scenario_like_cosim(tmp_path):
    pytest.importorskip("libcosimpy")
    path = tmp_path / "osc.ssp"
    system = load("oscillator-chain")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a signal-only scenario exports without loss
        export_ssp(system, path)
    cols = ["mass1.x", "mass1.v", "mass2.x", "mass2.v", "mass2.f"]
    h, n = system.experiment.step, 200
    runner = tmp_path / "run_libcosim.py"
    runner.write_text(LIBCOSIM_RUNNER)
    out = subprocess.run([sys.executable, str(runner), str(path), repr(h), str(n), *cols],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    lib = np.array(json.loads(out.stdout))
    ours = cosim.simulate(path, stop_time=n * h, extrapolation=0, progress=False)
    assert len(ours) == n + 1
    np.testing.assert_allclose(lib[:, 0], ours.index.values[1:], rtol=0, atol=1e-12)
    scale = np.abs(ours[cols].to_numpy()).max(axis=0)
    assert np.all(scale > 1e-3)  # the oscillators do move
    diff = np.abs(lib[:, 1:] - ours[cols].to_numpy()[1:])
    assert diff.max() <= 1e-12, diff.max(axis=0)
    # cosim's default-style extrapolation (order 2) is measurably different from libcosim's hold
    ext2 = cosim.simulate(path, stop_time=n * h, extrapolation=2, progress=False)
    assert np.abs(lib[:, 1:] - ext2[cols].to_numpy()[1:]).max() > 1e-4


def test_cli_export_and_run(tmp_path):
    out = tmp_path / "qc.ssp"
    exe = [sys.executable, "-m", "cosim.cli"]
    result = subprocess.run([*exe, "export", "quarter-car", "--ssp", str(out)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "cosim: warning: equilibrium solve" in result.stderr and f"wrote {out}" in result.stdout
    result = subprocess.run([*exe, "run", str(out), "--stop-time", "0.01"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "equilibrium: suspension.delta = 0.0228410709" in result.stdout
    bad = subprocess.run([*exe, "export", "quarter-car", "--ssp", str(tmp_path / "x.zip")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "must end in .ssp" in bad.stderr and "Traceback" not in bad.stderr
