"""The HTML report of ``cosim modes SCENARIO --html FILE.html``: the co-simulated modes beside the monolithic
linear model's (paired by frequency, :func:`cosim.analysis.modes.pair`), the identification's settings and
notes, a frequency / damping-ratio map of both sets, and the monolithic modes' shapes animated where the
system registers a ``geometry`` (:mod:`cosim.describe.registry`: the triple pendulum, the tractor-semitrailer, the
balloon chain)."""

from __future__ import annotations

from pathlib import Path

from .page import Page, esc, plotly, table
from .run import header


def modes_report(path: str | Path, system, name: str, monolithic: list[dict] | None, cosim: list[dict],
                 ident=None, parameters: dict | None = None) -> Path:
    plotly()
    import plotly.graph_objects as go

    from ...analysis.modes import pair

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


AMPLITUDE = 0.3  # largest coordinate of a drawn mode shape unless the geometry says (``geometry.amplitude``)
FRAMES = 24  # frames per period of an animation


def frame_ms(period: float | None) -> int:
    """Milliseconds per frame: one period in real time, bounded to 20 ms .. 250 ms a frame (a period of the
    balloon's bounce, 325 s, plays in 6 s; the frequency is in the figure's title)."""
    return max(20, min(250, int(1000 * (period or 1.0) / FRAMES)))


def _coordinates(m: dict, amplitude: float, k: int) -> list[float]:
    """Frame k's coordinates: amplitude * Im(shape * exp(2 pi i k / FRAMES)), the shape's real parts
    ``shape`` and imaginary parts ``shape_imag`` (a damped mode; none: a real shape, sin only)."""
    import math

    a = 2 * math.pi * k / FRAMES
    imag = m.get("shape_imag") or [0.0] * len(m["shape"])
    return [amplitude * (re * math.sin(a) + im * math.cos(a)) for re, im in zip(m["shape"], imag)]


def shapes(page: Page, name: str, system, modes: list[dict], parameters: dict | None) -> None:
    """One animated figure per monolithic mode with a ``shape`` when the system registers a ``geometry``: the
    system drawn at ``amplitude * Im(shape * exp(2 pi i k / FRAMES))``, k = 0 .. FRAMES - 1 (one period;
    a real shape: ``amplitude * shape * sin(2 pi k / FRAMES)``), amplitude ``geometry.amplitude`` (default
    AMPLITUDE), axis titles ``geometry.axes`` (default x, y [m]), what the amplitude is ``geometry.scaling``
    (default: at the largest coordinate)."""
    import plotly.graph_objects as go

    from ...describe.registry import lookup

    geometry = lookup(name, "geometry")
    with_shape = [m for m in modes if m.get("shape")]
    if geometry is None or not with_shape:
        page.section("Mode shapes", '<p class="note" id="mode-shapes">not drawn: '
                     + ("the system registers no geometry" if geometry is None else "its modes carry no shapes")
                     + "</p>", id="shapes")
        return
    amplitude = float(getattr(geometry, "amplitude", AMPLITUDE))
    xtitle, ytitle = getattr(geometry, "axes", ("x [m]", "y [m]"))
    scaling = getattr(geometry, "scaling", "at their largest coordinate")
    page.section("Mode shapes", f'<p class="note" id="mode-shapes">the monolithic modes\' shapes, scaled to '
                 f"{amplitude:g} {esc(scaling)}, over one period (press play: in real time, or at 250 ms a frame "
                 f"when a period is longer than {FRAMES * 0.25:g} s)</p>", id="shapes")
    for j, m in enumerate(with_shape):
        drawn = [geometry(_coordinates(m, amplitude, k), parameters=parameters, system=system)
                 for k in range(FRAMES)]

        def at(lines: list) -> list:
            return [go.Scatter(x=xs, y=ys, mode="lines+markers", line={"width": 3}, marker={"size": 8},
                               showlegend=False) for xs, ys in lines]

        xs = [x for lines in drawn for line in lines for x in line[0]]
        ys = [y for lines in drawn for line in lines for y in line[1]]
        pad = 0.1 * max(max(xs) - min(xs), max(ys) - min(ys))
        fig = go.Figure(data=at(drawn[0]), frames=[go.Frame(data=at(d), name=str(k)) for k, d in enumerate(drawn)])
        period = m.get("period_s")
        fig.update_layout(
            template="none", height=420, title={"text": f"mode {j + 1}: {m['frequency_hz']:.6g} Hz, {m['label']}",
                                                "x": 0.01},
            xaxis={"range": [min(xs) - pad, max(xs) + pad], "title": {"text": xtitle}, "scaleanchor": "y"},
            yaxis={"range": [min(ys) - pad, max(ys) + pad], "title": {"text": ytitle}},
            updatemenus=[{"type": "buttons", "showactive": False, "buttons": [{
                "label": "play", "method": "animate",
                "args": [None, {"frame": {"duration": frame_ms(period), "redraw": False},
                                "fromcurrent": True, "transition": {"duration": 0}, "mode": "immediate"}]}]}])
        page.figure(fig, cls="cosim-plot mode-shape")
