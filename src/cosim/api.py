"""The one obvious call: :func:`simulate` a scenario and get a pandas DataFrame."""

from __future__ import annotations

import dataclasses
import inspect
import time
from pathlib import Path
from typing import Any

import pandas as pd

from .describe.scenario import load
from .describe.system import System
from .errors import SimulationError
from .run.config import RunConfig, build
from .run.execution import Execution


def simulate(scenario: str | Path | System, config: RunConfig | None = None, **options: Any) -> pd.DataFrame:
    """Run ``scenario`` (built-in name, .toml/.ssp path or System) and return the results.

    The options are the fields of :class:`cosim.RunConfig` (documentation, default and check of each:
    :mod:`cosim.run.config`), given as ``config``, as keywords, or both (keywords over ``config``); an unknown
    keyword is a one-line UserError. ``help(cosim.simulate)`` shows them all in the signature.

    Index ``time`` (s); columns ``component.variable``; ``df.attrs["units"]`` maps columns to SI units ('' where
    none is declared), ``df.attrs["types"]`` to their FMI types. ``outputs`` lists the variables to record (any
    causality and FMI type; default: the scenario's ``outputs``, else every output), ``record`` adds more.
    Dtypes: float64 (Real), int64 (Integer; Enumeration: the item value, names in
    ``df.attrs["enumerations"]``), bool (Boolean), string (String). ``input`` drives unconnected inputs from
    a table (CSV path, or DataFrame with a ``time`` column): continuous Reals interpolated linearly,
    discrete variables held (:mod:`cosim.io.inputs`); default: the scenario's ``input``.
    ``out`` streams rows to a CSV file while running (units in the sidecar ``FILE.units.json``; written as
    ``FILE.part`` and renamed into place at the end, :mod:`cosim.io.outputs`). On failure a
    :class:`~cosim.errors.SimulationError` is raised whose ``partial`` holds the rows computed so far (also
    already in ``out``).

    ``out`` ending in ``.parquet`` writes Parquet (pyarrow) instead of CSV. ``every`` keeps one
    communication point in N (memory and files; the result checks still read every point). ``substeps`` maps
    components to sub-steps per macro step (multirate). ``rtol``, ``atol``, ``min_step``, ``max_step``,
    ``control`` ("outputs" or "energy") tune the variable-step methods ``adaptive`` and ``ecco``.
    ``on_residual`` ("refine", "warn" or "fail"; default: the scenario's ``[experiment] on_residual``, else
    "refine") is what the constraint hinge method does with a macro step ending above its tolerance;
    ``df.attrs["hinge"]`` records per hinge the largest residual (m) and the refined and above-tolerance step
    counts (docs/hinge-coupling.md). ``discard`` "retry" (default) retries discarded steps with halved steps
    after rolling all units back; "fail" stops. ``power`` adds ``bond.<a>--<b>.power`` / ``.residual`` columns
    for every port connection. ``runtime``
    "auto" (default: "native" where a C compiler is found, else "python"), "python" (the pythonfmu FMUs,
    every FMU used as found), "native" (the generated C FMUs of cosim's units, built on first use) or
    "native3" (the same as FMI 3.0 Co-Simulation FMUs, ``fmus/native3/``). A native runtime replaces an FMU
    only when its content shows cosim built it from a unit source, by the native build of that very source;
    third-party FMUs and FMUs of other units are used as they are (:func:`cosim.build.find_fmu`, lookup order
    in docs/user-guide.md). ``df.attrs["runtimes"]`` says per component what ran ("native", "python" or
    "third-party"), ``df.attrs["runtime"]`` summarizes it ("mixed" when cosim's units differ) and
    ``df.attrs["runtime_requested"]`` keeps the argument. ``isolate``
    True runs every unit in a worker process of its own (else the scenario's per-component ``isolate``):
    a crash, a hang past ``call_timeout`` (s, default 60) or memory beyond ``memory_limit`` (MB, default
    2048) in a unit fails the run: a SimulationError caused by a :class:`~cosim.errors.WorkerFailure` naming
    the unit, the FMI call, the time and the cause (docs/isolation.md).

    ``checkpoint`` writes the run's state (FMU states, the master's histories, the rows so far) to that file
    every ``checkpoint_every`` s of wall-clock time; ``resume`` continues the run of such a file, bit-identically
    to an uninterrupted run (the other arguments, ``out`` too, default to the checkpointed run's, and may only
    repeat them; :mod:`cosim.io.checkpoint`).

    ``real_time`` paces the macro steps to the wall clock (1 = real time, 2 = twice as fast; :mod:`cosim.run.realtime`):
    a step that falls behind is counted and the run goes on; ``df.attrs["real_time"]`` holds the requested and
    achieved factors, the worst lag behind the clock (s) and the late slices and steps. The results are
    bit-identical to an unpaced run. ``live`` lists variables (``component.variable``, recorded if they are not)
    for a status line on stderr about every second: simulated time, real-time factor, their values.

    ``df.attrs["wall_time_s"]`` is the run's wall-clock time (s: loading the scenario and the FMUs,
    initialization, equilibrium solve, steps, freeing); ``df.attrs["parameter_sources"]`` says where each set
    value came from ("scenario", "SSP", "--set", "parameters"; :func:`cosim.describe.checks.parameter_sources`) and
    ``df.attrs["equilibrium_solve"]`` how the equilibrium solve ended (iterations, largest residual, whether
    it met its tolerance); :func:`cosim.report_html` writes them into the HTML report.
    """
    began = time.perf_counter()
    config = build(config, **options)  # every option checked before the scenario is loaded
    system = scenario if isinstance(scenario, System) else load(scenario)
    execution = Execution(system, config)
    with execution:
        execution.initialize()
        execution.run()
        df = execution.result()
    df.attrs["wall_time_s"] = time.perf_counter() - began  # from the call: loading, initialization, steps, freeing
    if execution.close_failures:  # the run completed; a unit failed to terminate (it was freed all the same)
        raise SimulationError(f"{'; '.join(execution.close_failures)} (the unit was freed; the results are "
                              "complete)", partial=df)
    return df


def _signature() -> inspect.Signature:
    """simulate's signature as help() and editors show it: scenario, config, then every RunConfig field (keyword
    only, with its default), generated from the one list."""
    own = list(inspect.signature(simulate).parameters.values())[:2]
    fields = [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default, annotation=f.type)
              for f in dataclasses.fields(RunConfig)]
    return inspect.Signature([*own, *fields], return_annotation="pd.DataFrame")


simulate.__signature__ = _signature()
