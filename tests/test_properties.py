"""Property-based tests (hypothesis) over scenario descriptions, with the real native FMUs of the signal
oscillators (``SignalMass``, ``SignalSpringMass``).

* Random valid systems (1 to 3 coupled oscillator pairs, random masses, stiffnesses, dampings, initial
  conditions, method and extrapolation) run, and agree with the exact solution of the monolithic linear
  system (matrix exponential) over 0.2 s at H = 1 ms to omega H of the motion's scale, omega the pair's
  fastest eigenvalue magnitude [rad/s] (at least 1e-3): the velocity input ``v_in`` has no rate input, so the
  coupling is first order in omega H. Measured error / (omega H) at most 0.68 over 300 pairs drawn with half of
  the parameters at the range ends (the worst: m1 = 0.5 kg, kc = 100 N/m, Jacobi, 1.02e-2 of the scale at
  omega = 15 rad/s, above the fixed 1e-2 this test had).
* Random invalid ones (a valid one with one fault) are refused with one line naming the fault.
* Fuzz runs of the TOML and SSP loaders and of the model-description reader (``@pytest.mark.long``,
  ``make test-long``): any input gives a System (a ModelInfo) or a :class:`~cosim.errors.UserError`, never
  another exception.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

import cosim
from cosim.describe.scenario import from_dict
from cosim.errors import UserError
from cosim.run.execution import Execution

STOP, STEP = 0.2, 1e-3
PROPS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def oscillator(draw, coupled: bool) -> dict:
    p = {"m": draw(st.floats(0.5, 5.0)), "k": draw(st.floats(0.0, 200.0)), "c": draw(st.floats(0.0, 2.0)),
         "x0": draw(st.floats(-0.1, 0.1)), "v0": draw(st.floats(-0.5, 0.5))}
    if coupled:
        p["kc"] = draw(st.floats(0.0, 100.0))
    return p


@st.composite
def systems(draw) -> dict:
    """A scenario dict: n pairs (a_i: SignalMass, b_i: SignalSpringMass) coupled by their spring."""
    n = draw(st.integers(1, 3))
    comps, conns = {}, []
    for i in range(n):
        a, b = draw(oscillator(False)), draw(oscillator(True))
        b["s0"] = b["x0"] - a["x0"]  # the coupling spring starts relaxed at the initial positions
        comps[f"a{i}"] = {"fmu": "SignalMass.fmu", "parameters": a}
        comps[f"b{i}"] = {"fmu": "SignalSpringMass.fmu", "parameters": b}
        conns += [{"from": f"a{i}.v", "to": f"b{i}.v_in"}, {"from": f"b{i}.f", "to": f"a{i}.f"}]
    method = draw(st.sampled_from(["jacobi", "gauss-seidel"]))
    return {"name": "random", "experiment": {"stop_time": STOP, "step": STEP, "method": method,
                                             "extrapolation": draw(st.integers(1, 3))},
            "components": comps, "connections": conns}


def pair_matrix(a: dict, b: dict) -> np.ndarray:
    """The monolithic system matrix of one pair: y = [x1, v1, x2, v2, s], s' = v2 - v1, the spring force kc s on
    mass 1 (SI units)."""
    kc = b["kc"]
    return np.array([[0, 1, 0, 0, 0],
                     [-a["k"] / a["m"], -a["c"] / a["m"], 0, 0, kc / a["m"]],
                     [0, 0, 0, 1, 0],
                     [0, 0, -b["k"] / b["m"], -b["c"] / b["m"], -kc / b["m"]],
                     [0, -1, 0, 1, 0]])


def exact(a: dict, b: dict, t: np.ndarray) -> np.ndarray:
    """x1(t), x2(t) of one pair [m], by the matrix exponential of :func:`pair_matrix`."""
    A = pair_matrix(a, b)
    y0 = np.array([a["x0"], a["v0"], b["x0"], b["v0"], b["s0"]])
    return np.array([(expm(A * ti) @ y0)[[0, 2]] for ti in t])


def run(data: dict, base: Path):
    system = from_dict(data, base / "random.toml")
    with Execution(system, runtime="native") as ex:
        ex.initialize()
        ex.run()
        return ex.result()


@PROPS
@given(data=systems())
def test_random_valid_systems_run_and_match_the_exact_solution(native_fmus, data):
    df = run(data, Path(native_fmus["SignalMass"]).parent)
    assert len(df) == round(STOP / STEP) + 1 and np.all(np.isfinite(df.values))
    t = df.index.values[::20]
    for i in range(len(data["components"]) // 2):
        a, b = data["components"][f"a{i}"]["parameters"], data["components"][f"b{i}"]["parameters"]
        ref = exact(a, b, t)
        scale = max(1e-3, np.max(np.abs(ref)))
        got = np.column_stack([df[f"a{i}.x"].values[::20], df[f"b{i}.x"].values[::20]])
        omega = np.max(np.abs(np.linalg.eigvals(pair_matrix(a, b))))  # rad/s: the first-order coupling error's scale
        assert np.max(np.abs(got - ref)) <= max(1e-3, omega * STEP) * scale, (i, np.max(np.abs(got - ref)) / scale,
                                                                               omega * STEP)
    assert df.attrs["parameters"]["a0.m"] == data["components"]["a0"]["parameters"]["m"]


def _fault(kind: str, data: dict, draw) -> str:
    """Put one fault of ``kind`` into ``data``; return the text the error message must contain."""
    comps = data["components"]
    name = draw(st.sampled_from(sorted(comps)))
    params = comps[name]["parameters"]
    if kind == "negative mass":
        params["m"] = -draw(st.floats(0.0, 10.0))
        return f"parameter {name}.m = "
    if kind == "negative stiffness":
        params["k"] = -draw(st.floats(1e-6, 1e3))
        return f"parameter {name}.k = "
    if kind == "non-finite":
        params["c"] = draw(st.sampled_from([math.inf, -math.inf, math.nan]))
        return f"{name}.c"
    if kind == "unknown parameter":
        params["stiffnes"] = 1.0
        return "stiffnes"
    if kind == "missing FMU":
        comps[name]["fmu"] = "NoSuchUnit.fmu"
        return "NoSuchUnit.fmu"
    if kind == "unknown component":
        data["connections"][0]["from"] = "ghost.v"
        return "ghost"
    if kind == "unknown variable":
        data["connections"][0]["to"] = "b0.nothing"
        return "nothing"
    if kind == "two sources":
        data["connections"].append({"from": "b0.v", "to": "b0.v_in"})  # same unit: only the fault
        return "b0.v_in"
    if kind == "bad step":
        data["experiment"]["step"] = draw(st.sampled_from([0.0, -1e-3]))
        return "step"
    if kind == "stop before start":
        data["experiment"]["start_time"] = STOP + 1.0
        return "stop time"
    if kind == "bad substeps":
        comps[name]["substeps"] = 0
        return f"components.{name}.substeps"
    if kind == "non-finite gain":
        data["connections"][0]["gain"] = math.inf
        return "connections[0].gain"
    if kind == "unknown field":
        data["solver"] = "rk45"
        return "'solver'"
    raise AssertionError(kind)


FAULTS = ["negative mass", "negative stiffness", "non-finite", "unknown parameter", "missing FMU",
          "unknown component", "unknown variable", "two sources", "bad step", "stop before start", "bad substeps",
          "non-finite gain", "unknown field"]


@PROPS
@given(data=systems(), kind=st.sampled_from(FAULTS), draw=st.data())
def test_random_invalid_systems_are_refused_naming_the_fault(native_fmus, data, kind, draw):
    expect = _fault(kind, data, draw.draw)
    with pytest.raises(UserError) as err:
        run(data, Path(native_fmus["SignalMass"]).parent)
    message = str(err.value)
    assert "\n" not in message and expect in message, (kind, message)


# ------------------------------------------------------------------------------------------- fuzz (long)
KEYS = ["name", "description", "plot", "experiment", "components", "ports", "connections", "equilibrium", "outputs",
        "constants", "hinges", "aliases", "fmu", "parameters", "substeps", "isolate", "connect", "from", "to", "gain",
        "offset", "delay", "unknowns", "residuals", "guess", "tolerance", "hold", "start_time", "stop_time", "step",
        "method", "extrapolation", "forcing_period", "a", "b", "axes", "stiffness", "damping", "mode", "component",
        "point", "force", "inverse_mass"]
SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 20, 10 ** 20), st.floats(), st.text(max_size=8),
                    st.sampled_from(["a.b", "x.y", "sprung.m", "SignalMass.fmu"]))
VALUES = st.recursive(SCALARS, lambda ch: st.one_of(
    st.lists(ch, max_size=4), st.dictionaries(st.one_of(st.sampled_from(KEYS), st.text(max_size=5)), ch, max_size=5)),
    max_leaves=25)
FUZZ = settings(max_examples=1500, deadline=None, suppress_health_check=list(HealthCheck))


@pytest.mark.long
@FUZZ
@given(data=st.dictionaries(st.sampled_from(KEYS[:12]), VALUES, max_size=8))
def test_fuzz_scenario_dicts_give_a_system_or_a_user_error(data):
    data = {k: v for k, v in data.items() if v is not None}
    try:
        from_dict(data, Path("fuzz.toml"))
    except UserError:
        pass


@pytest.mark.long
@FUZZ
@given(text=st.one_of(st.text(max_size=300),
                      st.lists(st.sampled_from(["[components.a]", 'fmu = "A.fmu"', "[[connections]]", 'from = "a.y"',
                                                "to = 1", "[experiment]", "step = inf", "stop_time = -1", "x = [[[1]]]",
                                                "parameters = { m = nan }", "[aliases]", '"v" = ["a.b"]', "= =",
                                                "[[ports]]", "connect = [1, 2]", "\x00", "substeps = 0"]),
                               max_size=12).map("\n".join)))
def test_fuzz_toml_files_give_a_system_or_a_user_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("toml") / "fuzz.toml"
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    try:
        cosim.load(str(path))
    except UserError:
        pass


SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
ATTRS = st.one_of(st.text(alphabet="abcxyz.0123-e/", max_size=8),
                  st.sampled_from(["m", "m.x", "resources/m.fmu", "1e309", "nan", "x.fmu", "../x.fmu"]))


@st.composite
def ssp_archives(draw) -> bytes:
    comps = "".join(f'<ssd:Component name="{draw(ATTRS)}" source="{draw(ATTRS)}"/>'
                    for _ in range(draw(st.integers(0, 3))))
    conns = "".join(f'<ssd:Connection startElement="{draw(ATTRS)}" startConnector="{draw(ATTRS)}" '
                    f'endElement="{draw(ATTRS)}" endConnector="{draw(ATTRS)}"/>'
                    for _ in range(draw(st.integers(0, 3))))
    ann = draw(st.one_of(st.none(), VALUES))
    ann_xml = "" if ann is None else (
        '<ssd:Annotations><ssc:Annotation xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
        'type="org.cosim"><cosim:Scenario xmlns:cosim="urn:org.cosim:ssp:1">'
        + json.dumps(ann).replace("&", "&amp;").replace("<", "&lt;") + "</cosim:Scenario></ssc:Annotation>"
        "</ssd:Annotations>")
    exp = draw(st.sampled_from(["", '<ssd:DefaultExperiment startTime="0" stopTime="x"/>',
                                '<ssd:DefaultExperiment startTime="1" stopTime="0.5"/>']))
    ssd = (f'<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="{SSD_NS}" version="1.0" name="s">'
           f'<ssd:System name="s"><ssd:Elements>{comps}</ssd:Elements><ssd:Connections>{conns}</ssd:Connections>'
           f"</ssd:System>{exp}{ann_xml}</ssd:SystemStructureDescription>")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        if draw(st.booleans()):
            z.writestr("resources/m.fmu", b"not a zip")
    data = buf.getvalue()
    if draw(st.booleans()):  # one corrupted byte anywhere in the archive
        i = draw(st.integers(0, len(data) - 1))
        data = data[:i] + bytes([draw(st.integers(0, 255))]) + data[i + 1:]
    return data


@pytest.mark.long
@FUZZ
@given(data=ssp_archives())
def test_fuzz_ssp_archives_give_a_system_or_a_user_error(tmp_path_factory, monkeypatch_session, data):
    path = tmp_path_factory.mktemp("ssp") / "fuzz.ssp"
    path.write_bytes(data)
    try:
        cosim.load(str(path))
    except UserError:
        pass


@pytest.fixture(scope="module")
def monkeypatch_session(tmp_path_factory):
    """The SSP cache of the fuzz run in a folder of its own."""
    mp = pytest.MonkeyPatch()
    mp.setenv("COSIM_SSP_CACHE", str(tmp_path_factory.mktemp("ssp-cache")))
    yield mp
    mp.undo()


MD_TOKENS = ['"', "<", ">", "/", "=", " ", "x", "1e999", "nan", "-1", "", "Real", "Integer", "String",
             "Enumeration", 'index="99"', 'causality="input"', 'variability="constant"', 'valueReference="0"',
             "<!DOCTYPE x>", "\udcff"]


@pytest.mark.long
@FUZZ
@given(edits=st.lists(st.tuples(st.booleans(), st.integers(0, 10 ** 6), st.sampled_from(MD_TOKENS),
                                st.integers(0, 5)), min_size=1, max_size=4))
def test_fuzz_model_descriptions_give_model_info_or_a_user_error(built_fmus, tmp_path_factory, edits):
    """A real FMU whose modelDescription.xml has attribute values or characters replaced."""
    import re

    from cosim.fmi.unit import ModelInfo

    src = built_fmus["SignalSpringMass"]
    with zipfile.ZipFile(src) as z:
        text = z.read("modelDescription.xml").decode()
        others = [(i, z.read(i)) for i in z.infolist() if i.filename != "modelDescription.xml"]
    for attribute, at, token, width in edits:
        if attribute:
            m = list(re.finditer(r'="([^"]*)"', text))[at % len(re.findall(r'="([^"]*)"', text))]
            text = text[:m.start(1)] + token + text[m.end(1):]
        else:
            i = at % len(text)
            text = text[:i] + token + text[i + width:]
    path = tmp_path_factory.mktemp("md") / "Fuzz.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", text.encode("utf-8", "surrogateescape"))
        for info, data in others:
            z.writestr(info, data)
    try:
        ModelInfo.read(path)
    except UserError:
        pass
