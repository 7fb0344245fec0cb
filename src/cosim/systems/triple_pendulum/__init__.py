"""Triple pendulum (issue 10): three point-mass links in three FMUs hanging from a fixed pivot.

Scenario ``triple-pendulum`` (this folder); units ``models/triple_pendulum/``; monolithic references and
the paper's stability analysis in :mod:`.reference`; model page docs/models/triple-pendulum.md.
"""

from ...registry import register

SCENARIO = "triple-pendulum"

#: scenario parameter names (``[aliases]``) of the initial angles (rad) and rates (rad/s)
ANGLES = ("pendulum.theta1", "pendulum.theta2", "pendulum.theta3")
RATES = ("pendulum.omega1", "pendulum.omega2", "pendulum.omega3")
#: result columns of the link angles and rates
THETA = ("link1.theta", "link2.theta", "link3.theta")
OMEGA = ("link1.omega", "link2.omega", "link3.omega")
ENERGY = ("link1.energy", "link2.energy", "link3.energy")


def initial(theta=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)) -> dict[str, float]:
    """Scenario parameters for the initial angles and rates."""
    return {**dict(zip(ANGLES, map(float, theta))), **dict(zip(RATES, map(float, omega)))}


def modes(parameters: dict | None = None) -> list[dict]:
    """The correct linear model's modes (dicts frequency_hz, period_s, damping_ratio, label); ``parameters``
    may set ``pendulum.l``, ``pendulum.m``, ``pendulum.g``."""
    from .reference import G_DEFAULT, L_DEFAULT, M_DEFAULT, Chain
    from .reference import modes as _modes

    p = parameters or {}
    return _modes(Chain(m=float(p.get("pendulum.m", M_DEFAULT)), length=float(p.get("pendulum.l", L_DEFAULT)),
                        g=float(p.get("pendulum.g", G_DEFAULT))))


def cosim_modes(parameters: dict | None = None, step: float | None = None, runtime: str = "auto") -> list[dict]:
    """Modes identified from co-simulated free responses with hinge-consistent perturbations (.modes)."""
    from .modes import cosim_modes as _cosim_modes

    return _cosim_modes(step=step, runtime=runtime, parameters=parameters)


def report_arguments(parser) -> None:
    parser.add_argument("--runtime", choices=("auto", "python", "native"), default="auto",
                        help="FMUs of the co-simulated runs (default auto: native where a C compiler is found)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")


def report(parameters: dict | None = None, stop_time: float | None = None, step: float | None = None,
           plot_dir=None, runtime: str = "auto", json: bool = False, **_: object) -> str:
    """Trajectories vs the monolithic reference from 0.01 and 1 rad, energy drift, co-simulated linear modes,
    the paper's roots vs the correct ones; plots (.report)."""
    from .report import report as _report

    return _report(parameters, stop_time=stop_time, step=step, plot_dir=plot_dir, runtime=runtime, as_json=json)


register(SCENARIO, modes=modes, cosim_modes=cosim_modes, report=report, report_arguments=report_arguments)

from ...invariants import energy_sum  # noqa: E402

# the point-mass chain is conservative: its total energy is the sum of the links' (each kinetic + potential)
register(SCENARIO, energy=energy_sum(["link1.energy", "link2.energy", "link3.energy"]))
