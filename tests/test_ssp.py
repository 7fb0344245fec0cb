"""SSP 1.0 import/export (cosim.describe.ssp) with real FMUs, real archives, and libcosim and Ecos as independent
masters.

* Round trip: the quarter car (ports, equilibrium) exported and re-imported runs bit-identically to the
  TOML scenario; a delay and a gain/offset survive exactly through the org.cosim annotation.
* Export binds every value cosim sets before the run (equilibrium deflections, aliases resolved), in the
  binding form both other masters apply (the forms measured in one test); what SSP cannot express is named
  in one warning each, ``--strict`` refuses it.
* Bad archives: malformed SSD (file and line named), missing FMU, zip-slip entries refused.
* libcosim (libcosimpy 0.0.6) and Ecos (ecospy 0.7.2), each in a subprocess (tests/hosts/ssp_hosts.py),
  run every exported built-in scenario without hinges like cosim at extrapolation order 0 with one step of
  lag per feedthrough stage (their fixed-step algorithm), to 1e-12.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hosts.ssp_hosts import bound_parameters, run_ecos, run_libcosim  # tests/hosts (pytest puts tests/ on the path)
from lxml import etree

import cosim
from cosim.describe.scenario import builtin_names, load
from cosim.describe.ssp import PARAMETER_SET, SspExportWarning, export_ssp, load_ssp
from cosim.errors import UserError


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_SSP_CACHE", str(tmp_path / "cache"))


def test_quarter_car_round_trip_is_bit_identical(tmp_path):
    path = tmp_path / "qc.ssp"
    with pytest.warns(SspExportWarning, match="rate input unsprung.f_bottom_rate"):
        export_ssp(load("quarter-car"), path)
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        ssd = z.read("SystemStructure.ssd").decode()
    assert {"SystemStructure.ssd", "resources/QuarterCarRoad.fmu"} <= names
    assert ssd.count("<ssd:Connection ") == 11  # 4 port pairs expanded into signal connections
    system = load_ssp(path)
    assert [(p.a, p.b) for p in system.ports] == [(p.a, p.b) for p in load("quarter-car").ports]
    assert system.connections == []  # the port-derived signals are re-created from the ports
    assert system.components["road"].parameters == {"kind": "sine", "amplitude": 0.01, "frequency": 2.0}
    assert system.components["tire"].parameters == {}  # the bound deflections are solved again, not fixed
    ref = cosim.simulate("quarter-car", stop_time=0.2, progress=False)
    got = cosim.simulate(path, stop_time=0.2, progress=False)
    assert list(got.columns) == list(ref.columns) and len(got) == len(ref) == 2001
    np.testing.assert_array_equal(got.index.values, ref.index.values)
    np.testing.assert_array_equal(got.to_numpy(), ref.to_numpy())  # bit-identical
    assert got.attrs["equilibrium"] == ref.attrs["equilibrium"]
    assert got.attrs["method"] == ref.attrs["method"]
    assert got.attrs["parameters"] == ref.attrs["parameters"]


def test_export_binds_the_solved_deflections_for_other_tools(tmp_path):
    """The values cosim's equilibrium solve sets (tire.delta, suspension.delta) are bound, exactly, with the
    scenario's parameters, on each component in one inline set named PARAMETER_SET (no .ssv files, no
    system-level binding, no prefix: the form libcosim and Ecos apply, test_binding_forms_...). A String at its
    FMU's start value (road.kind = "sine") is not bound: OMSimulator 3.0 refuses ssv:String, and every tool
    starts from that value anyway; the org.cosim annotation keeps it for cosim."""
    path = tmp_path / "qc.ssp"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SspExportWarning)
        export_ssp(load("quarter-car"), path, parameters={"road.amplitude": 0.02})
    ref = cosim.simulate("quarter-car", stop_time=1e-4, parameters={"road.amplitude": 0.02}, progress=False)
    eq = ref.attrs["equilibrium"]
    assert eq["tire.delta"] == pytest.approx(0.0310, abs=5e-5)
    assert eq["suspension.delta"] == pytest.approx(0.0228, abs=5e-5)
    bound = bound_parameters(path)
    assert bound == {"road": {"amplitude": 0.02, "frequency": 2.0},
                     "tire": {"delta": eq["tire.delta"]}, "suspension": {"delta": eq["suspension.delta"]}}
    with zipfile.ZipFile(path) as z:
        assert not [n for n in z.namelist() if n.endswith(".ssv")]
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    sets = root.findall(".//{*}ParameterSet")
    assert len(sets) == 3 and {s.get("name") for s in sets} == {PARAMETER_SET}
    assert root.find("{*}System/{*}ParameterBindings") is None
    assert all(b.get("prefix") is None for b in root.iter("{*}ParameterBinding"))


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
isolate = true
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
    assert len(notes) == 3, notes
    assert notes[0].startswith("delay mass1.v -> mass2.v_in: transport delay 'L / 2' s cannot be expressed")
    assert notes[1].startswith("rate input mass1.f_rate: cosim sets it to the slope of mass1.f over each step "
                               "(extrapolation order 1)")
    assert notes[2].startswith("substeps of mass2: 2 sub-steps per macro step")
    with zipfile.ZipFile(path) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert '<ssc:LinearTransformation factor="0.75" offset="0.125"/>' in ssd
    back = load_ssp(path)
    assert [(c.source, c.target, c.gain, c.offset, c.delay) for c in back.connections] == \
        [(c.source, c.target, c.gain, c.offset, c.delay) for c in system.connections]
    assert back.constants == {"L": 0.004} and back.components["mass2"].substeps == 2
    assert (back.components["mass1"].isolate, back.components["mass2"].isolate) == (False, True)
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


SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"


def _rebind(src: Path, out: Path, form: str, values: dict[str, dict[str, float]]) -> Path:
    """``src`` with its parameter bindings replaced by ``values`` written in ``form``: ``file-per-component``
    (resources/<component>.ssv, set named after the component: cosim's export before issue 11),
    ``inline-common`` (inline on each component, one set name: cosim's export now), ``system-ssv`` (one
    system-level .ssv with component.variable names), ``shared-prefix`` (one .ssv bound on every component
    with prefix="<component>.")."""

    def pset(name: str, params: dict[str, float]) -> etree._Element:
        ps = etree.Element(f"{{{SSV_NS}}}ParameterSet", nsmap={"ssv": SSV_NS}, version="1.0", name=name)
        plist = etree.SubElement(ps, f"{{{SSV_NS}}}Parameters")
        for k, v in params.items():
            etree.SubElement(etree.SubElement(plist, f"{{{SSV_NS}}}Parameter", name=k), f"{{{SSV_NS}}}Real",
                             value=repr(v))
        return ps

    def binding(parent: etree._Element, **attrs: str) -> etree._Element:
        bs = parent.find(f"{{{SSD_NS}}}ParameterBindings")
        if bs is None:
            bs = etree.Element(f"{{{SSD_NS}}}ParameterBindings")
            anchor = parent.find(f"{{{SSD_NS}}}Connectors")
            if anchor is None:  # the system: bindings come before its elements
                parent.find(f"{{{SSD_NS}}}Elements").addprevious(bs)
            else:
                anchor.addnext(bs)
        return etree.SubElement(bs, f"{{{SSD_NS}}}ParameterBinding", attrs)

    files: dict[str, bytes] = {}
    with zipfile.ZipFile(src) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
        fmus = {n: z.read(n) for n in z.namelist() if n.endswith(".fmu")}
    system = root.find(f"{{{SSD_NS}}}System")
    flat = {f"{c}.{k}": v for c, d in values.items() for k, v in d.items()}
    for comp in system.iter(f"{{{SSD_NS}}}Component"):
        for old in comp.findall(f"{{{SSD_NS}}}ParameterBindings"):
            comp.remove(old)
        name = comp.get("name")
        if form == "file-per-component":
            files[f"resources/{name}.ssv"] = etree.tostring(pset(name, values[name]))
            binding(comp, source=f"resources/{name}.ssv")
        elif form == "inline-common":
            etree.SubElement(binding(comp), f"{{{SSD_NS}}}ParameterValues").append(pset(PARAMETER_SET, values[name]))
        elif form == "shared-prefix":
            binding(comp, source="resources/all.ssv", prefix=f"{name}.")
    if form == "shared-prefix":
        files["resources/all.ssv"] = etree.tostring(pset(PARAMETER_SET, flat))
    elif form == "system-ssv":
        files["resources/system.ssv"] = etree.tostring(pset(PARAMETER_SET, flat))
        binding(system, source="resources/system.ssv")
    with zipfile.ZipFile(out, "w") as z:
        z.writestr("SystemStructure.ssd", etree.tostring(root, xml_declaration=True, encoding="UTF-8"))
        for name, data in {**fmus, **files}.items():
            z.writestr(name, data)
    return out


def test_binding_forms_libcosim_and_ecos_apply(tmp_path):
    """Which parameter bindings the other masters apply (docs/ssp.md), on the exported oscillator-chain
    rebound with values unlike the FMUs' start values (read back after the first step / initialization):

    * libcosim applies every component's first component-level set (inline or .ssv file, whatever its
      name) by default; it ignores system-level bindings and ``prefix``;
    * Ecos applies nothing unless initialized with a set name, then every component-level set of that name
      (so per-component sets named after their component: at most one component); it too ignores
      system-level bindings and ``prefix``.

    Only component-level sets sharing one name reach both: cosim's export (``inline-common``)."""
    src = tmp_path / "osc.ssp"
    export_ssp(load("oscillator-chain"), src)
    values = {"mass1": {"v0": 0.125, "k": 90.0}, "mass2": {"kc": 33.0, "m": 2.5}}
    names = ["mass1.v0", "mass1.k", "mass2.kc", "mass2.m"]
    bound = np.array([0.125, 90.0, 33.0, 2.5])
    start = np.array([0.0, 100.0, 50.0, 1.0])  # the FMUs' start values
    first = np.array([True, True, False, False])  # mass1's values only
    expected = {  # form: (libcosim, Ecos init(), Ecos init(PARAMETER_SET), Ecos init("mass1")): bound where True
        "file-per-component": (True, False, False, first),
        "inline-common": (True, False, True, False),
        "system-ssv": (False, False, False, False),
        "shared-prefix": (False, False, False, False),
    }
    for form, (lib_ok, ecos_default, ecos_named, ecos_mass1) in expected.items():
        ssp = _rebind(src, tmp_path / f"{form}.ssp", form, values)
        got = [run_libcosim(ssp, 1e-3, 1, names)[-1, 1:]]
        got += [run_ecos(ssp, 1e-3, 1, names, ps)[0, 1:] for ps in (None, PARAMETER_SET, "mass1")]
        for label, row, applied in zip(("libcosim", "ecos", f"ecos {PARAMETER_SET}", "ecos mass1"), got,
                                       (lib_ok, ecos_default, ecos_named, ecos_mass1)):
            np.testing.assert_array_equal(row, np.where(applied, bound, start), err_msg=f"{form}: {label}")


def _lagged(system, h: float, runtime: str = "python"):
    """``system`` with its ports expanded into connections and every connection from an output with direct
    feedthrough (ModelStructure) from a connected input delayed by one step ``h``, and the names of those
    outputs: the master libcosim and Ecos run, whose
    fixed-step algorithm reads each output after the step and sets it as an input for the next step, so
    every feedthrough stage lags one step (cosim exchanges through feedthrough within the step)."""
    import copy

    from cosim.describe.checks import read_infos
    from cosim.run.coupling.wiring import expand_ports

    lagged = copy.deepcopy(system)
    infos, problems = read_infos(lagged, runtime)
    assert not problems, problems
    lagged.connections = expand_ports(lagged, infos, []) + lagged.connections
    lagged.ports = []
    driven = {tuple(c.target.split(".", 1)) for c in lagged.connections}
    feedthrough = {f"{comp}.{out}" for comp, info in infos.items() for out in info.outputs()
                   if any((comp, i) in driven for i in info.output_depends(out))}
    for c in lagged.connections:
        if c.source in feedthrough:
            c.delay = h
    return lagged, feedthrough


SCENARIOS = {  # name: (step [s], steps)
    "oscillator-chain": (1e-3, 200),
    "quarter-car": (1e-4, 2000),
    "ship": (0.05, 400),
    "ship-taylor": (0.05, 400),
}


CASES = [pytest.param(s, "python", id=f"{s}-python") for s in SCENARIOS] + [
    pytest.param(s, "native", id=f"{s}-native", marks=() if s == "quarter-car" else pytest.mark.long)
    for s in SCENARIOS]


@pytest.mark.parametrize("scenario, runtime", CASES)
def test_libcosim_and_ecos_run_exported_scenario_like_cosim(request, tmp_path, scenario, runtime):
    """Every built-in scenario without hinges, exported (pythonfmu or native FMUs: native for the quarter car in
    the default suite, the others under ``long``) and run by libcosimpy and ecospy
    (``init(parameter_set=PARAMETER_SET)``), against cosim's Jacobi at ``extrapolation=0`` (the exported
    rate inputs stay 0: inputs held over the step, as in both tools) with one step of lag per feedthrough
    stage (:func:`_lagged`). Every recorded output agrees to 1e-12 of its range (measured <= 1e-13); the only
    difference is where each tool reads a feedthrough output: Ecos after it sets the new inputs (at the same
    time as cosim), libcosim before (its row at t holds cosim's value at t - H; the quarter car's
    feedthrough outputs depend on the inputs only). Without the lag (plain ``--extrapolation 0``) the
    quarter car differs from both tools by O(H) (one step of force lag): ratio 2 when H halves, measured
    1.9e-3 of sprung.x's range over 0.2 s at H = 0.1 ms. The three signal-only scenarios have no
    feedthrough link and agree with plain ``--extrapolation 0`` directly."""
    if runtime == "native":
        request.getfixturevalue("native_fmus")  # built fresh once per session
    h, n = SCENARIOS[scenario]
    system = load(scenario)
    path = tmp_path / f"{scenario}.ssp"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SspExportWarning)  # rate inputs (extrapolation order 2): held here
        export_ssp(system, path, runtime=runtime)
    with zipfile.ZipFile(path) as z:
        native = [b"(native runtime)" in zipfile.ZipFile(z.open(n)).read("modelDescription.xml")
                  for n in z.namelist() if n.endswith(".fmu")]
    assert native and all(native) == (runtime == "native") and any(native) == all(native)
    lagged, feedthrough = _lagged(system, h, runtime)
    ref = cosim.simulate(lagged, stop_time=n * h, extrapolation=0, progress=False, runtime=runtime)
    cols = list(ref.columns)
    span = np.ptp(ref.to_numpy(), axis=0)
    scale = np.where(span > 0, span, 1.0)
    assert np.count_nonzero(span > 1e-6) >= 2, dict(zip(cols, span))  # it moves
    lib = run_libcosim(path, h, n, cols)
    ecos = run_ecos(path, h, n, cols, PARAMETER_SET)
    assert lib.shape == (n, len(cols) + 1) and ecos.shape == (n + 1, len(cols) + 1)
    np.testing.assert_allclose(lib[:, 0], ref.index.values[1:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ecos[:, 0], ref.index.values, rtol=0, atol=1e-12)
    ours = ref.to_numpy()
    through = np.array([c in feedthrough for c in cols])
    lib_ref = np.where(through, ours[:-1], ours[1:])  # libcosim: feedthrough outputs read before the exchange
    lib_err = np.abs(lib[:, 1:] - lib_ref).max(axis=0) / scale
    ecos_err = np.abs(ecos[:, 1:] - ours).max(axis=0) / scale
    assert lib_err.max() <= 1e-12, dict(zip(cols, lib_err))
    assert ecos_err.max() <= 1e-12, dict(zip(cols, ecos_err))
    plain = cosim.simulate(system, stop_time=n * h, extrapolation=0, progress=False, runtime=runtime)[cols].to_numpy()
    lag_effect = np.abs(plain - ours).max(axis=0) / scale
    if not feedthrough:
        assert lag_effect.max() <= 1e-12, dict(zip(cols, lag_effect))
        return
    k = cols.index("sprung.x")
    assert 1e-3 < lag_effect[k] < 3e-3, lag_effect[k]
    half = cosim.simulate(system, stop_time=n * h, step=h / 2, extrapolation=0, progress=False,
                          runtime=runtime)["sprung.x"]
    half_lag = cosim.simulate(_lagged(system, h / 2, runtime)[0], stop_time=n * h, step=h / 2, extrapolation=0,
                              progress=False, runtime=runtime)["sprung.x"]
    ratio = lag_effect[k] * scale[k] / np.abs(half.to_numpy() - half_lag.to_numpy()).max()
    assert 1.8 < ratio < 2.2, ratio  # first order in H


def test_linear_transformation_applied_by_libcosim_and_ecos(tmp_path):
    """A connection gain and offset (ssc:LinearTransformation factor, offset) mean the same in both tools:
    the oscillator chain with mass1.f = 0.75 mass2.f + 0.125 N agrees with cosim at extrapolation 0 to
    1e-12 of each range (measured: libcosim 6.7e-16 N, Ecos bit for bit)."""
    system = load("oscillator-chain")
    (back,) = [c for c in system.connections if c.source == "mass2.f"]
    back.gain, back.offset = 0.75, 0.125
    path = tmp_path / "gain.ssp"
    export_ssp(system, path)
    cols = ["mass1.x", "mass1.v", "mass2.x", "mass2.v", "mass2.f"]
    h, n = 1e-3, 200
    ours = cosim.simulate(system, stop_time=n * h, extrapolation=0, progress=False)[cols].to_numpy()
    plain = cosim.simulate("oscillator-chain", stop_time=n * h, extrapolation=0, progress=False)[cols].to_numpy()
    scale = np.ptp(ours, axis=0)
    assert np.abs(ours - plain).max() > 1e-3  # the transformation matters
    lib = run_libcosim(path, h, n, cols)
    ecos = run_ecos(path, h, n, cols, PARAMETER_SET)
    assert (np.abs(lib[:, 1:] - ours[1:]).max(axis=0) / scale).max() <= 1e-12
    assert (np.abs(ecos[:, 1:] - ours).max(axis=0) / scale).max() <= 1e-12


@pytest.mark.parametrize("scenario", builtin_names())
def test_every_builtin_scenario_exports_naming_what_is_lost(tmp_path, scenario):
    """Every built-in scenario exports; each hinge is named in a warning, ``strict`` refuses exactly the
    scenarios with warnings (one line), and cosim's re-import has the same components, ports and hinges."""
    system = load(scenario)
    path = tmp_path / f"{scenario}.ssp"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SspExportWarning)
        notes = export_ssp(system, path)
    for h in system.hinges:
        assert any(n.startswith(f"hinge {h.name}: rigid joint") for n in notes), (h.name, notes)
    if system.hinges:
        assert any(n.startswith(f"method {system.experiment.method}:") for n in notes), notes
    if notes:
        with pytest.raises(UserError, match=r"SSP 1\.0 cannot carry .* to other tools \(--strict") as err:
            export_ssp(system, tmp_path / "strict.ssp", strict=True)
        assert "\n" not in str(err.value) and not (tmp_path / "strict.ssp").exists()
    else:
        export_ssp(system, tmp_path / "strict.ssp", strict=True)
    back = load_ssp(path)
    assert list(back.components) == list(system.components)
    assert [(p.a, p.b) for p in back.ports] == [(p.a, p.b) for p in system.ports]
    assert [h.name for h in back.hinges] == [h.name for h in system.hinges]
    assert {c.name: c.parameters for c in back.components.values()} == \
        {c.name: c.parameters for c in system.components.values()}


def test_cli_export_and_run(tmp_path):
    out = tmp_path / "qc.ssp"
    exe = [sys.executable, "-m", "cosim.cli"]
    result = subprocess.run([*exe, "export", "quarter-car", "--ssp", str(out)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    warned = result.stderr.strip().splitlines()
    assert [w.split(":")[2].strip() for w in warned] == [
        "rate input unsprung.f_bottom_rate", "rate input unsprung.f_top_rate", "rate input sprung.f_bottom_rate"]
    assert all(w.startswith("cosim: warning: ") for w in warned) and f"wrote {out}" in result.stdout
    result = subprocess.run([*exe, "run", str(out), "--stop-time", "0.01"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "equilibrium: suspension.delta = 0.0228410709" in result.stderr  # header lines: stderr unless a tty
    bad = subprocess.run([*exe, "export", "quarter-car", "--ssp", str(tmp_path / "x.zip")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "must end in .ssp" in bad.stderr and "Traceback" not in bad.stderr


def test_cli_export_strict_refuses_what_ssp_cannot_express(tmp_path):
    """``--strict`` exits 2 with one line naming every part SSP 1.0 cannot express and writes nothing;
    the quarter car at ``--extrapolation 0`` (rate inputs held, as other tools do) exports strictly."""
    exe = [sys.executable, "-m", "cosim.cli", "export"]
    cases = {
        "quarter-car": ["rate input unsprung.f_bottom_rate", "rate input unsprung.f_top_rate",
                        "rate input sprung.f_bottom_rate"],
        "hinge-two-mass": ["hinge joint", "method constraint"],
    }
    for scenario, parts in cases.items():
        out = tmp_path / f"{scenario}.ssp"
        res = subprocess.run([*exe, scenario, "--ssp", str(out), "--strict"], capture_output=True, text=True)
        assert res.returncode == 2 and not out.exists(), res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in res.stderr, lines
        assert f"SSP 1.0 cannot carry {'; '.join(parts)} to other tools (--strict" in lines[0], lines[0]
        res = subprocess.run([*exe, scenario, "--ssp", str(out)], capture_output=True, text=True)
        assert res.returncode == 0 and out.exists(), res.stderr
        warned = [ln for ln in res.stderr.splitlines() if ln.startswith("cosim: warning: ")]
        assert [w[len("cosim: warning: "):].split(":")[0] for w in warned] == parts
    out = tmp_path / "qc0.ssp"
    res = subprocess.run([*exe, "quarter-car", "--ssp", str(out), "--strict", "--extrapolation", "0"],
                         capture_output=True, text=True)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert load_ssp(out).experiment.extrapolation == 0


def test_export_resolves_aliases_and_overrides(tmp_path):
    """``cosim export --set ALIAS=V`` binds every parameter the alias stands for (tractor-semitrailer:
    front_axle.M3 = front_axle.m and tractor.M3), and the overridden value, not the scenario's."""
    out = tmp_path / "ts.ssp"
    res = subprocess.run([sys.executable, "-m", "cosim.cli", "export", "tractor-semitrailer", "--ssp", str(out),
                          "--set", "front_axle.M3=712.5", "--set", "vehicle.speed=25"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "cosim: warning: hinge kingpin" in res.stderr
    bound = bound_parameters(out)
    assert bound["front_axle"]["m"] == bound["tractor"]["M3"] == 712.5
    assert bound["road"]["speed"] == 25.0 and "kind" not in bound["road"]  # "sine", its start: not bound
    back = load_ssp(out)
    assert back.components["road"].parameters["kind"] == "sine"  # from the org.cosim annotation
    assert back.aliases == load("tractor-semitrailer").aliases
    assert back.components["tractor"].parameters["M3"] == 712.5


def _reference_fmu(name: str) -> Path:
    """An FMI 2.0 Reference FMU (vendored in tests/data/reference-fmus; skip if absent)."""
    from shared import reference_fmu

    fmu = reference_fmu(2, name)
    if fmu.is_file():
        return fmu
    pytest.skip(f"Reference FMU {name}.fmu not found in tests/data/reference-fmus nor ../shared/fmus/reference")


def test_typed_parameters_are_bound_with_their_types(tmp_path):
    """The Reference FMU Feedthrough with a value of every FMI 2.0 type bound: the SSD holds ssv:Real, Integer,
    Boolean and String (Enumeration as ssv:Integer, with a warning: libcosim and Ecos skip it); libcosim and
    Ecos apply them (its outputs echo its inputs after one step) and cosim re-imports them with their types."""
    fmu = _reference_fmu("Feedthrough")
    toml = tmp_path / "ft.toml"
    toml.write_text(f'''name = "feedthrough"
[experiment]
stop_time = 0.1
step = 0.01
extrapolation = 0
[components.a]
fmu = "{fmu}"
[components.a.parameters]
Float64_fixed_parameter = 1.5
Float64_continuous_input = 2.5
Int32_input = 7
Boolean_input = true
String_input = "hello <&> world"
Enumeration_input = 2
''')
    path = tmp_path / "ft.ssp"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        notes = export_ssp(load(toml), path, strict=True)  # nothing SSP cannot express
    assert len(notes) == 2 and notes[0].startswith("parameter a.String_input (String) = 'hello <&> world': bound "
                                                   "as ssv:String") and "OMSimulator 3.0" in notes[0], notes
    assert notes[1].startswith("parameter a.Enumeration_input (Enumeration) = 2: bound as ssv:Integer"), notes
    assert [str(w.message) for w in caught if w.category is SspExportWarning] == notes
    with zipfile.ZipFile(path) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    kinds = {p.get("name"): etree.QName(p[0]).localname for p in root.iter(f"{{{SSV_NS}}}Parameter")}
    assert kinds == {"Float64_fixed_parameter": "Real", "Float64_continuous_input": "Real", "Int32_input": "Integer",
                     "Boolean_input": "Boolean", "String_input": "String", "Enumeration_input": "Integer"}
    back = load_ssp(path).components["a"].parameters
    assert back == {"Float64_fixed_parameter": 1.5, "Float64_continuous_input": 2.5, "Int32_input": 7,
                    "Boolean_input": True, "String_input": "hello <&> world", "Enumeration_input": 2}
    assert [type(back[k]) for k in ("Int32_input", "Boolean_input", "String_input")] == [int, bool, str]
    names = ["a.Float64_fixed_parameter", "a.Float64_continuous_output", "a.Int32_output:Integer",
             "a.Boolean_output:Boolean", "a.String_output:String"]
    expected = [1.5, 2.5, 7, True, "hello <&> world"]
    assert list(run_libcosim(path, 0.01, 1, names)[-1, 1:]) == expected
    assert list(run_ecos(path, 0.01, 1, names, PARAMETER_SET)[-1, 1:]) == expected
    ours = cosim.simulate(path, stop_time=0.01, progress=False)
    assert ours["a.Float64_continuous_output"].iloc[-1] == 2.5
    # the SSP 1.0 form ssv:Enumeration (item name): cosim applies it; libcosim aborts, Ecos refuses the archive
    enum = tmp_path / "enum.ssp"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(enum, "w") as z:
        for name in src.namelist():
            data = src.read(name)
            if name == "SystemStructure.ssd":
                tree = etree.fromstring(data)
                (p,) = [p for p in tree.iter(f"{{{SSV_NS}}}Parameter") if p.get("name") == "Enumeration_input"]
                p[0].tag, p[0].attrib["value"] = f"{{{SSV_NS}}}Enumeration", "Option 2"
                data = etree.tostring(tree)
            z.writestr(name, data)
    assert load_ssp(enum).components["a"].parameters["Enumeration_input"] == "Option 2"
    got = cosim.simulate(enum, stop_time=0.01, outputs=["a.Enumeration_output"], progress=False)
    assert list(got["a.Enumeration_output"]) == [2, 2]
    with pytest.raises(AssertionError, match=r"exit -6\).*ssp_parser\.cpp"):
        run_libcosim(enum, 0.01, 1, names)
    with pytest.raises(AssertionError, match="Unknown XML node in ssv:Parameter"):
        run_ecos(enum, 0.01, 1, names, PARAMETER_SET)


def test_typed_connections_run_in_libcosim_and_ecos_like_cosim(tmp_path):
    """Integer, Boolean, String and Real connections between Reference FMUs (Stair's Integer counter into
    Feedthrough a, a's typed outputs into Feedthrough b) run in all three masters, exactly, with the known lag:
    cosim (``extrapolation=0``) passes the counter through a into b within the exchange; Ecos and libcosim
    lag one step per feedthrough stage (b's copy of the counter one row late in Ecos), and libcosim reports
    a feedthrough output as read before the exchange (one more row). The counter steps 1 -> 5. What libcosim
    and Ecos refuse is left out of the SSD with a warning each and kept for cosim: an Integer to Real and an
    Enumeration connection."""
    stair, ft = _reference_fmu("Stair"), _reference_fmu("Feedthrough")
    toml = tmp_path / "typed.toml"
    toml.write_text(f'''name = "typed"
[experiment]
stop_time = 4.0
step = 0.5
extrapolation = 0
[components.stair]
fmu = "{stair}"
[components.a]
fmu = "{ft}"
parameters = {{ Boolean_input = true, String_input = "a to b", Enumeration_input = 2, Float64_continuous_input = 0.25 }}
[components.b]
fmu = "{ft}"
[[connections]]
from = "stair.counter"
to = "a.Int32_input"
[[connections]]
from = "a.Int32_output"
to = "b.Int32_input"
[[connections]]
from = "a.Boolean_output"
to = "b.Boolean_input"
[[connections]]
from = "a.String_output"
to = "b.String_input"
[[connections]]
from = "a.Float64_continuous_output"
to = "b.Float64_continuous_input"
[[connections]]
from = "a.Int32_output"
to = "b.Float64_discrete_input"
[[connections]]
from = "a.Enumeration_output"
to = "b.Enumeration_input"
''')
    system = load(toml)
    path = tmp_path / "typed.ssp"
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        notes = export_ssp(system, path)
    assert [n.split(":")[0] for n in notes] == ["connection a.Int32_output -> b.Float64_discrete_input",
                                                "connection a.Enumeration_output -> b.Enumeration_input",
                                                "parameter a.String_input (String) = 'a to b'",
                                                "parameter a.Enumeration_input (Enumeration) = 2"], notes
    with zipfile.ZipFile(path) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    assert len(root.findall(".//{*}Connection")) == 5
    back = load_ssp(path)
    assert [(c.source, c.target) for c in back.connections] == [(c.source, c.target) for c in system.connections][:5] \
        + [("a.Int32_output", "b.Float64_discrete_input"), ("a.Enumeration_output", "b.Enumeration_input")]
    cols = ["stair.counter", "a.Int32_output", "b.Int32_output", "b.Boolean_output", "b.String_output",
            "b.Float64_continuous_output"]
    kinds = ["Integer", "Integer", "Integer", "Boolean", "String", "Real"]
    ours = cosim.simulate(path, outputs=cols, progress=False)
    assert list(ours["stair.counter"]) == [1, 1, 2, 2, 3, 3, 4, 4, 5]
    full = cosim.simulate(path, outputs=["b.Float64_discrete_output", "b.Enumeration_output"], progress=False)
    assert list(full["b.Float64_discrete_output"]) == list(map(float, ours["a.Int32_output"]))  # kept for cosim
    assert set(full["b.Enumeration_output"]) == {2}
    names = [f"{c}:{k}" for c, k in zip(cols, kinds)]
    lib = run_libcosim(path, 0.5, 8, names)
    ecos = run_ecos(path, 0.5, 8, names, PARAMETER_SET)
    rows = [list(r) for r in ours[cols].itertuples(index=False)]
    rows = ours[cols].to_numpy(dtype=object)

    def shifted(lags: list[int], first: int) -> list[list]:
        """cosim's rows from ``first`` on, column j taken ``lags[j]`` rows earlier (the initial row before t0)."""
        return [[rows[max(i - lag, 0)][j] for j, lag in enumerate(lags)] for i in range(first, len(rows))]

    # one step of lag per feedthrough stage: b's Integer input comes through a's feedthrough (Ecos: 1 row);
    # libcosim also reads each feedthrough output before the exchange (one more row), the counter at its time
    assert [list(r[1:]) for r in ecos] == shifted([0, 0, 1, 0, 0, 0], 0)
    assert [list(r[1:]) for r in lib] == shifted([0, 1, 2, 1, 1, 1], 1)
    assert [r[3] for r in ecos] != [r[2] for r in rows]  # the lag is there: b's counter copy is late in Ecos


def test_input_table_is_named_and_packed_for_cosim(tmp_path):
    """A scenario ``input`` table (signals over time) has no SSP 1.0 form: the export names it in a warning
    (``--strict`` refuses it, exit 2), packs the CSV for cosim, and the re-imported archive runs exactly like
    the scenario file."""
    ft = _reference_fmu("Feedthrough")
    (tmp_path / "drive.csv").write_text("time,a.Float64_continuous_input,a.Int32_input\n0,0,1\n0.5,2,3\n1,1,5\n")
    toml = tmp_path / "table.toml"
    toml.write_text(f'''name = "table"
input = "drive.csv"
[experiment]
stop_time = 1.0
step = 0.1
[components.a]
fmu = "{ft}"
''')
    path = tmp_path / "table.ssp"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SspExportWarning)
        notes = export_ssp(load(toml), path)
    assert len(notes) == 1 and notes[0].startswith("input table drive.csv: signals over time"), notes
    with zipfile.ZipFile(path) as z:
        assert z.read("resources/drive.csv") == (tmp_path / "drive.csv").read_bytes()
    cols = ["a.Float64_continuous_output", "a.Int32_output"]
    ref = cosim.simulate(toml, outputs=cols, progress=False)
    got = cosim.simulate(path, outputs=cols, progress=False)
    assert ref["a.Float64_continuous_output"].iloc[5] == 2.0 and ref["a.Int32_output"].iloc[-1] == 5
    assert got.equals(ref)
    res = subprocess.run([sys.executable, "-m", "cosim.cli", "export", str(toml), "--ssp", str(tmp_path / "x.ssp"),
                          "--strict"], capture_output=True, text=True)
    assert res.returncode == 2 and "cannot carry input table drive.csv to other tools" in res.stderr, res.stderr


def test_ssp_content_cosim_ignores_is_warned_about_by_name(tmp_path):
    """An exported archive loads without the warning; geometry, a signal dictionary and a foreign annotation
    added to its SSD (all SSP 1.0 content cosim reads nothing from) give one warning naming each."""
    from cosim.describe.ssp import SspIgnoredWarning

    src = tmp_path / "osc.ssp"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SspExportWarning)
        export_ssp(load("oscillator-chain"), src)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SspIgnoredWarning)
        load_ssp(src)  # cosim's own export: nothing ignored
    with zipfile.ZipFile(src) as z:
        members = {n: z.read(n) for n in z.namelist()}
    root = etree.fromstring(members["SystemStructure.ssd"])
    ssd = "http://ssp-standard.org/SSP1/SystemStructureDescription"
    ssc = "http://ssp-standard.org/SSP1/SystemStructureCommon"
    system = root.find(f"{{{ssd}}}System")
    for comp in system.find(f"{{{ssd}}}Elements"):
        etree.SubElement(comp, f"{{{ssd}}}ElementGeometry", x1="0", y1="0", x2="1", y2="1")
    etree.SubElement(system, f"{{{ssd}}}SignalDictionaries")
    notes = etree.SubElement(etree.SubElement(root, f"{{{ssd}}}Annotations"), f"{{{ssc}}}Annotation",
                             type="org.example.layout")
    etree.SubElement(notes, "layout")
    members["SystemStructure.ssd"] = etree.tostring(root)
    out = tmp_path / "decorated.ssp"
    with zipfile.ZipFile(out, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    with pytest.warns(SspIgnoredWarning) as caught:
        load_ssp(out)
    assert len(caught) == 1
    assert str(caught[0].message) == (f"{out}: SSP content cosim ignores: ssd:ElementGeometry (2), "
                                      "ssd:SignalDictionaries, ssd:Annotation type='org.example.layout'")
