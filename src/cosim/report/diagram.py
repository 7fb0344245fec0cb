"""System diagrams: components with their ports and signal variables, connections, hinges and the input table.

:func:`diagram_svg` draws a :class:`~cosim.describe.system.System` (or a scenario name, ``.toml`` or ``.ssp`` path) as
a self-contained SVG; :func:`diagram_png` writes the same drawing as a PNG (matplotlib). No FMU is loaded:
each component's ports and variables come from its modelDescription.xml when its FMU is already there
(next to the scenario, then in ``fmus/``; nothing is built), otherwise from the names the scenario uses.

The layout is cosim's own, in pure Python, so that the diagram is the same on every machine and needs no
system package (Graphviz would need ``dot`` from apt): a layered drawing from left to right
(:mod:`cosim.report.layout`), signals flowing from outputs on the right of a box to inputs on the left of the next.
Marks: signal connection solid arrow; delayed connection dashed arrow with its delay; port connection thick
grey line between the two ports; hinge double red line with its axes; input table dotted green arrows.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from ..describe.system import System
from ..errors import UserError
from .layout import Placed, layer_layout

MAX_ROWS = 8  # signal variables shown per side of a box beyond the connected ones ("+N more" after)
FONT = 12.0  # px, monospace: a character is 0.6 FONT wide
ROW = 16.0  # px per row
PAD = 8.0
STYLE = {  # edge kind -> stroke, width, dash, arrow
    "signal": ("#1f4e9c", 1.3, "", True),
    "delayed": ("#7b2fa8", 1.3, "6 4", True),
    "port": ("#6b6b6b", 3.2, "", False),
    "hinge": ("#c0392b", 2.2, "", False),
    "table": ("#2e8b57", 1.3, "2 3", True),
}


@dataclass
class Row:
    """One line of a box: ``key`` ('in:x', 'out:x', 'port:p', or '' for text only), what it says, its side."""

    key: str
    text: str
    align: str = "left"  # "left" | "right" | "middle"
    style: str = "var"  # "title" | "sub" | "port" | "var" | "note"


@dataclass
class Box:
    """A component (``kind`` "component") or the input table ("table") with its rows."""

    name: str
    kind: str
    rows: list[Row] = field(default_factory=list)
    tooltip: str = ""

    @property
    def width(self) -> float:
        return max(140.0, max(len(r.text) for r in self.rows) * FONT * 0.6 + 2 * PAD)

    @property
    def height(self) -> float:
        return len(self.rows) * ROW + PAD

    def row_y(self, key: str) -> float:
        """Offset from the box's top to the middle of row ``key`` (the header's when it has no such row)."""
        for i, r in enumerate(self.rows):
            if r.key == key:
                return PAD / 2 + (i + 0.5) * ROW
        return PAD / 2 + 0.5 * ROW


@dataclass
class Edge:
    """A connection drawn between rows ``a`` and ``b`` ((box, row key)); ``kind`` a key of :data:`STYLE`."""

    kind: str
    a: tuple[str, str]
    b: tuple[str, str]
    label: str
    title: str


@dataclass
class Diagram:
    """What is drawn: the boxes and edges of a system, and notes (FMUs not found)."""

    name: str
    description: str
    boxes: dict[str, Box]
    edges: list[Edge]
    notes: list[str] = field(default_factory=list)


def _system(system: System | str | Path) -> System:
    """A System as it is, an FMU file as a system of that one component, else a scenario
    (cosim.describe.scenario.load)."""
    if isinstance(system, System):
        return system
    if str(system).endswith(".fmu"):
        return fmu_system(system)
    from ..describe.scenario import load

    return load(system)


def fmu_system(path: str | Path) -> System:
    """A system of the one FMU ``path`` (component named after the file), to show all its variables."""
    from ..describe.system import Component

    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: FMU file not found")
    name = path.stem
    return System(name=name, components={name: Component(name, str(path.resolve()))},
                  description=f"the FMU {path}: every input, output and parameter", source=str(path))


def _info(system: System, component):
    """The component's ModelInfo read from its FMU's model description when the FMU is there, else
    (None, why). Nothing is built or loaded."""
    from ..build import _locate
    from ..fmi.unit import ModelInfo

    search = [system.base_dir] if system.base_dir else []
    path = _locate(Path(component.fmu), search)
    if path is None:
        return None, f"{component.fmu} not found (not built yet?): variables named by the scenario only"
    try:
        return (ModelInfo.read(path, component.interface) if component.interface else ModelInfo.read(path)), ""
    except UserError as exc:
        return None, f"{exc}: variables named by the scenario only"


def _unit(v) -> str:
    return f" [{v.unit}]" if v is not None and v.unit and v.unit != "1" else ""


def _table_columns(system: System) -> tuple[str, list[str]] | None:
    """(file name, driven columns) of the scenario's input table; only its header line is read."""
    path = system.input_path()
    if path is None:
        return None
    try:
        with open(path, newline="", encoding="utf-8") as f:
            header = next(csv.reader(f), [])
    except (OSError, UnicodeDecodeError):
        return path.name, []
    return path.name, [h.strip() for h in header[1:] if "." in h]


def build(system: System | str | Path) -> Diagram:
    """The boxes and edges of ``system`` (a System, a built-in name, a .toml/.ssp path, or an .fmu: that one
    FMU with all its variables and parameters)."""
    single = str(system).endswith(".fmu") and not isinstance(system, System)
    system = _system(system)
    from ..run.coupling.wiring import split

    edges: list[Edge] = []
    used: dict[str, dict[str, set[str]]] = {c: {"in": set(), "out": set(), "port": set()} for c in system.components}

    def use(comp: str, side: str, var: str) -> None:
        if comp in used:
            used[comp][side].add(var)

    for pc in system.ports:
        (ca, pa), (cb, pb) = split(pc.a), split(pc.b)
        use(ca, "port", pa)
        use(cb, "port", pb)
        edges.append(Edge("port", (ca, f"port:{pa}"), (cb, f"port:{pb}"), "", f"port {pc.a} -- {pc.b}"))
    for c in system.connections:
        (cs, vs), (ct, vt) = split(c.source), split(c.target)
        use(cs, "out", vs)
        use(ct, "in", vt)
        delayed = not (isinstance(c.delay, (int, float)) and c.delay == 0)
        parts = [f"x{c.gain:g}" if c.gain != 1.0 else "", f"{c.offset:+g}" if c.offset else "",
                 f"delay {c.delay:g} s" if isinstance(c.delay, (int, float)) and delayed else
                 (f"delay {c.delay} s" if delayed else "")]
        label = " ".join(p for p in parts if p)
        edges.append(Edge("delayed" if delayed else "signal", (cs, f"out:{vs}"), (ct, f"in:{vt}"), label,
                          f"connection {c.source} -> {c.target}" + (f" ({label})" if label else "")))
    for h in system.hinges:
        label = f"{h.name} ({', '.join(h.axes)})"
        edges.append(Edge("hinge", (h.a.component, ""), (h.b.component, ""), label,
                          f"hinge {h.name}: {h.a.component} -- {h.b.component}, axes {', '.join(h.axes)}"))
    boxes: dict[str, Box] = {}
    table = _table_columns(system)
    if table is not None:
        file, columns = table
        rows = [Row("", "input table", "middle", "title"), Row("", file, "middle", "sub")]
        for col in columns:
            rows.append(Row(f"out:{col}", col, "right"))
            comp, var = split(col)
            use(comp, "in", var)
            edges.append(Edge("table", ("input table", f"out:{col}"), (comp, f"in:{var}"), "",
                              f"input table {file} -> {col}"))
        if not columns:
            rows.append(Row("", "(no columns read)", "middle", "note"))
        boxes["input table"] = Box("input table", "table", rows, f"input table {file}")
    from ..run.coupling.hinge import _names

    driven: dict[str, set[str]] = {c: set() for c in system.components}  # hinge force inputs: drawn as the hinge
    for h in system.hinges:
        for side in (h.a, h.b):
            for key, pattern in (("force", "{p}.f{a}"), ("force_rate", "{p}.f{a}_rate")):
                driven.setdefault(side.component, set()).update(_names(side, key, pattern, h.axes) or [])
    notes = []
    for comp in system.components.values():
        info, why = _info(system, comp)
        if why:
            notes.append(f"{comp.name}: {why}")
        boxes[comp.name] = _component_box(comp, info, used[comp.name], why, driven[comp.name], every=single)
    order = {name: i for i, name in enumerate(boxes)}
    boxes = dict(sorted(boxes.items(), key=lambda kv: (kv[0] != "input table", order[kv[0]])))
    return Diagram(system.name, system.description, boxes, edges, notes)


def _component_box(comp, info, used: dict[str, set[str]], why: str, driven: set[str] = frozenset(),
                   every: bool = False) -> Box:
    """A component's rows: title, FMU, ports, inputs (left), outputs (right); connected ones always shown,
    the variables of ports, rate inputs and the inputs ``driven`` by hinges left out (their lines stand for
    them). ``every``: all inputs and outputs, then the parameters with their start values."""
    rows = [Row("", comp.name, "middle", "title"), Row("", Path(comp.fmu).name, "middle", "sub")]
    if info is None:
        ports = sorted(used["port"])
        inputs, outputs = sorted(used["in"]), sorted(used["out"])
        kinds: dict[str, str] = {}
        variables: dict = {}
    else:
        ports = list(info.ports)
        kinds = {p.name: p.kind for p in info.ports.values()}
        hidden = {v for p in info.ports.values() for v in p.variables.values()} | set(info.rates.values()) | driven
        inputs = [n for n in info.inputs() if n not in hidden or n in used["in"]]
        outputs = [n for n in info.outputs() if n not in hidden or n in used["out"]]
        variables = info.variables
    for p in ports + sorted(used["port"] - set(ports)):
        rows.append(Row(f"port:{p}", f"port {p}" + (f" ({kinds[p]})" if p in kinds else ""), "middle", "port"))
    for side, names, align in (("in", inputs, "left"), ("out", outputs, "right")):
        names = names + sorted(used[side] - set(names))
        shown = [n for n in names if n in used[side]]
        shown += [n for n in names if n not in used[side]][:None if every else max(0, MAX_ROWS - len(shown))]
        for n in sorted(shown, key=names.index):
            arrow = ("> " + n + _unit(variables.get(n))) if side == "in" else (n + _unit(variables.get(n)) + " >")
            rows.append(Row(f"{side}:{n}", arrow, align))
        if len(names) > len(shown):
            word = "inputs" if side == "in" else "outputs"
            rows.append(Row("", f"+{len(names) - len(shown)} more {word}", align, "note"))
    if every and info is not None:
        for n, v in info.variables.items():
            if v.causality == "parameter":
                rows.append(Row(f"par:{n}", f"{n} = {v.start}{_unit(v)}", "left", "port"))
    if why:
        rows.append(Row("", "FMU not read", "middle", "note"))
    tip = f"{comp.name}: {Path(comp.fmu).name}" + (f" ({why})" if why else "")
    return Box(comp.name, "component", rows, tip)


# ------------------------------------------------------------------------------------------------ geometry
@dataclass
class Curve:
    """An edge's path: a start point and cubic Bezier segments (three points each), and its label spot."""

    start: tuple[float, float]
    segments: list[tuple[tuple[float, float], ...]]
    label_at: tuple[float, float]


def _layout(d: Diagram) -> tuple[dict[str, Placed], float, float]:
    """Box positions (left-to-right layers by signal flow and ports a -> b; hinges only pull their bodies
    together, so a chain of hinged bodies stacks in one layer) and the canvas size."""
    sizes = {n: (b.width, b.height) for n, b in d.boxes.items()}
    ends = [e for e in d.edges if e.a[0] in d.boxes and e.b[0] in d.boxes]
    return layer_layout(list(d.boxes), sizes, [(e.a[0], e.b[0]) for e in ends if e.kind != "hinge"],
                        ties=[(e.a[0], e.b[0]) for e in ends if e.kind == "hinge"])


def _anchor(p: Placed, box: Box, key: str, toward: float) -> tuple[float, float, float]:
    """The point on ``box`` where an edge at row ``key`` attaches, and its outward x direction (+1 / -1):
    inputs on the left, outputs on the right, ports and hinges on the side facing ``toward`` (an x)."""
    y = p.y + box.row_y(key)
    if key.startswith("in:"):
        side = -1.0
    elif key.startswith("out:"):
        side = 1.0
    else:
        side = 1.0 if toward >= p.x + p.w / 2 else -1.0
    return (p.x + p.w if side > 0 else p.x), y, side


def _line(p: tuple[float, float], q: tuple[float, float]) -> tuple[tuple[float, float], ...]:
    return (p, q, q)  # a straight piece as a cubic segment


def _curve(d: Diagram, placed: dict[str, Placed], e: Edge, below: float) -> Curve | None:
    """The path of ``e``: an S-curve from a right-hand anchor to a left-hand one further right; a signal
    running back (to a box not right of its source) goes round under the boxes it passes, ``below`` px lower."""
    if e.a[0] not in placed or e.b[0] not in placed:
        return None
    pa, pb = placed[e.a[0]], placed[e.b[0]]
    ax, ay, sa = _anchor(pa, d.boxes[e.a[0]], e.a[1], pb.x + pb.w / 2)
    bx, by, sb = _anchor(pb, d.boxes[e.b[0]], e.b[1], pa.x + pa.w / 2)
    if e.kind in ("port", "hinge") and e.a[1] == "" == e.b[1] and abs(pa.x - pb.x) < 1:  # same layer: vertical
        top, bottom = (pa, pb) if pa.y < pb.y else (pb, pa)
        x = top.x + top.w / 2
        start, end = (x, top.y + top.h), (x, bottom.y)
        return Curve(start, [_line(start, end)], (x + 8 + len(e.label) * 3, (start[1] + end[1]) / 2 + 3))
    if sa > 0 > sb and bx < ax + 24:  # backward: out right, under the boxes it passes, in from the left
        r, left = 18.0, bx - 18.0
        below += max(p.y + p.h for p in placed.values() if p.x < ax + r and p.x + p.w > left)
        pts = [(ax, ay), (ax + r, ay), (ax + r, below), (left, below), (left, by), (bx, by)]
        return Curve(pts[0], [_line(p, q) for p, q in zip(pts, pts[1:])], ((ax + left) / 2, below - 4))
    reach = max(40.0, abs(bx - ax) / 2)
    c1, c2 = (ax + sa * reach, ay), (bx + sb * reach, by)
    mid = ((ax + bx) / 2 + (sa + sb) * reach * 0.375, (ay + by) / 2)
    return Curve((ax, ay), [(c1, c2, (bx, by))], (mid[0], mid[1] - 4))


# ------------------------------------------------------------------------------------------------ rendering
LEGEND = [("signal", "signal connection"), ("delayed", "delayed connection"), ("port", "port connection"),
          ("hinge", "hinge"), ("table", "input table")]
TEXT_STYLE = {"title": ("bold", 13.0, "#111"), "sub": ("normal", 11.0, "#666"), "port": ("normal", FONT, "#444"),
              "var": ("normal", FONT, "#222"), "note": ("italic", 11.0, "#888")}


def _scene(d: Diagram):
    """Positions and curves of everything drawn, and the canvas size (px)."""
    placed, width, height = _layout(d)
    top, side = 48.0, 16.0  # the heading; room for the lanes of signals going back
    for p in placed.values():
        p.x += side
        p.y += top
    width += 2 * side
    bottom = max((p.y + p.h for p in placed.values()), default=top)
    curves = []
    lanes = 0  # signals going back run under the boxes, each in a lane of its own
    for e in d.edges:
        c = _curve(d, placed, e, 18.0 + 12 * lanes)
        lanes += c is not None and len(c.segments) > 1
        curves.append((e, c))
    low = max([bottom] + [c.label_at[1] + 4 for _, c in curves if c is not None])
    kinds = [k for k, _ in LEGEND if any(e.kind == k for e in d.edges)]
    legend_h = 24.0 if kinds else 0.0
    heading = max(len(d.name) * 14, len(d.description) * 11) * 0.6 + 24
    return placed, curves, kinds, max(width, heading, 420.0), low + 16 + legend_h + 8


def _path_d(c: Curve) -> str:
    out = f"M {c.start[0]:.1f} {c.start[1]:.1f}"
    for p1, p2, p3 in c.segments:
        out += f" C {p1[0]:.1f} {p1[1]:.1f} {p2[0]:.1f} {p2[1]:.1f} {p3[0]:.1f} {p3[1]:.1f}"
    return out


def _text_x(p: Placed, align: str) -> tuple[float, str]:
    if align == "left":
        return p.x + PAD, "start"
    if align == "right":
        return p.x + p.w - PAD, "end"
    return p.x + p.w / 2, "middle"


def diagram_svg(system: System | str | Path | Diagram) -> str:
    """The system (a System, a scenario name or .toml/.ssp path, an .fmu, or a :func:`build` result) drawn as
    a standalone SVG document (text): every component and connection is a ``<g>`` with ``class`` "component"
    or "connection KIND" and a ``<title>`` naming it (tooltips in a browser)."""
    d = system if isinstance(system, Diagram) else build(system)
    placed, curves, kinds, width, height = _scene(d)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
           f'viewBox="0 0 {width:.0f} {height:.0f}" font-family="monospace" font-size="{FONT:g}">',
           f"<title>{escape(d.name)}: system diagram</title>",
           "<defs>" + "".join(
               f'<marker id="arrow-{k}" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" '
               f'orient="auto-start-reverse"><path d="M 0 0 L 10 5 L 0 10 z" fill="{s[0]}"/></marker>'
               for k, s in STYLE.items() if s[3]) + "</defs>",
           f'<rect x="0" y="0" width="{width:.0f}" height="{height:.0f}" fill="white"/>',
           f'<text x="12" y="20" font-weight="bold" font-size="14">{escape(d.name)}</text>',
           f'<text x="12" y="36" font-size="11" fill="#555">{escape(d.description)}</text>']
    for name, box in d.boxes.items():
        p = placed[name]
        fill = "#f3f7ee" if box.kind == "table" else "#f7f9fc"
        out.append(f'<g class="{box.kind}" data-name={quoteattr(name)}><title>{escape(box.tooltip)}</title>'
                   f'<rect x="{p.x:.1f}" y="{p.y:.1f}" width="{p.w:.1f}" height="{p.h:.1f}" rx="5" fill="{fill}" '
                   f'stroke="#345" stroke-width="1.2"/>')
        for i, r in enumerate(box.rows):
            x, anchor = _text_x(p, r.align)
            weight, size, color = TEXT_STYLE[r.style]
            style = ' font-style="italic"' if weight == "italic" else (
                ' font-weight="bold"' if weight == "bold" else "")
            key = f" data-row={quoteattr(r.key)}" if r.key else ""
            y = p.y + PAD / 2 + (i + 0.5) * ROW + size * 0.35
            out.append(f'<text x="{x:.1f}" y="{y:.1f}" text-anchor="{anchor}" font-size="{size:g}" fill="{color}"'
                       f'{style}{key}>{escape(r.text)}</text>')
            if i == 1:
                out.append(f'<line x1="{p.x:.1f}" y1="{p.y + PAD / 2 + 2 * ROW:.1f}" x2="{p.x + p.w:.1f}" '
                           f'y2="{p.y + PAD / 2 + 2 * ROW:.1f}" stroke="#bcc5d0"/>')
        out.append("</g>")
    for e, c in curves:
        if c is None:
            continue
        stroke, sw, dash, arrow = STYLE[e.kind]
        dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
        marker = f' marker-end="url(#arrow-{e.kind})"' if arrow else ""
        data = f" data-from={quoteattr('.'.join(filter(None, (e.a[0], e.a[1].partition(':')[2]))))}" \
               f" data-to={quoteattr('.'.join(filter(None, (e.b[0], e.b[1].partition(':')[2]))))}"
        out.append(f'<g class="connection {e.kind}"{data}><title>{escape(e.title)}</title>')
        if e.kind == "hinge":  # a double line: a wide red stroke with a white core
            out.append(f'<path d="{_path_d(c)}" fill="none" stroke="{stroke}" stroke-width="{sw + 3:g}"/>'
                       f'<path d="{_path_d(c)}" fill="none" stroke="white" stroke-width="{sw - 0.8:g}"/>')
        else:
            out.append(f'<path d="{_path_d(c)}" fill="none" stroke="{stroke}" stroke-width="{sw:g}"'
                       f'{dash_attr}{marker} opacity="0.9"/>')
        if e.label:
            out.append(f'<text x="{c.label_at[0]:.1f}" y="{c.label_at[1]:.1f}" text-anchor="middle" font-size="10" '
                       f'fill="{stroke}">{escape(e.label)}</text>')
        out.append("</g>")
    x = 12.0
    y = height - 14
    for k in kinds:
        stroke, sw, dash, arrow = STYLE[k]
        text = dict(LEGEND)[k]
        dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
        marker = f' marker-end="url(#arrow-{k})"' if arrow else ""
        out.append(f'<g class="legend"><path d="M {x:.1f} {y:.1f} L {x + 30:.1f} {y:.1f}" stroke="{stroke}" '
                   f'stroke-width="{sw:g}"{dash_attr}{marker}/><text x="{x + 36:.1f}" y="{y + 4:.1f}" '
                   f'font-size="11">{escape(text)}</text></g>')
        x += 36 + len(text) * 11 * 0.6 + 24
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _arrowhead(verts: list[tuple[float, float]], size: float = 7.0) -> list[tuple[float, float]]:
    """The triangle (px) of an arrow ending at ``verts[-1]``, pointing along the last distinct segment."""
    end = verts[-1]
    before = next((v for v in reversed(verts[:-1]) if v != end), (end[0] - 1, end[1]))
    dx, dy = end[0] - before[0], end[1] - before[1]
    n = (dx * dx + dy * dy) ** 0.5
    ux, uy = dx / n, dy / n
    base = (end[0] - ux * size, end[1] - uy * size)
    return [end, (base[0] - uy * size / 2, base[1] + ux * size / 2), (base[0] + uy * size / 2, base[1] - ux * size / 2)]


def diagram_png(system: System | str | Path | Diagram, path: str | Path, dpi: int = 110) -> Path:
    """The drawing of :func:`diagram_svg` written as a PNG by matplotlib (same layout and marks)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch, PathPatch, Polygon
    from matplotlib.path import Path as MPath

    d = system if isinstance(system, Diagram) else build(system)
    placed, curves, kinds, width, height = _scene(d)
    fig = plt.figure(figsize=(width / 100, height / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.axis("off")
    pt = 72 / 100  # px -> points at 100 px per inch
    ax.text(12, 20, d.name, fontsize=14 * pt, weight="bold", family="monospace", va="baseline")
    ax.text(12, 36, d.description, fontsize=11 * pt, color="#555", family="monospace", va="baseline")
    for name, box in d.boxes.items():
        p = placed[name]
        ax.add_patch(FancyBboxPatch((p.x, p.y), p.w, p.h, boxstyle="round,pad=0,rounding_size=5",
                                    fc="#f3f7ee" if box.kind == "table" else "#f7f9fc", ec="#345", lw=1.2 * pt))
        for i, r in enumerate(box.rows):
            x, anchor = _text_x(p, r.align)
            weight, size, color = TEXT_STYLE[r.style]
            ax.text(x, p.y + PAD / 2 + (i + 0.5) * ROW, r.text, ha={"start": "left", "end": "right"}.get(anchor,
                    "center"), va="center", fontsize=size * pt, color=color, family="monospace",
                    weight="bold" if weight == "bold" else "normal", style="italic" if weight == "italic" else "normal")
    for e, c in curves:
        if c is None:
            continue
        stroke, sw, dash, arrow = STYLE[e.kind]
        verts = [c.start] + [q for seg in c.segments for q in seg]
        codes = [MPath.MOVETO] + [MPath.CURVE4] * (len(verts) - 1)
        ls = (0, tuple(float(v) * pt / max(sw * pt, 0.1) for v in dash.split())) if dash else "-"
        width_pt = (sw + 3 if e.kind == "hinge" else sw) * pt
        ax.add_patch(PathPatch(MPath(verts, codes), fc="none", ec=stroke, lw=width_pt, ls=ls))
        if e.kind == "hinge":
            ax.add_patch(PathPatch(MPath(verts, codes), fc="none", ec="white", lw=(sw - 0.8) * pt))
        if arrow:
            ax.add_patch(Polygon(_arrowhead(verts), closed=True, fc=stroke, ec="none"))
        if e.label:
            ax.text(*c.label_at, e.label, ha="center", va="baseline", fontsize=10 * pt, color=stroke,
                    family="monospace")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def outline(system: System | str | Path | Diagram) -> str:
    """The diagram as text (``cosim show`` without a file): boxes with their rows, then the connections."""
    d = system if isinstance(system, Diagram) else build(system)
    lines = [f"{d.name}: {d.description}" if d.description else d.name]
    for box in d.boxes.values():
        lines.append(f"  {box.tooltip}")
        lines += [f"      {r.text}" for r in box.rows[2:]]
    for kind, _ in LEGEND:
        for e in (e for e in d.edges if e.kind == kind):
            lines.append(f"  {e.title}")
    lines += [f"  note: {n}" for n in d.notes]
    return "\n".join(lines)
