"""The one obvious call: :func:`simulate` a scenario and get a pandas DataFrame."""

from __future__ import annotations

import inspect
import time
from pathlib import Path

import pandas as pd

from .algorithms.fixed_step import Algorithm
from .errors import SimulationError, UserError
from .execution import Execution
from .observers import CsvWriter, Observer, ParquetWriter, ProgressBar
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
    record: list[str] | None = None,
    input: str | Path | pd.DataFrame | None = None,
    start_time: float | None = None,
    extrapolation: int | None = None,
    out: str | Path | None = None,
    observers: list[Observer] = (),
    progress: bool = True,
    every: int = 1,
    substeps: dict[str, int] | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    min_step: float | None = None,
    max_step: float | None = None,
    control: str | None = None,
    on_residual: str | None = None,
    discard: str = "retry",
    power: bool = False,
    runtime: str = "auto",
    isolate: bool = False,
    call_timeout: float | None = None,
    memory_limit: float | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_every: float = 60.0,
    resume: str | Path | None = None,
    real_time: float | None = None,
    live: list[str] | None = None,
) -> pd.DataFrame:
    """Run ``scenario`` (built-in name, .toml/.ssp path or System) and return the results.

    Index ``time`` (s); columns ``component.variable``; ``df.attrs["units"]`` maps columns to SI units ('' where
    none is declared), ``df.attrs["types"]`` to their FMI types. ``outputs`` lists the variables to record (any
    causality and FMI type; default: the scenario's ``outputs``, else every output), ``record`` adds more.
    Dtypes: float64 (Real), int64 (Integer; Enumeration: the item value, names in
    ``df.attrs["enumerations"]``), bool (Boolean), string (String). ``input`` drives unconnected inputs from
    a table (CSV path, or DataFrame with a ``time`` column): continuous Reals interpolated linearly,
    discrete variables held (:mod:`cosim.inputs`); default: the scenario's ``input``.
    ``out`` streams rows to a CSV file while running (units in the sidecar ``FILE.units.json``; written as
    ``FILE.part`` and renamed into place at the end, :mod:`cosim.outputs`). On failure a
    :class:`~cosim.errors.SimulationError` is raised whose ``partial`` holds the rows computed so far (also
    already in ``out``).

    ``out`` ending in ``.parquet`` writes Parquet (pyarrow) instead of CSV. ``every`` keeps one
    communication point in N (memory and files). ``substeps`` maps components to sub-steps per macro
    step (multirate). ``rtol``, ``atol``, ``min_step``, ``max_step``, ``control`` ("outputs" or
    "energy") tune the variable-step methods ``adaptive`` and ``ecco``. ``on_residual`` ("refine",
    "warn" or "fail"; default: the scenario's ``[experiment] on_residual``, else "refine") is what the
    constraint hinge method does with a macro step ending above its tolerance; ``df.attrs["hinge"]``
    records per hinge the largest residual (m) and the refined and above-tolerance step counts
    (docs/hinge-coupling.md). ``discard`` "retry" (default)
    retries discarded steps with halved steps after rolling all units back; "fail" stops. ``power``
    adds ``bond.<a>--<b>.power`` / ``.residual`` columns for every port connection. ``runtime``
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
    repeat them; :mod:`cosim.checkpoint`).

    ``real_time`` paces the macro steps to the wall clock (1 = real time, 2 = twice as fast; :mod:`cosim.realtime`):
    a step that falls behind is counted and the run goes on; ``df.attrs["real_time"]`` holds the requested and
    achieved factors, the worst lag behind the clock (s) and the late slices and steps. The results are
    bit-identical to an unpaced run. ``live`` lists variables (``component.variable``, recorded if they are not)
    for a status line on stderr about every second: simulated time, real-time factor, their values.

    ``df.attrs["wall_time_s"]`` is the run's wall-clock time (s: loading the scenario and the FMUs,
    initialization, equilibrium solve, steps, freeing); ``df.attrs["parameter_sources"]`` says where each set
    value came from ("scenario", "SSP", "--set", "parameters"; :func:`cosim.checks.parameter_sources`) and
    ``df.attrs["equilibrium_solve"]`` how the equilibrium solve ended (iterations, largest residual, whether
    it met its tolerance); :func:`cosim.report_html` writes them into the HTML report.
    """
    began = time.perf_counter()
    system = scenario if isinstance(scenario, System) else load(scenario)
    run = dict(stop_time=stop_time, step=step, method=method, parameters=parameters, outputs=outputs,
               record=record, input=input, start_time=start_time, extrapolation=extrapolation, every=every,
               substeps=substeps, rtol=rtol, atol=atol, min_step=min_step, max_step=max_step, control=control,
               on_residual=on_residual,
               discard=discard, power=power, runtime=runtime, isolate=isolate, call_timeout=call_timeout,
               memory_limit=memory_limit)
    ck = None
    if resume is not None or checkpoint is not None:
        from . import checkpoint as ckmod

        if not (method is None or isinstance(method, str)):
            raise UserError("checkpoint/resume: give the method by name (a method object cannot be recorded)")
        if resume is not None:
            ck = ckmod.read(resume)
            run = ckmod.merge_arguments(ck, {k: v for k, v in run.items() if not ckmod.same(v, _DEFAULTS[k])})
            out = ck.get("out") if out is None else out  # the result file goes on where it was
    if out is not None:
        from .outputs import check_writable, result_format

        check_writable(out, "out")
        writer = ParquetWriter if result_format(out, "out") == "parquet" else CsvWriter
        observers = [*observers, writer(out, every=run["every"])]
    checkpointer = None
    if checkpoint is not None:
        from .outputs import check_writable

        checkpointer = ckmod.Checkpointer(check_writable(checkpoint, "--checkpoint"), checkpoint_every, run, out)
    if live:
        from .realtime import LiveView

        run["record"] = [*(run["record"] or []), *(v for v in live if v not in (run["record"] or []))]
        observers = [*observers, LiveView(live)]
        progress = False  # one status line at a time on stderr
    execution = Execution(system, observers=list(observers), checkpoint=checkpointer, real_time=real_time, **run)
    if progress:
        execution.observers.append(ProgressBar(execution.stop_time))
    with execution:
        execution.initialize(resume=ck)
        execution.run()
        df = execution.result()
    df.attrs["wall_time_s"] = time.perf_counter() - began  # from the call: loading, initialization, steps, freeing
    if execution.close_failures:  # the run completed; a unit failed to terminate (it was freed all the same)
        raise SimulationError(f"{'; '.join(execution.close_failures)} (the unit was freed; the results are "
                              "complete)", partial=df)
    return df


_DEFAULTS = {name: p.default for name, p in inspect.signature(simulate).parameters.items()}
