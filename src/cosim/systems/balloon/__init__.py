"""High-altitude balloon system (issue 10): balloon, aerodynamics, load bar, package, gondola, wind.

Scenario ``balloon`` (this folder); units ``models/balloon/``; physics shared with the units in
``cosim_units.balloon``; monolithic linear models: the Lagrangian (sympy) in :mod:`.reference` and the
report's own matrices (4-1)-(4-9) in :mod:`.report_matrices`; model page docs/models/balloon.md.
"""

SCENARIO = "balloon"
BODIES = ("load_bar", "package", "gondola")


def params(parameters: dict | None = None, system=None):
    """:class:`.reference.BalloonParams` of the scenario's units with ``parameters`` applied (unit defaults,
    scenario file, settings: one source, cosim.analysis.modes.parameter_values); ``system``: the scenario as
    loaded (e.g. the user's file of that name), default the built-in one."""
    from ...analysis.modes import parameter_values
    from ...describe.scenario import load
    from .reference import BalloonParams

    return BalloonParams.from_values(parameter_values(system if system is not None else load(SCENARIO), parameters))


def modes(held: bool = False, second: bool = False, altitude: float | None = None, p=None,
          spin_lock: str = "all") -> list[dict]:
    """Modes of the monolithic linear model (dicts frequency_hz, period_s, damping_ratio, label), sorted by
    frequency; ``held``: balloon centre fixed; ``second``: the report's second approximation; ``p``: the
    parameters (:func:`params`; default the data file's, at the float ``altitude``, default the data file's);
    ``spin_lock``: :func:`.reference.spin_groups` (default the report's phi1 = phi2 = phi3)."""
    from .reference import BalloonParams
    from .reference import modes as _modes

    return _modes(held=held, second=second, p=p if p is not None else BalloonParams.default(altitude=altitude),
                  spin_lock=spin_lock)


def chain_start(pitch=(0.0, 0.0, 0.0), roll=(0.0, 0.0, 0.0), rates=None, altitude: float | None = None,
                p=None) -> dict[str, float]:
    """Scenario parameters for a chain starting at rest with the given body angles (rad): each body's top
    hinge is put at the lower end of the body above (consistent initial hinge positions). The units take
    ``top_*0`` from the chain's rest position (hanging straight down at the float ``altitude``, default the
    data file's), so these are the displacements from it. ``p``: the cable lengths of these parameters
    (:func:`params`) instead of the data file's."""
    import numpy as np

    from .reference import BalloonParams

    p = p if p is not None else BalloonParams.default(altitude=altitude)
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


#: what ``cosim modes balloon`` takes when the user sets nothing: the first approximation (aero reactions off)
MODES_DEFAULTS = {"aero.reactions": 0.0}


def _held(parameters) -> bool:
    return float((parameters or {}).get("balloon.held", 0.0)) > 0.5


def _second(parameters) -> bool:
    return float((parameters or {}).get("aero.reactions", 0.0)) > 0.5


def _settings(parameters: dict | None) -> dict:
    from ...analysis.settings import run_parameters

    return run_parameters(parameters, defaults=MODES_DEFAULTS)


def at_float(p) -> None:
    """Refuse (one line, exit 2) parameters with which the balloon does not float at its altitude: the modes
    are those of the linearization about the float point, where the weight of the shell and the three
    bodies equals the lift fixed by ``balloon.solid_mass`` (otherwise the co-simulated balloon sinks or rises
    and its free responses are not the linear model's)."""
    from ...errors import UserError

    weight = p.m0 + sum(p.masses)
    if abs(weight - p.solid_mass) > 1e-9 * p.solid_mass:
        raise UserError(f"balloon: balloon.solid_mass = {p.solid_mass:g} kg differs from the shell and body masses "
                        f"(balloon.m + load_bar.m + package.m + gondola.m = {weight:g} kg): the balloon does not "
                        f"float at its altitude, so it has no modes about float; add --set "
                        f"balloon.solid_mass={weight:g}")


def spin_lock(values: dict) -> str:
    """The spin lock of the units as set (``package.spin_lock``, ``gondola.spin_lock``, 1: tied to the body
    above): "all" (phi1 = phi2 = phi3), "12" (phi1 = phi2) or "none" (see :func:`.reference.spin_groups`)."""
    upper = float(values.get("package.spin_lock", 0.0)) > 0.5
    lower = float(values.get("gondola.spin_lock", 0.0)) > 0.5
    if upper and lower:
        return "all"
    if upper:
        return "12"
    if lower:
        from ...errors import UserError

        raise UserError("balloon: gondola.spin_lock=1 without package.spin_lock=1 ties phi3 to phi2 alone, a lock "
                        "the report never uses and the reference does not model; set both, or package only")
    return "none"


REPORT_KEYS = ("frequency_hz", "period_s", "damping_ratio", "time_constant_s")


def regular_bodies(values: dict) -> None:
    """Refuse (one line, exit 2) a hanging body with no tilt inertia about its mass centre: ``I1`` = 0 (the
    report's (3-6)) and no share of the bob above at its top (``lower_share`` = 1 of the body above): it
    cannot be integrated on its own (cosim_units.hanging)."""
    from ...errors import UserError

    for body, above in (("package", "load_bar"), ("gondola", "package")):
        top = (1.0 - float(values[f"{above}.lower_share"])) * float(values[f"{body}.m_upper"])
        if float(values[f"{body}.I1"]) <= 0.0 and top <= 0.0:
            raise UserError(f"balloon: {body} has no tilt inertia ({body}.I1 = 0, the report's (3-6), and "
                            f"{above}.lower_share = 1 leaves no share of the {above}'s bob at its top); set "
                            f"{above}.lower_share below 1 or {body}.I1 > 0")


def linear_modes(parameters: dict | None = None, system=None, **_: object) -> list[dict]:
    """Monolithic modes for ``cosim modes balloon``: every setting applied (:func:`params`); the first
    approximation unless aero.reactions=1 is set, the balloon free unless balloon.held=1. Each mode of the
    Lagrangian (:mod:`.reference`) carries the same mode of the report's own matrices (:mod:`.report_matrices`,
    the second monolithic column) as ``report_frequency_hz``, ``report_period_s``, ``report_damping_ratio``
    (matched by label and order). The x-z pendulation and bounce modes carry their shapes over
    (x, z, pitch1, pitch2, pitch3) as ``shape`` (real parts) and ``shape_imag`` (imaginary parts), scaled to
    1 m at the point that moves most (.chain_view), drawn by :func:`geometry`."""
    from ...analysis.modes import parameter_values
    from ...describe.scenario import load
    from . import chain_view, report_matrices

    par = _settings(parameters)
    values = parameter_values(system if system is not None else load(SCENARIO), par)
    from .reference import BalloonParams

    p = BalloonParams.from_values(values)
    at_float(p)
    regular_bodies(values)
    lock = spin_lock(values)
    held, second = _held(par), _second(par)
    out = modes(held=held, second=second, p=p, spin_lock=lock)
    report = report_matrices.modes(held=held, second=second, p=p) if lock == "all" else []
    taken: set[int] = set()
    for m in out:
        for k, r in enumerate(report):
            if k not in taken and r["label"] == m["label"]:
                taken.add(k)
                m.update({f"report_{key}": r[key] for key in REPORT_KEYS if key in r})
                break
    drawn = chain_view.shapes(p, second=second, held=held)
    for m in out:
        q = drawn.get(m["label"])
        if q is not None:
            m.update(shape=[float(v) for v in q.real], shape_imag=[float(v) for v in q.imag])
    return out


def geometry(shape, parameters: dict | None = None, system=None, **_: object) -> list[tuple[list, list]]:
    """The chain in the x-z plane (m): the balloon's circle, then attachment -> load bar -> package -> gondola,
    at ``shape`` = (x, z, pitch1, pitch2, pitch3) (m, m, rad) with every setting applied (.chain_view)."""
    from .chain_view import draw

    key = (id(system), repr(sorted((parameters or {}).items())))
    if _DRAWN_WITH[0] != key:  # the parameters take a probe of the FMUs (s): once per report, not per frame
        _DRAWN_WITH[:] = [key, system, params(_settings(parameters), system)]  # system held: its id stays its own
    return draw(_DRAWN_WITH[2], shape)


_DRAWN_WITH: list = [None, None, None]  # (system id and settings, system, BalloonParams) of the last drawing
geometry.axes = ("x [m]", "z [m] (from the float point)")
geometry.amplitude = 10.0  # m at the point that moves most (shapes scaled to 1 m there, .chain_view)
geometry.scaling = "m at the point that moves most"


def modes_detail(parameters: dict | None = None, system=None, **_: object) -> str:
    """``cosim modes balloon --detail``: the two monolithic columns side by side (Lagrangian, report matrices)
    and the report entries checked against the assembled matrices."""
    from . import report_matrices

    rows = ["monolithic columns: Lagrangian (reference.py) | report matrices (4-1)-(4-9) (report_matrices.py)",
            f"  {'period [s]':>14} {'report [s]':>14} {'rel.':>9}  label"]
    for m in linear_modes(parameters, system):
        a, b = m.get("period_s"), m.get("report_period_s")
        rel = f"{b / a - 1.0:9.1e}" if a and b and a != float("inf") else f"{'-':>9}"
        fmt = lambda x: f"{x:14.6f}" if x is not None and x != float("inf") else f"{'-':>14}"  # noqa: E731
        rows.append(f"  {fmt(a)} {fmt(b)} {rel}  {m['label']}")
    rows.append("report entries (printed closed form vs assembled matrices):")
    for name, printed, got in report_matrices.printed_checks(params(_settings(parameters), system)):
        rows.append(f"  {name:<10} {printed: .6e} {got: .6e}  rel {abs(printed / got - 1.0) if got else 0.0:.1e}")
    return "\n".join(rows)


def cosim_modes(parameters: dict | None = None, step: float | None = None, runtime: str = "auto",
                method=None, duration: float | None = None, amplitude: float | None = None, system=None,
                **_: object) -> list[dict]:
    """Co-simulated modes with every setting applied (.identify): free swing (x-z pendulation), for the free
    balloon the bounce release, and with aero reactions on (the second approximation) the spin decay;
    ``step``: the macro step of every identification run (default each run's own, .identify).
    ``duration``/``amplitude`` are refused: each run has its own (60 s swing from 1e-3 rad, 200 s bounce from
    1 m, 100 s spin-down from 1e-5 rad/s)."""
    from ...errors import UserError
    from . import identify

    if duration is not None or amplitude is not None:
        raise UserError("modes balloon: --duration and --amplitude set the generic identification (add --generic); "
                        "the balloon's own runs have theirs (a 60 s swing from 1e-3 rad, a 200 s bounce from 1 m, "
                        "a 100 s spin-down from 1e-5 rad/s)")

    par = _settings(parameters)
    at_float(params(par, system))
    held = _held(par)
    steps = {} if step is None else {"step": step}
    steps["system"] = system
    got, _ = identify.pendulation(held=held, runtime=runtime, parameters=par, method=method, **steps)
    if not held:
        got.append(identify.bounce(runtime=runtime, parameters=par, method=method, **steps)[0])
    if _second(par):
        got.append(identify.spin_decay(runtime=runtime, parameters=par, method=method, **steps)[0])
    return sorted(got, key=lambda d: d["frequency_hz"])


def report_arguments(parser) -> None:
    parser.add_argument("--runtime", choices=("auto", "python", "native"), default="auto",
                        help="FMUs of the gust runs (default auto: native where a C compiler is found)")
    parser.add_argument("--json", action="store_true", help="print one JSON document (peaks, mode shapes, plots)")


def report(parameters: dict | None = None, stop_time: float | None = None, step: float | None = None,
           plot_dir=None, runtime: str = "auto", json: bool = False, **_: object) -> str:
    """Gust response (cosim's own example: the report has no gust case), first vs second approximation, the
    bodies' attitude and rates, the Euler-angle sets of section 2.3, chain motion, peaks, mode shapes (.report)."""
    from .report import report as _report

    return _report(parameters, stop_time=stop_time, step=step, plot_dir=plot_dir, runtime=runtime, as_json=json)


from cosim.describe.registry import register  # noqa: E402

register(SCENARIO, modes=linear_modes, cosim_modes=cosim_modes, report=report, report_arguments=report_arguments,
         modes_detail=modes_detail, geometry=geometry)
