"""Ship pitch-roll near 2:1 internal resonance (Nayfeh, Mook, Marshall): scenario, reference, modulation eqs."""

from ...describe.registry import register


def report_arguments(parser) -> None:
    parser.add_argument("--runtime", choices=("auto", "python", "native"), default="auto",
                        help="FMUs of the co-simulated runs (default auto: native where a C compiler is found)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.add_argument("--no-orbit", action="store_true",
                        help="leave out part 3, the Taylor model's self-sustained orbit (a bisection of ~1 min)")
    parser.add_argument("--orbit-iterations", type=int, default=20,
                        help="bisection steps for the Taylor model's periodic orbit (default 20)")


def report(parameters: dict | None = None, stop_time: float | None = None, step: float | None = None,
           plot_dir=None, runtime: str = "auto", json: bool = False, no_orbit: bool = False,
           orbit_iterations: int = 20, **_: object) -> str:
    """Free decay vs the modulation equations, the third-order barge vs its references, the Taylor model's
    self-sustained orbit vs the energy model, the six-DOF barge vs its references (.report)."""
    from .report import report as _report

    return _report(parameters, stop_time=stop_time, step=step, plot_dir=plot_dir, runtime=runtime, as_json=json,
                   orbit=not no_orbit, orbit_iterations=orbit_iterations)


register("ship", report=report, report_arguments=report_arguments)
