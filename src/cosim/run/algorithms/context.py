"""What a coupling method sees: the :class:`Context` (units, exchange plan, clock, hooks), and what it
declares: its :class:`Capabilities` and an options dataclass.

The :class:`~cosim.run.execution.Execution` owns the lifecycle (load, initialize, equilibrium, run, result,
terminate) and hands every method the same small context instead of itself; a method never reads or
writes the execution's fields, and the execution never probes a method with ``getattr``: it reads
:attr:`Algorithm.capabilities`. See docs/algorithms.md for the call order and how to add a method.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..state import State

if TYPE_CHECKING:
    from ...fmi.unit import Unit
    from ..coupling.hinge import Hinge
    from ..coupling.power import PowerMonitor
    from ..coupling.signals import SignalCoupling
    from ..coupling.wiring import ExchangePlan


@dataclass
class Clock:
    """Times of the run (s). ``time`` is the last communication point reached (kept by the execution)."""

    start: float
    stop: float
    step: float
    time: float


@dataclass
class Hooks:
    """Observer hooks a method calls while it steps. ``power`` is the power-bond monitor (None unless the
    run asked for power bonds or the method needs them, see :class:`Capabilities`)."""

    power: PowerMonitor | None = None

    def inputs_applied(self, t: float, h: float, unit: str | None = None) -> None:
        """The method set the inputs for [t, t+h] (of ``unit`` only, if given) and is about to step."""
        if self.power is not None:
            self.power.inputs_applied(t, h, unit)


@dataclass
class Context:
    """Everything a coupling method works with.

    ``units`` by component name (declaration order); ``plan`` the public exchange plan (value references,
    slots, gains, offsets, rate inputs, delay lines; :class:`~cosim.run.coupling.wiring.ExchangePlan`);
    ``exchange(t, hold=None)`` runs it at time t; ``hinges`` the hinge constraints of the system (their
    points are resolved by :class:`~cosim.run.coupling.hinge.HingeSet`); ``substeps`` sub-steps per component
    (only those > 1); ``extrapolation`` the rate-input extrapolation order 0-3. ``kept``: what the runs of one
    :class:`~cosim.fmi.unit.UnitPool` (a sweep worker) keep of this structure, for the very same (reset) unit
    objects (:meth:`~cosim.fmi.unit.UnitPool.plans`; read and added to by the parts that keep something); None
    without a pool.
    """

    units: dict[str, Unit]
    plan: ExchangePlan
    exchange: Callable[..., int]
    clock: Clock
    hooks: Hooks
    extrapolation: int
    substeps: dict[str, int] = field(default_factory=dict)
    hinges: list[Hinge] = field(default_factory=list)
    kept: dict | None = None

    def signals(self, order: int | None = None) -> SignalCoupling:
        """A new signal-coupling component over this context (see :mod:`cosim.run.coupling.signals`)."""
        from ..coupling.signals import SignalCoupling

        return SignalCoupling(self, self.extrapolation if order is None else order)


@dataclass(frozen=True)
class Capabilities:
    """What a method can do and needs (read by the execution, like a libcosim ``algorithm``'s traits).

    ``variable_step``: the method chooses its steps (``next_step`` after every ``step``);
    ``hinges``: it couples hinge constraints; ``needs_power``: it needs the power-bond monitor;
    ``compiled``: the compiled loop (:mod:`cosim.run.fastloop`) can run its fixed steps.
    """

    variable_step: bool = False
    hinges: bool = False
    needs_power: bool = False
    compiled: bool = False


def steps_like(alg: object, base: type, parts: tuple[str, ...]) -> bool:
    """True if ``alg`` (an instance of ``base``) inherits the methods ``parts`` of ``base`` unchanged."""
    cls = type(alg)
    return all(getattr(cls, p) is getattr(base, p) for p in parts)


@dataclass
class NoOptions:
    """A method without options."""


class Algorithm:
    """Protocol of a coupling method (subclass, give it an ``Options`` dataclass, register it in
    :mod:`cosim.run.algorithms`).

    ``Algorithm(options=None, **fields)`` builds ``Options(**fields)`` (or replaces fields of the given
    options); every option is also readable as an attribute. Then ``setup(context)`` once after the units
    are initialized, ``step(t, h)`` per macro step (advances every unit to t+h, performs the exchange at
    t+h, returns the step taken), ``rollback(t)`` after the execution restored every unit to t (discard
    retry).
    """

    name = "base"
    Options: type = NoOptions
    initial_step: float | None = None  # variable-step methods: first step to try; then ``next_step``
    next_step: float | None = None

    def __init__(self, options: Any = None, **fields: Any) -> None:
        opts = options if options is not None else self.Options()
        if fields:
            known = {f.name for f in dataclasses.fields(self.Options)}
            unknown = sorted(set(fields) - known)
            if unknown:
                from ...errors import UserError

                raise UserError(f"method {self.name}: unknown option(s) {', '.join(unknown)} "
                                f"(options: {', '.join(sorted(known)) or 'none'})")
            opts = dataclasses.replace(opts, **fields)
        self.options = opts
        for f in dataclasses.fields(opts):
            setattr(self, f.name, getattr(opts, f.name))
        self.configure()

    def configure(self) -> None:
        """Check and normalize the options (called after they are set)."""

    def engine_step(self) -> str | None:
        """The built-in step the compiled loop (:mod:`cosim.run.fastloop`) runs for this method: ``"jacobi"``,
        ``"gauss-seidel"`` or ``"hinge"``; None when the method steps its own way (a subclass overriding
        ``step`` or a pass it is made of runs in Python)."""
        return None

    def start_up(self, t: float, h: float, compiled=None) -> bool:
        """The start-up window at the first step [t, t+h] (s) of a method whose step opens with one (Jacobi, the
        hinge methods: :meth:`SignalCoupling.start_up <cosim.run.coupling.signals.SignalCoupling.start_up>`, with
        ``compiled`` making its runs' first steps in C); True if it ran. The compiled loop calls it before its first
        batch; here: none."""
        return False

    @classmethod
    def option_names(cls) -> set[str]:
        return {f.name for f in dataclasses.fields(cls.Options)}

    def set_options(self, **fields: Any) -> None:
        """Change options before ``setup`` (the execution forwards ``simulate``'s keywords this way)."""
        self.options = dataclasses.replace(self.options, **fields)
        for k, v in fields.items():
            setattr(self, k, v)
        self.configure()

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities()

    def setup(self, ctx: Context) -> None:
        self.ctx = ctx

    def step(self, t: float, h: float) -> float:
        raise NotImplementedError

    def rollback(self, t: float) -> None:
        """The units were restored to their states at ``t`` (discard retry): forget newer history."""
        self.ctx.exchange(t)

    # explicit state between macro steps (cosim.run.state): what a checkpoint stores
    def get_state(self) -> State:
        """The method's state between two macro steps as plain values (histories, learned Jacobians, counters;
        not the units' FMU states, which the checkpoint takes from the units). A method without it cannot be
        checkpointed (:attr:`exposes_state`)."""
        raise NotImplementedError(f"method {self.name} does not expose its state (get_state/set_state)")

    def set_state(self, state: State) -> None:
        """Put a state of :meth:`get_state` back, after :meth:`setup` on the same system and options."""
        raise NotImplementedError(f"method {self.name} does not expose its state (get_state/set_state)")

    @property
    def exposes_state(self) -> bool:
        """Whether this method implements :meth:`get_state` and :meth:`set_state`."""
        cls = type(self)
        return cls.get_state is not Algorithm.get_state and cls.set_state is not Algorithm.set_state

    # result extensions (empty by default)
    def extra_columns(self) -> dict[str, str]:
        """Result columns this method adds (name -> SI unit)."""
        return {}

    def extra_values(self) -> np.ndarray:
        """Values of :meth:`extra_columns` at the current communication point."""
        return np.zeros(0)

    def extra_meta(self) -> dict:
        """Entries this method adds to ``df.attrs``."""
        return {}

    def describe(self) -> str:
        return self.name
