"""The HTML report of a sweep (``cosim sweep ... --html``, DIR/report.html; ``cosim.report_html(summary, path)``).

Sections: the specification (``DIR/sweep.json``: scenario, grid, distributions, metrics, runtime), the summary
table (one row a run, sortable by any column), every metric against every swept parameter (scatter; a heat
map of the grid mean when two grid axes have several values each) and the failed runs with the first line of
their causes.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from .page import Page, plotly, table

FIXED = ("run", "status", "error", "warnings", "wall_time_s")


def _spec(summary: pd.DataFrame) -> dict:
    out = summary.attrs.get("out")
    path = Path(out) / "sweep.json" if out else None
    if path is not None and path.is_file():
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            return {}
    return {}


def swept_and_metrics(summary: pd.DataFrame, spec: dict) -> tuple[list[str], list[str]]:
    """The parameter columns and the metric columns of a summary (from the specification when there)."""
    metrics = [m for m in spec.get("metrics", []) if m in summary.columns]
    if not spec:  # no sweep.json: the columns between run and status are the parameters
        cols = list(summary.columns)
        params = cols[cols.index("run") + 1:cols.index("status")] if "status" in cols else []
        metrics = cols[cols.index("wall_time_s") + 1:] if "wall_time_s" in cols else []
        return params, metrics
    params = [c for c in summary.columns if c not in FIXED and c not in metrics]
    return params, metrics


def first_line(text: object) -> str:
    lines = str(text or "").strip().splitlines()
    return lines[0] if lines else "(no message)"


def sweep_report(summary: pd.DataFrame, path: str | Path, title: str | None = None) -> Path:
    """Write the HTML report of a sweep summary (the DataFrame :func:`cosim.sweep` returns) to ``path``."""
    plotly()
    import plotly.graph_objects as go

    spec = _spec(summary)
    params, metrics = swept_and_metrics(summary, spec)
    name = spec.get("scenario") or "sweep"
    page = Page(title or f"cosim sweep: {name}")
    failed = summary[summary["status"] != "ok"]
    ok = summary[summary["status"] == "ok"]
    facts = [("scenario", name), ("file", spec.get("source", "")), ("runs", len(summary)), ("ok", len(ok)),
             ("failed", len(failed)),
             ("with warnings", int((ok["warnings"] > 0).sum()) if "warnings" in summary.columns else ""),
             ("stop time [s]", spec.get("stop_time")), ("macro step [s]", spec.get("step")),
             ("method", spec.get("method") or "the scenario's"), ("runtime", spec.get("runtime", "")),
             ("grid", ", ".join(f"{k} ({len(v)} values)" for k, v in spec.get("grid", {}).items())),
             ("Monte Carlo", f"{spec['monte_carlo']} samples of " + ", ".join(
                 f"{k} ~ {v}" for k, v in spec.get("dist", {}).items()) + f", seed {spec.get('seed')}"
              if spec.get("monte_carlo") else ""),
             ("metrics", ", ".join(metrics)), ("results", summary.attrs.get("out", ""))]
    page.section("Sweep", table(["", "value"], facts, id="sweep-table", sortable=False), id="sweep")
    counted = ["warnings"] if "warnings" in summary.columns else []  # (a summary of an earlier version: none)
    shown = ["run", *params, "status", *counted, "wall_time_s", *metrics]
    rows = [[r[c] for c in shown] for _, r in summary.iterrows()]
    page.section("Summary (click a heading to sort)", table(
        [c if c != "wall_time_s" else "wall time [s]" for c in shown], rows, id="summary-table",
        row_class=["" if s == "ok" else "fail" for s in summary["status"]]), id="summary")
    grid = [k for k, v in spec.get("grid", {}).items() if len(v) > 1 and k in summary.columns] if spec else [
        p for p in params if summary[p].nunique() > 1]
    numeric = [p for p in params if pd.api.types.is_numeric_dtype(summary[p])]
    page.section("Metrics against parameters", "" if metrics and params else
                 "<p>no metric given (--metric): nothing to plot</p>", id="plots")
    for m in metrics:
        for p in params:
            fig = go.Figure(go.Scatter(x=ok[p].to_numpy() if p in numeric else ok[p].astype(str).to_numpy(),
                                       y=ok[m].to_numpy(dtype=float), mode="markers",
                                       text=[f"run {r}" for r in ok["run"]], name=m))
            fig.update_layout(template="none", title={"text": f"{m} against {p}", "x": 0.01}, height=340,
                              xaxis_title=p, yaxis_title=m, margin={"l": 70, "r": 20, "t": 40, "b": 50})
            page.figure(fig, cls="cosim-plot scatter")
        if len(grid) == 2:
            a, b = grid
            mean = ok.groupby([b, a])[m].mean().unstack(a)  # Monte Carlo samples at a grid point: their mean
            fig = go.Figure(go.Heatmap(x=[str(v) for v in mean.columns], y=[str(v) for v in mean.index],
                                       z=mean.to_numpy(dtype=float), colorbar={"title": {"text": m}}))
            fig.update_layout(template="none", title={"text": f"{m} over {a} and {b}", "x": 0.01}, height=420,
                              xaxis_title=a, yaxis_title=b, margin={"l": 90, "r": 20, "t": 40, "b": 50})
            page.figure(fig, cls="cosim-plot heatmap")
    if len(failed):
        page.section(f"Failed runs ({len(failed)})", table(
            ["run", *params, "cause"], [[r["run"], *[r[p] for p in params], first_line(r["error"])]
                                        for _, r in failed.iterrows()], id="failed-table"), id="failed")
    else:
        page.section("Failed runs", "<p id=failed-table>none</p>", id="failed")
    return page.write(path)
