"""Power bonds: power through every port connection and the energy residual of the coupling.

A port connection (expanded in :func:`cosim.run.coupling.wiring.expand_ports`) moves x, v (a) from the body
to the element and the force f from the element to the body. Both sides see the same velocity v at a
communication point, but not the same force *within* a step: the element's force is known at the
communication points, f_e(t) and f_e(t+H), while the body integrates with the force the master applied,
f_b(s) = f_b0 + f_rate s (extrapolated or interpolated; held, rate 0, for inputs without a rate input).
Power into the body from the element side P_e = f_e v; from the body side P_b = f_b v. The residual
work of one step (trapezoidal rule on the communication points, Sadjina et al. 2017, "Energy
conservation and power bonds in co-simulations", ECCO) is

    dW = H/2 [ (f_e(t) - f_b0) v(t) + (f_e(t+H) - f_b0 - f_rate H) v(t+H) ]     (J)

It vanishes when the applied force agrees with the element's force at both ends of the step. Columns
``bond.<a>--<b>.power`` (W, P_e at the communication point) and ``bond.<a>--<b>.residual`` (J, the
accumulated residual work) are added to the results (``power=True``). The monitor also accumulates, per bond, the
energy moved through it, integral |P_e| dt (J, the same trapezoidal rule, summed step by step in time order:
:attr:`PowerMonitor.through`), the scale of the result's ``power_bond`` check (:mod:`cosim.run.invariants`).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..state import State, put
from .dense import total as total_of
from .wiring import split

if TYPE_CHECKING:
    from ...describe.system import PortConnection
    from ...fmi.unit import ModelInfo, RealBlock, Unit
    from ..fastloop import CompiledPower
    from .wiring import ExchangePlan


@dataclass
class Bond:
    """One port connection: slots of the body velocity and of the element force; the body's force input."""

    name: str
    v_slot: int
    f_slot: int
    inputs: RealBlock  # [f] or [f, f_rate] of the body
    has_rate: bool
    body: str = ""


class PowerMonitor:
    """Tracks power and residual work of every port connection (``ports``) over an exchange plan.

    Coupling methods call :meth:`inputs_applied` through the context's hooks
    (:meth:`cosim.run.algorithms.context.Hooks.inputs_applied`); the execution calls :meth:`update` at every
    communication point.
    """

    def __init__(self, ports: list[PortConnection], infos: dict[str, ModelInfo], units: dict[str, Unit],
                 plan: ExchangePlan, kept: dict | None = None) -> None:
        self.plan = plan
        self.bonds = self._bonds(ports, infos, units, plan, kept)
        ahead = [b for b in self.bonds if hasattr(b.inputs, "request")]
        self._ahead = ahead if len(ahead) > 1 else []
        self._compiled: CompiledPower | None | bool = None  # built at the first inputs_applied (False: none)
        self._kept = kept  # a pool's plans: the compiled reads of the last run over the same bonds' blocks
        self.columns = [c for b in self.bonds for c in (f"{b.name}.power", f"{b.name}.residual")]
        self.units = {c: ("W" if c.endswith(".power") else "J") for c in self.columns}
        n = len(self.bonds)
        self.v_idx = np.array([b.v_slot for b in self.bonds], dtype=int)
        self.f_idx = np.array([b.f_slot for b in self.bonds], dtype=int)
        self.applied = np.full(n, np.nan)  # f_b0 of the step being taken
        self.rate = np.zeros(n)
        self.residual = np.zeros(n)
        self.prev_f, self.prev_v = np.zeros(n), np.zeros(n)  # force and velocity at the previous point
        self.last_step_work = np.zeros(n)
        self.through = np.zeros(n)  # per bond the energy moved through it so far, integral |P| dt (J, trapezoidal)
        # [accumulated |P| dt (J), previous communication point (s), 1 once there is one]: one array, so
        # that the compiled loop (cosim.run.fastloop) updates the monitor in place
        self.acc = np.array([0.0, 0.0, 0.0])

    @staticmethod
    def _bonds(ports: list[PortConnection], infos: dict[str, ModelInfo], units: dict[str, Unit],
               plan: ExchangePlan, kept: dict | None) -> list[Bond]:
        """The bonds of ``ports`` over ``plan``; with ``kept`` (a pool's plans), those kept there when they were
        made over the very same unit objects (reset, not re-instantiated), slots and equal ports. A Bond holds
        no run state: names, slots and the body's input block."""
        old = kept.get(("power bonds",)) if kept is not None else None
        if (old is not None and old["slots"] is plan.slots and len(old["units"]) == len(units)
                and all(x is y for x, y in zip(old["units"], units.values())) and old["ports"] == ports):
            return old["bonds"]
        bonds: list[Bond] = []
        for pc in ports:
            ends = []
            for ref in (pc.a, pc.b):
                comp, port = split(ref)
                ends.append((comp, infos[comp].ports[port]))
            (bc, body), (ec, elem) = sorted(ends, key=lambda e: e[1].kind != "body")
            if "v" not in body.variables or "f" not in body.variables or "f" not in elem.variables:
                continue
            v_key, f_key = (bc, body.variables["v"]), (ec, elem.variables["f"])
            if v_key not in plan.slots or f_key not in plan.slots:
                continue
            f_in = body.variables["f"]
            rate = infos[bc].rates.get(f_in)
            block = units[bc].block([f_in] + ([rate] if rate else []))
            bonds.append(Bond(f"bond.{pc.a}--{pc.b}", plan.slots[v_key], plan.slots[f_key], block,
                              rate is not None, bc))
        if kept is not None:
            kept["power bonds",] = {"bonds": bonds, "units": list(units.values()), "slots": plan.slots,
                                    "ports": copy.deepcopy(ports)}
        return bonds

    _STATE = ("applied", "rate", "residual", "prev_f", "prev_v", "last_step_work", "through", "acc")

    def get_state(self) -> State:
        """Applied forces (N) and rates (N/s), residual and step work (J), previous force and velocity,
        the energy through each bond (J), the accumulator [|P| dt (J), previous time (s), flag]."""
        return {k: getattr(self, k).copy() for k in self._STATE}

    def set_state(self, state: State) -> None:
        for k in self._STATE:  # in place: the compiled loop updates these arrays
            put(getattr(self, k), state[k], f"power monitor {k}")

    @property
    def t_prev(self) -> float | None:
        return float(self.acc[1]) if self.acc[2] else None

    @property
    def prev_fv(self) -> tuple[np.ndarray, np.ndarray]:
        return self.prev_f, self.prev_v

    def inputs_applied(self, t: float, h: float, unit: str | None = None) -> None:
        """Called by the coupling method after it set the inputs for [t, t+h], before the units step
        (``unit``: only the bonds whose body is that unit, for methods that step units one by one). Every bond at
        once is read in C where the compiled loop could read it (:class:`~cosim.run.fastloop.CompiledPower`)."""
        if unit is None and not self._ahead:
            fast = self._compiled
            if fast is None:
                from ..fastloop import compiled_power

                fast = self._compiled = compiled_power(self, self._kept) or False
            if fast:
                fast()
                return
        for b in self._ahead:  # isolated bodies: all asked before the first get waits (IsolatedBlock.request)
            if unit is None or b.body == unit:
                b.inputs.request()
        for k, b in enumerate(self.bonds):
            if unit is not None and b.body != unit:
                continue
            vals = b.inputs.get()
            self.applied[k] = vals[0]
            self.rate[k] = vals[1] if b.has_rate else 0.0

    def step_work(self, t: float) -> np.ndarray:
        """Residual work (J) per bond of the step from the previous communication point to ``t``."""
        if self.t_prev is None:
            return np.zeros(len(self.bonds))
        h = t - self.t_prev
        values = self.plan.values
        f1, v1 = values[self.f_idx], values[self.v_idx]
        f0, v0 = self.prev_fv
        fb0 = np.where(np.isnan(self.applied), f0, self.applied)
        fb1 = fb0 + self.rate * h
        return 0.5 * h * ((f0 - fb0) * v0 + (f1 - fb1) * v1)

    def energy_scale(self, t: float | None = None) -> float:
        """A work scale (J) for relative tolerances: accumulated |P| dt so far (up to ``t`` if given,
        the step not yet committed included), at least 1e-300."""
        total = float(self.acc[0])
        if t is not None and self.t_prev is not None:
            values = self.plan.values
            f0, v0 = self.prev_fv
            total += total_of(0.5 * (t - self.t_prev) * (np.abs(f0 * v0)
                                                         + np.abs(values[self.f_idx] * values[self.v_idx])))
        return max(total, 1e-300)

    def update(self, t: float) -> np.ndarray:
        """Commit the communication point ``t``; returns [power, residual] per bond."""
        values = self.plan.values
        f1, v1 = values[self.f_idx].copy(), values[self.v_idx].copy()
        work = self.step_work(t)
        if self.t_prev is not None:
            h = t - self.t_prev
            moved = 0.5 * h * (np.abs(self.prev_f * self.prev_v) + np.abs(f1 * v1))  # J per bond, this step
            self.acc[0] = self.acc[0] + total_of(moved)
            self.through += moved  # one step at a time, as the compiled loop's power_update adds it
        self.last_step_work[:] = work
        self.residual += work
        self.acc[1], self.acc[2] = t, 1.0
        self.prev_f[:], self.prev_v[:] = f1, v1
        self.applied[:] = np.nan
        self.rate[:] = 0.0
        return np.column_stack([f1 * v1, self.residual]).ravel()
