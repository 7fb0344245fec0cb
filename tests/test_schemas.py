"""Files cosim writes for other tools against the normative XSDs (issue 22, section 2).

* Every model description ``cosim build`` writes (pythonfmu FMI 2.0, native FMI 2.0, native FMI 3.0) validates:
  FMI 2.0 against ../shared/schemas/fmi2; FMI 3.0 against the final FMI 3.0 schema. The FMI 3.0 XSDs in
  ../shared/schemas/fmi3 are a 2018 pre-release (fmiVersion must match ``3.0-...``, ``Variable`` elements, no
  ``instantiationToken``): they reject every FMI 3.0 FMU, the Reference FMUs included (checked below), so the
  FMI 3.0 3.0.x schema that fmpy ships stands in.
* Value references are numbered from 1 (OMSimulator refuses 0 in FMI 3.0 ``dependencies``), every dependency
  names a known, and every String and Enumeration parameter has the causality, variability and initial the
  standard allows for a parameter with a start value.
* Every SSD ``cosim export --ssp`` writes (every built-in scenario; both runtimes for the quarter car)
  validates against the SSP 1.0 XSDs (inline parameter sets against the SSV schema), with identifier names
  and no empty ``ssd:Connections``; cosim reads its own scenario and component names back.
"""

from __future__ import annotations

import copy
import re
import warnings
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from cosim.describe.scenario import builtin_names, load
from cosim.describe.schemas import fmi3_schema_file, violations
from cosim.describe.ssp import SSD, SSV, SspExportWarning, export_ssp, load_ssp

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "schemas"
pytestmark = pytest.mark.skipif(not SHARED.is_dir(), reason=f"normative XSDs not found at {SHARED}")
FMI2 = SHARED / "fmi2" / "fmi2ModelDescription.xsd"
SSD_XSD = SHARED / "ssp" / "SystemStructureDescription.xsd"
SSV_XSD = SHARED / "ssp" / "SystemStructureParameterValues.xsd"
REFERENCE = ROOT.parent / "shared" / "fmus" / "reference" / "fmi3"
IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def _md(fmu: Path) -> etree._Element:
    with zipfile.ZipFile(fmu) as z:
        return etree.fromstring(z.read("modelDescription.xml"))


@pytest.fixture(scope="session")
def native3_fmus(built_fmus) -> dict[str, Path]:
    from cosim.build import unit_sources
    from cosim.build.native import build_native, native_dir

    built, _ = build_native(unit_sources(), native_dir(3), fmi=3)
    return {p.stem: p for p in built}


def test_shared_fmi3_xsd_is_a_prerelease_and_the_final_one_accepts_the_reference_fmus():
    """Why FMI 3.0 is checked against fmpy's copy: the shared one rejects the Reference FMUs' fmiVersion."""
    if not REFERENCE.is_dir():
        pytest.skip(f"Reference FMUs not found at {REFERENCE}")
    shared = SHARED / "fmi3" / "fmi3ModelDescription.xsd"
    for fmu in sorted(REFERENCE.glob("*.fmu")):
        assert any("fmiVersion" in v for v in violations(_md(fmu), shared)), fmu.name
        assert violations(_md(fmu), fmi3_schema_file()) == [], fmu.name


def _rules(root: etree._Element) -> list[str]:
    """Value references from 1; dependencies name knowns; String/Enumeration parameters with a start value as the
    standard allows them (causality parameter: variability fixed or tunable, initial exact, a start)."""
    bad = []
    v3 = root.get("fmiVersion").startswith("3")
    variables = list(root.find("ModelVariables"))
    vrs = {int(v.get("valueReference")) for v in variables}
    if min(vrs) < 1:
        bad.append(f"value reference {min(vrs)} (numbered from 1)")
    for v in variables:
        kind = etree.QName(v).localname if v3 else etree.QName(v[0]).localname
        if kind in ("String", "Enumeration") and v.get("causality") == "parameter":
            start = (v.find("Start") is not None and v.find("Start").get("value") is not None) if (
                v3 and kind == "String") else (v.get("start") if v3 else v[0].get("start")) is not None
            if v.get("variability") not in ("fixed", "tunable") or v.get("initial", "exact") != "exact" or not start:
                bad.append(f"{kind} parameter {v.get('name')}: variability={v.get('variability')}, "
                           f"initial={v.get('initial')}, start={start}")
    ms = root.find("ModelStructure")
    if v3:
        for u in ms:
            deps = [int(d) for d in (u.get("dependencies") or "").split()]
            if not {int(u.get("valueReference")), *deps} <= vrs:
                bad.append(f"{u.tag} {u.get('valueReference')}: dependencies {deps} not all value references")
    else:
        for u in ms.iter("Unknown"):
            deps = [int(d) for d in (u.get("dependencies") or "").split()]
            if not all(1 <= i <= len(variables) for i in [int(u.get("index")), *deps]):
                bad.append(f"Unknown {u.get('index')}: indices {deps} outside 1..{len(variables)}")
    return bad


def test_every_model_description_validates(built_fmus, native_fmus, native3_fmus):
    """All three builds of every unit: no schema violation, no rule broken (41 units in each native build)."""
    sets = {"python": (built_fmus, FMI2), "native": (native_fmus, FMI2), "native3": (native3_fmus, fmi3_schema_file())}
    checked = 0
    for runtime, (fmus, xsd) in sets.items():
        assert fmus, runtime
        for name, fmu in fmus.items():
            root = _md(fmu)
            assert violations(root, xsd) == [], f"{runtime} {name}"
            assert _rules(root) == [], f"{runtime} {name}"
            checked += 1
    assert checked >= len(built_fmus) + 2 * len(native_fmus) and len(native3_fmus) == len(native_fmus)


def test_a_broken_description_is_caught(native3_fmus, native_fmus):
    """Beside the valid path: the FMI 3.0 Annotations moved before ModelVariables, and a value reference 0, are
    each reported (the checks can fail)."""
    root = _md(native3_fmus["QuarterCarRoad"])
    moved = copy.deepcopy(root)
    ann = moved.find("Annotations")
    moved.remove(ann)
    moved.insert(list(moved).index(moved.find("ModelVariables")), ann)
    assert any("Annotations" in v for v in violations(moved, fmi3_schema_file()))
    zero = copy.deepcopy(_md(native_fmus["QuarterCarRoad"]))
    zero.find("ModelVariables")[0].set("valueReference", "0")
    assert "value reference 0 (numbered from 1)" in _rules(zero)


def _export(system, path: Path, runtime: str = "python") -> etree._Element:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SspExportWarning)
        export_ssp(system, path, runtime=runtime)
    with zipfile.ZipFile(path) as z:
        assert not [n for n in z.namelist() if n.endswith(".ssv")]  # parameter sets are inline
        return etree.fromstring(z.read("SystemStructure.ssd"))


def _ssd_problems(ssd: etree._Element) -> list[str]:
    bad = violations(ssd, SSD_XSD)
    for pset in ssd.iter(f"{{{SSV}}}ParameterSet"):
        bad += violations(etree.fromstring(etree.tostring(pset)), SSV_XSD)
    names = [ssd.get("name")] + [e.get("name") for e in ssd.iter(f"{{{SSD}}}System", f"{{{SSD}}}Component")]
    bad += [f"name {n!r} is not an identifier" for n in names if not IDENT.fullmatch(n)]
    bad += ["empty ssd:Connections" for c in ssd.iter(f"{{{SSD}}}Connections") if len(c) == 0]
    return bad


@pytest.mark.parametrize("scenario", builtin_names())
def test_every_exported_ssd_validates(tmp_path, monkeypatch, scenario):
    monkeypatch.setenv("COSIM_SSP_CACHE", str(tmp_path / "cache"))
    system = load(scenario)
    ssd = _export(system, tmp_path / "x.ssp")
    assert _ssd_problems(ssd) == []
    back = load_ssp(tmp_path / "x.ssp")
    assert back.name == scenario and list(back.components) == list(system.components)


def test_native_export_and_renamed_components_validate_and_read_back(tmp_path, monkeypatch, native_fmus):
    """The native quarter car validates; then the oscillator chain with component names that are not
    identifiers ('mass-1', '2nd mass'): the SSD has identifier names, cosim reads the scenario back with its own
    names and runs it bit-identically to the scenario itself."""
    import cosim
    from cosim.describe.scenario import from_dict

    monkeypatch.setenv("COSIM_SSP_CACHE", str(tmp_path / "cache"))
    assert _ssd_problems(_export(load("quarter-car"), tmp_path / "n.ssp", "native")) == []
    data = {"name": "oscillator chain 2", "experiment": {"stop_time": 0.05, "step": 1e-3, "extrapolation": 0},
            "components": {"mass-1": {"fmu": "SignalMass.fmu", "parameters": {"v0": 0.5}},
                           "2nd mass": {"fmu": "SignalSpringMass.fmu", "parameters": {"kc": 40.0}}},
            "connections": [{"from": "mass-1.v", "to": "2nd mass.v_in"}, {"from": "2nd mass.f", "to": "mass-1.f"}]}
    system = from_dict(data, tmp_path / "renamed.toml")
    ssd = _export(system, tmp_path / "r.ssp")
    assert _ssd_problems(ssd) == []
    assert [c.get("name") for c in ssd.iter(f"{{{SSD}}}Component")] == ["mass_1", "x2nd_mass"]
    back = load_ssp(tmp_path / "r.ssp")
    assert back.name == "oscillator chain 2" and list(back.components) == ["mass-1", "2nd mass"]
    a = cosim.simulate(system, progress=False)
    b = cosim.simulate(back, progress=False)
    assert list(a.columns) == list(b.columns) and (a.to_numpy() == b.to_numpy()).all()
    assert a["2nd mass.x"].abs().max() > 1e-6  # it moves


def test_the_schema_check_reports_an_empty_connections_element():
    """The export's guard can fail: an SSD with ``<ssd:Connections/>`` breaks the SSP 1.0 schema."""
    ssd = etree.fromstring(
        f'<ssd:SystemStructureDescription xmlns:ssd="{SSD}" version="1.0" name="s"><ssd:System name="s">'
        '<ssd:Connections/></ssd:System></ssd:SystemStructureDescription>')
    assert any("Connections" in v for v in violations(ssd, SSD_XSD))
    ssd.find(f"{{{SSD}}}System").remove(ssd.find(f"{{{SSD}}}System/{{{SSD}}}Connections"))
    assert violations(ssd, SSD_XSD) == []


def test_bundled_schemas_are_the_normative_ones():
    """The XSDs cosim checks its own exports against at build and export time (src/cosim/schemas) are the
    files of ../shared/schemas, byte for byte (with their license texts)."""
    from cosim.describe.schemas import HERE

    for kind in ("fmi2", "ssp"):
        bundled = sorted(p.name for p in (HERE / kind).glob("*.xsd"))
        assert bundled == sorted(p.name for p in (SHARED / kind).glob("*.xsd")), kind
        for name in bundled:
            data = (HERE / kind / name).read_bytes()
            assert data == (SHARED / kind / name).read_bytes(), f"{kind}/{name}"
            assert b"BSD" in data or b"Redistribution and use" in data, f"{kind}/{name}: license text"
