"""The one list of run options: :class:`RunConfig` (documentation, default and validation of each).

``cosim.simulate(scenario, config, **options)``, :class:`cosim.Execution`, :func:`cosim.sweep`, ``cosim run``
(its flags are generated from the fields' ``cli`` metadata, :func:`add_arguments`) and the analyses
(:mod:`cosim.analysis.settings`) all take a RunConfig or build one from keywords checked against its fields
(:func:`build`), so an option is declared here once. A field without a command-line flag names why it is
Python-only (``python_only`` metadata). Fields marked ``recorded`` define the run's results and are written into
a checkpoint (:mod:`cosim.io.checkpoint`); the others say how the run is driven (result file, progress, pacing,
checkpoints) and change no result.

Validation here needs no scenario (types, signs, choices: one line naming the option); what depends on the
scenario (a step against its FMUs, names of components and variables) is checked by the execution.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

from ..errors import UserError, close_matches, did_you_mean


def _option(default: Any, doc: str, *, cli: dict | None = None, python_only: str | None = None,
            recorded: bool = True) -> Any:
    """One RunConfig field: its default, documentation (with units), command-line flag (argparse keywords plus
    ``flag``) or the reason it has none, and whether it defines the results (recorded in a checkpoint)."""
    return field(default=default, metadata={"doc": doc, "cli": cli, "python_only": python_only,
                                            "recorded": recorded})


@dataclass(frozen=True)
class RunConfig:
    """Every option of one run (times in s). ``None`` takes the scenario's value; see each field's doc."""

    stop_time: float | None = _option(None, "stop time [s] (default: the scenario's [experiment] stop_time)",
                                      cli={"flag": "--stop-time", "type": float, "help": "stop time [s]"})
    step: float | None = _option(None, "macro (communication) step [s] > 0 (default: the scenario's)",
                                 cli={"flag": "--step", "type": float, "help": "macro step [s]"})
    method: Any = _option(None, "coupling method: a registered name (cosim.run.algorithms), an Algorithm object or "
                          "class (default: the scenario's)",
                          cli={"flag": "--method", "help": "coupling method (cosim.run.algorithms: jacobi, jacobi-pc, "
                               "gauss-seidel, adaptive, ecco, constraint, ...)"})
    parameters: Mapping | None = _option(None, "parameter values {component.variable: value} (SI units of each "
                                         "variable), over the scenario's",
                                         cli={"flag": "--set", "action": "append", "metavar": "NAME=VALUE",
                                              "help": "set a parameter, e.g. road.frequency=11"})
    outputs: list[str] | None = _option(None, "recorded variables component.variable (any causality and type; "
                                        "default: the scenario's outputs, else every output)",
                                        cli={"flag": "--outputs", "action": "append", "metavar": "COMPONENT.VARIABLE",
                                             "help": "record these variables instead of the scenario's outputs "
                                                     "(repeatable)"})
    record: list[str] | None = _option(None, "variables recorded in addition to outputs",
                                       cli={"flag": "--record", "action": "append", "metavar": "COMPONENT.VARIABLE",
                                            "help": "also record this variable (repeatable; any causality: output, "
                                                    "local, parameter, input; any FMI type)"})
    input: Any = _option(None, "input table driving unconnected inputs: CSV path or DataFrame with a time column [s] "
                         "(default: the scenario's input)",
                         cli={"flag": "--input", "metavar": "FILE.csv",
                              "help": "drive unconnected inputs from a CSV table (columns time, component.variable; "
                                      "continuous Reals interpolated linearly, discrete variables held); replaces "
                                      "the scenario's input"})
    start_time: float | None = _option(None, "start time [s] (default: the scenario's)",
                                       cli={"flag": "--start-time", "type": float, "help": "start time [s]"})
    extrapolation: int | None = _option(None, "rate-input extrapolation order 0..3 (default: the scenario's)",
                                        cli={"flag": "--extrapolation", "type": int, "choices": (0, 1, 2, 3),
                                             "help": "rate-input extrapolation order (coupling error order + 1)"})
    out: str | Path | None = _option(None, "result file streamed while running (.csv, or .parquet)",
                                     cli={"flag": "--out", "help": "result file (.csv streamed while running, or "
                                          ".parquet)"}, recorded=False)
    observers: tuple = _option((), "extra cosim.io.observers.Observer objects told every communication point",
                               python_only="Observer objects are Python code", recorded=False)
    progress: bool = _option(True, "a progress bar on stderr (shown on a terminal, for runs longer than 2 s)",
                             cli={"flag": "--no-progress", "action": "store_false", "dest": "progress",
                                  "default": True, "help": "no progress bar on stderr"}, recorded=False)
    every: int = _option(1, "keep one communication point in N (memory and files; the result checks still read "
                            "every point), N >= 1",
                         cli={"flag": "--every", "type": int, "default": 1, "metavar": "N",
                              "help": "keep one communication point in N"})
    substeps: Mapping | None = _option(None, "sub-steps per macro step {component: N >= 1} (multirate)",
                                       cli={"flag": "--substeps", "action": "append", "metavar": "COMPONENT=N",
                                            "help": "sub-steps of COMPONENT per macro step (multirate; repeatable)"})
    rtol: float | None = _option(None, "relative tolerance of the variable-step methods (adaptive, ecco)",
                                 cli={"flag": "--rtol", "type": float, "help": "relative tolerance (adaptive, ecco)"})
    atol: float | None = _option(None, "absolute tolerance of the variable-step methods, in the outputs' units",
                                 cli={"flag": "--atol", "type": float, "help": "absolute tolerance (adaptive, ecco)"})
    min_step: float | None = _option(None, "smallest step [s] of the variable-step methods and of the discard "
                                     "retry (default: step / 1024)",
                                     cli={"flag": "--min-step", "type": float, "metavar": "SECONDS",
                                          "help": "smallest step of variable-step methods and discard retries [s]"})
    max_step: float | None = _option(None, "largest step [s] of the variable-step methods",
                                     cli={"flag": "--max-step", "type": float, "metavar": "SECONDS",
                                          "help": "largest step of variable-step methods [s]"})
    control: str | None = _option(None, "error control of method adaptive: 'outputs' or 'energy'",
                                  cli={"flag": "--control", "choices": ("outputs", "energy"),
                                       "help": "error control of method adaptive"})
    on_residual: str | None = _option(None, "constraint hinges, a macro step ending above tolerance: 'refine', "
                                      "'warn' or 'fail' (default: the scenario's, else 'refine')",
                                      cli={"flag": "--on-residual", "choices": ("refine", "warn", "fail"),
                                           "help": "constraint hinges: a macro step ending above the corrector's "
                                                   "tolerance is retaken in sub-steps (refine, default), kept with a "
                                                   "warning (warn) or stops the run (fail)"})
    discard: str = _option("retry", "a discarded step: 'retry' (roll back, halve the step) or 'fail'",
                           cli={"flag": "--discard", "choices": ("retry", "fail"), "default": "retry",
                                "help": "a discarded step is retried with halved steps (retry, default) or fails"})
    power: bool = _option(False, "add bond.<a>--<b>.power [W] and .residual columns for every port connection",
                          cli={"flag": "--power", "action": "store_true", "default": False,
                               "help": "record the power [W] of every port connection"})
    runtime: str = _option("auto", "unit FMUs: 'auto', 'python', 'native' or 'native3' (docs/native.md)",
                           cli={"flag": "--runtime", "choices": ("auto", "python", "native"), "default": "auto",
                                "help": "unit FMUs: auto (default: native where a C compiler is found, else "
                                        "pythonfmu), pythonfmu, or native C (built on first use); with --fmi 3: "
                                        "native3"})
    isolate: bool = _option(False, "run every unit in a worker process of its own (docs/isolation.md)",
                            cli={"flag": "--isolate", "action": "store_true", "default": False,
                                 "help": "run every unit in a worker process: a crash, hang or runaway memory fails "
                                         "the run, not the master (docs/isolation.md)"})
    isolate_shared: bool = _option(False, "isolated units share one worker process (the master stays protected, "
                                   "the units are not from each other; docs/isolation.md)",
                                   cli={"flag": "--isolate-shared", "action": "store_true", "default": False,
                                        "help": "isolated units share one worker process: fewer process wake-ups "
                                                "per step, a crash still names its unit (docs/isolation.md)"},
                                   recorded=False)
    isolate_cores: str = _option("auto", "isolated units: 'one' runs the master's thread and the workers on one core "
                                 "(a wake-up is a switch on that core), 'all' on every core the master may use; "
                                 "'auto': 'one' unless every worker and the master have a core of their own and the "
                                 "units do not share a worker (docs/isolation.md)",
                                 cli={"flag": "--isolate-cores", "choices": ("auto", "one", "all"), "default": "auto",
                                      "help": "isolated units: run the master and the workers on one core (one), on "
                                              "every core (all), or auto (default: one unless each process has a "
                                              "core of its own; docs/isolation.md)"},
                                 recorded=False)
    call_timeout: float | None = _option(None, "isolated units: deadline of one FMI call [s] > 0 (default 60)",
                                         cli={"flag": "--call-timeout", "type": float, "metavar": "SECONDS",
                                              "help": "isolated units: deadline of one call before the worker is "
                                                      "killed (default 60)"})
    memory_limit: float | None = _option(None, "isolated units: memory a worker may add [MB] >= 0, 0: none "
                                         "(default 2048)",
                                         cli={"flag": "--memory-limit", "type": float, "metavar": "MB",
                                              "help": "isolated units: address space a worker may add to its start "
                                                      "size (default 2048)"})
    checkpoint: str | Path | None = _option(None, "checkpoint file written while running (cosim.io.checkpoint)",
                                            cli={"flag": "--checkpoint", "metavar": "FILE",
                                                 "help": "write the run's state (FMU states, master histories, rows "
                                                         "so far) to FILE while running"}, recorded=False)
    checkpoint_every: float = _option(60.0, "wall-clock time between checkpoints [s] > 0",
                                      cli={"flag": "--checkpoint-every", "type": float, "metavar": "SECONDS",
                                           "help": "wall-clock seconds between checkpoints (default 60)"},
                                      recorded=False)
    resume: str | Path | None = _option(None, "continue the run checkpointed in this file, bit-identically",
                                        cli={"flag": "--resume", "metavar": "FILE",
                                             "help": "continue the run checkpointed in FILE (same settings)"},
                                        recorded=False)
    real_time: float | None = _option(None, "pace the macro steps to the wall clock: factor > 0 (1 = real time)",
                                      cli={"flag": "--real-time", "nargs": "?", "const": 1.0, "metavar": "FACTOR",
                                           "help": "pace the macro steps to the wall clock (FACTOR 1 = real time, "
                                                   "the default; 2 = twice as fast); reports the achieved factor and "
                                                   "the worst lag"}, recorded=False)
    live: list[str] | None = _option(None, "variables component.variable on a status line on stderr each second",
                                     cli={"flag": "--live", "nargs": "+", "metavar": "VAR",
                                          "help": "status line each second on stderr: time, real-time factor and "
                                                  "these COMPONENT.VARIABLEs"}, recorded=False)

    def __post_init__(self) -> None:
        self._validate(OPTIONS)

    def _validate(self, names: Any) -> None:
        """Each check of the options ``names`` (one UserError line naming the option), then the rules between
        options."""
        for name in names:
            check = _CHECKS.get(name)
            if check is not None:
                check(name, getattr(self, name))
        if (self.checkpoint is not None or self.resume is not None) and not (
                self.method is None or isinstance(self.method, str)):
            raise UserError("checkpoint/resume: give the method by name (a method object cannot be recorded)")

    def replace(self, **changes: Any) -> RunConfig:
        """A copy with ``changes`` (names checked as :func:`build` does; only the changed options are validated
        again, the others were when this one was made)."""
        _check_names(changes)
        if not changes:
            return self
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.__dict__.update(changes)
        new._validate([name for name in OPTIONS if name in changes])  # in field order, as a new config
        return new

    def recorded(self) -> dict[str, Any]:
        """The options that define the results (what a checkpoint records and a resume must repeat)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.metadata["recorded"]}

    def changed(self) -> dict[str, Any]:
        """The options that differ from their defaults."""
        return {k: v for k, v in options(self).items() if not _same(v, DEFAULTS[k])}


def options(config: RunConfig) -> dict[str, Any]:
    """Every option by name (values as given, not copied as :func:`dataclasses.asdict` would)."""
    return {f.name: getattr(config, f.name) for f in fields(config)}


def _same(a: Any, b: Any) -> bool:
    """Whether an option's value is its default (an empty list, tuple or dict is none; a DataFrame never is)."""
    a, b = (None if isinstance(x, (dict, list, tuple)) and not x else x for x in (a, b))
    if a is b:
        return True
    if hasattr(a, "equals") or hasattr(b, "equals") or isinstance(a, bool) != isinstance(b, bool):
        return False
    return bool(a == b)


OPTIONS: tuple[str, ...] = tuple(f.name for f in fields(RunConfig))
PER_RUN: tuple[str, ...] = ("out", "observers", "checkpoint", "checkpoint_every", "resume", "real_time", "live")
"""Options that drive one interactive run and have no meaning in a sweep (:func:`cosim.sweep`'s own ``out`` and
``progress`` are its folder and progress line)."""
DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(RunConfig) if f.default is not MISSING}


def _check_names(options: Mapping[str, Any], where: str = "run option") -> None:
    for key in options:
        if key not in DEFAULTS:
            raise UserError(f"unknown {where} {key!r}{did_you_mean(close_matches(key, OPTIONS))}; the options are "
                            "the fields of cosim.RunConfig")


def build(config: RunConfig | None = None, **options: Any) -> RunConfig:
    """``config`` (default: all defaults) with ``options`` (RunConfig field names) replacing its values."""
    if config is not None and not isinstance(config, RunConfig):
        raise UserError(f"config must be a cosim.RunConfig, got {type(config).__name__}")
    # the defaults were validated once (DEFAULT_CONFIG): only the options given are validated again
    return (DEFAULT_CONFIG if config is None else config).replace(**options)


# ------------------------------------------------------------------------------------------- validation
def _number(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False,
            what: str = "a number") -> None:
    if value is None:
        return
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
    if ok and positive:
        ok = value > 0
    if ok and nonnegative:
        ok = value >= 0
    if not ok:
        raise UserError(f"{name} must be {what}, got {value!r}")


def _seconds(name: str, value: Any) -> None:
    _number(name, value, what="a finite number of seconds")


def _positive_seconds(name: str, value: Any) -> None:
    _number(name, value, positive=True, what="a positive number of seconds")


def _positive(name: str, value: Any) -> None:
    _number(name, value, positive=True, what="a positive number")


def _names(name: str, value: Any) -> None:
    if value is None:
        return
    if isinstance(value, (str, bytes)) or not all(isinstance(v, str) for v in value):
        raise UserError(f"{name} must be a list of 'component.variable' names, got {value!r}")


def _mapping(name: str, value: Any) -> None:
    if value is not None and not isinstance(value, Mapping):
        raise UserError(f"{name} must be a dict, got {type(value).__name__}")


def _flag(name: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise UserError(f"{name} must be True or False, got {value!r}")


def _choice(*choices: str, optional: bool = True):
    def check(name: str, value: Any) -> None:
        if (value is None and optional) or value in choices:
            return
        raise UserError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return check


def _whole(minimum: int, optional: bool):
    def check(name: str, value: Any) -> None:
        if value is None and optional:
            return
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise UserError(f"{name} must be a whole number >= {minimum}, got {value!r}")
    return check


def _path(name: str, value: Any) -> None:
    if value is not None and not isinstance(value, (str, Path)):
        raise UserError(f"{name} must be a file path, got {type(value).__name__}")


def _input(name: str, value: Any) -> None:
    if value is not None and not isinstance(value, (str, Path)) and type(value).__name__ != "DataFrame":
        raise UserError(f"input must be a CSV path or a pandas DataFrame, got {type(value).__name__}")


def _call_timeout(name: str, value: Any) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                              or not math.isfinite(value) or not value > 0):
        raise UserError(f"call timeout must be a positive number of s, got {value!r}")


def _memory_limit(name: str, value: Any) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                              or not math.isfinite(value) or not value >= 0):
        raise UserError(f"memory limit must be a number of MB >= 0 (0: no limit), got {value!r}")


def _checkpoint_every(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise UserError(f"--checkpoint-every {value}: expected a positive number of seconds")


def _real_time(name: str, value: Any) -> None:
    if value is not None:
        from .realtime import check_factor

        check_factor(value)


def _observers(name: str, value: Any) -> None:
    from ..io.observers import Observer

    bad = [o for o in value if not isinstance(o, Observer)]
    if bad:
        raise UserError(f"observers must be cosim.io.observers.Observer objects, got {type(bad[0]).__name__}")


_CHECKS = {
    "stop_time": _seconds, "start_time": _seconds, "step": _positive_seconds, "parameters": _mapping,
    "outputs": _names, "record": _names, "live": _names, "input": _input,
    "extrapolation": _whole(0, optional=True), "out": _path, "observers": _observers, "progress": _flag,
    "every": _whole(1, optional=False), "substeps": _mapping, "rtol": _positive, "atol": _positive,
    "min_step": _positive_seconds, "max_step": _positive_seconds,
    "discard": _choice("retry", "fail", optional=False), "power": _flag,
    "runtime": _choice("auto", "python", "native", "native3", optional=False), "isolate": _flag,
    "isolate_shared": _flag, "isolate_cores": _choice("auto", "one", "all", optional=False),
    "call_timeout": _call_timeout, "memory_limit": _memory_limit, "checkpoint": _path,
    "checkpoint_every": _checkpoint_every, "resume": _path, "real_time": _real_time,
}
"""Per option, its check (one UserError line naming the option). control and on_residual are checked by the
method they apply to (its own choices); method by :func:`cosim.run.algorithms.make_method`."""

DEFAULT_CONFIG = RunConfig()
"""Every option at its default (frozen; :func:`build` replaces what it is given)."""


# ------------------------------------------------------------------------------------------- command line
def add_arguments(parser: Any, overrides: Mapping[str, dict] | None = None, skip: tuple[str, ...] = ()) -> None:
    """Add one flag per RunConfig field that has one (``cli`` metadata) to an argparse ``parser``; ``overrides``:
    per field, argparse keywords replacing the declared ones (a converter with a friendlier message, a help
    text listing what is registered at run time); ``skip``: fields left out (a command's own meaning of them)."""
    for f in fields(RunConfig):
        spec = f.metadata["cli"]
        if spec is None or f.name in skip:
            continue
        spec = dict(spec)
        spec.update((overrides or {}).get(f.name, {}))
        flag = spec.pop("flag")
        spec.setdefault("dest", f.name)
        parser.add_argument(flag, **spec)


def cli_flags() -> dict[str, str]:
    """Field name -> its command-line flag (fields that have one)."""
    return {f.name: f.metadata["cli"]["flag"] for f in fields(RunConfig) if f.metadata["cli"] is not None}


def python_only() -> dict[str, str]:
    """Field name -> why it has no command-line flag."""
    return {f.name: f.metadata["python_only"] for f in fields(RunConfig) if f.metadata["cli"] is None}


def documentation() -> dict[str, str]:
    """Field name -> its documentation line (units, default)."""
    return {f.name: f.metadata["doc"] for f in fields(RunConfig)}
