"""System description: components, connections, equilibrium; pure data, no FMU is loaded here."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Component:
    """One FMU instance: ``fmu`` is a file name or path, ``parameters`` start values by variable name,
    ``substeps`` the number of equal sub-steps the unit takes per macro step (multirate), ``isolate`` whether
    it runs in a worker process of its own, ``interface`` the FMU interface to run ("cs", "me" or None: CS
    when the FMU has it, else Model Exchange; cosim.fmi.me), ``tolerance`` the relative tolerance passed to the
    FMU's experiment setup (for a Model Exchange unit also CVODE's; None: the FMU's default)."""

    name: str
    fmu: str
    parameters: dict[str, float | int | bool | str] = field(default_factory=dict)
    substeps: int = 1  # multirate: sub-steps per macro step (the unit steps H / substeps)
    isolate: bool = False  # run the unit in a worker process (docs/isolation.md)
    interface: str | None = None  # "cs" | "me" | None (CS if the FMU has it, else ME)
    tolerance: float | None = None  # relative; fmi2SetupExperiment's tolerance, CVODE's rtol for ME units


@dataclass
class Connection:
    """Signal ``source`` ('comp.output') -> ``target`` ('comp.input'): target = gain * source + offset.

    ``delay`` (s) is a transport delay: a number, or an expression of scenario parameters (for example
    ``"(L + N) / speed"``) evaluated when the execution starts. ``converts``: the scenario gives the gain
    explicitly (``gain = 1.0`` included), which declares the connection a conversion between the units of
    its ends, so ends in different units are accepted; a gain other than 1 always does.
    """

    source: str
    target: str
    gain: float = 1.0
    offset: float = 0.0
    delay: float | str = 0.0
    converts: bool = False

    def __post_init__(self) -> None:
        # a gain other than 1 always declares a conversion (Connection(..., gain=2.0) from Python, as before);
        # converts=True (a scenario's explicit gain = 1.0) declares one where the numbers carry over as they are
        if self.gain != 1.0:
            self.converts = True


@dataclass
class PortConnection:
    """Two mechanical ports 'comp.port' joined; expanded by the master into signal connections."""

    a: str
    b: str


@dataclass
class Equilibrium:
    """Static-equilibrium solve at initialization: find ``unknowns`` (parameters) so ``residuals`` are 0.

    ``hold`` gives parameter values used only during the solve (for example a road amplitude of 0, so
    the road is at rest), restored before initialization ends.
    """

    unknowns: list[str]
    residuals: list[str]
    guess: list[float] | None = None
    tolerance: float = 1e-12
    hold: dict[str, float] = field(default_factory=dict)


@dataclass
class HingeSide:
    """One body's end of a hinge. ``point`` ('P') fills every name by the convention of
    ``cosim_units.rigid`` (outputs P.x, P.vx, P.ax, W.P.P.xx, inputs P.fx, P.fx_rate per axis); explicit
    lists (one name per hinge axis; ``inverse_mass`` d x d; ``cross`` {other hinge: d x d'}) override it."""

    component: str
    point: str | None = None
    position: list[str] | None = None
    velocity: list[str] | None = None
    acceleration: list[str] | None = None
    force: list[str] | None = None
    force_rate: list[str] | None = None
    inverse_mass: list[list[str]] | None = None
    cross: dict[str, list[list[str]]] = field(default_factory=dict)


@dataclass
class Hinge:
    """A rigid joint between a point of body ``a`` and a point of body ``b`` (position of a = position of b
    along every axis in ``axes``). The hinge force acts on a, its reaction on b. ``stiffness`` (N/m) and
    ``damping`` (N.s/m) define the penalty bushing used when the units give neither rollback nor W;
    ``mode`` forces a coupling ('auto', 'constraint', 'baumgarte', 'penalty')."""

    name: str
    a: HingeSide
    b: HingeSide
    axes: list[str] = field(default_factory=lambda: ["x"])
    stiffness: float | None = None
    damping: float | None = None
    mode: str = "auto"


@dataclass
class Experiment:
    """Default run settings (s)."""

    start_time: float = 0.0
    stop_time: float = 1.0
    step: float = 1e-3
    method: str = "jacobi"
    extrapolation: int = 2
    # period of the periodic forcing (s): a number, or an expression of [constants] and numeric
    # parameters ("1/road.frequency"); used by cosim.analysis.nonlinear (Poincare, Lyapunov, bifurcation)
    forcing_period: float | str | None = None
    # constraint hinge corrector: a macro step ending above its tolerance is "refine"d (default), "warn"s
    # or "fail"s (cosim.run.algorithms.constraint, docs/hinge-coupling.md); None: the method's default
    on_residual: str | None = None


@dataclass
class System:
    """A complete co-simulation scenario. ``base_dir`` resolves relative FMU paths."""

    name: str
    components: dict[str, Component]
    connections: list[Connection] = field(default_factory=list)
    ports: list[PortConnection] = field(default_factory=list)
    equilibrium: Equilibrium | None = None
    experiment: Experiment = field(default_factory=Experiment)
    outputs: list[str] = field(default_factory=list)
    constants: dict[str, float] = field(default_factory=dict)
    aliases: dict[str, list[str]] = field(default_factory=dict)
    hinges: list[Hinge] = field(default_factory=list)
    description: str = ""
    plot: list[str] = field(default_factory=list)
    input: str | None = None  # input table (CSV) driving unconnected inputs, relative to base_dir (cosim.io.inputs)
    base_dir: Path | None = None
    source: str = "<memory>"

    def input_path(self) -> Path | None:
        """The scenario's input table, resolved against the scenario's folder (None when it has none)."""
        if self.input is None:
            return None
        path = Path(self.input)
        return path if path.is_absolute() or self.base_dir is None else self.base_dir / path

    def parameter_names(self) -> list[str]:
        """Every 'component.parameter' given in the scenario, and the aliases (settable with --set)."""
        return [f"{c.name}.{p}" for c in self.components.values() for p in c.parameters] + list(self.aliases)
