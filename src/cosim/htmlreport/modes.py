"""The HTML report of ``cosim modes SCENARIO --html FILE.html``: the co-simulated modes beside the monolithic
linear model's (paired by frequency, :func:`cosim.analysis.modes.pair`), the identification's settings and
notes, a frequency / damping-ratio map of both sets, and the monolithic modes' shapes animated where the
system registers a ``geometry`` (:mod:`cosim.registry`; the triple pendulum does)."""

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
    shapes(page, name, system, monolithic or [], parameters)
    return page.write(path)


AMPLITUDE = 0.3  # largest coordinate of a drawn mode shape (display only: the linear shape scaled)
FRAMES = 24  # frames per period of an animation


def shapes(page: Page, name: str, system, modes: list[dict], parameters: dict | None) -> None:
    """One animated figure per monolithic mode with a ``shape`` when the system registers a ``geometry``: the
    system drawn at ``AMPLITUDE * shape * sin(2 pi k / FRAMES)``, k = 0 .. FRAMES - 1 (one period)."""
    import math

    import plotly.graph_objects as go

    from ..registry import lookup

    geometry = lookup(name, "geometry")
    with_shape = [m for m in modes if m.get("shape")]
    if geometry is None or not with_shape:
        page.section("Mode shapes", '<p class="note" id="mode-shapes">not drawn: '
                     + ("the system registers no geometry" if geometry is None else "its modes carry no shapes")
                     + "</p>", id="shapes")
        return
    page.section("Mode shapes", f'<p class="note" id="mode-shapes">the monolithic modes\' shapes, scaled to '
                 f"{AMPLITUDE:g} at their largest coordinate, over one period (press play)</p>", id="shapes")
    for j, m in enumerate(with_shape):
        def at(k: int, m=m) -> list:
            q = [AMPLITUDE * s * math.sin(2 * math.pi * k / FRAMES) for s in m["shape"]]
            return [go.Scatter(x=xs, y=ys, mode="lines+markers", line={"width": 3}, marker={"size": 10},
                               showlegend=False) for xs, ys in geometry(q, parameters=parameters, system=system)]

        reach = [max(max(map(abs, xs)), max(map(abs, ys))) for k in (FRAMES // 4, 3 * FRAMES // 4)
                 for xs, ys in geometry([AMPLITUDE * s * (1 if k < FRAMES // 2 else -1) for s in m["shape"]],
                                        parameters=parameters, system=system)]
        r = 1.1 * max(reach)
        fig = go.Figure(data=at(0), frames=[go.Frame(data=at(k), name=str(k)) for k in range(FRAMES)])
        period = m.get("period_s") or 1.0
        fig.update_layout(
            template="none", height=420, title={"text": f"mode {j + 1}: {m['frequency_hz']:.6g} Hz, {m['label']}",
                                                "x": 0.01},
            xaxis={"range": [-r, r], "title": {"text": "x [m]"}, "scaleanchor": "y"},
            yaxis={"range": [-r, 0.2 * r], "title": {"text": "y [m]"}},
            updatemenus=[{"type": "buttons", "showactive": False, "buttons": [{
                "label": "play", "method": "animate",
                "args": [None, {"frame": {"duration": max(20, int(1000 * period / FRAMES)), "redraw": False},
                                "fromcurrent": True, "transition": {"duration": 0}, "mode": "immediate"}]}]}])
        page.figure(fig, cls="cosim-plot mode-shape")
