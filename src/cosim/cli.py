"""Command line: ``cosim list | run | check | export | build | validate``. Exit 2 on user errors, 1 on run failures.

The CLI holds no logic the Python API lacks; every command is a thin front over a function.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .errors import CosimError, SimulationError, UserError


def _parse_set(items: list[str], typed: bool = False) -> dict[str, float | str]:
    """``--set COMPONENT.NAME=VALUE`` items. ``typed``: the values stay text, converted to each variable's
    declared type by the execution (cosim.fmi.values.coerce); otherwise numbers become floats."""
    from .describe.checks import Overrides

    out: dict[str, float | str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name or "." not in name:
            raise UserError(f"--set {item!r}: expected COMPONENT.NAME=VALUE")
        if typed:
            out[name] = value
            continue
        try:
            out[name] = float(value)
        except ValueError:
            out[name] = value  # strings are checked against the variable's type by the execution
    return Overrides(out, "--set")  # range errors name --set as the source


def _analysis_settings(args: argparse.Namespace, more: dict | None = None) -> dict[str, float | str]:
    """The ``--set`` items of an analysis command, checked against the scenario before anything runs (a name
    it does not have, a value out of range: one line, exit 2, as ``cosim run``). ``more``: other settings the
    command applies to its runs (e.g. the first value of each --vary), checked with them. The result goes
    whole to every part of the analysis (cosim.analysis.settings)."""
    from .analysis.settings import check_parameters
    from .describe.scenario import load

    params = _parse_set(args.set or [])
    runtime = getattr(args, "runtime", None)  # report: a system option, not parsed here
    check_parameters(load(args.scenario), {**params, **more} if more else params,
                     runtime=runtime if runtime in ("auto", "python", "native") else "auto")
    return params


def _cell(v: object) -> str:
    """One summary cell: floats in e-format, other types (int, bool, str) as they are."""
    return f"{v:24.6e}" if isinstance(v, float) else str(v).rjust(24)


def _summary(df, columns: list[str]) -> str:
    units = df.attrs.get("units", {})
    cols = [c for c in columns if c in df.columns] or list(df.columns[:4])
    n = len(df)
    rows = sorted({int(round(i * (n - 1) / 12)) for i in range(13)}) if n else []
    table = df.iloc[rows][cols]
    header = "time [s]".rjust(10) + "".join(f"{c} [{units.get(c, '')}]".rjust(24) for c in cols)
    lines = [header]
    for t, row in table.iterrows():
        lines.append(f"{t:10.4f}" + "".join(_cell(v) for v in row.values))
    lines.append("")
    real = [df[c].dtype.kind == "f" for c in cols]
    lines.append("max |value|".rjust(10) + "".join(f"{df[c].abs().max():24.6e}" if r else "".rjust(24)
                                                   for c, r in zip(cols, real)))
    lines.append("rms".rjust(10) + "".join(f"{math.sqrt((df[c] ** 2).mean()):24.6e}" if r else "".rjust(24)
                                           for c, r in zip(cols, real)))
    return "\n".join(lines)


def plot(df, columns: list[str], path: Path, title: str) -> None:
    """Write a PNG with one axis per variable (time in s on the x axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = [c for c in columns if c in df.columns] or list(df.columns[:3])
    units = df.attrs.get("units", {})
    fig, axes = plt.subplots(len(cols), 1, figsize=(8, 2.2 * len(cols)), sharex=True, squeeze=False)
    for ax, c in zip(axes[:, 0], cols):
        ax.plot(df.index.values, df[c].values, lw=0.8)
        ax.set_ylabel(f"{c}\n[{units.get(c, '')}]")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _write(df, path: Path) -> None:
    from .io.outputs import check_writable, write_frame

    check_writable(path, "--out")
    write_frame(df, path)


def _info_stream():
    """Where the run's header lines go: stdout on a terminal, stderr otherwise (stdout keeps the table)."""
    return sys.stdout if sys.stdout.isatty() else sys.stderr


def _check_outputs(args: argparse.Namespace) -> None:
    """Before a run: a known result format and writable folders for --out and --plot (one line, exit 2)."""
    from .io.outputs import check_writable, result_format

    if args.out:
        result_format(args.out, "--out")
        check_writable(args.out, "--out")
    if args.plot:
        check_writable(args.plot, "--plot")
    check_html(args)
    if getattr(args, "checkpoint_every", None) is not None and not getattr(args, "checkpoint", None):
        raise UserError("--checkpoint-every: give the checkpoint file with --checkpoint FILE")


def check_html(args: argparse.Namespace) -> None:
    """Before a run or an analysis: ``--html FILE`` names an .html file in a writable folder and plotly is there
    (one line, exit 2)."""
    path = getattr(args, "html", None)
    if not path:
        return
    from .io.outputs import check_writable
    from .report.html.page import plotly

    if not str(path).lower().endswith((".html", ".htm")):
        raise UserError(f"--html {path}: the report file name must end in .html")
    check_writable(path, "--html")
    plotly()


def write_html(args: argparse.Namespace, write, info=None) -> int:
    """Write the ``--html`` report by ``write(path)``; 0, or 1 with one line when it fails (results kept)."""
    if not getattr(args, "html", None):
        return 0
    try:
        write(Path(args.html))
    except CosimError:
        raise
    except Exception as exc:  # noqa: BLE001 - the computation is done; say why the report is not
        print(f"cosim: error: --html {args.html}: writing the report failed ({type(exc).__name__}: {exc})",
              file=sys.stderr)
        return 1
    print(f"wrote {args.html}", file=info or _info_stream())
    return 0


def _kept(out: str | None, partial) -> str:
    if partial is None:  # failed before the first row (initialization): no file was written
        return f"; nothing written to {out}" if out else ""
    rows = len(partial)
    if out and Path(f"{out}.part").is_dir():  # Parquet row groups not merged (disk full): where they are
        out = f"{out}.part"
    return f"; {rows} rows computed so far kept in {out}" if out else "; no --out given, the rows are not kept"


def cmd_recover(args: argparse.Namespace) -> int:
    from .io.outputs import recover

    target, rows = recover(args.part)
    print(f"{target}: {rows} rows recovered from {args.part}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from .api import simulate
    from .describe.scenario import load
    from .run.interrupt import Interrupted, stop_on_signals

    system = load(args.scenario)
    if args.resume and not args.out:  # the result file goes on where the checkpointed run wrote it
        from .io.checkpoint import read

        args.out = read(args.resume).get("out")
    _check_outputs(args)
    config = run_config(args)

    def ckpt() -> str:
        there = args.checkpoint and Path(args.checkpoint).exists()
        return f"; resume from the last checkpoint with --resume {args.checkpoint}" if there else ""

    try:
        with stop_on_signals():
            df = simulate(system, config)
    except Interrupted as exc:
        print(f"cosim: {exc}{_kept(args.out, exc.partial)}{ckpt()}", file=sys.stderr)
        return exc.exit_code
    except SimulationError as exc:
        print(f"cosim: run failed: {exc}{_kept(args.out, exc.partial)}{ckpt()}", file=sys.stderr)
        return 1
    info = _info_stream()
    print(f"{system.name}: {system.description}", file=info)
    print(f"method: {df.attrs['method']}, step {df.attrs['step']:g} s, {len(df) - 1} steps, "
          f"{_runtime_words(df.attrs)}", file=info)
    for name, value in df.attrs.get("equilibrium", {}).items():
        print(f"equilibrium: {name} = {value:.9g}", file=info)
    line = hinge_summary(df.attrs.get("hinge", {}))
    if line:
        print(line, file=info)
    if "real_time" in df.attrs:
        from .run.realtime import summary

        print(summary(df.attrs["real_time"]), file=info)
    for line in df.attrs.get("warnings", []):  # plausibility checks beyond their thresholds (cosim.run.invariants)
        print(f"cosim: warning: {line}", file=sys.stderr)
    print(_summary(df, system.plot))
    if args.out:
        print(f"wrote {args.out}", file=info)
    if args.plot:
        try:
            plot(df, system.plot, Path(args.plot), system.description or system.name)
        except Exception as exc:  # noqa: BLE001 - the results are written; say why the plot is not
            kept = f"; the results are in {args.out}" if args.out else ""
            print(f"cosim: error: --plot {args.plot}: plotting failed ({type(exc).__name__}: {exc}){kept}",
                  file=sys.stderr)
            return 1
        print(f"wrote {args.plot}", file=info)
    from .report.html import report_html

    return write_html(args, lambda path: report_html(df, path, system=system), info)


def _substeps(items: list[str]) -> dict[str, int]:
    """``--substeps COMPONENT=N`` items."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            out[name] = int(value)
        except ValueError:
            sep = ""
        if not sep or not name:
            raise UserError(f"--substeps {item!r}: expected COMPONENT=N (a whole number of sub-steps)")
    return out


def run_config(args: argparse.Namespace, skip: tuple[str, ...] = ()):
    """The RunConfig of ``cosim run``'s flags: each field from its flag (cosim.run.config.add_arguments), the
    ``--set`` items typed by the execution, ``--runtime`` with ``--fmi``, --checkpoint-every only with
    --checkpoint. ``skip``: fields the command has no flag for (``add_arguments(skip=...)``; its own --out)."""
    from .run.config import RunConfig, cli_flags

    given = {name: getattr(args, name) for name in cli_flags() if name not in skip}
    given["parameters"] = _parse_set(args.parameters, typed=True) if args.parameters else None
    given["substeps"] = _substeps(args.substeps) if args.substeps else None
    given["runtime"] = _runtime(args)
    if given.get("checkpoint_every", 60.0) is None:
        given["checkpoint_every"] = 60.0
    return RunConfig(**given)


def hinge_summary(record: dict) -> str | None:
    """One line on the constraint corrector (``df.attrs["hinge"]``) if any hinge refined a step, kept one
    above its tolerance, or ended one above it; else None."""
    worth = {n: r for n, r in record.items() if r["refined_steps"] or r["steps_above_tol"]
             or (r.get("tol") is not None and not r["max_residual"] <= r["tol"])}
    if not worth:
        return None
    parts = [f"{n} {r['refined_steps']} refined, {r['steps_above_tol']} above tol, max residual "
             f"{r['max_residual']:.3g} m" for n, r in worth.items()]
    tol = next(iter(worth.values())).get("tol")
    return f"hinge corrector (tol {tol:g} m): " + "; ".join(parts)


def _runtime_words(attrs: dict) -> str:
    """What ran, per component kind (cosim.build.describe_runtimes); "(auto)" when the runtime was chosen."""
    from .build import describe_runtimes

    words = describe_runtimes(attrs.get("runtimes", {}), attrs.get("runtime", ""))
    return words + (" (auto)" if attrs.get("runtime_requested") == "auto" else "")


def _runtime(args: argparse.Namespace) -> str:
    """``--runtime`` with ``--fmi``: the FMI 3.0 build of the native units is runtime ``native3``."""
    if getattr(args, "fmi", 2) == 3:
        from .build import resolve_runtime

        if args.runtime == "python" or resolve_runtime(args.runtime) != "native":
            raise UserError("--fmi 3 needs --runtime native (the pythonfmu units are FMI 2.0 only)"
                            + ("; no C compiler found for runtime auto" if args.runtime == "auto" else ""))
        return "native3"
    return args.runtime


def cmd_list(args: argparse.Namespace) -> int:
    from .describe.scenario import builtin_names, load

    for name in builtin_names():
        print(f"{name:24s} {load(name).description}")
    return 0


def cmd_build(args: argparse.Namespace) -> int:
    from .build import build_all, unit_sources
    from .io.outputs import check_writable

    out = Path(args.out) if args.out else None
    models = Path(args.models) if args.models else None
    if out is not None:
        check_writable(out, "--out", folder=True)
    fresh: list[Path] = []  # units whose content hash is unchanged since they were built (cosim.build.cache)
    if args.fmi == 3 and not args.native:
        raise UserError("--fmi 3 needs --native (the pythonfmu units are FMI 2.0 only)")
    if args.native:
        from .build.native import build_native, compiler

        compiler()  # one line, exit 2, when there is none
        built, notes = build_native(unit_sources(models), out, fmi=args.fmi, force=args.force, fresh=fresh)
        for note in notes:
            print(f"cosim: note: {note}", file=sys.stderr)
    else:
        built = build_all(out, models, force=args.force, fresh=fresh)
    for fmu in built:
        print(f"up to date {fmu}" if fmu in fresh else f"built {fmu}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from .fmi.validate import validate

    failed = 0
    for path in args.fmus:  # each FMU on its own lines; a broken one does not stop the others
        report = validate(path, isolate=args.isolate)
        for line in report.lines():
            print(line, flush=True)
        failed += not report.ok
    return 1 if failed else 0


def cmd_check(args: argparse.Namespace) -> int:
    from .describe.checks import check
    from .describe.scenario import load

    report = check(load(args.scenario), _parse_set(args.set or [], typed=True), input=args.input)
    if not report.ok:
        print(report.format(), file=sys.stderr)
        return 2
    print(report.format())
    return 0


def cmd_params(args: argparse.Namespace) -> int:
    import json

    from .describe.parameters import format_table, parameters

    df = parameters(args.scenario, runtime=args.runtime)
    if args.json:
        rows = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
                for r in df.to_dict(orient="records")]
        print(json.dumps(rows, allow_nan=False))
    else:
        print(format_table(df))
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    """Draw the system (cosim.report.diagram): an SVG or PNG file, or the outline as text; no FMU is loaded."""
    from .io.outputs import check_writable
    from .report.diagram import diagram_png, diagram_svg, outline

    if args.svg and args.png:
        raise UserError("show: give one of --svg FILE and --png FILE")
    target = args.svg or args.png
    if target:
        check_writable(target, "--svg" if args.svg else "--png")
    import warnings

    from .report.diagram import build

    with warnings.catch_warnings(record=True) as caught:  # an SSP's content cosim ignores: one line each
        warnings.simplefilter("always")
        system = build(args.scenario)
    for w in caught:
        print(f"cosim: warning: {w.message}", file=sys.stderr)
    if args.svg:
        Path(args.svg).write_text(diagram_svg(system), encoding="utf-8")
    elif args.png:
        diagram_png(system, args.png)
    else:
        print(outline(system))
    if target:
        print(f"wrote {target}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    import warnings

    from .describe.scenario import load
    from .describe.ssp import export_ssp

    if not args.ssp:
        raise UserError("export: give the output file with --ssp FILE.ssp")
    if not args.ssp.endswith(".ssp"):
        raise UserError(f"--ssp {args.ssp!r}: the file name must end in .ssp")
    from .io.outputs import check_writable

    check_writable(args.ssp, "--ssp")
    system = load(args.scenario)
    if args.extrapolation is not None:
        system.experiment.extrapolation = args.extrapolation
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        notes = export_ssp(system, Path(args.ssp), runtime=args.runtime,
                           parameters=_parse_set(args.set or []), strict=args.strict)
    for note in notes:
        print(f"cosim: warning: {note}", file=sys.stderr)
    print(f"wrote {args.ssp}")
    return 0


def _scenario_name(scenario: str) -> str:
    """The registry key of a scenario argument: a built-in name, or the ``name`` of a .toml/.ssp file."""
    from .describe.scenario import builtin_names, load

    return scenario if scenario in builtin_names() else load(scenario).name


def _registered(scenario: str, what: str, command: str):
    """What a system registered for ``scenario`` (cosim.describe.registry); one line naming what is missing
    otherwise."""
    from .describe.registry import lookup, providers

    fn = lookup(_scenario_name(scenario), what)
    if fn is None:
        have = providers(what)
        raise UserError(f"scenario {scenario!r}: no {what} registered by its system for 'cosim {command}' "
                        f"(registered for: {', '.join(have) or 'none'})")
    return fn


def _system_options(args: argparse.Namespace, what: str, command: str) -> dict:
    """The system's own options (``<what>_arguments`` in the registry) parsed from the words argparse left."""
    from .describe.registry import lookup

    add = lookup(_scenario_name(args.scenario), f"{what}_arguments")
    sub = argparse.ArgumentParser(prog=f"cosim {command} {args.scenario}", add_help=False)
    if add is not None:
        add(sub)
    try:
        opts, rest = sub.parse_known_args(getattr(args, "extra", []) or [])
    except SystemExit as exc:
        raise UserError(f"{command} {args.scenario}: bad system option") from exc
    if rest:
        raise UserError(f"{command} {args.scenario}: unrecognized arguments: {' '.join(rest)}"
                        + (f" (the system's options: {', '.join(a.option_strings[0] for a in sub._actions)})"
                           if add is not None else " (the system declares no options)"))
    return vars(opts)


def _plot_dir(args: argparse.Namespace) -> Path | None:
    """Plots go next to the results: ``--plot-dir`` or results/<scenario>/ (``--no-plot``: none)."""
    from .io.outputs import check_writable

    if getattr(args, "no_plot", False):
        return None
    folder = Path(args.plot_dir) if args.plot_dir else Path("results") / Path(args.scenario).stem
    return check_writable(folder, "--plot-dir", folder=True)  # before the computation, not after


def cmd_modes(args: argparse.Namespace) -> int:
    import json

    from .analysis.modes import format_modes, identify, normalize
    from .describe.registry import entries
    from .describe.scenario import load

    system = load(args.scenario)
    name = _scenario_name(args.scenario)
    reg = entries(name)
    params = _analysis_settings(args)
    check_html(args)
    mono = reg["modes"](parameters=params, system=system) if "modes" in reg else None
    ident = None
    cosim_modes: list[dict] = []
    if not args.no_cosim:
        if "cosim_modes" in reg and not args.generic:
            given = {k: v for k, v in (("duration", args.duration), ("amplitude", args.amplitude)) if v is not None}
            cosim_modes = reg["cosim_modes"](parameters=params, step=args.step, runtime=args.runtime, system=system,
                                             **given)
        else:
            ident = identify(system, params, step=args.step, duration=args.duration,
                             amplitude=1e-6 if args.amplitude is None else args.amplitude, runtime=args.runtime)
            cosim_modes = ident.modes
    mono = normalize(mono) if mono is not None else None
    cosim_modes = normalize(cosim_modes)
    from .report.html.modes import modes_report

    def html(path: Path) -> None:
        modes_report(path, system, name, mono, cosim_modes, ident, params)

    if args.json:
        print(json.dumps({"scenario": name, "monolithic": mono or [], "cosim": cosim_modes}, allow_nan=False))
        return write_html(args, html, sys.stderr)
    print(format_modes(name, mono, cosim_modes, ident))
    if args.detail:
        detail = reg.get("modes_detail")
        print(detail(parameters=params, step=args.step, runtime=args.runtime, system=system) if detail
              else "(no detailed modes report registered)")
    return write_html(args, html, sys.stdout)


def cmd_bode(args: argparse.Namespace) -> int:
    fn = _registered(args.scenario, "bode", "bode")
    opts = _system_options(args, "bode", "bode")
    plot_dir = _plot_dir(args)
    from .describe.scenario import load

    print(fn(parameters=_analysis_settings(args), step=args.step, runtime=args.runtime, plot_dir=plot_dir,
             system=load(args.scenario), **opts))
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from .describe.scenario import builtin_names

    fn = _registered(args.scenario, "report", "report")
    if args.scenario not in builtin_names():  # the systems' reports run their built-in scenario by name
        name = _scenario_name(args.scenario)
        raise UserError(f"report {args.scenario}: the report of {name!r} runs the built-in scenario, not this file's "
                        f"values; give its name with --set for each change (cosim report {name} --set ...)")
    opts = _system_options(args, "report", "report")
    params = _analysis_settings(args)
    check_html(args)
    plot_dir = _plot_dir(args)
    import tempfile
    import time

    with tempfile.TemporaryDirectory(prefix="cosim-report-") as scratch:
        if plot_dir is None and args.html:  # --no-plot: the figures of the HTML report only
            plot_dir = Path(scratch)
        began = time.time()
        text = fn(parameters=params, stop_time=args.stop_time, step=args.step, plot_dir=plot_dir, **opts)
        print(text, end="")
        if not args.html:
            return 0
        from .describe.scenario import load
        from .report.html.analysis import analysis_report

        figures = sorted(p for p in plot_dir.glob("*.png") if p.stat().st_mtime >= began - 1.0) if plot_dir else []
        return write_html(args, lambda path: analysis_report(path, load(args.scenario), args.scenario, text, figures,
                                                             params), sys.stdout)


def cmd_bench(args: argparse.Namespace) -> int:
    from .describe.registry import lookup, providers

    fn = lookup(args.target, "bench")
    if fn is None:
        raise UserError(f"bench {args.target!r}: no benchmark registered under that name "
                        f"(registered: {', '.join(providers('bench')) or 'none'})")
    return fn(steps=args.steps, drift_time=args.drift_time, full=args.full, no_pitch=args.no_pitch)


# ------------------------------------------------------------------ nonlinear dynamics (cosim.analysis.nonlinear)
def cmd_poincare(args: argparse.Namespace) -> int:
    from .analysis.nonlinear import plot_poincare, poincare

    _check_outputs(args)
    df = poincare(args.scenario, _analysis_settings(args), points=args.points,
                  transient_periods=args.transient_periods, step=args.step, runtime=args.runtime)
    print(f"Poincare map of {args.scenario}: {len(df)} points at t = k T, T = {df.attrs['forcing_period']:.9g} s, "
          f"macro step {df.attrs['step']:.9g} s ({df.attrs['steps_per_period']} per period; asked "
          f"{df.attrs['step_asked']:g} s)")
    main = df.attrs.get("plot") or [c for c in df.columns if c != "time"][:2]
    cols = [c for x in main for c in (x, x[:-2] + ".v") if c in df.columns and x.endswith(".x")] or main
    print(df[list(dict.fromkeys(cols))].describe().loc[["mean", "std", "min", "max"]].to_string())
    print("std: the spread of the points over the section (the attractor's size), not an uncertainty of the mean "
          "(the points of one trajectory are not independent samples)")
    if args.out:
        _write(df, Path(args.out))
        print(f"wrote {args.out}")
    if args.plot:
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        plot_poincare(df, Path(args.plot), title=f"{args.scenario}: Poincare map ({len(df)} points)")
        print(f"wrote {args.plot}")
    return 0


def cmd_lyapunov(args: argparse.Namespace) -> int:
    import json

    from .analysis.nonlinear import lyapunov

    res = lyapunov(args.scenario, _analysis_settings(args), periods=args.periods,
                   transient_periods=args.transient_periods, step=args.step, runtime=args.runtime,
                   windows=args.windows, seed=args.seed)
    if args.json:
        print(json.dumps(res.to_json()))
        return 0
    print(f"largest Lyapunov exponent of {args.scenario}: {res.exponent_per_s:+.4f} +- {res.uncertainty_per_s:.4f} 1/s "
          f"({res.per_forcing_period:+.4f} per forcing period T = {res.forcing_period:.6g} s)")
    print(f"+- is one standard error over {res.windows} independent windows (each its own kick direction, phase and "
          f"start time; per window the least-squares slope of ln d at equal forcing phase)")
    print(f"{res.counted_periods} periods counted, {res.restarts} start(s) of the perturbed copy, "
          f"macro step {res.step:.6g} s ({res.steps_per_period} per period)")
    verdict = ("chaotic (positive beyond its uncertainty)" if res.exponent_per_s > 2 * res.uncertainty_per_s else
               "stable (negative beyond its uncertainty)" if res.exponent_per_s < -2 * res.uncertainty_per_s else
               "undecided within 2 standard errors")
    print(f"verdict: {verdict}")
    return 0


def cmd_bifurcation(args: argparse.Namespace) -> int:
    from .analysis.nonlinear import bifurcation, parse_range, plot_bifurcation

    notes: list[str] = []
    vary = dict(parse_range(v, notes) for v in args.vary)
    for note in notes:
        print(f"cosim: note: {note}", file=sys.stderr)
    args.plot = args.plot or "results/bifurcation.png"
    _check_outputs(args)
    params = _analysis_settings(args, {name: float(values[0]) for name, values in vary.items() if len(values)})
    df = bifurcation(args.scenario, vary, params, points=args.points,
                     transient_periods=args.transient_periods, step=args.step, runtime=args.runtime,
                     processes=args.processes)
    print(f"bifurcation of {args.scenario}: {len(df)} Poincare points over "
          + ", ".join(f"{k} ({len(v)} values)" for k, v in vary.items()))
    out = Path(args.out) if args.out else None
    if out:
        _write(df, out)
        print(f"wrote {out}")
    plot_path = Path(args.plot)
    plot_path.parent.mkdir(parents=True, exist_ok=True)
    plot_bifurcation(df, plot_path, args.variable, title=f"{args.scenario}: bifurcation diagram")
    print(f"wrote {plot_path}")
    return 0


def cmd_averaging(args: argparse.Namespace) -> int:
    import json

    from .describe.scenario import load

    analysis = _registered(args.scenario, "averaging", "averaging")()  # module with report(), format_report()
    res = analysis.report(direct=not args.no_direct, runtime=args.runtime, parameters=_analysis_settings(args),
                          system=load(args.scenario))
    print(json.dumps(res.to_json()) if args.json else analysis.format_report(res))
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from .analysis.sweep import parse_dists, parse_grid, run_warnings, sweep

    grid = parse_grid(args.grid or [])
    dist = parse_dists(args.dist or [])
    client = None
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise UserError("--scheduler needs dask.distributed: pip install 'cosim[sweep]'") from None
        try:
            client = Client(args.scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise UserError(f"--scheduler {args.scheduler}: cannot connect ({exc})") from None
    out = Path(args.out or f"results/sweep-{Path(args.scenario).stem}")
    html_note = None
    if args.html is None:  # DIR/report.html by default, where plotly is installed
        from importlib.util import find_spec

        args.html = str(out / "report.html") if find_spec("plotly") else None
        html_note = None if args.html else ("no report.html: HTML reports need plotly "
                                            "(pip install 'cosim-toolkit[html]')")
    check_html(args)
    try:
        df = sweep(args.scenario, grid=grid, monte_carlo=args.monte_carlo, dist=dist, metrics=args.metric or [],
                   workers=args.workers, client=client, seed=args.seed, out=out, plot=args.plot,
                   config=run_config(args, skip=_sweep_skip()))
    finally:
        if client is not None:
            client.close()
    import pandas as pd

    with pd.option_context("display.max_rows", 60, "display.width", 200, "display.max_colwidth", 60):
        print(df.drop(columns=["error"]).to_string(index=False) if len(df) <= 60 else df.describe().to_string())
    failed = df[df["status"] != "ok"]
    for _, row in failed.head(5).iterrows():
        print(f"run {row['run']} failed: {row['error']}")
    warned = df[(df["status"] == "ok") & (df["warnings"] > 0)]
    for _, row in warned.head(5).iterrows():  # plausibility checks beyond their thresholds (cosim.run.invariants)
        lines = run_warnings(out, int(row["run"]))
        print(f"cosim: warning: run {row['run']}: {lines[0] if lines else ''}"
              + (f" (and {len(lines) - 1} more)" if len(lines) > 1 else ""), file=sys.stderr)
    if len(warned) > 5:
        print(f"cosim: warning: {len(warned) - 5} more runs with warnings (summary column 'warnings', the lines in "
              f"{out / 'status'}/run-ID.json)", file=sys.stderr)
    print(f"wrote {out / 'summary.parquet'} ({len(df)} runs, {len(failed)} failed, {len(warned)} with warnings) and "
          f"{out / 'runs'}/" + (f"; plot {args.plot}" if args.plot else ""))
    if html_note:
        print(f"cosim: note: {html_note}", file=sys.stderr)
    from .report.html import report_html

    code = write_html(args, lambda path: report_html(df, path), sys.stdout)
    return 1 if len(failed) else code


def _sweep_skip() -> tuple[str, ...]:
    """RunConfig fields without a ``cosim sweep`` flag: one interactive run's (cosim.run.config.PER_RUN; --out is
    the sweep's folder) and the progress bar (the sweep prints its own progress line)."""
    from .run.config import PER_RUN

    return (*PER_RUN, "progress")


def _sweep_parser(sub) -> None:
    s = sub.add_parser("sweep", help="run a scenario over a parameter grid or Monte Carlo samples (process pool, "
                                     "or a Dask cluster with --scheduler); Parquet results and summary")
    s.add_argument("scenario")
    s.add_argument("--grid", action="append", metavar="NAME=v1,v2,...|NAME=START:STOP:N|NAME=START:STOP/STEP",
                   help="swept parameter (repeatable: Cartesian product), e.g. vehicle.speed=10:30:5 (5 values) "
                        "or vehicle.speed=10:30/5")
    s.add_argument("--monte-carlo", type=int, metavar="N", help="number of Monte Carlo samples of the --dist")
    s.add_argument("--dist", action="append", metavar="NAME=normal(mu,sigma)|uniform(a,b)|lognormal(mu,sigma)",
                   help="sampled parameter (repeatable)")
    s.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (draw k of NAME depends on seed, k, NAME)")
    s.add_argument("--workers", type=int, help="local worker processes (default: the usable cores)")
    s.add_argument("--out", metavar="DIR", help="output folder (default results/sweep-SCENARIO); re-running with "
                                              "the same DIR skips the runs already complete")
    from .run.config import add_arguments

    add_arguments(s, {"stop_time": {"help": "stop time of every run [s]"},  # the run options of cosim run
                      "method": {"help": f"coupling method ({', '.join(_method_names())})"}}, skip=_sweep_skip())
    s.add_argument("--metric", action="append", metavar="VARIABLE:max|min|rms|mean|NAME",
                   help="metric column (repeatable): a statistic of a result or a metric the system registers")
    s.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed scheduler")
    s.add_argument("--plot", metavar="DIR/summary.png", help="PNG: every metric against every swept parameter")
    s.add_argument("--html", metavar="FILE.html", help="HTML report: sortable summary, metrics against parameters, "
                   "failed runs (default DIR/report.html where plotly is installed)")
    s.set_defaults(func=cmd_sweep)


def _factor(text: str) -> float:
    """``--real-time FACTOR``: a positive number (argparse names the option on error)."""
    from .run.realtime import check_factor

    try:
        return check_factor(text)
    except UserError as exc:
        try:
            float(text)
            hint = ""
        except ValueError:  # a word: most likely the scenario written after the option
            hint = " (name the scenario before --real-time)"
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--real-time: ") + hint) from None


def _method_names() -> list[str]:
    from .run.algorithms.fixed_step import available_methods

    return list(available_methods())


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim", description="Co-simulation of FMI 2.0 vehicle units.")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("list", help="list built-in scenarios")
    s.set_defaults(func=cmd_list)
    s = sub.add_parser("run", help="run a scenario (built-in name, .toml or .ssp file)")
    s.add_argument("scenario")
    from .run.config import add_arguments

    add_arguments(s, {"real_time": {"type": _factor},  # one flag per RunConfig field (cosim.run.config)
                      "method": {"help": f"coupling method ({', '.join(_method_names())})"}})
    s.add_argument("--plot", help="PNG plot of the scenario's main variables")
    s.add_argument("--html", metavar="FILE.html", help="self-contained HTML report: scenario, parameters and their "
                   "sources, equilibrium, checks, interactive plots of every recorded variable (needs plotly)")
    s.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version of the native units (3: FMI 3.0 Co-Simulation build in fmus/native3/)")
    s.set_defaults(func=cmd_run)
    s = sub.add_parser("recover", help="make FILE from the FILE.part a killed run left (Parquet: its complete row "
                       "groups merged; CSV: cut after its last complete line)")
    s.add_argument("part", metavar="FILE.part")
    s.set_defaults(func=cmd_recover)
    s = sub.add_parser("build", help="build the FMUs of models/ (pythonfmu, or native C with --native)")
    s.add_argument("--native", action="store_true", help="native FMUs: generated C, no Python at run time")
    s.add_argument("--out", help="output folder (default: fmus/, with --native fmus/native/, with --fmi 3 "
                   "fmus/native3/; installed without a checkout: ~/.cache/cosim/VERSION/fmus/...)")
    s.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version of the native build (3: FMI 3.0 Co-Simulation; needs --native)")
    s.add_argument("--models", help="unit sources (default: models/; installed: the package's copy)")
    s.add_argument("--force", action="store_true",
                   help="rebuild every unit (default: only units whose script, support package or build tool "
                        "changed, judged by a content hash)")
    s.set_defaults(func=cmd_build)
    s = sub.add_parser("check", help="check a scenario without running it (all problems, unconnected inputs, loops)")
    s.add_argument("scenario")
    s.add_argument("--input", metavar="FILE.csv", help="input table to check (replaces the scenario's input)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="set a parameter, e.g. road.frequency=11")
    s.set_defaults(func=cmd_check)
    s = sub.add_parser("params", help="every settable name of a scenario: alias or component.variable, unit, "
                                      "default, range, description; of an .fmu: every variable")
    s.add_argument("scenario", help="a built-in name, a .toml file, an .ssp archive, or an .fmu (its variables)")
    s.add_argument("--json", action="store_true", help="print a JSON list of {name, target, causality, type, unit, "
                                                       "default, min, max, range, description}")
    s.add_argument("--runtime", choices=("python", "native"), default="python", help="unit FMUs to read")
    s.set_defaults(func=cmd_params)
    s = sub.add_parser("show", help="draw a scenario's system (components, ports, signal variables, connections, "
                                    "hinges, input table) as SVG or PNG, or print it; reads no FMU binary")
    s.add_argument("scenario", help="a built-in name, a .toml file or an .ssp archive")
    s.add_argument("--svg", metavar="FILE", help="write the diagram as an SVG file")
    s.add_argument("--png", metavar="FILE", help="write the diagram as a PNG file")
    s.set_defaults(func=cmd_show)
    s = sub.add_parser("export", help="export a scenario as an SSP 1.0 archive")
    s.add_argument("scenario")
    s.add_argument("--ssp", metavar="FILE", help="output .ssp file")
    s.add_argument("--runtime", choices=("python", "native"), default="python",
                   help="FMUs packed into the SSP: pythonfmu (default) or native C")
    s.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="set a parameter (aliases resolved) before the values are computed and bound")
    s.add_argument("--extrapolation", type=int, choices=(0, 1, 2, 3),
                   help="rate-input extrapolation order stored for cosim (0: what other tools do, no rate-input loss)")
    s.add_argument("--strict", action="store_true",
                   help="refuse (exit 2) a scenario with parts SSP 1.0 cannot express (hinges, delays, rate inputs)")
    s.set_defaults(func=cmd_export)
    s = sub.add_parser("validate", help="validate FMUs (static and dynamic checks)")
    s.add_argument("fmus", nargs="+")
    s.add_argument("--isolate", action="store_true",
                   help="run the dynamic checks of each FMU in a worker process: an FMU that crashes, hangs "
                        "(60 s per call) or exhausts memory is one error line (about 2 s more per FMU)")
    s.set_defaults(func=cmd_validate)
    s = sub.add_parser("modes", help="modes of any scenario: identified from co-simulated free responses, beside "
                                     "the monolithic linear model a system registers")
    s.add_argument("scenario")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="set a parameter, e.g. suspension.c=0")
    s.add_argument("--step", type=float, help="macro step of the identification runs [s] (default: the scenario's)")
    s.add_argument("--duration", type=float, help="length of each free response [s] (default min(stop, 1000 steps))")
    s.add_argument("--amplitude", type=float,
                   help="initial-condition perturbation (SI units; default 1e-6, or the system identification's own)")
    s.add_argument("--runtime", choices=("auto", "python", "native"), default="auto", help="unit FMUs")
    s.add_argument("--json", action="store_true", help='print {"scenario", "monolithic": [...], "cosim": [...]}')
    s.add_argument("--no-cosim", action="store_true", help="monolithic modes only (no FMU runs)")
    s.add_argument("--generic", action="store_true",
                   help="generic identification even where the system registers its own")
    s.add_argument("--detail", action="store_true", help="also the system's detailed modes report (tractor)")
    s.add_argument("--html", metavar="FILE.html", help="HTML report: the mode table, co-simulated beside monolithic")
    s.set_defaults(func=cmd_modes)
    s = sub.add_parser("bode", help="frequency response curves a system registers (tractor-semitrailer: "
                                    "--speed V..., --checks N); plots into --plot-dir")
    s.add_argument("scenario")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="set a parameter")
    s.add_argument("--step", type=float, help="macro step of co-simulated checks [s]")
    s.add_argument("--runtime", choices=("auto", "python", "native"), default="auto",
                   help="unit FMUs of the co-simulated checks: auto (default: native where a C compiler is found, "
                        "else pythonfmu), pythonfmu, native C")
    s.add_argument("--plot-dir", help="folder for the plots (default results/SCENARIO/)")
    s.add_argument("--no-plot", action="store_true", help="write no plots")
    s.set_defaults(func=cmd_bode, extra_allowed=True)
    s = sub.add_parser("report", help="the report a system registers (tractor-semitrailer: pavement loads, ISO 2631 "
                                      "ride; --settle, --cab-x, --cab-z); plots into --plot-dir")
    s.add_argument("scenario")
    s.add_argument("--stop-time", type=float, help="simulated time [s] (default: the system's)")
    s.add_argument("--step", type=float, help="macro step [s] (default: the scenario's)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="set a parameter, e.g. vehicle.speed=25, tractor.M1=3500, road.kind=iso8608")
    s.add_argument("--plot-dir", help="folder for the plots (default results/SCENARIO/)")
    s.add_argument("--no-plot", action="store_true", help="write no plots")
    s.add_argument("--html", metavar="FILE.html", help="HTML report: the report's text and figures in one file")
    s.set_defaults(func=cmd_report, extra_allowed=True)
    s = sub.add_parser("bench", help="benchmarks a system registers: 'hinge' = hinge coupling methods")
    s.add_argument("target", help="system benchmark (hinge)")
    s.add_argument("--steps", type=float, nargs="+", help="macro steps [s] (default 1e-2 5e-3 1e-3 1e-4)")
    s.add_argument("--drift-time", type=float, default=10.0, help="undamped run for the energy drift [s]")
    s.add_argument("--full", action="store_true", help="10 s drift runs also below H = 1 ms (slow)")
    s.add_argument("--no-pitch", action="store_true", help="skip the planar pitch case")
    s.set_defaults(func=cmd_bench)
    _nonlinear_parsers(sub)
    _sweep_parser(sub)
    return p


def _nonlinear_parsers(sub) -> None:
    """cosim poincare | lyapunov | bifurcation | averaging."""
    def common(s, transient: int) -> None:
        s.add_argument("scenario")
        s.add_argument("--set", action="append", metavar="NAME=VALUE", help="set a parameter, e.g. road.frequency=11")
        s.add_argument("--transient-periods", type=int, default=transient, help="forcing periods dropped first")
        s.add_argument("--step", type=float, help="macro step [s], reduced to divide the forcing period exactly")
        s.add_argument("--runtime", choices=("auto", "python", "native"), default="auto",
                       help="unit FMUs: auto (default: native where a C compiler is found, else pythonfmu), "
                            "pythonfmu, or native C (built on first use)")

    s = sub.add_parser("poincare", help="stroboscopic Poincare map (one sample per forcing period)")
    common(s, 100)
    s.add_argument("--points", type=int, default=200, help="Poincare points (forcing periods) to keep")
    s.add_argument("--out", help="CSV (or .parquet) of the points")
    s.add_argument("--plot", help="PNG scatter of the points")
    s.set_defaults(func=cmd_poincare)
    s = sub.add_parser("lyapunov", help="largest Lyapunov exponent of the co-simulation (two trajectories)")
    common(s, 50)
    s.add_argument("--periods", type=int,
                   help="forcing periods after the transient (default: 300 s of simulated time, at least 300)")
    s.add_argument("--windows", type=int, default=8,
                   help="at least this many independent windows (restarts of the perturbed copy), >= 3")
    s.add_argument("--seed", type=int, default=0, help="seed of the kick directions and phases")
    s.add_argument("--json", action="store_true",
                   help="print {exponent_per_s, uncertainty_per_s, uncertainty_method, windows, per_forcing_period, "
                        "history, ...}")
    s.set_defaults(func=cmd_lyapunov)
    s = sub.add_parser("bifurcation", help="Poincare points against a varied parameter (process pool), plotted")
    common(s, 100)
    s.add_argument("--vary", action="append", required=True, metavar="NAME=START:STOP:N|NAME=START:STOP/STEP",
                   help="parameter range: N values, or by STEP, e.g. road.frequency=2:12/0.5 (repeatable: grid)")
    s.add_argument("--points", type=int, default=50, help="Poincare points per parameter value")
    s.add_argument("--variable", help="variable on the vertical axis (default: the first recorded)")
    s.add_argument("--processes", type=int, help="worker processes (default: CPU count)")
    s.add_argument("--out", help="CSV (or .parquet) of all points")
    s.add_argument("--plot", help="PNG of the diagram (default results/bifurcation.png)")
    s.set_defaults(func=cmd_bifurcation)
    s = sub.add_parser("averaging", help="first-order averaging analysis (quarter-car: Zhu & Liang eqs. (42)-(53))")
    s.add_argument("scenario", help="a scenario whose system registers an averaging analysis (quarter-car)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="road.frequency=F [Hz], road.amplitude=A [m]")
    s.add_argument("--json", action="store_true",
                   help="print {steady_state, eigenvalues, stable, amplitude_averaged, amplitude_direct}")
    s.add_argument("--no-direct", action="store_true", help="skip the co-simulated (direct) amplitudes")
    s.add_argument("--runtime", choices=("auto", "python", "native"), default="auto",
                   help="FMUs of the direct co-simulation")
    s.set_defaults(func=cmd_averaging)


def main(argv: list[str] | None = None) -> int:
    p = parser()
    try:
        args, extra = p.parse_known_args(argv)
        if extra and not getattr(args, "extra_allowed", False):
            p.error(f"unrecognized arguments: {' '.join(extra)}")
        args.extra = extra  # bode/report: the system's own options (cosim.describe.registry *_arguments)
    except SystemExit as exc:  # argparse: bad option -> exit 2 with its own one-line message
        return int(exc.code or 0)
    try:
        return args.func(args)
    except UserError as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return 2
    except CosimError as exc:
        print(f"cosim: failed: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # a file the command writes or reads: one line naming it
        if isinstance(exc, BrokenPipeError):  # output piped into a reader that stopped early (cosim list | head)
            return 0
        print(f"cosim: error: {exc.filename or ''}{': ' if exc.filename else ''}{exc.strerror or exc}",
              file=sys.stderr)
        return 2


def run() -> None:
    """Console entry point: exit with :func:`main`'s code."""
    import os

    code = main()
    try:
        sys.stdout.flush()
    except BrokenPipeError:  # the reader closed the pipe early: silence the flush at shutdown
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    sys.exit(code)


if __name__ == "__main__":
    run()
