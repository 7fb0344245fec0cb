"""The one interface of a co-simulation unit: what the master, the engine, checkpoints and observers call.

Every unit kind implements :class:`UnitProtocol` with the same signatures (tests/test_unit_protocol.py checks
each member of each kind, and that the master's modules call nothing else on a unit):

- :class:`cosim.fmi.unit.Unit2`: FMI 2.0 Co-Simulation, :class:`cosim.fmi.unit3.Unit3`: FMI 3.0 Co-Simulation, both
  thin adapters of :class:`cosim.fmi.unit.Unit`, which holds the FMI-independent logic once;
- :class:`cosim.fmi.me.MeUnit2` / :class:`cosim.fmi.me.MeUnit3`: Model Exchange FMUs integrated by CVODE;
- :class:`cosim.fmi.isolation.proxy.IsolatedUnit`: any of these in a worker process.

Order of calls (times in s)::

    Unit(path, name, info)                      instantiate (the kind chosen from the ModelInfo)
    setup(start, stop, tolerance)               the experiment
    enter_initialization()
      set_value(...) / block(names).set(...)    parameters, start values, inputs
    exit_initialization()                       the unit is at ``start``, ``time == start``
    loop over macro steps [t, t+h]:
      save_state()                              rollback point (methods that may redo a step)
      block.set(inputs); do_step(t, h); block.get()   ``time == t+h`` after a successful step
      restore_state()                           redo from the rollback point (then set, step, get again)
      get_state() / set_state(s, t) / free_state(s)   extra states (hinge trial steps, iterations)
      serialize_state() / deserialize_state(b, t)     checkpoints between macro steps
    terminate()                                 end of the run (skipped after a failed unit)
    free()                                      always, once; ``alive`` is False afterwards
    reset()                                     instead of free: back to right after instantiation
                                                (then setup again; a pool's reuse, ``can_reset``)

A failed call raises :class:`cosim.errors.FmuError` (naming unit, time, FMI call and the FMU's messages);
``do_step`` also :class:`cosim.errors.StepDiscarded` and :class:`cosim.errors.TerminateRequested`; an
isolated unit :class:`cosim.errors.WorkerFailure`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    import numpy as np

    from .unit import ModelInfo


@runtime_checkable
class BlockProtocol(Protocol):
    """A fixed list of variables of one unit moved in one FMI call per type, buffers allocated once."""

    names: list[str]

    def get(self) -> np.ndarray | list:
        """The current values (numeric: float64 array, for Real blocks a view reused by the next get)."""

    def set(self, values: np.ndarray | list) -> None:
        """Send ``values`` to the unit (in ``names`` order)."""


@runtime_checkable
class UnitProtocol(Protocol):
    """One FMU instance as the master sees it (module docstring: kinds and order of calls)."""

    name: str  # the component's name in the system
    info: ModelInfo  # the FMU's model description, read once
    time: float  # s: the unit's current time (start after exit_initialization, t+h after do_step)
    fmi_calls: dict[str, int]  # counts of doStep, getState, setState (result metadata, checkpoints)
    messages: list[str]  # the FMU's last log messages, "[status] text"
    errors_logged: int  # error messages the FMU logged since instantiation or reset
    isolated: bool  # True when the FMU runs in a worker process

    @property
    def alive(self) -> bool:
        """True from instantiation until :meth:`free`."""

    @property
    def can_rollback(self) -> bool:
        """The FMU can get and set its state (save/restore, get/set/free_state work)."""

    @property
    def can_serialize(self) -> bool:
        """The FMU can serialize its state (checkpoints)."""

    @property
    def can_reset(self) -> bool:
        """The FMU exports its version's reset."""

    @property
    def last_successful_time(self) -> float | None:
        """s: the time the last step reached (a terminated or early-returning step stops short), or None."""

    def setup(self, start_time: float, stop_time: float | None = None, tolerance: float | None = None) -> None:
        """The experiment: start, stop (s), relative tolerance; first call after instantiation or reset."""

    def enter_initialization(self) -> None:
        """Enter initialization mode (after :meth:`setup`)."""

    def exit_initialization(self) -> None:
        """Leave initialization mode: ready to step from the start time."""

    def do_step(self, t: float, h: float) -> None:
        """One communication step [t, t+h] (s), inputs set before; ``time`` is t+h afterwards."""

    def step_failed(self, t: float, status: int, errors_before: int) -> None:
        """Raise the error of a failed step from ``t`` (s) the compiled loop made (FMI ``status``, errors logged
        before the call)."""

    def terminated(self) -> bool:
        """The FMU asked to end the simulation (after a step raised TerminateRequested or answered discard)."""

    def terminate(self) -> None:
        """End the run (fmiXTerminate)."""

    def reset(self) -> None:
        """Back to the state right after instantiation (saved states freed, counters cleared)."""

    def free(self) -> None:
        """Free the instance and everything it holds; a second call does nothing."""

    def report(self) -> dict:
        """What the unit did beyond FMI calls, for result metadata (a Model Exchange unit's solver), or {}."""

    def block(self, names: list[str]) -> BlockProtocol:
        """A reusable batched transfer of ``names`` (:class:`BlockProtocol`)."""

    def set_value(self, name: str, value: float | int | bool | str | bytes) -> None:
        """Set one variable (slow path), converted to its declared type."""

    def get_value(self, name: str) -> float | int | bool | str | bytes:
        """Get one variable (slow path)."""

    def get_state(self, state: object | None = None) -> object:
        """Save the FMU state (into ``state`` if given); a handle for set_state / free_state."""

    def set_state(self, state: object, time: float) -> None:
        """Restore a state saved at ``time`` (s)."""

    def free_state(self, state: object) -> None:
        """Free a state from :meth:`get_state`."""

    def save_state(self) -> None:
        """Make the current state the unit's one rollback point."""

    def restore_state(self) -> None:
        """Return to the last :meth:`save_state` point (``time`` too)."""

    def serialize_state(self) -> bytes:
        """The FMU's current state as bytes (its own format; checkpoints)."""

    def deserialize_state(self, data: bytes, time: float) -> None:
        """Put the FMU into a state from :meth:`serialize_state`, reached at ``time`` (s)."""


MEMBERS: tuple[str, ...] = tuple(sorted(
    {n for n in vars(UnitProtocol) if not n.startswith("_")} | set(UnitProtocol.__annotations__)))
"""Every member of :class:`UnitProtocol` (attributes, properties and methods), for conformance checks."""
