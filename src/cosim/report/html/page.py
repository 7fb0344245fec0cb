"""One self-contained HTML page: plotly.js embedded once, figures, tables (sortable), linked zoom.

Why plotly: it is maintained, its Python package ships the plotly.js bundle (so the page opens offline, from a
file, with no network; cosim ships plotly's smaller cartesian bundle of the same version, :func:`plotly_js`),
it encodes numpy arrays as base64 typed arrays (compact pages) and its figures zoom, pan and hover in any
browser without a server. The page draws the figures near the screen first and the others
as they scroll near it; it sets ``window.cosimRendered`` (ms since navigation) when the first screen's figures
are drawn, and ``window.cosimDrawAll()`` draws every figure (then ``window.cosimAllDrawn``), which the browser
tests and benchmarks/html_report.py use.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from pathlib import Path

from ...errors import UserError

CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1200px;padding:0 1em;color:#222}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;margin-top:1.6em}
table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}
th,td{border:1px solid #ddd;padding:2px 6px;text-align:left;vertical-align:top}
td.num{text-align:right;font-variant-numeric:tabular-nums;font-family:ui-monospace,monospace}
th.sortable{cursor:pointer;background:#f3f3f3}th.sortable:after{content:" \\2195";color:#999}
tr.fail td{background:#fde8e8}tr.set td{background:#eef5ff}tr.ok td.verdict{color:#070}
pre{background:#f7f7f7;padding:0.6em;overflow-x:auto;font-size:0.85em}
.note{color:#555;font-size:0.9em}.warn{color:#a40}.diagram svg{max-width:100%;height:auto}
"""

# sort a table by a clicked header: numbers by data-value, else text; a second click reverses
SORT_JS = """
document.querySelectorAll('table.sortable th').forEach(function(th, col){
  th.classList.add('sortable');
  th.addEventListener('click', function(){
    var body = th.closest('table').tBodies[0], rows = Array.from(body.rows);
    var dir = th.dataset.dir === 'asc' ? -1 : 1; th.dataset.dir = dir > 0 ? 'asc' : 'desc';
    function key(r){ var c = r.cells[col], v = c.dataset.value;
      return v !== undefined && v !== '' && !isNaN(Number(v)) ? [0, Number(v)] : [1, c.textContent]; }
    rows.sort(function(a, b){ var x = key(a), y = key(b);
      if (x[0] !== y[0]) return x[0] - y[0];
      return dir * (x[1] < y[1] ? -1 : x[1] > y[1] ? 1 : 0); });
    rows.forEach(function(r){ body.appendChild(r); });
  });
});
"""

# Draw the figures near the screen at once and the others as they scroll near it (a long report starts fast);
# window.cosimDrawAll() draws every figure (a promise). The x axes of the figures of one link group follow each
# other: zooming or panning one sets the range of every drawn one, and a figure drawn later starts at it.
PLOT_JS = """
(function(){
  var figs = JSON.parse(document.getElementById('cosim-figures').textContent);
  var groups = {};
  figs.forEach(function(f){ if (f.link) (groups[f.link] = groups[f.link] || {range: null, busy: false,
                                                                          figs: []}).figs.push(f); });
  function follow(f){
    var g = groups[f.link], gd = document.getElementById(f.id);
    gd.on('plotly_relayout', function(ev){
      if (g.busy) return;
      var lo, hi, auto = false;
      Object.keys(ev).forEach(function(k){
        var m = k.match(/^xaxis\\d*\\.(range\\[([01])\\]|range|autorange)$/);
        if (!m) return;
        if (m[1] === 'autorange') auto = true;
        else if (m[1] === 'range') { lo = ev[k][0]; hi = ev[k][1]; }
        else if (m[2] === '0') lo = ev[k]; else hi = ev[k];
      });
      var upd;
      if (lo !== undefined && hi !== undefined) { g.range = [lo, hi]; upd = {'xaxis.range': [lo, hi]}; }
      else if (auto) { g.range = null; upd = {'xaxis.autorange': true}; }
      else return;
      g.busy = true;
      Promise.all(g.figs.filter(function(o){ return o !== f && o.drawn; }).map(function(o){
        return Plotly.relayout(o.id, upd); })).then(function(){ g.busy = false; });
    });
  }
  function draw(f){
    if (f.drawn) return f.drawn;
    var layout = f.figure.layout, g = f.link && groups[f.link];
    if (g && g.range) { layout.xaxis = layout.xaxis || {}; layout.xaxis.range = g.range.slice();
                        layout.xaxis.autorange = false; }
    f.drawn = Plotly.newPlot(f.id, {data: f.figure.data, layout: layout, frames: f.figure.frames || [],
                                    config: {responsive: true, displaylogo: false}}).then(function(){
      if (g) follow(f);
      document.getElementById(f.id).classList.add('drawn');
    });
    return f.drawn;
  }
  window.cosimDrawAll = function(){ return Promise.all(figs.map(draw)).then(function(){
    window.cosimAllDrawn = performance.now(); }); };
  var near = function(f){ var r = document.getElementById(f.id).getBoundingClientRect();
                          return r.top < window.innerHeight + 600 && r.bottom > -600; };
  var first = figs.filter(near);
  if ('IntersectionObserver' in window) {
    var io = new IntersectionObserver(function(entries){
      entries.forEach(function(e){ if (e.isIntersecting) { draw(figs.find(function(f){
        return f.id === e.target.id; })); io.unobserve(e.target); } });
    }, {rootMargin: '600px 0px'});
    figs.forEach(function(f){ io.observe(document.getElementById(f.id)); });
  } else { first = figs; }
  Promise.all(first.map(draw)).then(function(){ window.cosimRendered = performance.now(); });
})();
"""


def esc(x: object) -> str:
    return html.escape(str(x), quote=True)


def number(x: object, digits: int = 9) -> str:
    """A table cell for a value: numbers right-aligned with ``digits`` significant digits shown and the exact
    value (repr) in ``data-value``; other values as text."""
    if isinstance(x, bool) or x is None:
        return f"<td>{esc('' if x is None else x)}</td>"
    if isinstance(x, (int, float)) or hasattr(x, "dtype"):
        try:
            v = float(x)
        except (TypeError, ValueError):
            return f"<td>{esc(x)}</td>"
        shown = "" if math.isnan(v) else f"{v:.{digits}g}"
        exact = repr(int(x)) if isinstance(x, int) else repr(v)
        return f'<td class="num" data-value="{esc(exact)}">{esc(shown)}</td>'
    return f"<td>{esc(x)}</td>"


def table(headers: Sequence[str], rows: Sequence[Sequence[object]], *, id: str = "", sortable: bool = True,
          row_class: Sequence[str] | None = None) -> str:
    """An HTML table; each cell a value (see :func:`number`) or ``("html", text)`` for ready markup."""
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = []
    for i, r in enumerate(rows):
        cells = "".join(c[1] if isinstance(c, tuple) and c and c[0] == "html" else number(c) for c in r)
        cls = f' class="{esc(row_class[i])}"' if row_class and row_class[i] else ""
        body.append(f"<tr{cls}>{cells}</tr>")
    attrs = (f' id="{esc(id)}"' if id else "") + (' class="sortable"' if sortable else "")
    return f"<table{attrs}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def plotly():
    """The plotly package, or one line saying how to install it."""
    try:
        import plotly as mod
        import plotly.graph_objects  # noqa: F401
        import plotly.subplots  # noqa: F401
    except ImportError:
        raise UserError("--html needs plotly (HTML reports): pip install 'cosim-toolkit[html]'") from None
    return mod


CARTESIAN = Path(__file__).with_name("js") / "plotly-cartesian.min.js"  # npm plotly.js-cartesian-dist-min, MIT


def plotly_js() -> str:
    """The plotly.js embedded in a page: the cartesian bundle shipped here (1.5 MB: scatter, heat map and the
    other 2-D traces; it starts in 40 % of the full bundle's CPU time in Chromium) when it is the version of
    plotly.js the installed plotly package writes for, else that package's full bundle (4.8 MB)."""
    from plotly.offline import get_plotlyjs, get_plotlyjs_version

    if CARTESIAN.is_file():
        text = CARTESIAN.read_text(encoding="utf-8")
        if f" v{get_plotlyjs_version()}\n" in text[:200]:
            return text
    return get_plotlyjs()


class Page:
    """Sections of markup and figures, written as one file with plotly.js embedded once."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.parts: list[str] = []
        self.figures: list[dict] = []

    def add(self, markup: str) -> None:
        self.parts.append(markup)

    def section(self, heading: str, markup: str = "", id: str = "") -> None:
        self.add(f'<h2{f" id={chr(34)}{esc(id)}{chr(34)}" if id else ""}>{esc(heading)}</h2>{markup}')

    def figure(self, fig, link: str | None = None, cls: str = "cosim-plot") -> str:
        """Place a plotly figure here; ``link``: figures of the same group zoom their x axes together."""
        fid = f"fig{len(self.figures)}"
        self.figures.append({"id": fid, "link": link, "figure": json.loads(fig.to_json())})
        height = fig.layout.height or 450  # kept before it is drawn: the page does not move when it is
        self.add(f'<div id="{fid}" class="{esc(cls)}" style="min-height:{int(height)}px"'
                 f'{f" data-link={chr(34)}{esc(link)}{chr(34)}" if link else ""}></div>')
        return fid

    def render(self) -> str:
        figures = json.dumps(self.figures, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
        lib = f"<script>{plotly_js()}</script>" if self.figures else ""  # plotly.js only where it draws
        draw = PLOT_JS if self.figures else "window.cosimRendered = performance.now();"
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{esc(self.title)}</title><style>{CSS}</style>{lib}</head><body>"
                f"<h1>{esc(self.title)}</h1>{''.join(self.parts)}"
                f'<script type="application/json" id="cosim-figures">{figures}</script>'
                f"<script>{SORT_JS}{draw}</script></body></html>\n")

    def write(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.render(), encoding="utf-8")
        return path
