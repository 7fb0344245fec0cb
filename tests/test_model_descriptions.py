"""Model descriptions of every FMU that ``cosim build`` and ``cosim build --native`` produce (issue 11, item 4):

* the FMI 2.0 rules, read from the XML: outputs ``initial="calculated"`` without a start value, parameters and
  inputs with one; ModelStructure lists exactly the outputs (dependencies on inputs only, CS knowns) and the
  initial unknowns (dependencies on inputs and initial="exact" variables only), no Derivatives (no state or
  derivative variables are exposed); generationTool names cosim; needsExecutionTool true for pythonfmu,
  false for native; both runtimes carry the same description but for those two attributes; fmpy validates;
* the declared dependencies cover what the FMUs do: every known perturbed, an output that changes must list it;
* the FMU Compliance Checker on every pythonfmu FMU (libpython preloaded): 0 warnings, 0 errors; without
  libpython the checker cannot load one (what needsExecutionTool="true" says); a defective copy is counted;
* the master reads output values after initialization (no start values to trust).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import fmucheck
import pytest
from fmpy.validation import validate_fmu
from fmucheck import FMUCHECK

import cosim
from cosim.errors import FmuError
from cosim.fmi.unit import ModelInfo, Unit


def _root(path: Path) -> ET.Element:
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def _rules(path: Path, runtime: str) -> list[str]:
    """Every FMI 2.0 model-description rule of issue 11 that ``path`` breaks (empty: none)."""
    root = _root(path)
    bad: list[str] = []
    svs = list(root.find("ModelVariables"))
    index = {i + 1: sv for i, sv in enumerate(svs)}
    outputs = [i for i, sv in index.items() if sv.get("causality") == "output"]
    exact = {i for i, sv in index.items() if sv.get("initial") == "exact" or (
        sv.get("causality") == "parameter" and sv.get("initial") is None)}
    inputs = {i for i, sv in index.items() if sv.get("causality") == "input"}
    for sv in svs:
        typed = sv[0]
        name = sv.get("name")
        if sv.get("causality") == "output":
            if sv.get("initial") != "calculated" or "start" in typed.attrib:
                bad.append(f"output {name}: initial={sv.get('initial')!r}, start={typed.get('start')!r}")
        elif sv.get("causality") in ("parameter", "input") and "start" not in typed.attrib:
            bad.append(f"{sv.get('causality')} {name} has no start value")
        if typed.get("derivative") is not None:
            bad.append(f"{name} declares a derivative (no state variables are exposed)")
    ms = root.find("ModelStructure")
    if ms.find("Derivatives") is not None:
        bad.append("ModelStructure/Derivatives present without state derivative variables")

    def unknowns(tag: str, knowns: set[int]) -> None:
        listed = [] if ms.find(tag) is None else list(ms.find(tag))
        got = [int(u.get("index")) for u in listed]
        if got != outputs:
            bad.append(f"{tag} lists {got}, expected the outputs {outputs}")
        for u in listed:
            deps = u.get("dependencies")
            if deps is None:
                bad.append(f"{tag} {u.get('index')}: no dependencies attribute")
                continue
            ids = [int(d) for d in deps.split()]
            if ids != sorted(set(ids)) or not set(ids) <= knowns:
                bad.append(f"{tag} {u.get('index')}: dependencies {ids} not sorted or not knowns {sorted(knowns)}")
            kinds = u.get("dependenciesKind")
            if kinds is not None and len(kinds.split()) != len(ids):
                bad.append(f"{tag} {u.get('index')}: dependenciesKind length differs from dependencies")

    unknowns("Outputs", inputs)
    unknowns("InitialUnknowns", inputs | exact)
    tool = root.get("generationTool", "")
    if tool != f"cosim {cosim.__version__} ({runtime} runtime)":
        bad.append(f"generationTool {tool!r}")
    if root.find("CoSimulation").get("needsExecutionTool") != ("true" if runtime == "python" else "false"):
        bad.append(f"needsExecutionTool {root.find('CoSimulation').get('needsExecutionTool')!r} for {runtime}")
    bad += [f"fmpy: {p}" for p in validate_fmu(str(path))]
    return bad


def test_every_built_fmu_follows_the_model_description_rules(built_fmus, native_fmus):
    assert len(built_fmus) >= 40 and len(native_fmus) >= 39
    broken = {f"{runtime}/{name}": problems for runtime, fmus in (("python", built_fmus), ("native", native_fmus))
              for name, path in fmus.items() if (problems := _rules(path, runtime))}
    assert not broken, broken


def test_both_runtimes_carry_the_same_description(built_fmus, native_fmus):
    """Apart from generationTool, generationDateAndTime and needsExecutionTool the XML is the same."""
    def canonical(path: Path) -> str:
        root = _root(path)
        root.attrib.pop("generationTool")
        root.find("CoSimulation").attrib.pop("needsExecutionTool")
        for el in root.iter():
            el.text = el.tail = None  # indentation
        return ET.tostring(root, encoding="unicode")

    for name, native in native_fmus.items():
        assert canonical(built_fmus[name]) == canonical(native), name


# ---------------------------------------------------------------------------------------------- measured
def _choices(description: str) -> list[str]:
    m = re.search(r"; one of (.+)$", description)
    return [c.strip() for c in m.group(1).split(",")] if m else []


def _perturbed(var) -> list:
    """Values to try for a known, in order (the first one the FMU accepts is used)."""
    if var.type == "String":
        return [c for c in _choices(var.description) if c != var.start]
    x = float(var.start)
    return [x * 1.25 + 0.5, x * 0.75 - 0.5, 0.5 * x, x + 1e-3]


class _Probe:
    """One FMU, instantiated afresh per probe: output values after initialization and after setting an input."""

    def __init__(self, path: Path) -> None:
        self.info = ModelInfo.read(path)
        self.outputs = [n for n in self.info.outputs() if self.info.variables[n].type == "Real"]

    def values(self, known: dict | None = None, later: dict | None = None) -> dict[str, float]:
        unit = Unit(self.info.path, "probe", self.info)
        try:
            unit.setup(0.0)
            unit.enter_initialization()
            for n, v in (known or {}).items():
                unit.set_value(n, v)
            unit.exit_initialization()
            for n, v in (later or {}).items():  # an input at the first communication point
                unit.set_value(n, v)
            return {n: unit.get_value(n) for n in self.outputs}
        finally:
            unit.terminate()
            unit.free()


def _changed(a: dict[str, float], b: dict[str, float]) -> set[str]:
    return {n for n in a if not (a[n] == b[n] or (math.isnan(a[n]) and math.isnan(b[n])))}


def _undeclared(path: Path) -> tuple[list[str], int, int]:
    """(outputs that change with a known they do not list, knowns probed, knowns for which the FMU refused
    every perturbed value)."""
    probe = _Probe(path)
    info = probe.info
    root = _root(path)
    names = [sv.get("name") for sv in root.find("ModelVariables")]
    listed = {tag: {names[int(u.get("index")) - 1]: {names[int(d) - 1] for d in u.get("dependencies", "").split()}
                    for u in root.find(f"ModelStructure/{tag}")} for tag in ("Outputs", "InitialUnknowns")}
    base = probe.values()
    wrong, probed, refused = [], 0, 0
    knowns = [v for v in info.variables.values() if v.causality in ("parameter", "input")]
    for var in knowns:
        if var.type == "String" and not _choices(var.description):
            continue  # a free string (a data file path): no other valid value to try
        for value in _perturbed(var):
            try:
                got = probe.values({var.name: value})
            except FmuError:
                continue  # out of the parameter's range: try the next value
            probed += 1
            wrong += [f"InitialUnknowns {o} <- {var.name}" for o in _changed(base, got)
                      if var.name not in listed["InitialUnknowns"][o]]
            if var.causality == "input":
                moved = _changed(base, probe.values(later={var.name: value}))
                wrong += [f"Outputs {o} <- {var.name}" for o in moved if var.name not in listed["Outputs"][o]]
            break
        else:
            refused += 1
    return wrong, probed, refused


def test_declared_dependencies_cover_what_the_fmus_do(native_fmus, built_fmus):
    """Every parameter, choice and input of every native FMU (the descriptions are the pythonfmu ones, see
    above) and of the Python-only FaultInjector is perturbed in its own fresh instance: an output whose value
    after initialization changes must list that known in InitialUnknowns, and an output that changes when an
    input is set at the first communication point must list it in Outputs. Listing more is allowed (the
    standard's dependencies are an upper bound). Measured: 746 knowns probed, each accepted a perturbed value;
    not probed: the 3 free string parameters (data file paths of BalloonWind and TsRoad)."""
    fmus = {**native_fmus, "FaultInjector": built_fmus["FaultInjector"]}
    wrong, probed, refused = {}, 0, 0
    for name, path in fmus.items():
        w, p, r = _undeclared(path)
        probed, refused = probed + p, refused + r
        if w:
            wrong[name] = w
    assert not wrong, wrong
    assert probed >= 500 and refused == 0, (probed, refused)


def test_master_reads_outputs_after_initialization(built_fmus):
    """No output carries a start value; the quarter car's first row shows the static suspension force
    (the sprung weight m g, 6.808 N, where the old XML declared 0) from the FMU after initialization."""
    info = ModelInfo.read(built_fmus["QuarterCarSuspension"])
    assert all(info.variables[n].start is None for n in info.outputs())
    df = cosim.simulate("quarter-car", stop_time=1e-3, step=1e-3, progress=False)
    sprung = ModelInfo.read(built_fmus["QuarterCarSprung"])
    weight = float(sprung.variables["m"].start) * float(sprung.variables["g"].start)
    assert df["suspension.f_top"].iloc[0] == pytest.approx(weight, rel=1e-9)
    assert df["suspension.f_top"].iloc[0] == pytest.approx(6.808, abs=5e-4)


# ---------------------------------------------------------------------------------------------- fmuCheck
needs_fmucheck = pytest.mark.skipif(not FMUCHECK.is_file(), reason=f"FMU Compliance Checker not found at "
                                                                    f"{FMUCHECK} (set COSIM_FMUCHECK)")


@needs_fmucheck
def test_every_python_fmu_passes_the_fmu_compliance_checker(built_fmus, tmp_path):
    """``fmuCheck.linux64 -k cs`` with this interpreter's libpython preloaded (fmucheck.python_host_env): 0
    warnings, 0 errors, 0 messages of the FMU, results written, for every FMU of ``cosim build``."""
    env = fmucheck.python_host_env()
    failures = {}
    for name, path in built_fmus.items():
        counts, problem = fmucheck.check(path, tmp_path / name, env)
        if problem:
            failures[name] = f"warnings, errors, FMU-reported = {counts}: {problem}"
    assert not failures, failures


@needs_fmucheck
def test_python_fmu_needs_its_execution_tool(built_fmus, native_fmus, tmp_path):
    """needsExecutionTool="true" is the truth: without libpython preloaded the checker cannot even load the
    pythonfmu binary (undefined Python symbols), while the native build of the same unit passes."""
    env = {"PATH": fmucheck.python_host_env()["PATH"]}
    counts, problem = fmucheck.check(built_fmus["SignalMass"], tmp_path / "python", env)
    assert problem.startswith("fatal error") and "undefined symbol: _Py" in problem, problem
    assert fmucheck.check(native_fmus["SignalMass"], tmp_path / "native", env) == ((0, 0, 0), "")


@needs_fmucheck
def test_compliance_checker_counts_a_defective_copy(native_fmus, tmp_path):
    """The parsing above can fail: outputs turned back into initial="exact" without start values (the old
    description) give one checker error per output."""
    src = native_fmus["QuarterCarSuspension"]
    bad = tmp_path / "QuarterCarSuspension.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'initial="calculated"', b'initial="exact"')
            zout.writestr(item, data)
    counts, problem = fmucheck.check(bad, tmp_path / "work")
    assert counts[:2] == (0, 4) and problem, (counts, problem)
