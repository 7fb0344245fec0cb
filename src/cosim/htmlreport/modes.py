"""The HTML report of ``cosim modes SCENARIO --html FILE.html``: the co-simulated modes beside the monolithic
linear model's (paired by frequency, :func:`cosim.analysis.modes.pair`), the identification's settings and
notes, and a frequency / damping-ratio map of both sets. Animated mode shapes are not drawn (no system
registers a geometry yet)."""

from __future__ import annotations

from pathlib import Path

from .page import Page, esc, plotly, table
from .run import header


def modes_report(path: str | Path, system, name: str, monolithic: list[dict] | None, cosim: list[dict],
                 ident=None, parameters: dict | None = None) -> Path:
    plotly()
    import plotly.graph_objects as go

    from ..analysis.modes import pair

    page = Page(f"cosim modes: {name}")
    header(page, system, {"scenario": name})
    settings = [(k, v, getattr(parameters, "origin", "parameters")) for k, v in (parameters or {}).items()]
    if settings:
        page.section("Settings", table(["name", "value", "source"], settings, id="settings-table"), id="settings")
    if ident is not None:
        how = (f"identified from free responses of the FMUs: macro step {ident.step:g} s, {ident.duration:g} s "
               f"each, {len(ident.perturbed)} perturbations, rank {ident.rank}, fit residual {ident.residual:.1e}")
    elif cosim:
        how = "identified by the system's own co-simulated identification"
    else:
        how = "not computed (--no-cosim)"
    page.section("Co-simulated modes", f'<p class="note">{esc(how)}</p>', id="cosim")
    cols = ["f [Hz]", "period [s]", "zeta", "label"]
    page.add(table(["#", *cols], [(i + 1, m["frequency_hz"], m["period_s"], m["damping_ratio"], m["label"])
                                  for i, m in enumerate(cosim)], id="cosim-table"))
    if monolithic is None:
        page.section("Monolithic linear model", "<p>none registered for this scenario</p>", id="monolithic")
    else:
        rows = []
        for m, c, rel in pair(monolithic, cosim):
            rows.append((m["frequency_hz"], m["damping_ratio"], m["label"],
                         None if c is None else c["frequency_hz"], None if c is None else c["damping_ratio"],
                         "" if c is None else c["label"], rel))
        page.section("Monolithic beside co-simulated", table(
            ["monolithic f [Hz]", "monolithic zeta", "monolithic label", "co-sim f [Hz]", "co-sim zeta",
             "co-sim label", "relative f difference"], rows, id="modes-table"), id="monolithic")
    fig = go.Figure()
    for label, modes, symbol in (("monolithic", monolithic or [], "circle-open"), ("co-simulated", cosim, "x")):
        osc = [m for m in modes if m["damping_ratio"] is not None]
        fig.add_trace(go.Scatter(x=[m["frequency_hz"] for m in osc], y=[m["damping_ratio"] for m in osc],
                                 mode="markers", name=label, marker={"symbol": symbol, "size": 10}))
    fig.update_layout(template="none", title={"text": "modes: frequency and damping ratio", "x": 0.01},
                      xaxis_title="frequency [Hz]", yaxis_title="damping ratio [1]", height=380)
    page.figure(fig, cls="cosim-plot modes")
    for note in ident.notes if ident is not None else []:
        page.add(f'<p class="note">note: {esc(note)}</p>')
    page.add('<p class="note">animated mode shapes: not drawn (no system registers a geometry yet)</p>')
    return page.write(path)
