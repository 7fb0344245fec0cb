"""The HTML report of ``cosim report SCENARIO --html FILE.html``: the system's report text, the settings
given, and the PNG figures the report wrote (embedded as data URIs: the page stays one file)."""

from __future__ import annotations

import base64
from pathlib import Path

from .page import Page, esc, table
from .run import header


def analysis_report(path: str | Path, system, name: str, text: str, figures: list[Path],
                    parameters: dict | None = None) -> Path:
    page = Page(f"cosim report: {name}")
    header(page, system, {"scenario": name})
    settings = [(k, v, getattr(parameters, "origin", "parameters")) for k, v in (parameters or {}).items()]
    if settings:
        page.section("Settings", table(["name", "value", "source"], settings, id="settings-table"), id="settings")
    page.section("Report", f'<pre id="report-text">{esc(text)}</pre>', id="report")
    if figures:
        page.section("Figures")
        for f in figures:
            data = base64.b64encode(f.read_bytes()).decode("ascii")
            page.add(f'<figure><img class="report-figure" alt="{esc(f.name)}" style="max-width:100%" '
                     f'src="data:image/png;base64,{data}"><figcaption>{esc(f.name)}</figcaption></figure>')
    return page.write(path)
