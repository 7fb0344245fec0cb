"""High-altitude balloon system (issue 10): balloon, aerodynamics, load bar, package, gondola, wind.

Scenario ``balloon`` (this folder); units ``models/balloon/``; physics shared with the units in
``cosim_units.balloon``; monolithic linear model (Lagrangian, sympy) in :mod:`.reference`; model page
docs/models/balloon.md.
"""

SCENARIO = "balloon"
BODIES = ("load_bar", "package", "gondola")


def modes(held: bool = False, second: bool = False, altitude: float | None = None) -> list[dict]:
    """Modes of the monolithic linear model (dicts frequency_hz, period_s, damping_ratio, label), sorted by
    frequency; ``held``: balloon centre fixed; ``second``: the report's second approximation; ``altitude``:
    the float altitude (default the data file's)."""
    from .reference import BalloonParams
    from .reference import modes as _modes

    return _modes(held=held, second=second, p=BalloonParams.default(altitude=altitude))


def _altitude(parameters) -> float | None:
    value = (parameters or {}).get("balloon.altitude")
    return None if value is None else float(value)


def chain_start(pitch=(0.0, 0.0, 0.0), roll=(0.0, 0.0, 0.0), rates=None, altitude: float | None = None
                ) -> dict[str, float]:
    """Scenario parameters for a chain starting at rest with the given body angles (rad): each body's top
    hinge is put at the lower end of the body above (consistent initial hinge positions). The units take
    ``top_*0`` from the chain's rest position (hanging straight down at the float ``altitude``, default the
    data file's), so these are the displacements from it."""
    import numpy as np

    from .reference import BalloonParams

    p = BalloonParams.default(altitude=altitude)
    top = np.zeros(3)
    rest = 0.0
    out: dict[str, float] = {}
    for i, body in enumerate(BODIES):
        for a, value in zip("xyz", top):
            out[f"{body}.top_{a}0"] = float(value - rest) if a == "z" else float(value)
        rest -= p.cables[i]
        out[f"{body}.pitch0"] = float(pitch[i])
        out[f"{body}.roll0"] = float(roll[i])
        cr, sr, cp, sp = np.cos(roll[i]), np.sin(roll[i]), np.cos(pitch[i]), np.sin(pitch[i])
        axis = np.array([sp * cr, -sr, cp * cr])  # R e3 for yaw 0
        top = top - axis * p.cables[i]
    return out


def _held(parameters) -> bool:
    return float((parameters or {}).get("balloon.held", 0.0)) > 0.5


def _second(parameters) -> bool:
    return float((parameters or {}).get("aero.reactions", 0.0)) > 0.5


def linear_modes(parameters: dict | None = None) -> list[dict]:
    """Monolithic modes for ``cosim modes balloon`` (``balloon.held``, ``aero.reactions`` from parameters;
    first approximation unless aero.reactions=1 is set)."""
    return modes(held=_held(parameters), second=_second(parameters), altitude=_altitude(parameters))


def cosim_modes(parameters: dict | None = None, step: float | None = None, runtime: str = "auto") -> list[dict]:
    """Co-simulated modes: free swing (x-z pendulation), for the free balloon the bounce release, and with
    aero reactions on (the second approximation) the spin decay."""
    from . import identify

    held = _held(parameters)
    got, _ = identify.pendulation(held=held, runtime=runtime, step=step or 0.01)
    if not held:
        got.append(identify.bounce(runtime=runtime)[0])
    if _second(parameters):
        got.append(identify.spin_decay(runtime=runtime)[0])
    return sorted(got, key=lambda d: d["frequency_hz"])


def report_arguments(parser) -> None:
    parser.add_argument("--runtime", choices=("auto", "python", "native"), default="auto",
                        help="FMUs of the gust runs (default auto: native where a C compiler is found)")
    parser.add_argument("--json", action="store_true", help="print one JSON document (peaks, mode shapes, plots)")


def report(parameters: dict | None = None, stop_time: float | None = None, step: float | None = None,
           plot_dir=None, runtime: str = "auto", json: bool = False, **_: object) -> str:
    """Gust response, first vs second approximation (report 4.4), chain motion, peaks, mode shapes (.report)."""
    from .report import report as _report

    return _report(parameters, stop_time=stop_time, step=step, plot_dir=plot_dir, runtime=runtime, as_json=json)


from cosim.registry import register  # noqa: E402

register(SCENARIO, modes=linear_modes, cosim_modes=cosim_modes, report=report, report_arguments=report_arguments)
