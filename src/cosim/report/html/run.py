"""The HTML report of one run (``cosim run SCENARIO --html FILE.html``, ``cosim.report_html(df, path)``).

Sections: scenario (name, description, file), run (method, step, runtimes, wall time), equilibrium solve,
parameters (value, SI unit, where it came from), checks and warnings, time series by component (min/max
envelope for display, :mod:`.decimate`; x axes zoom together) with a table of each variable's statistics over
every sample (the numbers a reader compares, not the decimated ones).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from .decimate import envelope
from .page import Page, esc, table

BUCKETS = 1000  # display buckets per trace (~ one per pixel column of a 1100 px wide plot): at most 2002 points


def component_of(column: str) -> str:
    """The group a result column is plotted in: its component (``bond`` and ``hinge`` columns together)."""
    return column.split(".", 1)[0]


def _system(df: pd.DataFrame, system):
    """The System the run came from: the one given, else the scenario file or name in ``df.attrs`` (None
    when it cannot be loaded again: the report then shows what the attrs hold)."""
    if system is not None:
        return system
    from ...describe.scenario import builtin_names, load
    from ...errors import UserError

    for key in (df.attrs.get("source"), df.attrs.get("scenario")):
        if not key:
            continue
        if key in builtin_names() or Path(str(key)).is_file():
            try:
                return load(key)
            except UserError:
                return None
    return None


def header(page: Page, system, attrs: dict) -> None:
    name = system.name if system is not None else attrs.get("scenario", "")
    description = system.description if system is not None else ""
    source = str(system.source) if system is not None else attrs.get("source", "")
    page.section("Scenario", f'<p><b id="scenario-name">{esc(name)}</b>: {esc(description)}</p>'
                             f'<p class="note">file: {esc(source)}</p>', id="scenario")
    page.add(diagram(system))


def diagram(system) -> str:
    """The system diagram of :func:`cosim.report.diagram.diagram_svg` (drawn from the scenario, no FMU loaded) as
    inline SVG; one line saying why when it cannot be drawn."""
    if system is None:
        return '<p class="note" id="diagram">system diagram: not drawn (the scenario could not be loaded again)</p>'
    from ..diagram import diagram_svg

    try:
        svg = diagram_svg(system)
    except Exception as exc:  # noqa: BLE001 - the report goes on without the picture, and says why
        return f'<p class="warn" id="diagram">system diagram: not drawn ({esc(type(exc).__name__)}: {esc(exc)})</p>'
    start = svg.find("<svg")
    return f'<div class="diagram" id="diagram" style="overflow-x:auto">{svg[start:]}</div>'


def run_section(page: Page, df: pd.DataFrame) -> None:
    from ...build import describe_runtimes

    a = df.attrs
    rows = [("method", a.get("method", "")), ("macro step [s]", a.get("step")),
            ("start time [s]", float(df.index[0]) if len(df) else None),
            ("stop time [s]", float(df.index[-1]) if len(df) else None), ("rows", len(df)),
            ("runtime", describe_runtimes(a.get("runtimes", {}), a.get("runtime", ""))
             + (" (auto)" if a.get("runtime_requested") == "auto" else "")),
            ("wall time [s]", a.get("wall_time_s"))]
    if "retried_steps" in a:
        rows.append(("retried steps", a["retried_steps"]))
    parts = [table(["", "value"], rows, id="run-table", sortable=False)]
    if a.get("runtimes"):
        parts.append(table(["component", "runtime", "note"],
                           [(c, k, a.get("runtime_notes", {}).get(c, "")) for c, k in a["runtimes"].items()],
                           id="runtimes-table"))
    if a.get("input"):
        parts.append(f"<p>input table {esc(a['input'].get('table'))} drives "
                     f"{esc(', '.join(a['input'].get('inputs', [])))}</p>")
    if a.get("terminated"):
        parts.append(f'<p class="warn">terminated early: {esc(a["terminated"])}</p>')
    page.section("Run", "".join(parts), id="run")


def equilibrium_section(page: Page, df: pd.DataFrame, system) -> None:
    a = df.attrs
    values = a.get("equilibrium") or {}
    if not values and (system is None or system.equilibrium is None):
        page.section("Equilibrium solve", "<p>none: the scenario declares no [equilibrium]</p>", id="equilibrium")
        return
    solve = a.get("equilibrium_solve", {})
    units = _variable_units(system)
    parts = [table(["unknown", "value", "unit"], [(n, v, units.get(n, "")) for n, v in values.items()],
                   id="equilibrium-table")]
    if solve:
        verdict = "met" if solve["met"] else "NOT met"
        parts.append(f'<p class="{"note" if solve["met"] else "warn"}">{esc(solve["method"])}: '
                     f'{solve["iterations"]} iterations, largest residual {solve["max_residual"]:.3g} '
                     f'(tolerance {solve["tolerance"]:.3g}: {verdict})</p>')
        parts.append(table(["residual", "value at the solution", "unit"],
                           [(n, v, units.get(n, "")) for n, v in solve["residuals"].items()],
                           id="equilibrium-residuals"))
    if system is not None and system.equilibrium is not None and system.equilibrium.hold:
        parts.append("<p class=note>held during the solve: " + esc(", ".join(
            f"{k} = {v:g}" for k, v in system.equilibrium.hold.items())) + "</p>")
    page.section("Equilibrium solve", "".join(parts), id="equilibrium")


def _variable_units(system) -> dict[str, str]:
    """``component.variable`` -> SI unit from the model descriptions (no FMU loaded); {} when unreadable."""
    if system is None:
        return {}
    from ...describe.checks import read_infos

    infos, _ = read_infos(system, "python")
    return {f"{c}.{n}": v.unit or "" for c, info in infos.items() for n, v in info.variables.items()}


def parameters_section(page: Page, df: pd.DataFrame, system) -> None:
    """Every settable parameter: the value the run used, unit, source (default, scenario, SSP, --set,
    equilibrium solve), range and description (:func:`cosim.parameters`)."""
    a = df.attrs
    used = a.get("parameters", {})
    sources = a.get("parameter_sources", {})
    solved = a.get("equilibrium", {})
    rows, classes = [], []
    table_df = None
    if system is not None:
        from ...describe.parameters import parameters
        from ...errors import UserError

        try:
            table_df = parameters(system)
        except UserError:
            table_df = None
    if table_df is None:  # only what the run recorded
        for name, value in used.items():
            rows.append((name, value, "", sources.get(name, "scenario"), "", ""))
    else:
        for r in table_df.itertuples():
            if r.causality != "parameter":
                continue
            target = r.target.split(", ")[0] if r.target else r.name
            if target in solved:
                value, src = solved[target], "equilibrium solve"
            elif target in used:
                value, src = used[target], sources.get(target, "scenario")
            else:
                value, src = r.default, "default"
            name = r.name + (f" \u2192 {r.target}" if r.target else "")
            rows.append((name, value, r.unit or "", src, r.range, r.description))
    for r in rows:
        classes.append("set" if str(r[3]).startswith(("--set", "parameters")) else "")
    page.section("Parameters", table(["name", "value", "unit", "source", "range", "description"], rows,
                                     id="parameters-table", row_class=classes), id="parameters")


def checks_section(page: Page, df: pd.DataFrame) -> None:
    a = df.attrs
    parts = []
    warnings = a.get("warnings", [])
    parts.append("<ul id=warnings>" + "".join(f'<li class="warn">{esc(w)}</li>' for w in warnings) + "</ul>"
                 if warnings else "<p id=warnings>no warnings</p>")
    checks = a.get("checks", [])
    if checks:
        parts.append(table(["check", "subject", "measure", "value", "threshold", "unit", "verdict"],
                           [(c.get("name"), c.get("subject"), c.get("measure", ""), c.get("value"),
                             c.get("threshold"), c.get("unit", ""), "ok" if c.get("ok") else "beyond threshold")
                            for c in checks], id="checks-table",
                           row_class=["ok" if c.get("ok") else "fail" for c in checks]))
    hinge = a.get("hinge", {})
    if hinge:
        parts.append("<p>constraint corrector per hinge:</p>" + table(
            ["hinge", "max residual [m]", "tolerance [m]", "refined steps", "steps above tolerance"],
            [(n, r.get("max_residual"), r.get("tol"), r.get("refined_steps"), r.get("steps_above_tol"))
             for n, r in hinge.items()], id="hinge-table"))
    if a.get("unconnected_inputs"):
        parts.append("<p>unconnected inputs held at their start values:</p>" + table(
            ["input", "value"], list(a["unconnected_inputs"].items()), id="unconnected-table"))
    page.section("Checks and warnings", "".join(parts), id="checks")


def statistics(df: pd.DataFrame, column: str) -> tuple[float, float, float, float] | None:
    """min, max, final value and rms over every sample of a numeric column; None for other types."""
    if df[column].dtype.kind not in "fiub":
        return None
    y = df[column].to_numpy(dtype=float)
    return float(np.nanmin(y)), float(np.nanmax(y)), float(y[-1]), float(math.sqrt(np.nanmean(y * y)))


def series_section(page: Page, df: pd.DataFrame, buckets: int = BUCKETS) -> None:
    """One figure per component, one row per unit (shared x axis), every figure's x axis linked."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    units = df.attrs.get("units", {})
    t = df.index.to_numpy(dtype=float)
    groups: dict[str, list[str]] = {}
    for c in df.columns:
        if df[c].dtype.kind in "fiub":
            groups.setdefault(component_of(c), []).append(c)
    shown = min(len(t), 2 * buckets + 2)
    note = (f"{len(t)} samples per variable; plotted: the min/max envelope of {buckets} buckets (every peak "
            f"kept, at most {shown} points per line); the statistics below use every sample"
            if len(t) > 2 * buckets else f"{len(t)} samples per variable, all plotted")
    page.section("Time series", f'<p class="note" id="decimation">{esc(note)}</p>', id="series")
    for comp, cols in groups.items():
        by_unit: dict[str, list[str]] = {}
        for c in cols:
            by_unit.setdefault(units.get(c, "") or "-", []).append(c)
        fig = make_subplots(rows=len(by_unit), cols=1, shared_xaxes=True, vertical_spacing=0.04)
        for row, (unit, names) in enumerate(by_unit.items(), start=1):
            for c in names:
                x, y = envelope(t, df[c].to_numpy(dtype=float), buckets)
                fig.add_trace(go.Scatter(x=x, y=y, name=f"{c} [{unit}]", mode="lines", line={"width": 1},
                                         line_shape="hv" if df[c].dtype.kind in "iub" else "linear"),
                              row=row, col=1)
            fig.update_yaxes(title_text=f"[{unit}]", row=row, col=1, showgrid=True, gridcolor="#eee",
                             zeroline=False)
        fig.update_xaxes(title_text="time [s]", row=len(by_unit), col=1)
        fig.update_xaxes(showgrid=True, gridcolor="#eee")
        fig.update_layout(template="none", height=90 + 170 * len(by_unit),
                          margin={"l": 70, "r": 20, "t": 30, "b": 40}, hovermode="x unified",
                          legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 1, "xanchor": "right"})
        page.add(f'<h3 class="component">{esc(comp)}</h3>')
        page.figure(fig, link="time", cls="cosim-plot timeseries")
    rows = []
    for comp, cols in groups.items():
        for c in cols:
            s = statistics(df, c)
            rows.append((comp, c, units.get(c, ""), *s))
    text = [c for c in df.columns if df[c].dtype.kind not in "fiub"]
    page.add("<h3>Statistics (every sample)</h3>" + table(
        ["component", "variable", "unit", "min", "max", "final", "rms"], rows, id="stats-table"))
    if text:
        page.add(f'<p class="note">not plotted (text): {esc(", ".join(text))}</p>')


def run_report(df: pd.DataFrame, path: str | Path, system=None, title: str | None = None,
               buckets: int = BUCKETS) -> Path:
    """Write the HTML report of the run whose result is ``df`` (from :func:`cosim.simulate`) to ``path``."""
    from .page import plotly

    plotly()
    system = _system(df, system)
    name = system.name if system is not None else df.attrs.get("scenario", "run")
    page = Page(title or f"cosim run: {name}")
    header(page, system, df.attrs)
    run_section(page, df)
    equilibrium_section(page, df, system)
    parameters_section(page, df, system)
    checks_section(page, df)
    series_section(page, df, buckets)
    return page.write(path)
