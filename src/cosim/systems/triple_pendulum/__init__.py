"""Triple pendulum (issue 10): three point-mass links in three FMUs hanging from a fixed pivot.

Scenario ``triple-pendulum`` (this folder); units ``models/triple_pendulum/``; monolithic references and
the paper's stability analysis in :mod:`.reference`; model page docs/models/triple-pendulum.md.
"""

from ...describe.registry import register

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


def chain(parameters: dict | None = None, system=None):
    """The monolithic chain (:class:`.reference.Chain`) of the scenario's links with ``parameters`` applied
    (unit defaults, scenario file, settings: cosim.analysis.modes.parameter_values). Bob k is shared by the
    links meeting at it: lower_share m of link k plus upper_share m_upper of link k + 1; g is link 1's."""
    from ...analysis.modes import parameter_values
    from ...describe.scenario import load
    from .reference import Chain

    v = parameter_values(system if system is not None else load(SCENARIO), parameters)
    links = [f"link{i}" for i in (1, 2, 3)]
    bobs = []
    for i, link in enumerate(links):
        m = v[f"{link}.lower_share"] * v[f"{link}.m"]
        if i + 1 < len(links):
            m += v[f"{links[i + 1]}.upper_share"] * v[f"{links[i + 1]}.m_upper"]
        bobs.append(float(m))
    return Chain(m=bobs, length=[float(v[f"{link}.l"]) for link in links], g=float(v["link1.g"]))


def modes(parameters: dict | None = None, system=None, **_: object) -> list[dict]:
    """The correct linear model's modes (dicts frequency_hz, period_s, damping_ratio, label) of the chain
    with every setting applied (:func:`chain`: ``pendulum.l``, ``pendulum.m``, ``link2.m``, ...)."""
    from .reference import modes as _modes

    return _modes(chain(parameters, system))


def cosim_modes(parameters: dict | None = None, step: float | None = None, runtime: str = "auto",
                duration: float = 2.0, amplitude: float = 1e-4, system=None, **_: object) -> list[dict]:
    """Modes identified from co-simulated free responses with hinge-consistent perturbations (.modes):
    ``duration`` (s) of each response, ``amplitude`` (rad; rates 3 times it in rad/s)."""
    from .modes import cosim_modes as _cosim_modes

    return _cosim_modes(step=step, runtime=runtime, parameters=parameters, duration=duration, amplitude=amplitude,
                        system=system)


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


def geometry(shape, parameters: dict | None = None, system=None, **_: object) -> list[tuple[list, list]]:
    """The chain drawn at link angles ``shape`` (theta_1..3, rad from the downward vertical): one polyline
    pivot -> bob 1 -> bob 2 -> bob 3 in the plane (x right, y up, m), lengths of the scenario's links with
    ``parameters`` applied; for the modes report's animated mode shapes."""
    import math

    from .reference import _full

    c = chain(parameters, system)
    x, y = [0.0], [0.0]
    for theta, length in zip(shape, _full(c.length, c.n)):
        x.append(x[-1] + length * math.sin(theta))
        y.append(y[-1] - length * math.cos(theta))
    return [(x, y)]


register(SCENARIO, modes=modes, cosim_modes=cosim_modes, report=report, report_arguments=report_arguments,
         geometry=geometry)

from ...run.invariants import energy_sum  # noqa: E402

# the point-mass chain is conservative: its total energy is the sum of the links' (each kinetic + potential)
register(SCENARIO, energy=energy_sum(["link1.energy", "link2.energy", "link3.energy"]))
