"""Self-contained HTML reports of runs, analyses and sweeps (plotly, its JS embedded once; docs/user-guide.md).

:func:`report_html` writes the report of a run (the DataFrame of :func:`cosim.simulate`) or of a sweep (the
summary DataFrame of :func:`cosim.sweep`); ``cosim modes --html`` and ``cosim report --html`` use
:mod:`.modes` and :mod:`.analysis`.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd


def is_sweep(df: pd.DataFrame) -> bool:
    """A sweep summary (one row a run: ``run``, ``status``, ``error``), not a run's time series."""
    return {"run", "status", "error"} <= set(df.columns) and df.index.name != "time"


def report_html(df_or_sweep: pd.DataFrame, path: str | Path, system=None, title: str | None = None) -> Path:
    """Write the HTML report of a run result or a sweep summary to ``path``; return the path.

    ``system``: the :class:`cosim.System` of a run (default: loaded again from ``df.attrs["source"]``, the
    scenario's file or built-in name), for the parameter table's units, ranges and defaults.
    """
    if is_sweep(df_or_sweep):
        from .sweep import sweep_report

        return sweep_report(df_or_sweep, path, title=title)
    from .run import run_report

    return run_report(df_or_sweep, path, system=system, title=title)
