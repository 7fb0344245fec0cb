"""The one obvious call: :func:`simulate` a scenario and get a pandas DataFrame."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from .algorithms.fixed_step import Algorithm
from .execution import Execution
from .observers import CsvWriter, Observer, ProgressBar
from .scenario import load
from .system import System


def simulate(
    scenario: str | Path | System,
    stop_time: float | None = None,
    step: float | None = None,
    method: str | Algorithm | type[Algorithm] | None = None,
    parameters: dict[str, float | int | bool | str] | None = None,
    outputs: list[str] | None = None,
    *,
    start_time: float | None = None,
    extrapolation: int | None = None,
    out: str | Path | None = None,
    observers: list[Observer] = (),
    progress: bool = True,
) -> pd.DataFrame:
    """Run ``scenario`` (built-in name, .toml/.ssp path or System) and return the results.

    Index ``time`` (s); columns ``component.variable``; ``df.attrs["units"]`` maps columns to SI units.
    ``out`` streams rows to a CSV file while running. On failure a :class:`~cosim.errors.SimulationError`
    is raised whose ``partial`` holds the rows computed so far (also already in ``out``).
    """
    system = scenario if isinstance(scenario, System) else load(scenario)
    obs = list(observers)
    if out is not None:
        obs.append(CsvWriter(out))
    execution = Execution(system, stop_time=stop_time, step=step, start_time=start_time, method=method,
                          extrapolation=extrapolation, parameters=parameters, outputs=outputs, observers=obs)
    if progress:
        execution.observers.append(ProgressBar(execution.stop_time))
    with execution:
        execution.initialize()
        execution.run()
        return execution.result()
