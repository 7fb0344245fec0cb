"""System diagrams (cosim.report.diagram, `cosim show`): every built-in scenario and an SSP export drawn as SVG that
parses as XML, names every component and connection, and keeps boxes apart; no FMU is loaded."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from itertools import combinations

import pytest
from shared import ROOT

from cosim.cli import main
from cosim.describe.scenario import builtin_names, load
from cosim.report.diagram import diagram_svg

SVG = "{http://www.w3.org/2000/svg}"


def groups(svg: str) -> tuple[dict[str, tuple[float, float, float, float]], dict[str, str]]:
    """Boxes (data-name -> x, y, w, h) and connections (title -> class) of a diagram."""
    root = ET.fromstring(svg)
    boxes, edges = {}, {}
    for g in root.iter(f"{SVG}g"):
        cls = g.get("class", "")
        if cls in ("component", "table"):
            r = g.find(f"{SVG}rect")
            boxes[g.get("data-name")] = tuple(float(r.get(k)) for k in ("x", "y", "width", "height"))
        elif cls.startswith("connection"):
            edges[g.find(f"{SVG}title").text] = cls
    return boxes, edges


def expected_edges(system) -> set[str]:
    out = {f"port {p.a} -- {p.b}" for p in system.ports}
    out |= {f"connection {c.source} -> {c.target}" for c in system.connections}
    out |= {f"hinge {h.name}: {h.a.component} -- {h.b.component}, axes {', '.join(h.axes)}" for h in system.hinges}
    return out


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_scenario_is_drawn(name):
    system = load(name)
    boxes, edges = groups(diagram_svg(system))
    assert set(boxes) == set(system.components)
    assert {t.split(" (")[0] if t.startswith("connection") else t for t in edges} == expected_edges(system)
    assert len(edges) == len(system.ports) + len(system.connections) + len(system.hinges)
    for (a, ra), (b, rb) in combinations(boxes.items(), 2):  # no two boxes overlap
        apart = ra[0] + ra[2] <= rb[0] or rb[0] + rb[2] <= ra[0] or ra[1] + ra[3] <= rb[1] or rb[1] + rb[3] <= ra[1]
        assert apart, f"{name}: boxes {a} and {b} overlap"


def test_quarter_car_runs_left_to_right_with_ports():
    svg = diagram_svg("quarter-car")
    boxes, edges = groups(svg)
    xs = [boxes[n][0] for n in ("road", "tire", "unsprung", "suspension", "sprung")]
    assert xs == sorted(xs) and len(set(xs)) == 5  # the port chain, one layer each
    assert set(edges.values()) == {"connection port"}
    assert 'data-row="port:surface"' in svg and "port surface (body)" in svg


def test_hinges_are_marked_and_their_force_inputs_left_out():
    svg = diagram_svg("tractor-semitrailer")
    _, edges = groups(svg)
    assert edges["hinge kingpin: tractor -- trailer, axes x, z"] == "connection hinge"
    assert "kingpin (x, z)" in svg
    assert "kingpin.fx" not in svg  # driven by the hinge: the hinge line stands for it


def test_ssp_export_is_drawn(tmp_path):
    ssp = tmp_path / "oc.ssp"
    assert main(["export", "oscillator-chain", "--ssp", str(ssp)]) == 0
    boxes, edges = groups(diagram_svg(ssp))
    assert set(boxes) == {"mass1", "mass2"}
    assert edges == {"connection mass1.v -> mass2.v_in": "connection signal",
                     "connection mass2.f -> mass1.f": "connection signal"}


def test_delay_gain_and_input_table_are_marked(tmp_path):
    (tmp_path / "force.csv").write_text("time,mass1.f\n0,0\n1,1\n")
    fmus = (ROOT / "fmus").as_posix()
    (tmp_path / "s.toml").write_text(f"""
name = "marked"
input = "force.csv"
[components.mass1]
fmu = "{fmus}/SignalMass.fmu"
[components.mass2]
fmu = "{fmus}/SignalSpringMass.fmu"
[components.ghost]
fmu = "NotBuilt.fmu"
[[connections]]
from = "mass1.v"
to = "mass2.v_in"
delay = 0.01
gain = 2.0
[[connections]]
from = "ghost.y"
to = "mass2.v_in"
delay = "L / speed"
""")
    svg = diagram_svg(tmp_path / "s.toml")
    boxes, edges = groups(svg)
    assert set(boxes) == {"input table", "mass1", "mass2", "ghost"}
    assert edges["connection mass1.v -> mass2.v_in (x2 delay 0.01 s)"] == "connection delayed"
    assert edges["connection ghost.y -> mass2.v_in (delay L / speed s)"] == "connection delayed"
    assert edges["input table force.csv -> mass1.f"] == "connection table"
    assert "FMU not read" in svg and "y &gt;" in svg  # the missing FMU: the names the scenario uses
    assert boxes["input table"][0] < boxes["mass1"][0] < boxes["mass2"][0]


def test_no_fmu_is_loaded():
    code = ("import cosim.report.diagram as d, cosim.fmi.unit as u, sys; d.diagram_svg('tractor-semitrailer'); "
            "d.diagram_svg('balloon'); print(len(u._LIBRARIES), 'pythonfmu' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.split() == ["0", "False"]


def test_cosim_show_writes_svg_and_png(tmp_path, capsys):
    svg, png = tmp_path / "qc.svg", tmp_path / "qc.png"
    assert main(["show", "quarter-car", "--svg", str(svg)]) == 0
    ET.fromstring(svg.read_text())
    assert main(["show", "triple-pendulum", "--png", str(png)]) == 0
    head = png.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and int.from_bytes(head[16:20], "big") > 300  # width in px
    assert main(["show", "quarter-car", "--svg", str(svg), "--png", str(png)]) == 2
    assert "give one of --svg FILE and --png FILE" in capsys.readouterr().err
    assert main(["show", "oscillator-chain"]) == 0
    out = capsys.readouterr().out
    assert "connection mass2.f -> mass1.f" in out and "> v_in [m/s]" in out


def test_cosim_show_of_an_fmu_lists_every_variable(capsys):
    assert main(["show", str(ROOT / "fmus" / "SignalMass.fmu")]) == 0
    out = capsys.readouterr().out
    for row in ("> f [N]", "x [m] >", "v [m/s] >", "m = 1.0 [kg]", "k = 100.0 [N/m]"):
        assert row in out
    assert main(["show", "fmus/Nope.fmu"]) == 2
