"""Compiled inner loop of the fixed-step methods (``_fastloop.c``), with the Python loop as fallback.

The C loop performs whole batches of macro steps over the public exchange plan
(:class:`~cosim.run.coupling.wiring.ExchangePlan`: value references, slots, gains, offsets, delay lines, rate
inputs resolved once): every unit's ``fmi2DoStep`` or ``fmi3DoStep`` (FMI 2.0 and 3.0 units alike, its version's
functions, :class:`~cosim.fmi.unit.FmiNames`) through the FMU's own function pointer, the exchanges,
the finiteness check, and the recorded row of every step straight into the result storage (the run's
:class:`~cosim.io.observers.Recorder`, reserved for the run's length: :meth:`Recording.row_room`); the other
observers get a view of a whole batch's rows at once. Results are
bit-identical to the Python loop: same calls in the same order, same IEEE arithmetic (compiled with
``-ffp-contract=off``; the Python side's small dense algebra and polynomial combinations are written in
fixed order for this, :mod:`cosim.run.coupling.dense`, :mod:`cosim.run.coupling.extrapolation`).

Covered: ``jacobi`` with rate-input extrapolation 0-3 (its start-up window and steps too),
``jacobi-pc`` (state save/restore and corrector passes), ``gauss-seidel``, transport delays, multirate
sub-steps, algebraic loops (fixed-point iteration), input tables of Real inputs (``OP_TABLE``: C's
``table_value`` is :meth:`~cosim.io.inputs.InputSignal.at`), the power monitor, and the ``constraint`` hinge
(from its first step: start-up window, probe, predictor, trials with state save/restore, sub-steps with the hinge
forces along the step, Broyden update, dense solve, power bonds). :func:`why_not` names what keeps a run in Python
(discard retry, variable steps, Baumgarte/penalty hinges, a method overriding its step, ...). No C
compiler, or ``COSIM_FASTLOOP=0`` in the environment, runs the Python loop. The library is compiled with
gcc on first use into ``$COSIM_CACHE`` (default ``~/.cache/cosim``) under a name hashed from
the source, so an edited source is recompiled.

A failing FMI call stops the batch; the Python side then raises exactly what the Python loop raises. In a
plain Jacobi step a failed ``fmi2DoStep`` is handed back to the shared signal coupling
(:meth:`~cosim.run.coupling.signals.SignalCoupling.resume_failed`, which raises it and steps the remaining
units as usual); in the stateful steps (hinge, corrector passes, Gauss-Seidel; units that never discard:
pythonfmu and cosim native builds) the
unit's error is raised with the call counts and unit times the Python loop would have; a failed get/set
raises the unit's :class:`~cosim.errors.FmuError`; a non-finite value is reported by
:meth:`Execution.observe`.
"""

from __future__ import annotations

import copy
import ctypes
import hashlib
import os
import platform
import sys
from ctypes import POINTER, c_int64, c_void_p
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..fmi.fmi2 import carray
from .cabi import HEADER, compile_library
from .cabi import read as read_abi

if TYPE_CHECKING:
    from .execution import Execution

SOURCE = Path(__file__).with_name("_fastloop.c")
# the direct path's struct (cosim's own native units: template.c fills it), defined once beside the generator
DIRECT_HEADER = Path(__file__).resolve().parents[1] / "build" / "native" / "cosim_direct.h"
ABI = read_abi()  # every structure and constant of the boundary, from the header _fastloop.h
_S = ABI.structs
(_CUnit, _COp, _CDelay, _CRate, _CResult, _CHBlock, _CHUnit, _CHinge, _CPC, _CMultirate, _CGS, _CPower, _CCtx,
 _CWindow) = (_S[f"cosim_{n}"] for n in ("unit", "op", "delay", "rate", "result", "hblock", "hunit", "hinge", "pc",
                                         "multirate", "gs", "power", "ctx", "window"))
OP_GET, OP_SET, OP_TABLE = (ABI.constants[n] for n in ("OP_GET", "OP_SET", "OP_TABLE"))
(DONE, FAILED_DO_STEP, FAILED_EXCHANGE, NON_FINITE, FAILED_APPLY, FAILED_HINGE, FAILED_POWER, DELAY_FULL,
 LOOP_DIVERGED, HINGE_RETRY) = (ABI.constants[n] for n in (
    "DONE", "FAILED_DO_STEP", "FAILED_EXCHANGE", "NON_FINITE", "FAILED_APPLY", "FAILED_HINGE", "FAILED_POWER",
    "DELAY_FULL", "LOOP_DIVERGED", "HINGE_RETRY"))
FMI2, FMI3 = ABI.constants["FMI2"], ABI.constants["FMI3"]
TRIAL_RESTORE, TRIAL_FORCES, TRIAL_OTHERS = (ABI.constants[n] for n in ("TRIAL_RESTORE", "TRIAL_FORCES",
                                                                        "TRIAL_OTHERS"))
SOLVE_SAVE, SOLVE_FRESH = ABI.constants["SOLVE_SAVE"], ABI.constants["SOLVE_FRESH"]
JACOBIANS = {"probe": 0, "broyden": 1, "w": 2}  # cosim_hinge.jacobian
# the failed call of a stateful step (cosim_result.call): the FmiNames member naming it in the unit's FMI version
_HC = {"HC_DO_STEP": "do_step", "HC_GET_STATE": "get_state", "HC_SET_STATE": "set_state",
       "HC_GET_REAL": "get_real", "HC_SET_REAL": "set_real", "HC_SINGULAR": "solve"}
HINGE_CALLS = tuple(_HC[k] for k in sorted(_HC, key=ABI.constants.__getitem__))  # indexed by cosim_result.call

_lib: ctypes.CDLL | None = None
_load_error: str | None = None


def _addr(a: np.ndarray) -> int:
    """``a.ctypes.data`` (the address of an array's first element) by a buffer view: 1.3 against 6.6 us, and a
    one-step tractor call asks about 150 times; a zero-size or read-only array through ``ctypes.data``."""
    try:
        return ctypes.addressof(ctypes.c_char.from_buffer(a))
    except (TypeError, ValueError):
        return a.ctypes.data


def _fill_block(c, block, call: str, direct: bool = False) -> None:
    """Point the C block ``c`` (cosim_op, cosim_hblock, cosim_rate) at ``block``'s unit, its FMI version's Real
    transfer ``call`` (``"get_real"`` or ``"set_real"``, :class:`~cosim.fmi.unit.FmiNames`) and buffers; with
    ``direct`` (the compiled loop's own tables and the hinge trial engine's, which it reuses), at the unit's direct
    path for it where it has one (:func:`_direct`)."""
    unit = block.unit
    c.fn, c.component, c.errors = unit.c_function(getattr(unit.fmi, call)), unit.c_instance, unit.c_errors
    c.fmi, c.vr, c.buf = _version(unit), block.vr_address, block.buffer_address
    if direct:
        _direct(c, block, call == "set_real")


# address of an FMI function -> its library's cosim_direct_v1 (0: none); ctypes never unloads a library, so an
# address stays the one function for the process's life
_DIRECT_FN: dict[int, int] = {}
# (cosim_direct_v1, set, value references) -> None (refused) or (Real indices, their address, output groups): what
# the library answered for a block, which depends on the library and the block only
_DIRECT_BLOCK: dict[tuple, tuple | None] = {}
# (cosim_direct_v1, instance) -> the instance's cosim_direct (the same for every block of it: pointers into the
# instance and the library's tables) and its address
_DIRECT_ROOM: dict[tuple[int, int], tuple] = {}


def direct_enabled() -> bool:
    """False when ``COSIM_DIRECT=0`` (or no, false, off) is in the environment: every block takes its FMI call."""
    return os.environ.get("COSIM_DIRECT", "1").strip().lower() not in ("0", "no", "false", "off")


def _direct(c, block, for_set: bool) -> None:
    """The direct path of the filled C block ``c`` (``cosim_direct.h``): where ``block``'s unit is one of cosim's
    own native FMI 2.0 units and it accepts the block's value references (every one a Real; for a set, an input or
    tunable parameter), C moves the values on the unit's Reals with fmi2GetReal's / fmi2SetReal's operations;
    otherwise (third-party and pythonfmu FMUs, FMI 3.0, a refused block, ``COSIM_DIRECT=0``) the FMI call. The
    library's answer is kept per block's value references, the filled struct per instance."""
    c.direct, c.index, c.need = None, None, 0
    lib, n = _lib, len(block.names)
    if lib is None or c.fmi != FMI2 or not n or not _DIRECT_ON[0]:
        return
    sym = _DIRECT_FN.get(c.fn)
    if sym is None:
        sym = _DIRECT_FN[c.fn] = lib.cosim_direct_find(c.fn) or 0
    if not sym:
        return
    vrs = ctypes.string_at(c.vr, 4 * n)
    key = (sym, for_set, vrs)
    room = _DIRECT_ROOM.get((sym, c.component))
    if key not in _DIRECT_BLOCK or room is None:
        fresh = carray(ctypes.c_char, _DIRECT_SIZE[0])()
        index, need = np.empty(n, dtype=np.int64), c_int64(0)
        ok = lib.cosim_direct_block(sym, c.component, int(for_set), c.vr, n, fresh, _addr(index), ctypes.byref(need))
        # a block's answer is made once and never replaced: the C blocks of every instance with these value
        # references point at its index array, so a second instance's fill must not free it
        if key not in _DIRECT_BLOCK:
            _DIRECT_BLOCK[key] = (index, _addr(index), int(need.value)) if ok else None
        if ok and room is None:
            room = _DIRECT_ROOM[sym, c.component] = (fresh, ctypes.addressof(fresh))
    answer = _DIRECT_BLOCK[key]
    if answer is not None and room is not None:
        c.direct, c.index, c.need = room[1], answer[1], answer[2]


_DIRECT_SIZE = [0]  # sizeof(cosim_direct), set by load()
_DIRECT_ON = [True]  # direct_enabled() as every load() call (each table's construction starts with one) reads it


_VERSIONS = {2: FMI2, 3: FMI3}


def _version(unit) -> int:
    """FMI2 or FMI3 (the header's constants) for ``unit``."""
    return _VERSIONS[unit.fmi.version]


def _blocks(ex: Execution) -> list:
    """Every block of real variables the compiled loop would move for ``ex`` (exchange, rate inputs, power
    monitor inputs, hinge transfers)."""
    blocks = [op.block for op in ex.wiring.plan.ops if op.kind in ("get", "set", "table")]
    blocks += [e.block for e in ex.algorithm.extrapolation.entries]
    if ex.monitor is not None:
        blocks += [b.inputs for b in ex.monitor.bonds]
    if ex.algorithm.capabilities.hinges:
        blocks += [part[0] for parts in ex.algorithm.hs.transfers().values() for part in parts]
    return blocks


def _fill_op(c, op, keep: list, direct: bool = False) -> None:
    """Point the C op ``c`` (cosim_op) at the exchange op ``op`` (get, set or table) without its delay lines;
    the arrays it points into are appended to ``keep``."""
    _fill_block(c, op.block, "get_real" if op.kind == "get" else "set_real", direct)
    c.n = len(op.block.names)
    if op.kind == "table":
        _table_op(c, op, keep)
        return
    slot = np.ascontiguousarray(op.slots, dtype=np.int64)
    keep.append(slot)
    c.slot = _addr(slot)
    if op.kind == "get":
        c.kind = OP_GET
        return
    gain = np.ascontiguousarray(op.gains, dtype=np.float64)
    off = np.ascontiguousarray(op.offsets, dtype=np.float64)
    keep += [gain, off]
    c.kind = OP_SET
    c.gain, c.offset = _addr(gain), _addr(off)


def _op_call(op) -> str:
    """The FMI call of exchange op ``op`` in its unit's version (what a failure of it names)."""
    fmi = op.block.unit.fmi
    return fmi.get_real if op.kind == "get" else fmi.set_real


def _table_op(c, op, keep: list) -> None:
    """An input-table op (TableOp, Real inputs): every signal's times and values, read by C's table_value
    (InputSignal.at at the exchange's time)."""
    sigs = op.signals
    times = [np.ascontiguousarray(s.times, dtype=np.float64) for s in sigs]
    vals = [np.ascontiguousarray(s.values, dtype=np.float64) for s in sigs]
    rows = np.array([len(s.times) for s in sigs], dtype=np.int64)
    linear = np.array([int(s.linear) for s in sigs], dtype=np.int64)
    tt = carray(c_void_p, len(sigs))(*[_addr(a) for a in times])
    tv = carray(c_void_p, len(sigs))(*[_addr(a) for a in vals])
    keep += [*times, *vals, rows, linear, tt, tv]
    c.kind = OP_TABLE
    c.rows, c.linear, c.tt, c.tv = _addr(rows), _addr(linear), ctypes.addressof(tt), ctypes.addressof(tv)


class CompiledExchange:
    """:meth:`Wiring.exchange <cosim.run.coupling.wiring.Wiring.exchange>` at one time in C (``cosim_exchange``:
    the ops of the plan as ``cosim_run`` runs them after a step), for the exchanges made outside the compiled
    loop: initialization, the start-up window, the steps the Python loop takes. Same calls, same arithmetic;
    a failed call raises the unit's error as the Python plan does. The ops hold the units' FMI instances (a unit
    keeps its instance until it is freed, with the wiring, by ``Execution.close``). Built by
    :func:`compiled_exchange`."""

    def __init__(self, wiring, lib: ctypes.CDLL) -> None:
        ops = wiring.plan.ops
        self.lib, self._keep = lib, []
        self._cops = carray(_COp, max(1, len(ops)))()
        for c, op in zip(self._cops, ops):
            _fill_op(c, op, self._keep)
        self._op_units = [op.block.unit for op in ops]
        self._op_calls = [_op_call(op) for op in ops]
        self.point_at(wiring.values)

    def point_at(self, values: np.ndarray) -> None:
        """Write the exchanged values into ``values`` (the wiring's slots, float64, contiguous) from now on."""
        self._ctx = _CCtx(ops=ctypes.addressof(self._cops), n_ops=len(self._op_units), values=_addr(values),
                          n_values=values.size, loops=0)
        self._values = values  # the plan's slots, updated in place (the ctx points at them)
        self._res = _CResult()

    def over(self, values: np.ndarray) -> CompiledExchange:
        """The same ops into another wiring's slots ``values`` (:meth:`Wiring.renewed`: a pool's next run)."""
        new = copy.copy(self)
        new.point_at(values)
        return new

    def __call__(self, t: float) -> int:
        """The exchange at ``t`` (s); returns 1 (iterations: plans with algebraic loops are not compiled)."""
        res = self._res
        self.lib.cosim_exchange(self._ctx, t, res)
        if res.where != DONE:  # FAILED_EXCHANGE: the only failure of a plan without delay lines
            self._op_units[res.index].raise_error(self._op_calls[res.index], int(res.status), int(res.errors_before))
        return 1


def compiled_exchange(wiring) -> CompiledExchange | None:
    """A :class:`CompiledExchange` for ``wiring``, or None when its exchange stays in Python: algebraic loops,
    delay lines, typed or non-Float64 transfers, units the compiled loop does not step (isolated, Model
    Exchange, other FMI versions), the compiled loop unavailable."""
    plan = wiring.plan
    if plan.loops or plan.delays:
        return None
    if wiring.values.dtype != np.float64 or not wiring.values.flags.c_contiguous:
        return None
    for op in plan.ops:
        if op.kind not in ("get", "set", "table") or (op.kind == "table" and op.signals[0].type != "Real"):
            return None
        if not _compilable(op.block):
            return None
    lib = load()
    return CompiledExchange(wiring, lib) if lib is not None else None


def _compilable(block) -> bool:
    """True when C can move ``block``: Float64 scalars of an in-process FMI 2.0 or 3.0 Co-Simulation unit with an
    error counter (what :func:`why_not` asks of a compiled run's units)."""
    unit = block.unit
    return (getattr(block, "addressable", False) and not getattr(unit, "isolated", False)
            and getattr(unit.info, "interface", "cs") != "me" and unit.fmi.version in (2, 3)
            and hasattr(unit, "c_errors"))


class CompiledRates:
    """:meth:`RateExtrapolator.apply <cosim.run.coupling.extrapolation.RateExtrapolator.apply>` of every entry in
    C (``cosim_apply``: the rate inputs as ``cosim_run`` sets them at a step's start) for the steps outside the
    compiled loop (the start-up window): the samples are copied into C's history, the products and sums are C's,
    term by term in sample order as :meth:`~cosim.run.coupling.extrapolation.RateExtrapolator.combine`. A row of
    C's history is copied again only when another sample array stands at its place (the extrapolator makes a new
    array per sample and never changes one in place). Built by :func:`compiled_rates`."""

    def __init__(self, entries: list, lib: ctypes.CDLL, samples: int) -> None:
        self.lib, self.n = lib, len(entries)
        self._crates = carray(_CRate, max(1, self.n))()
        self._hist = []
        for c, e in zip(self._crates, entries):
            _fill_block(c, e.block, "set_real")
            c.m = len(e.slots)
            hist = np.zeros((samples, len(e.slots)))
            c.hist = _addr(hist)
            self._hist.append(hist)
        self._units = [e.block.unit for e in entries]
        self._w = np.zeros(2 * samples)
        self._ctx = _CCtx(rates=ctypes.addressof(self._crates), n_rates=self.n, w=_addr(self._w))
        self._res = _CResult()
        self.samples = samples
        self.bind()

    def bind(self) -> CompiledRates:
        """Ready for a new run (a pool's next run over the same entries): no sample copied yet."""
        self._rows: list[list[np.ndarray | None]] = [[None] * self.samples for _ in self._hist]  # the arrays there
        return self

    def __call__(self, w: np.ndarray, samples: list[list[np.ndarray]]) -> None:
        """Set every entry's value and rate, sum_i w[:, i] samples[entry][i] (``w``: 2 x count weights)."""
        count = w.shape[1]
        for hist, rows, s in zip(self._hist, self._rows, samples):
            for q, x in enumerate(s):
                if rows[q] is not x:
                    hist[q] = x
                    rows[q] = x
        self._w[:2 * count] = w.ravel()
        ctx, res = self._ctx, self._res
        ctx.n_hist = count
        self.lib.cosim_apply(ctx, res)
        if res.where != DONE:  # FAILED_APPLY: the entry's fmi2SetReal / fmi3SetFloat64
            unit = self._units[res.index]
            unit.raise_error(unit.fmi.set_real, int(res.status), int(res.errors_before))


class CompiledPower:
    """:meth:`PowerMonitor.inputs_applied <cosim.run.coupling.power.PowerMonitor.inputs_applied>` of every bond in
    C (``cosim_apply`` with no rate inputs: each body's force input and rate read into the monitor's ``applied``
    and ``rate``, in place), for the steps outside the compiled loop. Built by :func:`compiled_power`."""

    def __init__(self, monitor, lib: ctypes.CDLL) -> None:
        self.lib = lib
        bonds = monitor.bonds
        self._blocks = carray(_CHBlock, len(bonds))()
        for c, b in zip(self._blocks, bonds):
            _fill_block(c, b.inputs, "get_real")
            c.n = len(b.inputs.names)
        self._units = [b.inputs.unit for b in bonds]
        self._cpower = _CPower(inputs=ctypes.addressof(self._blocks), n=len(bonds))
        self._ctx = _CCtx(n_rates=0, pw=ctypes.addressof(self._cpower))
        self._res = _CResult()
        self.bind(monitor)

    def bind(self, monitor) -> CompiledPower:
        """Write into ``monitor``'s arrays (its ``applied`` and ``rate``, in place): this run's monitor, over the same
        bonds' blocks."""
        self._arrays = (monitor.applied, monitor.rate)  # the monitor's own arrays, held: their addresses stay theirs
        self._cpower.applied, self._cpower.rate = _addr(monitor.applied), _addr(monitor.rate)
        return self

    def __call__(self) -> None:
        res = self._res
        self.lib.cosim_apply(self._ctx, res)
        if res.where != DONE:  # FAILED_POWER: the bond's fmi2GetReal / fmi3GetFloat64
            unit = self._units[res.index]
            unit.raise_error(unit.fmi.get_real, int(res.status), int(res.errors_before))


class CompiledTrial:
    """One trial of a hinge method's joined units in C (``cosim_trial``): optionally their saved states restored
    (:meth:`HingeCoupling._restore <cosim.run.algorithms.constraint.HingeCoupling._restore>` when no exchange
    follows it) and the hinge forces set (:meth:`HingeSet.set_forces
    <cosim.run.coupling.hinge.HingeSet.set_forces>`), then each unit's doStep over [t, t+h] and the hinge points
    read (:meth:`HingeSet.read_pv <cosim.run.coupling.hinge.HingeSet.read_pv>`), as the Python calls make them in
    the same order; the calls counted and the units' times kept as theirs; a failed call raises what the Python
    call raises. For the trials made outside the compiled loop (the start-up window, the steps the Python loop
    takes). With the W blocks in C too (:attr:`solves`), :meth:`solve` makes a whole corrector solve of a step
    (``cosim_solve``). Built by :func:`compiled_trial`."""

    def __init__(self, method, lib: ctypes.CDLL, tr: dict[str, list[tuple]], solves: bool, others: bool) -> None:
        hs = method.hs
        units = self.units = list(method.units)  # the unit table: every unit, in the compiled loop's order
        self.lib, self.n = lib, hs.n
        index = {u.name: j for j, u in enumerate(units)}
        self.joined = list(method.c_units)
        self._ji = [index[u.name] for u in self.joined]
        self.others = list(method.other_units) if others else []
        self._oi = np.array([index[u.name] for u in self.others], dtype=np.int64)
        self._cunits = carray(_CUnit, len(units))()
        for cu, u in zip(self._cunits, units):
            cu.do_step, cu.component, cu.errors, cu.fmi = (u.c_function(u.fmi.do_step), u.c_instance, u.c_errors,
                                                           _version(u)) if _compilable_unit(u) else (None, None, 0, 0)
            out = u.c_step_outputs if cu.fmi else None  # FMI 3.0: the unit's own fmi3DoStep out-arguments
            if out is not None:
                cu.flags, cu.last_time = out
        self._keep: list[np.ndarray] = []
        # on the direct path where the unit has one: the compiled loop reuses these blocks (FastRunner._hinge_setup),
        # 10 to 12 transfers a macro step; the trials outside it get fmi2GetReal's / fmi2SetReal's operations too
        self.blocks = blocks = _hinge_blocks(tr, ("w", "pv", "force") if solves else ("pv", "force"), index,
                                             self._keep, direct=True)
        self.solves = solves
        self._hcu = carray(_CHUnit, len(self.joined))()
        for c, u, j in zip(self._hcu, self.joined, self._ji):
            c.unit = j
            c.get_state, c.set_state, c.free_state = (u.c_function(f) for f in u.fmi.rollback())
            c.reuse = int(u.reuses_state)
        self._calls = np.zeros((len(units), 3), dtype=np.int64)
        self._times = np.zeros(len(units))
        n = self.n
        self._scratch = np.zeros(22 * n * n + 24 * n)  # SOLVE_SCRATCH(n) >= broyden's 4 n + 16 n^2 + 8 n
        self._learned = np.zeros((2 * n, 2 * n))
        self._counts = np.zeros(3, dtype=np.int64)
        self._chinge = hg = _CHinge(n=n, pv=ctypes.addressof(blocks["pv"][0]), n_pv=blocks["pv"][1],
                                    force=ctypes.addressof(blocks["force"][0]), n_force=blocks["force"][1],
                                    cu=ctypes.addressof(self._hcu), n_cu=len(self.joined), calls=_addr(self._calls),
                                    times=_addr(self._times), scratch=_addr(self._scratch),
                                    other=_addr(self._oi), n_other=len(self.others))
        if solves:
            hg.w, hg.n_w = ctypes.addressof(blocks["w"][0]), blocks["w"][1]
            hg.learned, hg.solve_counts = _addr(self._learned), _addr(self._counts)
        self._ctx = _CCtx(units=ctypes.addressof(self._cunits), n_units=len(units),
                          hg=ctypes.addressof(self._chinge))
        self._res = _CResult()
        self._args = (ctypes.byref(self._ctx), ctypes.byref(self._res))
        self.bind(method)

    def bind(self, method) -> CompiledTrial:
        """The trials of ``method`` (this run's hinge method, over the units and hinge set the tables were built for):
        its corrector options in the C tables, no force arrays pointed at yet."""
        if self.solves:
            hg = self._chinge
            hg.iterations, hg.has_tol = method.iterations, int(method.tol is not None)
            hg.tol = float(method.tol) if method.tol is not None else 0.0
            hg.jacobian, hg.stall_ratio = JACOBIANS[method.jacobian], method.stall_ratio
            hg.probe_step, hg.probe_gap = method.probe_step, method.probe_gap
        self._lam: tuple = (None, None)  # the force arrays hg points at (held: their addresses stay theirs)
        return self

    def __call__(self, t: float, h: float, lam0: np.ndarray, lam1: np.ndarray, restore: bool, forces: bool
                 ) -> np.ndarray:
        """The trial over [t, t+h] (s) with the forces ``lam0`` + ``lam1`` s (N, N/s; float64, contiguous);
        returns a new 4 x n array of the hinge points (side a / b positions (m), side a / b velocities (m/s))."""
        units = self.joined
        if lam0 is not self._lam[0] or lam1 is not self._lam[1]:
            self._chinge.lam0, self._chinge.lam1 = _addr(lam0), _addr(lam1)
            self._lam = (lam0, lam1)
        if restore:  # a unit's slot object may change when it saves (memory not reused)
            for c, u in zip(self._hcu, units):
                c.slot = u.state_slot()
        res = self._res
        ctx_ref, res_ref = self._args
        self.lib.cosim_trial(ctx_ref, t, h, (TRIAL_RESTORE if restore else 0) | (TRIAL_FORCES if forces else 0),
                             res_ref)
        if res.where == DONE:
            for u in units:
                u.fmi_calls["doStep"] += 1
                if restore:
                    u.fmi_calls["setState"] += 1
                u.time = t + h
            return self._scratch[:4 * self.n].reshape(4, self.n).copy()
        self._failed(t, h, restore, forces)
        raise AssertionError("unreachable")  # _failed raises

    def solve(self, t: float, h: float, lam0: np.ndarray, lam1: np.ndarray, learned: np.ndarray | None, save: bool
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int, int]:
        """:meth:`HingeCoupling._solve <cosim.run.algorithms.constraint.HingeCoupling._solve>` of the step [t, t+h]
        (s) in C (``cosim_solve``), every dof a constraint one: the predicted forces ``lam0`` / ``lam1`` (N, N/s)
        corrected in place, the joined units' states saved first if ``save``, a probe when ``learned`` is None
        (jacobian "probe"; else the W-based Jacobian alone). Returns (the learned Jacobian correction (new array),
        the final residual [g; h g'] (m), the last trial's hinge points (4 x n, m and m/s), corrections, probe
        trials, re-probes); the units' calls counted and times kept as the Python calls keep them; a failed call
        raises what Python raises."""
        units, n = self.joined, self.n
        if lam0 is not self._lam[0] or lam1 is not self._lam[1]:
            self._chinge.lam0, self._chinge.lam1 = _addr(lam0), _addr(lam1)
            self._lam = (lam0, lam1)
        for c, u in zip(self._hcu, units):
            c.slot = u.state_slot()
        if learned is not None:
            self._learned[...] = learned
        calls, times = self._calls, self._times
        before = [u.time for u in units]
        for j, tu in zip(self._ji, before):
            calls[j] = 0
            times[j] = tu
        res = self._res
        ctx_ref, res_ref = self._args
        self.lib.cosim_solve(ctx_ref, t, h, (SOLVE_SAVE if save else 0) | (SOLVE_FRESH if learned is None else 0),
                             res_ref)
        failed = -1 if res.where == DONE or HINGE_CALLS[int(res.call)] != "get_state" else int(res.index)
        for j, u, tu in zip(self._ji, units, before):
            d, g, st = calls[j].tolist()
            fc = u.fmi_calls
            fc["doStep"] += d
            fc["getState"] += g
            fc["setState"] += st
            u.time = float(times[j])
            if g and j != failed:
                u.saved_at(tu)
        if res.where != DONE:
            self._raise_step(t, h, units)
        sc = self._scratch
        pv = sc[:4 * n].reshape(4, n).copy()
        c = self._counts.tolist()
        return self._learned.copy(), sc[4 * n:6 * n].copy(), pv, c[0], c[1], c[2]

    def steps(self, t: float, h: float):
        """:meth:`SignalCoupling.step <cosim.run.coupling.signals.SignalCoupling.step>` of the other units (not joined
        by a hinge; :attr:`others`, empty when one of them stays in Python) over [t, t+h] (s) in C (``cosim_trial``
        with TRIAL_OTHERS); returns the first termination request, or None, as it does."""
        from ..errors import TerminateRequested

        units, calls = self.others, self._calls
        calls[self._oi] = 0
        res = self._res
        ctx_ref, res_ref = self._args
        self.lib.cosim_trial(ctx_ref, t, h, TRIAL_OTHERS, res_ref)
        for j, u in zip(self._oi.tolist(), units):
            d = int(calls[j, 0])
            if d:
                u.fmi_calls["doStep"] += d
                u.time = t + h
        if res.where == DONE:
            return None
        try:
            self._raise_step(t, h, units)
        except TerminateRequested as exc:
            return exc

    def _raise_step(self, t: float, h: float, units: list) -> None:
        """The error of the failed call C reported (the calls made already counted) among ``units`` (the joined or
        the other units), as the Python calls raise it: a termination request of one unit lets the units after it
        step (SignalCoupling.step), then it is raised."""
        from ..errors import TerminateRequested

        res = self._res
        call = HINGE_CALLS[int(res.call)]
        if call == "solve":
            raise np.linalg.LinAlgError("singular matrix")
        unit = self.units[int(res.index)]
        if call != "do_step":
            unit.raise_error(getattr(unit.fmi, call), int(res.status), int(res.errors_before))
        term = None
        try:
            unit.step_failed(t, int(res.status), int(res.errors_before))
        except TerminateRequested as exc:
            term = exc
        for u in units[units.index(unit) + 1:]:
            try:
                u.do_step(t, h)
            except TerminateRequested as exc:
                term = term or exc
        raise term

    def broyden(self, jac: np.ndarray, du: np.ndarray, dr: np.ndarray) -> np.ndarray:
        """:meth:`HingeCoupling._broyden <cosim.run.algorithms.constraint.HingeCoupling._broyden>` in C
        (``cosim_broyden``, the compiled loop's own update): the updated Jacobian (a new array), or ``jac`` itself
        when the update is skipped (rounding floor, not finite, condition number above 1e12)."""
        m2, o = len(du), 4 * self.n
        sc = self._scratch
        new = sc[o:o + m2 * m2].reshape(m2, m2)
        new[...] = jac
        sc[o + m2 * m2:o + m2 * m2 + m2] = du
        sc[o + m2 * m2 + m2:o + m2 * m2 + 2 * m2] = dr
        ctx_ref, res_ref = self._args
        self.lib.cosim_broyden(ctx_ref, m2, res_ref)
        return new.copy() if self._res.index else jac

    def _failed(self, t: float, h: float, restore: bool, forces: bool) -> None:
        """Counts and times of the calls made, then the Python calls' error (a termination request of one unit
        lets the units after it step, as :meth:`SignalCoupling.step <cosim.run.coupling.signals.SignalCoupling.step>`
        does)."""
        res, units = self._res, self.joined
        call, j = HINGE_CALLS[int(res.call)], self._ji.index(int(res.index))
        # what C made, unit by unit: the restores (a failed one counted, its time kept), then the forces, then the
        # doSteps up to the failed one (counted; Unit.step_failed sets its time)
        for i, u in enumerate(units):
            if restore and (call != "set_state" or i <= j):
                u.fmi_calls["setState"] += 1
                if call != "set_state" or i < j:
                    u.time = t
            if call not in ("set_state", "set_real") and (call != "do_step" or i <= j):
                u.fmi_calls["doStep"] += 1
                u.time = t + h
        self._raise_step(t, h, units)


def _hinge_blocks(tr: dict, kinds: tuple[str, ...], index: dict[str, int], keep: list[np.ndarray],
                  direct: bool = False) -> dict:
    """kind -> (a ctypes array of ``_CHBlock``, count) for the hinge transfers ``tr`` (HingeSet.transfers) of each
    of ``kinds`` ("w", "pv", "force"): each block's FMI call and unit index (``index``: unit name -> slot), its
    index arrays and signs, whose arrays are appended to ``keep`` (they must outlive the C structs)."""
    blocks = {}
    for kind in kinds:
        arr = carray(_CHBlock, max(1, len(tr[kind])))()
        for c, part in zip(arr, tr[kind]):
            block = part[0]
            _fill_block(c, block, "set_real" if kind == "force" else "get_real", direct)
            c.n, c.unit = len(block.names), index[block.unit.name]
            if kind == "w":
                a, b, sign = part[1], part[2], part[3]
            elif kind == "pv":
                a, b, sign = part[1], part[2], np.zeros(len(part[1]))
            else:
                a, b, sign = part[2], part[3].astype(np.int64), part[1]
            arrays = [np.ascontiguousarray(a, dtype=np.int64), np.ascontiguousarray(b, dtype=np.int64),
                      np.ascontiguousarray(sign, dtype=np.float64)]
            keep += arrays
            c.a, c.b, c.sign = (_addr(x) for x in arrays)
        blocks[kind] = (arr, len(tr[kind]))
    return blocks


def _kept_or_built(kept: dict | None, name: str, structure, build):
    """``build()``; with a pool (``kept``: its plans, :attr:`Execution.plans`), the object an earlier run kept under
    ``(name,)`` when its key ``structure()`` is this run's (objects compared by identity, values by equality:
    :func:`_same_structure`), else ``build()``'s, kept for the next run."""
    if kept is None:
        return build()
    key = structure()
    old = kept.get((name,))
    if old is not None and _same_structure(old[0], key):
        return old[1]
    new = build()
    kept[name,] = (key, new)
    return new


def _instances(units) -> tuple:
    """The FMI instance addresses of ``units`` (None for a unit without one here: isolated)."""
    return tuple(getattr(u, "c_instance", None) for u in units)


def compiled_trial(method, kept: dict | None = None) -> CompiledTrial | None:
    """A :class:`CompiledTrial` for the hinge ``method``'s joined units (``c_units``), or None when a trial stays
    in Python: a unit other than an in-process FMI 2.0 Co-Simulation unit with rollback, sub-steps, a hinge block
    C cannot move (see :func:`_compilable`), C unavailable. With a pool (``kept``), the last run's, bound to
    ``method``, where it has the same units, instances, hinge set and solve."""
    units, hs, substeps = method.c_units, method.hs, method.ctx.substeps
    if not units or not all(_trial_unit(u, substeps) for u in units):
        return None
    tr = hs.transfers()
    names = {u.name for u in units}
    inside = lambda kind: all(_compilable(part[0]) and part[0].unit.name in names for part in tr[kind])  # noqa: E731
    if not (inside("pv") and inside("force")):
        return None
    lib = load()
    # the whole solve in C (cosim_solve): W read by C, every hinge a constraint one with W declared
    solves = inside("w") and method.compiled_reason() is None
    # the other units' steps in C: in-process FMI 2.0 / 3.0 Co-Simulation units without sub-steps
    others = all(_compilable_unit(u) and substeps.get(u.name, 1) == 1 for u in method.other_units)
    if lib is None:
        return None
    every, other = list(method.units), method.other_units

    def key() -> tuple[tuple, tuple]:
        return (*every, hs, *units, *other), (len(every), len(units), len(other), _instances(every), solves, others)

    return _kept_or_built(kept, "trial", key, lambda: CompiledTrial(method, lib, tr, solves, others)).bind(method)


def _compilable_unit(unit) -> bool:
    """True for a unit whose doStep C can make: an in-process FMI 2.0 or 3.0 Co-Simulation unit with an error
    counter."""
    return (not getattr(unit, "isolated", False) and getattr(unit.info, "interface", "cs") != "me"
            and hasattr(unit, "c_errors") and unit.fmi.version in (2, 3))


def _trial_unit(unit, substeps: dict[str, int]) -> bool:
    """True for a joined unit whose trials C can make: an in-process FMI 2.0 Co-Simulation unit (not isolated,
    not Model Exchange) with an error counter, rollback and no sub-steps."""
    return (not getattr(unit, "isolated", False) and getattr(unit.info, "interface", "cs") != "me"
            and hasattr(unit, "c_errors") and unit.fmi.version == 2 and unit.can_rollback
            and substeps.get(unit.name, 1) == 1)


def compiled_power(monitor, kept: dict | None = None) -> CompiledPower | None:
    """A :class:`CompiledPower` for ``monitor`` (a PowerMonitor), or None when a bond's body stays in Python (see
    :func:`_compilable`), its arrays are not contiguous float64, or C is unavailable. With a pool (``kept``), the
    last run's, bound to ``monitor``, where its bonds have the same input blocks and instances."""
    if not monitor.bonds or not all(_compilable(b.inputs) for b in monitor.bonds):
        return None
    if not all(a.dtype == np.float64 and a.flags.c_contiguous for a in (monitor.applied, monitor.rate)):
        return None
    lib = load()
    if lib is None:
        return None
    blocks = [b.inputs for b in monitor.bonds]
    key = lambda: (tuple(blocks), (len(blocks), _instances(b.unit for b in blocks)))  # noqa: E731
    return _kept_or_built(kept, "power", key, lambda: CompiledPower(monitor, lib)).bind(monitor)


def compiled_rates(entries: list, samples: int, kept: dict | None = None) -> CompiledRates | None:
    """A :class:`CompiledRates` for the rate-input ``entries`` (RateInput of the plan) with up to ``samples``
    samples per fit, or None when one of them stays in Python (see :func:`_compilable`) or C is unavailable. With
    a pool (``kept``), the last run's where it has the same entries and instances."""
    if not entries or not all(_compilable(e.block) for e in entries):
        return None
    lib = load()
    if lib is None:
        return None
    key = lambda: (tuple(entries), (len(entries), _instances(e.block.unit for e in entries), samples))  # noqa: E731
    return _kept_or_built(kept, "rates", key, lambda: CompiledRates(entries, lib, samples)).bind()


def cache_dir() -> Path:
    """Where the compiled library is kept: $COSIM_CACHE, else $XDG_CACHE_HOME/cosim or ~/.cache/cosim."""
    from ..paths import user_cache

    return user_cache()


# -O3: the same operations as -O2 (-ffp-contract=off, no fast-math: no fused or reassociated arithmetic)
CFLAGS = ["-O3", "-shared", "-fPIC", "-ffp-contract=off", "-fno-fast-math"]


def _compile(target: Path) -> None:
    compile_library(SOURCE, target, [*CFLAGS, f"-I{DIRECT_HEADER.parent}"], ("-lm", "-ldl"))


def load() -> ctypes.CDLL | None:
    """The compiled loop (compiled and cached on first use), or None if disabled or not buildable."""
    global _lib, _load_error
    if os.environ.get("COSIM_FASTLOOP", "1").strip().lower() in ("0", "no", "false", "off"):
        return None
    _DIRECT_ON[0] = direct_enabled()
    if _lib is not None or _load_error is not None:
        return _lib
    try:
        if not sys.platform.startswith(("linux", "darwin")):
            raise RuntimeError(f"not built on {sys.platform}")
        key = hashlib.sha1(SOURCE.read_bytes() + HEADER.read_bytes() + DIRECT_HEADER.read_bytes()
                           + platform.machine().encode()
                           + sys.platform.encode() + " ".join(CFLAGS).encode()).hexdigest()
        target = cache_dir() / f"_fastloop-{key[:16]}.so"
        if not target.exists():
            _compile(target)
        lib = ctypes.CDLL(str(target))  # CDLL releases the GIL; pythonfmu FMUs take it back in their calls
        lib.cosim_run.restype = None
        lib.cosim_run.argtypes = [POINTER(_CCtx), c_int64, c_int64, POINTER(_CResult)]
        lib.cosim_exchange.restype = None
        lib.cosim_exchange.argtypes = [POINTER(_CCtx), ctypes.c_double, POINTER(_CResult)]
        lib.cosim_apply.restype = None
        lib.cosim_apply.argtypes = [POINTER(_CCtx), POINTER(_CResult)]
        lib.cosim_trial.restype = None
        lib.cosim_trial.argtypes = [POINTER(_CCtx), ctypes.c_double, ctypes.c_double, c_int64, POINTER(_CResult)]
        lib.cosim_solve.restype = None
        lib.cosim_solve.argtypes = [POINTER(_CCtx), ctypes.c_double, ctypes.c_double, c_int64, POINTER(_CResult)]
        lib.cosim_run_window.restype = None
        lib.cosim_run_window.argtypes = [POINTER(_CCtx), POINTER(_CWindow), POINTER(_CResult)]
        lib.cosim_broyden.restype = None
        lib.cosim_broyden.argtypes = [POINTER(_CCtx), c_int64, POINTER(_CResult)]
        lib.cosim_direct_size.restype = c_int64
        lib.cosim_direct_size.argtypes = []
        lib.cosim_direct_find.restype = c_void_p
        lib.cosim_direct_find.argtypes = [c_void_p]
        lib.cosim_direct_block.restype = c_int64
        lib.cosim_direct_block.argtypes = [c_void_p, c_void_p, c_int64, c_void_p, c_int64, c_void_p, c_void_p,
                                           POINTER(c_int64)]
        _DIRECT_SIZE[0] = int(lib.cosim_direct_size())
        _lib = lib
    except Exception as exc:  # noqa: BLE001 - any failure means: use the Python loop
        _load_error = f"{type(exc).__name__}: {exc}"
    return _lib


def load_error() -> str | None:
    """Why :func:`load` gave None (compiler missing, build failed, ...), or None."""
    return _load_error


def why_not(ex: Execution) -> str | None:
    """None if ``ex`` can use the compiled loop, else the reason it cannot."""
    return _run_reason(ex) or _structure_reason(ex)


def _run_reason(ex: Execution) -> str | None:
    """What keeps ``ex`` from the compiled loop in its method and options (:func:`why_not`'s checks but those of its
    units and exchange, :func:`_structure_reason`)."""
    alg = ex.algorithm
    caps = alg.capabilities
    if not caps.compiled:
        return f"method {alg.name}"
    if alg.engine_step() is None:
        return f"method {alg.name} overrides its step (the compiled loop runs the built-in steps only)"
    if caps.hinges:
        reason = alg.compiled_reason()
        if reason is not None:
            return reason
        if not all(u.info.never_discards for u in alg.units):
            return "hinge run with units that may discard or terminate (pythonfmu and cosim native builds only)"
    elif alg.engine_step() == "gauss-seidel":
        if alg.iterations and alg.can_rollback:
            return "gauss-seidel corrector iterations"
        if not all(u.info.never_discards for u in alg.units):
            return "gauss-seidel with units that may discard or terminate (pythonfmu and cosim native builds only)"
    elif alg.iterations and alg.can_rollback and not all(u.info.never_discards for u in alg.units):
        return "corrector iterations with units that may discard or terminate (pythonfmu and cosim native builds only)"
    if ex.saves_for_retry:
        return "discard retry (states saved every step)"
    return None


def _structure_reason(ex: Execution) -> str | None:
    """What keeps ``ex`` from the compiled loop in its units' kinds, its exchange and the library (after
    :func:`_run_reason`'s): the same for every run of one structure (:func:`_structure`), so a pool's run of a
    structure the compiled loop ran before skips them (:func:`runner`)."""
    alg = ex.algorithm
    if any(getattr(u, "isolated", False) for u in alg.units):
        return "isolated units"
    if any(getattr(u.info, "interface", "cs") == "me" for u in alg.units):
        return "Model Exchange units (CVODE integrates them in Python between communication points)"
    if any(u.fmi.version not in (2, 3) for u in alg.units):
        return "units of an FMI version other than 2.0 and 3.0"
    if not all(hasattr(u, "c_errors") for u in alg.units):
        return "units without an error counter"
    plan = ex.wiring.plan
    for op in plan.ops:
        if op.kind in ("typed-get", "typed-set"):
            return "exchange of Integer, Enumeration, Boolean or String variables (the compiled loop moves Reals)"
        if op.kind == "table" and op.signals[0].type != "Real":
            return "inputs of type Integer, Enumeration, Boolean or String driven by an input table (--input)"
        if op.kind not in ("get", "set", "table"):
            return "unsupported exchange operation"
    if not all(getattr(b, "addressable", False) for b in _blocks(ex)):
        return "FMI 3.0 exchange of variables other than Float64 scalars (Float32, arrays: moved in Python)"
    if load() is None:
        return "compiled loop unavailable" + (f" ({_load_error})" if _load_error else "")
    return None


# the FastRunner attributes that depend on the run's structure alone (FastRunner._tables), kept in a pool's plans
_TABLES = ("units", "_cunits", "_keep", "_rings", "_op_units", "_op_calls", "_cops", "n_hist", "_crates", "_hist",
           "_hblocks", "_cu", "_other", "_hcu", "_wsu", "_hinge_dof", "_scratch", "_solve_counts", "_chinge", "_same",
           "_fresh", "_lam1_kept", "_cpower", "_applied_from")


def _structure(ex: Execution) -> tuple[tuple, tuple]:
    """What the compiled loop's tables (:meth:`FastRunner._tables`) are made of: (objects, compared by identity:
    the units, the exchange plan's ops, the rate inputs, the hinge set, the power bonds' input blocks; values,
    compared by equality: the counts, the units' FMI instances, the step (the delay rings' room), the delays, the
    extrapolation order, the method's engine step and joined units, the power slots, the direct path's switch;
    the compiled library is loaded once a process). A pool's next run takes the kept tables only when both are the
    same."""
    alg, plan, mon = ex.algorithm, ex.wiring.plan, ex.monitor
    ext, hinge = alg.extrapolation, alg.capabilities.hinges
    bonds = mon.bonds if mon is not None else ()
    objects = (*alg.units, plan.ops, *ext.entries, alg.hs if hinge else None, *(b.inputs for b in bonds))
    values = (len(alg.units), len(ext.entries), len(bonds), _instances(alg.units), ex.step_size,
              tuple((i, line.delay) for i, line in ex.wiring.delays.items()), ext.order, alg.engine_step(),
              tuple(u.name for u in alg.c_units) if hinge else None,
              (mon.v_idx.tobytes(), mon.f_idx.tobytes()) if mon is not None else None, _DIRECT_ON[0])
    return objects, values


def _same_structure(a: tuple[tuple, tuple], b: tuple[tuple, tuple]) -> bool:
    return len(a[0]) == len(b[0]) and all(x is y for x, y in zip(a[0], b[0])) and a[1] == b[1]


def runner(ex: Execution, n_total: int) -> FastRunner | None:
    """A :class:`FastRunner` for the fixed-step run of ``ex`` over ``n_total`` steps, or None (:func:`why_not`). A
    pool's run of a structure the compiled loop ran before (its tables kept, :func:`_kept_or_built`, only after the
    structure's checks passed) skips those checks: only the run's own are made."""
    if _run_reason(ex) is not None:
        return None
    key = _structure(ex) if ex.plans is not None else None
    old = ex.plans.get(("fastloop",)) if key is not None else None
    if (old is None or not _same_structure(old[0], key)) and _structure_reason(ex) is not None:
        return None
    return FastRunner(ex, n_total, key)


class FastRunner:
    """Runs batches of macro steps of one execution in C and keeps the Python objects in step."""

    def __init__(self, ex: Execution, n_total: int, structure: tuple[tuple, tuple] | None = None) -> None:
        """``structure``: :func:`_structure` of ``ex``, where the caller made it."""
        self.ex = ex
        self.n = int(n_total)
        self.lib = load()
        alg = ex.algorithm
        self.ext = alg.extrapolation
        self.hinge = alg if alg.capabilities.hinges else None
        self.gs = alg.engine_step() == "gauss-seidel"
        # a pool's runs of one structure: the tables of the last one, where they still apply
        self.__dict__.update(_kept_or_built(ex.plans, "fastloop", lambda: structure or _structure(ex),
                                            lambda: self._tables(ex)))
        self._keep = list(self._keep)  # the run's own arrays (Gauss-Seidel, multirate) join the tables' ones
        self._delays = [(ex.wiring.delays[i], *ring) for i, *ring in self._rings]  # the run's lines, kept rings
        units = self.units
        self._hist_t = np.zeros(self.n_hist)
        self._w = np.zeros((2, self.n_hist))
        # the start-up steps' own weights (row k: step k's 2 x count_start[k]) and the samples recorded in the history
        # (below n_hist the rest are the start-up window's predicted samples), cosim_ctx.w_start / fill
        self._w_start = np.zeros((self.n_hist, 2 * self.n_hist))
        self._count_start = np.zeros(self.n_hist, dtype=np.int64)
        self._fill = np.array([self.n_hist], dtype=np.int64)
        self.n_extra = len(alg.extra_columns())
        self._calls = np.zeros((len(units), 3), dtype=np.int64)  # doStep, getState, setState made in C
        self._hinge_options = False  # the hinge's options and tables set in its tables (the run's first batch)
        self._times = np.zeros(len(units))
        self.pc = (int(alg.iterations) if self.hinge is None and not self.gs and alg.iterations and alg.can_rollback
                   else 0)
        # C keeps the call counts and unit times (states saved and restored, or units stepped one by one)
        self.stateful = self.hinge is not None or self.pc > 0 or self.gs
        self._nsub = {u.name: ex.substeps.get(u.name, 1) for u in units}
        self._cmr = self._multirate_setup() if ex.substeps else None
        self._cgs = self._gs_setup() if self.gs else None
        if self.pc:
            self._su = carray(_CHUnit, len(units))()
            self._state_functions(self._su, list(range(len(units))))  # once a run; the slots per batch
            self._w_corr = np.zeros((2, self.n_hist))
            self._cpc = _CPC(passes=self.pc, w_corr=_addr(self._w_corr), su=ctypes.addressof(self._su),
                             n_su=len(units), calls=_addr(self._calls), times=_addr(self._times))
        self._rec = np.ascontiguousarray(ex.record_slots, dtype=np.int64)
        self._loops = 1 if ex.wiring.plan.loops else 0  # algebraic loops: the exchange iterates (Wiring.exchange)
        self._before = np.zeros(max(1, len(ex.wiring.values)))
        self.n_power = 0
        if ex.monitor is not None:
            self._power_arrays(ex.monitor)
        self.batch = int(max(16, min(4096, 200_000 // max(1, len(units) + len(self._op_units)))))
        width = len(self._rec) + 1 + 2 * self.n_power + self.n_extra  # one step's row
        self._row = np.empty(ABI.constants["ROW_TILE"] * width)  # scratch: the rows not yet in the result columns
        self._dest = np.ascontiguousarray(ex.row_columns, dtype=np.int64)  # its values' result columns
        if len(self._dest) != width:
            raise RuntimeError("the result storage's columns do not match the compiled loop's rows")
        self._res = _CResult()
        self._ctx = self._context()

    def _tables(self, ex: Execution) -> dict[str, object]:
        """The C tables that depend on the run's structure alone (:func:`_structure`): the units' step functions and
        instances, the exchange ops with their delay rings, the rate inputs, the hinge's transfers and the power
        bonds' inputs. Returns them by attribute name (:data:`_TABLES`): with a pool they are kept for its next run
        of the same structure."""
        units = list(ex.algorithm.units)
        self.units = units
        self._cunits = carray(_CUnit, max(1, len(units)))()
        for j, u in enumerate(units):
            cu = self._cunits[j]
            cu.do_step, cu.component, cu.errors, cu.fmi = u.c_function(u.fmi.do_step), u.c_instance, u.c_errors, \
                _version(u)
            out = u.c_step_outputs  # FMI 3.0: the unit's own fmi3DoStep out-arguments
            if out is not None:
                cu.flags, cu.last_time = out
        ops = ex.wiring.plan.ops
        self._keep: list[object] = []
        self._rings: list[tuple] = []  # (the link's index in wiring.delays, _CDelay, t buffer, u buffer, head_len)
        self._op_units = []
        self._op_calls = []
        self._cops = carray(_COp, max(1, len(ops)))()
        for j, op in enumerate(ops):
            c = self._cops[j]
            _fill_op(c, op, self._keep, direct=True)
            self._op_units.append(op.block.unit)
            self._op_calls.append(_op_call(op))
            if op.kind == "set" and op.delayed:
                entries = np.array([q for q, _ in op.delayed], dtype=np.int64)
                structs = [self._delay_struct(i, ex.wiring.delays[i], ex.step_size) for _, i in op.delayed]
                lines = carray(c_void_p, len(op.delayed))(*[ctypes.addressof(d) for d in structs])
                self._keep += [entries, lines]
                c.n_delayed, c.delayed, c.lines = len(op.delayed), _addr(entries), ctypes.addressof(lines)
        ext = ex.algorithm.extrapolation
        self.n_hist = ext.order + 1
        self._crates = carray(_CRate, max(1, len(ext.entries)))()
        self._hist = []
        for j, e in enumerate(ext.entries):
            block, c = e.block, self._crates[j]
            _fill_block(c, block, "set_real", direct=True)
            c.m = len(e.slots)
            arrays = [np.ascontiguousarray(e.slots, dtype=np.int64), np.ascontiguousarray(e.gains, dtype=np.float64),
                      np.ascontiguousarray(e.offsets, dtype=np.float64), np.zeros((self.n_hist, len(e.slots)))]
            self._keep += arrays
            c.slot, c.gain, c.offset, c.hist = (_addr(a) for a in arrays)
            self._hist.append(arrays[3])
        if self.hinge is not None:
            self._hinge_setup()
        self._cpower = None
        if ex.monitor is not None:
            self._power_setup(ex.monitor)
        return {name: self.__dict__[name] for name in _TABLES if name in self.__dict__}

    def _context(self) -> _CCtx:
        """The run's context (cosim_ctx): every table, set once (the hinge's per batch, :meth:`_hinge_batch`)."""
        ex, values = self.ex, self.ex.wiring.values
        if values.dtype != np.float64 or not values.flags.c_contiguous:
            raise TypeError("wiring.values must be a contiguous float64 array")
        self._values = values
        ptr = ctypes.addressof
        return _CCtx(units=ptr(self._cunits), n_units=len(self.units), ops=ptr(self._cops),
                     n_ops=len(self._op_units), values=_addr(values), n_values=values.size,
                     rec=_addr(self._rec), n_rec=self._rec.size, start=ex.start_time, h=ex.step_size,
                     stop=ex.stop_time, n_total=self.n, rows=None, rates=ptr(self._crates),
                     n_rates=len(self.ext.entries), n_hist=self.n_hist, w=_addr(self._w),
                     hist_t=_addr(self._hist_t), w_start=_addr(self._w_start),
                     count_start=_addr(self._count_start), n_start=0, fill=_addr(self._fill), hg=None,
                     n_extra=self.n_extra,
                     pw=ptr(self._cpower) if self._cpower is not None else None,
                     pc=ptr(self._cpc) if self.pc else None,
                     mr=ptr(self._cmr) if self._cmr is not None else None,
                     gs=ptr(self._cgs) if self._cgs is not None else None, loops=self._loops,
                     before=_addr(self._before), row_dest=_addr(self._dest), row=_addr(self._row))

    def _gs_setup(self) -> _CGS:
        """Gauss-Seidel: the sequence, slot owners, rate entries and bond bodies per unit, and room for the
        method's history of exchanged values (GaussSeidel.hist_t / hist_v, at most 4 points)."""
        alg, plan = self.ex.algorithm, self.ex.wiring.plan
        index = {u.name: j for j, u in enumerate(self.units)}
        seq = np.array([index[u.name] for u in alg.sequence], dtype=np.int64)
        owner = np.ascontiguousarray(alg.slot_owner, dtype=np.int64)
        entry_of = np.array([-1 if (e := plan.rate_input_of(u.name)) is None else e for u in self.units],
                            dtype=np.int64)
        mon = self.ex.monitor
        bodies = np.array([index[b.body] for b in mon.bonds] if mon is not None else [0], dtype=np.int64)
        self._gs_w = np.zeros((2, self.n_hist))
        self._gs_t, self._gs_len = np.zeros(4), np.zeros(1, dtype=np.int64)
        self._gs_v = np.zeros((4, len(plan.values)))
        self._gs_guess = np.zeros(len(plan.values))
        self._keep += [seq, owner, entry_of, bodies]
        return _CGS(n_seq=len(seq), seq=_addr(seq), owner=_addr(owner), entry_of=_addr(entry_of),
                    bond_body=_addr(bodies), w_corr=_addr(self._gs_w), order=self.ext.order,
                    hist_t=_addr(self._gs_t), hist_v=_addr(self._gs_v), hist_len=_addr(self._gs_len),
                    guess=_addr(self._gs_guess), calls=_addr(self._calls), times=_addr(self._times))

    def _multirate_setup(self) -> _CMultirate:
        """Sub-steps per unit, with the shift factors and moment weights of every sub-step (the step is
        fixed); the coefficient matrices are the grid's (set per batch)."""
        from .coupling.extrapolation import moment_weights, shift_factors

        ex, plan, nc = self.ex, self.ex.wiring.plan, self.n_hist
        h = ex.step_size
        n_sub = np.array([self._nsub[u.name] for u in self.units], dtype=np.int64)
        entry = np.array([-1 if (e := plan.rate_input_of(u.name)) is None else e for u in self.units],
                         dtype=np.int64)
        f_ptrs, wm_ptrs = carray(c_void_p, len(self.units))(), carray(c_void_p, len(self.units))()
        for j, n in enumerate(n_sub.tolist()):
            if n > 1:
                d = h / n
                f = np.ascontiguousarray([shift_factors(nc, i * d) for i in range(n)], dtype=np.float64)
                wm = np.ascontiguousarray(moment_weights(nc - 1, d), dtype=np.float64)
                self._keep += [f, wm]
                f_ptrs[j], wm_ptrs[j] = _addr(f), _addr(wm)
        m_max = max([len(e.slots) for e in plan.rate_inputs] or [1])
        self._cm = np.zeros((2, nc, nc))
        self._mr_scratch = np.zeros(2 * nc * m_max)
        self._keep += [n_sub, entry, f_ptrs, wm_ptrs]
        return _CMultirate(n_sub=_addr(n_sub), entry=_addr(entry), nc=nc, cm=_addr(self._cm),
                           f=ctypes.addressof(f_ptrs), wm=ctypes.addressof(wm_ptrs),
                           scratch=_addr(self._mr_scratch))

    def _delay_struct(self, i: int, line, h: float) -> _CDelay:
        """A C ring buffer for ``line`` (link ``i``'s delay line): room for the delay window in steps of ``h`` plus
        margin (a new line's length is 0 or 1: the margin covers the runs that keep the ring)."""
        cap = int(line.delay / h) + 64 + len(line)
        t_buf, u_buf, hl = np.zeros(cap), np.zeros(cap), np.zeros(2, dtype=np.int64)
        d = _CDelay(delay=line.delay, cap=cap, t=_addr(t_buf), u=_addr(u_buf), head_len=_addr(hl))
        self._rings.append((i, d, t_buf, u_buf, hl))
        return d

    def _delays_to_c(self) -> None:
        for line, d, t_buf, u_buf, hl in self._delays:
            n = len(line)
            if n + 8 > d.cap:
                raise RuntimeError("delay line longer than its compiled buffer")
            t_buf[:n], u_buf[:n] = list(line.t), list(line.u)
            hl[:] = (0, n)

    def _delays_from_c(self) -> None:
        from collections import deque

        for line, d, t_buf, u_buf, hl in self._delays:
            idx = (int(hl[0]) + np.arange(int(hl[1]))) % d.cap
            line.t, line.u = deque(t_buf[idx].tolist()), deque(u_buf[idx].tolist())

    def _power_setup(self, mon) -> None:
        """The power-bond monitor's tables: the bodies' force-input blocks and the monitor's slots (its arrays are
        the run's own, :meth:`_power_arrays`)."""
        index = {u.name: j for j, u in enumerate(self.units)}
        n = len(mon.bonds)
        blocks = carray(_CHBlock, max(1, n))()
        for j, b in enumerate(mon.bonds):
            block, unit, c = b.inputs, b.inputs.unit, blocks[j]
            _fill_block(c, block, "get_real", direct=True)
            c.n, c.unit = len(block.names), index[unit.name]
        slots = [np.ascontiguousarray(mon.v_idx, dtype=np.int64), np.ascontiguousarray(mon.f_idx, dtype=np.int64)]
        self._keep += [blocks, *slots]
        p = self._cpower = _CPower()
        p.inputs, p.n = ctypes.addressof(blocks), n
        p.v_slot, p.f_slot = _addr(slots[0]), _addr(slots[1])
        self._applied_from = self._power_sources(mon.bonds)
        p.applied_from = _addr(self._applied_from) if self._applied_from is not None else None

    def _power_arrays(self, mon) -> None:
        """Point the power tables at this run's monitor ``mon`` (its arrays, updated in place)."""
        p = self._cpower
        for key, arr in (("applied", mon.applied), ("rate", mon.rate), ("residual", mon.residual),
                         ("prev_f", mon.prev_f), ("prev_v", mon.prev_v), ("last_work", mon.last_step_work),
                         ("through", mon.through), ("acc", mon.acc)):
            if arr.dtype != np.float64 or not arr.flags.c_contiguous:
                raise TypeError(f"power monitor array {key} must be contiguous float64")
            setattr(p, key, _addr(arr))
        self.power_bonds = mon.bonds
        self.n_power = len(mon.bonds)

    def _power_sources(self, bonds: list) -> np.ndarray | None:
        """Per bond the addresses (value, rate; 0 for none) in the buffer of the rate input that sets the bond's
        input [and rate] right before the monitor reads them (``cosim_run``: the rate inputs, then the reads), where
        the unit gives back the bits set (:attr:`~cosim.fmi.unit.ModelInfo.inputs_read_back`): the read is then a
        copy of what was set, not an FMI call. 0 0 where the get is made; None when no bond has a source."""
        if self.gs:  # Gauss-Seidel reads the bonds of each unit in its own order (gs_step): every read a get
            return None
        out = np.zeros(2 * len(bonds), dtype=np.uintp)
        entries = [(e, list(e.block.names), len(e.slots)) for e in self.ext.entries]  # once, not once a bond
        for j, b in enumerate(bonds):
            block = b.inputs
            if not block.unit.info.inputs_read_back:
                continue
            for e, names, m in entries:
                if e.block.unit is not block.unit or block.names[0] not in names[:m]:
                    continue
                i = names.index(block.names[0])
                if len(block.names) == 2 and names[m + i] != block.names[1]:
                    continue
                base = e.block.buffer_address
                out[2 * j] = base + 8 * i
                out[2 * j + 1] = base + 8 * (m + i) if len(block.names) == 2 else 0
                break
        return out if out.any() else None

    def _hinge_setup(self) -> None:
        """Static part of the constraint hinge description (blocks, index arrays, unit tables)."""
        alg, index = self.hinge, {u.name: j for j, u in enumerate(self.units)}
        hs = alg.hs
        tr = hs.transfers()
        trial = alg.trial_engine()  # its blocks are these (the same unit table), if it has the W blocks
        if trial and trial.solves and trial.units == self.units:
            self._hblocks = trial.blocks
            self._keep.append(trial)
        else:
            self._hblocks = _hinge_blocks(tr, ("w", "pv", "force"), index, self._keep, direct=True)
        self._cu = [index[u.name] for u in alg.c_units]
        self._other = np.array([index[u.name] for u in alg.other_units], dtype=np.int64)
        self._hcu = carray(_CHUnit, max(1, len(self._cu)))()
        self._state_functions(self._hcu, self._cu)
        self._wsu = carray(_CHUnit, len(self.units))()  # the whole window's rollback of every unit (cosim_window.su)
        self._state_functions(self._wsu, list(range(len(self.units))))
        n = hs.n
        self._hinge_dof = np.zeros(n, dtype=np.int64)
        for i, d in enumerate(hs.dofs):
            self._hinge_dof[d] = i
        self._scratch = np.zeros(22 * n * n + 24 * n)  # SOLVE_SCRATCH(n): hinge_step's corrector is cosim_solve's
        self._solve_counts = np.zeros(3, dtype=np.int64)
        self._same, self._fresh = np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
        self._lam1_kept = np.zeros(n)
        self._chinge = _CHinge(same=_addr(self._same), fresh=_addr(self._fresh), lam1_kept=_addr(self._lam1_kept))

    def _hinge_batch(self, h: float) -> dict:
        """The per-batch part, for steps of ``h`` (s): the method's state arrays, the units' current rollback slots
        (Python's save_state may give a unit a new one), the steps of that size known (the force predictor) and
        whether the Jacobian is to be measured; at the run's first batch the method's options and tables too."""
        alg, hg = self.hinge, self._chinge
        state = alg.export_state()
        self._same[0], self._fresh[0] = alg.steps_of(h), int(alg.fresh)
        self._state_slots(self._hcu, self._cu)
        if not self._hinge_options:  # once a run (the options are the run's; the tables may be a pool's last run's)
            hg.n = alg.hs.n
            (hg.w, hg.n_w), (hg.pv, hg.n_pv), (hg.force, hg.n_force) = (
                (ctypes.addressof(a), m) for a, m in (self._hblocks[k] for k in ("w", "pv", "force")))
            hg.cu, hg.n_cu = ctypes.addressof(self._hcu), len(self._cu)
            hg.other, hg.n_other = _addr(self._other), len(self._other)
            hg.iterations, hg.has_tol = alg.iterations, int(alg.tol is not None)
            hg.tol = float(alg.tol) if alg.tol is not None else 0.0
            hg.jacobian = JACOBIANS[alg.jacobian]
            hg.hinge_dof, hg.n_hinges = _addr(self._hinge_dof), len(alg.hs.hinges)
            hg.stall_ratio, hg.probe_step, hg.probe_gap = alg.stall_ratio, alg.probe_step, alg.probe_gap
            hg.solve_counts = _addr(self._solve_counts)
            hg.restore_exchange = int(alg.restore_exchange)
            hg.calls, hg.times, hg.scratch = _addr(self._calls), _addr(self._times), _addr(self._scratch)
            self._hinge_options = True
        for key in ("lam0", "lam1", "lam_end", "coeffs", "n_coeffs", "learned", "pos", "vel", "work", "max_violation",
                    "corrections", "probes", "max_residual"):
            arr = state[key]
            assert arr.flags.c_contiguous
            setattr(hg, key, _addr(arr))
        return state

    def _state_functions(self, table, indices: list[int]) -> None:
        """The units ``indices``' index and FMU-state functions in ``table`` (cosim_hunit; they depend on the units
        alone: a pool's later runs of the structure take them with the tables)."""
        for j, ui in enumerate(indices):
            u = self.units[ui]
            c = table[j]
            c.unit = ui
            c.get_state, c.set_state, c.free_state = (u.c_function(f) for f in u.fmi.rollback())
            c.reuse = int(u.reuses_state)

    def _state_slots(self, table, indices: list[int]) -> None:
        """The units ``indices``' own rollback slots in ``table`` (Unit.state_slot, shared with Python; Python's
        save_state may give a unit a new one; their functions: :meth:`_state_functions`, set with the table);
        counters and unit times reset for the batch."""
        for j, ui in enumerate(indices):
            table[j].slot = self.units[ui].state_slot()
        self._calls[:] = 0
        self._times[:] = [u.time for u in self.units]

    def _sync_units(self, k0: int, k1: int, h: float, saved: list[int]) -> None:
        """Counts and unit times after a stateful batch; rollback time of the ``saved`` units if steps
        [k0, k1) were taken."""
        ex = self.ex
        for j, u in enumerate(self.units):
            u.fmi_calls["doStep"] += int(self._calls[j, 0])
            u.fmi_calls["getState"] += int(self._calls[j, 1])
            u.fmi_calls["setState"] += int(self._calls[j, 2])
            u.time = float(self._times[j])
        if k1 > k0:
            t = ex.start_time + (k1 - 1) * h
            for ui in saved:
                self.units[ui].saved_at(t)

    def _hinge_done(self, state: dict, k0: int, k1: int, h: float, last: float) -> None:
        """Counts, unit times, rollback times and the method's state after steps [k0, k1) (k1 may be a
        step that failed; ``last``: the length of the batch's last step, h but for a run's last step)."""
        self._sync_units(k0, k1, h, self._cu)
        if k1 > k0:
            self.hinge.import_state(state, h, k1 - k0, last)

    # ---------------------------------------------------------------------------------------------
    def advance(self, k: int, until: int | None = None) -> int:
        """Run steps k, k+1, ... (up to ``until``, default all) in C; returns the first step not completed.

        A step the C loop started but could not finish (a failed fmi2DoStep) is left to the Python loop,
        which raises the unit's error; other failures raise here. Between batches a requested stop
        (:mod:`cosim.run.interrupt`) returns to the Python loop, which raises it. After every batch the Python
        objects hold the whole state (histories, delay lines, hinge state), so a segment boundary changes
        no result.
        """
        from .interrupt import requested

        ex, res = self.ex, self._res
        if ex.wiring.values is not self._values:
            raise RuntimeError("wiring.values was replaced after the compiled loop was set up")
        start, h, stop = ex.start_time, ex.step_size, ex.stop_time
        ext, rates = self.ext, len(self.ext.entries)
        n_c, last = self.n, min(h, stop - (start + (self.n - 1) * h))  # the last step (s)
        own = last != h and bool(rates or self.stateful or self._cmr is not None)  # other weights for the last step
        if own and (self.pc or self.gs or self._cmr is not None):
            n_c = self.n - 1  # a shortened last step of passes or sub-steps on the grid: the Python loop takes it
        joins = own and n_c == self.n  # a batch may take the last step with it (_join_last)
        if until is not None:
            n_c = min(n_c, until)
        while k < n_c:
            if requested() is not None:
                return k
            hb = last if k == self.n - 1 else h  # the batch's step: a shorter last one a batch of its own, or joined
            if rates and k == 0 and not (self.pc or self.gs or self._cmr is not None):
                ex.algorithm.start_up(start, hb, self.window)  # its runs' steps in C (window): no-op if made, not due
            if self.hinge is not None and not self.hinge.compiled_ready(hb):
                return k  # a history short of samples (no start-up window): the corrector passes in Python
            if rates and self._rates_to_c(k, hb) is None:
                return k
            k1 = min(n_c, k + self.batch, self.n)
            hstate = self._hinge_batch(hb) if self.hinge is not None else None
            reaches = k1 == self.n and k < self.n - 1  # the run's last step and steps before it
            ends = reaches and joins and self._join_last(k, h, last, rates)
            if reaches and own and not ends:
                k1 = self.n - 1  # a shortened last step: a batch of its own
            if self._cmr is not None and rates:
                o = ext.order
                self._cm[0] = ext.grid_coefficients(list(range(-o, 1)), h)
                self._cm[1] = ext.grid_coefficients(list(range(1 - o, 2)), h)
            if self.gs:
                alg = ex.algorithm
                if len(alg.hist_t) <= ext.order:
                    return k  # Gauss-Seidel's start-up corrector passes run in Python
                m = len(alg.hist_t)
                self._gs_t[:m], self._gs_len[0] = list(alg.hist_t), m
                self._gs_v[:m] = list(alg.hist_v)
                if rates:
                    o = ext.order
                    self._gs_w[:] = ext.grid_weights(0, self.n_hist, list(range(1 - o, 2)), h)
                self._calls[:] = 0
                self._times[:] = [u.time for u in self.units]
            if self.pc:
                self._state_slots(self._su, list(range(len(self.units))))
                if rates:
                    o = ext.order
                    self._w_corr[:] = ext.grid_weights(0, self.n_hist, list(range(1 - o, 2)), h)
            if self._delays:
                self._delays_to_c()
            self._ctx.hg = ctypes.addressof(self._chinge) if hstate is not None else None
            self._ctx.rows, self._ctx.row_stride = ex.row_room(k1 - k)  # into the result storage, at its next row
            try:
                self.lib.cosim_run(self._ctx, k, k1, res)
            finally:
                if ends:
                    self._ctx.w_last = None
                    if hstate is not None:
                        self._chinge.last_new = 0
            if rates:
                self._rates_from_c()
            if self._delays:
                self._delays_from_c()
            done = int(res.step)
            complete = done + 1 if res.where == NON_FINITE else done  # NON_FINITE: that step is complete
            if self.pc:  # counts, unit times and rollback times kept by C
                self._sync_units(k, complete, h, list(range(len(self.units))))
            if self.gs:
                self._sync_units(k, complete, h, [])
                m = int(self._gs_len[0])
                ex.algorithm.load_history(self._gs_t[:m].tolist(), [v.copy() for v in self._gs_v[:m]])
            if hstate is not None:
                self._hinge_done(hstate, k, complete, h, last if ends and complete == self.n else hb)
            if res.where == DELAY_FULL:
                raise RuntimeError("compiled loop: delay line buffer full")
            if res.where == HINGE_RETRY:  # the corrector needs a new probe or on_residual: Python retakes it
                if done > k:  # (C put back lambda1 of a linear predictor's step: Python's predictor starts from it)
                    self._completed(k, done, self.units)
                return done
            if res.where in (FAILED_POWER, LOOP_DIVERGED) or (self.stateful and res.where not in (DONE, NON_FINITE)):
                if done > k:
                    self._completed(k, done, self.units)
                if res.where == LOOP_DIVERGED and not self.stateful:  # the units stepped before the exchange
                    t = start + done * h
                    self._stepped(self.units, t, min(h, stop - t), 1)
                self._hinge_failed(done)
            if done > k:
                self._completed(k, done, self.units)
            if res.where == DONE:
                k = done
                continue
            t = start + done * h
            hk = min(h, stop - t)
            t_next = start + (done + 1) * h if done + 1 < self.n else stop
            if res.where == FAILED_DO_STEP:
                self._failed_step(t, hk)
                return done
            if res.where == FAILED_APPLY:  # setting the rate inputs failed, before any unit stepped
                e = ext.entries[res.index]
                e.block.unit.raise_error(e.block.unit.fmi.set_real, int(res.status), int(res.errors_before))
            if not self.stateful:
                self._stepped(self.units, t, hk, 1)
            if res.where == FAILED_EXCHANGE:
                self._op_units[res.index].raise_error(self._op_calls[res.index], int(res.status),
                                                      int(res.errors_before))
            # NON_FINITE: the step is complete; the observation reports the offending unit
            if not rates:
                ext.record(t_next)
            ex.time = t_next
            ex.observe(t_next)
            k = done + 1
        return k

    def _join_last(self, k: int, h: float, last: float, rates: int) -> bool:
        """Make the run's last step, ``last`` (s) long instead of the grid's ``h`` (its rounding), in the batch from
        step ``k`` of the steps before it, that batch's rate inputs and hinge set up (a batch without corrector
        passes, Gauss-Seidel or sub-steps, whose shortened last step the Python loop takes). What a batch of its own
        would set for it differently is set for that step alone: the rate inputs' weights over its length
        (cosim_ctx.w_last: RateExtrapolator.weights at that step over the history it will hold, the samples cosim_run
        records at t + h) and, with a hinge, whether its force predictor knows no step of its size
        (cosim_hinge.last_new: ``HingeCoupling.steps_of(last)`` is 0 beyond 1e-12 of h). False, nothing set, when it
        stays a batch of its own: a start-up step (the start-up's weights), or a hinge whose learned correction the
        new size forgets (``HingeCoupling.keeps_jacobian``: a batch of its own measures the Jacobian)."""
        if self._ctx.n_start > self.n - 1 or (self.hinge is not None and not self.hinge.keeps_jacobian(last)):
            return False
        if rates:
            start, n_hist = self.ex.start_time, self.n_hist
            times = (list(self.ext.times) + [(start + j * h) + h for j in range(k, self.n - 1)])[-n_hist:]
            w = self.ext.weights(start + (self.n - 1) * h, last, times) if len(times) == n_hist else None
            if w is None or w.shape != self._w.shape:
                return False
            if not hasattr(self, "_w_last"):
                self._w_last = np.zeros_like(self._w)
            self._w_last[:] = w
            self._ctx.w_last = _addr(self._w_last)
        if self.hinge is not None:
            self._chinge.last_new = int(not abs(h - last) <= 1e-12 * last)
        return True

    def window(self, t0: float, h: float, p: int, states: list | None = None, runs: int = 1) -> tuple[int, int]:
        """The start-up window's runs in C (SignalCoupling.start_up's ``compiled``) of a plain Jacobi or a hinge run:
        each run's p steps from t0 (s; the run's start) of ``h`` (s), as Jacobi's step or
        HingeCoupling._pass(window=True) makes them (no rows; the hinge's: no residual record or force coefficients;
        the rate inputs' samples growing or the last run's predicted ones). Returns (the runs made whole, the steps of
        the next run made).

        With ``states`` (every unit's state saved at t0 by SignalCoupling.start_up, in the units' order) and ``runs`` >
        1, a hinge run without delay lines makes the whole window in one call (``cosim_run_window``): every run with its
        rollback (the units' states set, the exchange at t0, the history back to its sample at t0 with the run's
        samples as the next run's predicted ones, the method's state arrays put back: what SignalCoupling._back_to,
        set_future and the memo do). A run that stops there, or whose rollback fails, is handed back as a run of its own
        after the runs made whole: (those runs, its steps made). Otherwise one run: its steps before one the Python
        loop is to take (a step C hands back, HINGE_RETRY; after a non-finite value; a failed doStep of Jacobi, raised
        by the Python step as SignalCoupling.resume_failed says); (0, 0) when the window stays in Python. Another
        failed call raises the unit's error, as the Python step does (the window then is not made)."""
        ex, res, hg = self.ex, self._res, self._chinge if self.hinge is not None else None
        if (self.pc or self.gs or self._cmr is not None or t0 != ex.start_time or h != ex.step_size
                or p < 1 or (hg is not None and not self.hinge.compiled_ready(h, window=True))
                or self._rates_to_c(0, h, window=True) != p):
            return 0, 0
        whole = (states is not None and runs > 1 and hg is not None and not self._delays
                 and len(states) == len(self.units) and self._next_runs(t0, h, p))
        hstate = self._hinge_batch(h) if hg is not None else None
        if whole:
            self._whole_window(states, hstate, runs, p)
        if self._delays:
            self._delays_to_c()
        self._ctx.hg, self._ctx.rows = ctypes.addressof(hg) if hg is not None else None, None
        if hg is not None:
            hg.window = 1
        # the window's steps are all of h, past a stop time inside it too (as its Python steps): a stop a step beyond
        self._ctx.stop = max(ex.stop_time, ex.start_time + (p + 1) * h)
        try:
            if whole:
                self.lib.cosim_run_window(self._ctx, self._cwin, res)
            else:
                self.lib.cosim_run(self._ctx, 0, p, res)
        finally:
            self._ctx.stop = ex.stop_time
            if hg is not None:
                hg.window = 0
        made = int(self._runs_done[0]) if whole else 0
        # after a rollback in C the history's samples since it, then the last run's predicted ones: p + 1 slots in all
        self._rates_from_c(p + 1 - int(self._fill[0]) if made else None)
        if made == runs:
            self._sync_units(0, p, h, self._cu)
            return made, 0
        if self._delays:
            self._delays_from_c()
        done = int(res.step)
        complete = done + 1 if res.where == NON_FINITE else done  # NON_FINITE: that step is complete
        if hg is None:
            if complete:
                self._stepped(self.units, t0 + (complete - 1) * h, h, complete)
        elif complete < p:
            self._hinge_done(hstate, 0, complete, h, h)
        else:  # the whole run: SignalCoupling.start_up restores the method's state (its memo) next; the units' counts
            self._sync_units(0, complete, h, self._cu)
        if res.where == DELAY_FULL:
            raise RuntimeError("compiled loop: delay line buffer full")
        if hg is None and res.where == FAILED_DO_STEP:  # as advance hands a failed doStep of Jacobi to Python
            self._failed_step(t0 + done * h, h)
            return 0, done
        if hg is None and res.where in (FAILED_EXCHANGE, LOOP_DIVERGED):  # Jacobi's units stepped before the exchange
            self._stepped(self.units, t0 + done * h, h, 1)
        if res.where not in (DONE, NON_FINITE, HINGE_RETRY):  # the error the Python step raises
            self._hinge_failed(done)
        return made, complete

    def _next_runs(self, t0: float, h: float, p: int) -> bool:
        """The weights of the window's runs after the first (``cosim_window.w_next``): their history holds the sample
        at t0 (s) and the last run's p samples ahead, recorded at t0 + j h + h as cosim_run records them; False when
        their start-up steps are not the p steps of a run (then every run is a run of its own)."""
        if not hasattr(self, "_w_next"):
            self._w_next = np.zeros_like(self._w_start)
            self._count_next = np.zeros_like(self._count_start)
            self._runs_done = np.zeros(1, dtype=np.int64)
        future = [(t0 + j * h) + h for j in range(p)]
        return self._start_up_rows(0, [t0], future, self._w_next, self._count_next) == (p, p + 1)

    def _whole_window(self, states: list, hstate: dict, runs: int, p: int) -> None:
        """cosim_window's table: every unit's state functions and its state saved at t0 (``states``, ctypes
        c_void_p), and the method's state arrays the window's steps change (``hstate``'s, the predictor counts)."""
        for c, st in zip(self._wsu, states):  # (the functions: the tables', _hinge_setup)
            c.slot = ctypes.addressof(st)
        arrays = [*hstate.values(), self._same, self._fresh]
        self._win_arrays = arrays  # alive while C holds their addresses
        keep = carray(c_void_p, len(arrays))(*[_addr(a) for a in arrays])
        nbytes = np.array([a.nbytes for a in arrays], dtype=np.int64)
        self._win_keep = (keep, nbytes, np.zeros(int(nbytes.sum()), dtype=np.uint8))
        self._cwin = _CWindow(runs=runs, p=p, w_next=_addr(self._w_next), count_next=_addr(self._count_next),
                              su=ctypes.addressof(self._wsu), n_su=len(self.units), keep=ctypes.addressof(keep),
                              keep_bytes=_addr(nbytes), n_keep=len(arrays), keep_buf=_addr(self._win_keep[2]),
                              runs_done=_addr(self._runs_done))

    def _failed_step(self, t: float, hk: float) -> None:
        """A plain Jacobi step [t, t + hk] (s) whose unit ``res.index`` failed its doStep in C: the units before it
        stepped, its sub-steps before the failed one counted; the signal coupling's next step raises the error as a
        Python step would and steps the remaining units (SignalCoupling.resume_failed)."""
        res = self._res
        self._stepped(self.units[: res.index], t, hk, 1)
        sub = int(res.sub)
        failed = self.units[res.index]
        failed.fmi_calls["doStep"] += sub  # the sub-steps made before the one that failed
        at = t + sub * (hk / self._nsub[failed.name]) if sub else t
        self.ex.algorithm.signals.resume_failed(res.index, res.status, res.errors_before, at)

    def _rates_to_c(self, k: int, h: float, window: bool = False) -> int | None:
        """The rate inputs' samples and weights for a batch from step ``k`` of ``h`` (s): the grid's weights, and
        for the start-up steps (the window's predicted samples pending, or a window run's history growing) each
        step's own over the samples it will have (RateExtrapolator.weights and .record, made ahead). Returns the
        start-up steps (0: none), None when step k is for the Python loop (outside a ``window`` run: a history short of
        samples, the step's start-up window or corrector passes, and a run shorter than its start-up; a start-up with
        sub-steps, corrector passes or Gauss-Seidel, which read a full history; a shortened step in it; an uneven
        record)."""
        ext, ctx, n_hist = self.ext, self._ctx, self.n_hist
        start, step = self.ex.start_time, self.ex.step_size
        times, future = list(ext.times), list(ext.future_times)
        count = len(times) + len(future)
        ctx.n_start, self._fill[0] = 0, n_hist
        if len(times) == n_hist and not future:  # every step of the fixed grid: the same weights (cached)
            w = ext.weights(start + k * step, h)
            if w.shape != self._w.shape:
                return None
            self._w[:] = w
            self._hist_t[:] = times
            for buf, hist in zip(self._hist, ext.history):
                buf[:] = hist
            return 0
        if (self.pc or self.gs or self._cmr is not None or h != step or count > n_hist
                or (not window and (ext.short or k + n_hist > self.n))):  # (a run shorter than its start-up: Python)
            return None
        rows = self._start_up_rows(k, times, future, self._w_start, self._count_start)
        if rows is None:
            return None
        j = rows[0]
        self._w[:] = ext.weights(start + j * step, step, times)  # the steps after the start-up
        ctx.n_start, self._fill[0] = j, len(ext.times)
        self._hist_t[:count] = ext.times + ext.future_times
        for buf, hist, ahead in zip(self._hist, ext.history, ext.future):
            buf[:count] = hist + ahead
        return j - k

    def _start_up_rows(self, k: int, times: list[float], future: list[float], w_rows: np.ndarray,
                       counts: np.ndarray) -> tuple[int, int] | None:
        """Each start-up step's weights from step ``k``, over the samples it will have (RateExtrapolator.weights, and
        .record made ahead on ``times`` and ``future``, s, updated in place), into rows of ``w_rows`` and ``counts``.
        Returns (the step after them, the samples of the last), or None where cosim_run's fill cannot make them (not
        one predicted sample replaced per record; more start-up steps than samples). With a pool, what an earlier run
        made of equal arguments (a function of them, the start time, the step and the order alone: the same values)."""
        plans = self.ex.plans
        key = ("start-up rows", k, tuple(times), tuple(future), self.ex.start_time, self.ex.step_size, self.ext.order,
               self.n_hist)
        kept = plans.get(key) if plans is not None else None
        if kept is not None:
            out, rows, made, times[:], future[:] = kept
            w_rows[k:k + len(rows)], counts[k:k + len(rows)] = rows, made
            return out
        out = self._start_up_steps(k, times, future, w_rows, counts)
        if plans is not None:
            end = out[0] if out is not None else k
            plans[key] = (out, w_rows[k:end].copy(), counts[k:end].copy(), list(times), list(future))
        return out

    def _start_up_steps(self, k: int, times: list[float], future: list[float], w_rows: np.ndarray,
                        counts: np.ndarray) -> tuple[int, int] | None:
        """:meth:`_start_up_rows` made."""
        ext, n_hist = self.ext, self.n_hist
        start, step = self.ex.start_time, self.ex.step_size
        j, count = k, 0
        while len(times) < n_hist or future:  # the start-up steps, each with the samples it will have
            if j >= n_hist:
                return None
            t = start + j * step
            w = ext.weights(t, step, times + future)
            w_rows[j, :w.size] = w.ravel()
            counts[j] = count = w.shape[1]
            tr = t + step  # the record after the step (cosim_run: t + hk), as RateExtrapolator.record makes it
            dropped = 0
            while future and future[0] <= tr:
                del future[0]
                dropped += 1
            if dropped != (1 if len(future) + dropped else 0) or (times and tr <= times[-1]):
                return None  # not one predicted sample replaced per record (cosim_run's fill): in Python
            times.append(tr)
            if len(times) > n_hist:
                del times[0]
            j += 1
        return j, count

    def _rates_from_c(self, ahead: int | None = None) -> None:
        """Give the extrapolation C's samples back: the history (its first ``fill`` slots) and the predicted samples
        still ahead (the ``ahead`` slots after it; by default up to the count the start-up steps kept)."""
        fill, n_start = int(self._fill[0]), self._ctx.n_start
        if ahead is None:
            ahead = 0
            if n_start and fill < self.n_hist:
                ahead = int(self._count_start[n_start - 1]) - fill if self.ext.future_times else 0
        self._ctx.n_start = 0
        t = self._hist_t.tolist()
        self.ex.algorithm.signals.load_history(t[:fill], [list(b[:fill].copy()) for b in self._hist],
                                                t[fill:fill + ahead],
                                                [list(b[fill:fill + ahead].copy()) for b in self._hist])

    def _hinge_failed(self, k: int) -> None:
        """Raise what the Python step raises for the failure the C loop reported in step ``k`` (hinge,
        corrector and Gauss-Seidel steps; power reads and diverging algebraic loops in every step)."""
        ex, res = self.ex, self._res
        t = ex.start_time + k * ex.step_size
        if res.where == FAILED_POWER:  # reading a body's applied force failed
            unit = self.power_bonds[res.index].inputs.unit
            unit.raise_error(unit.fmi.get_real, int(res.status), int(res.errors_before))
        if res.where == LOOP_DIVERGED:  # Wiring.exchange's error
            from ..errors import UserError

            raise UserError(f"algebraic loop {' -> '.join(ex.wiring.loops[0])} did not converge in 100 iterations")
        if res.where == FAILED_APPLY:
            unit = ex.algorithm.extrapolation.entries[res.index].block.unit
            unit.raise_error(unit.fmi.set_real, int(res.status), int(res.errors_before))
        if res.where == FAILED_EXCHANGE:
            self._op_units[res.index].raise_error(self._op_calls[res.index], int(res.status), int(res.errors_before))
        call = HINGE_CALLS[int(res.call)]
        if call == "solve":
            raise np.linalg.LinAlgError("singular matrix")
        unit = self.units[int(res.index)]
        if call == "do_step":
            n, sub = self._nsub[unit.name], int(res.sub)
            hk = min(ex.step_size, ex.stop_time - t)
            unit.step_failed(t + sub * (hk / n) if sub else t, int(res.status), int(res.errors_before))
        unit.raise_error(getattr(unit.fmi, call), int(res.status), int(res.errors_before))  # the count before the call

    def _stepped(self, units: list, t: float, hk: float, count: int) -> None:
        for u in units:
            n = self._nsub[u.name]
            u.fmi_calls["doStep"] += count * n
            if n > 1:  # Unit.time after the last sub-step [t + s, t + s + (hk - s)]
                s = (n - 1) * (hk / n)
                u.time = (t + s) + (hk - s)
            else:
                u.time = t + hk

    def _completed(self, k0: int, k1: int, units: list) -> None:
        """Bring units, extrapolation history, execution time and observers up to steps [k0, k1)."""
        ex = self.ex
        h = ex.step_size
        t = ex.start_time + (k1 - 1) * h
        if not self.stateful:
            self._stepped(units, t, min(h, ex.stop_time - t), k1 - k0)
        times = ex.written_times(k1 - k0)  # the rows are in the result storage (Recording.row_room)
        if not self.ext.entries:
            for tn in times[-(self.n_hist):].tolist():
                self.ext.record(tn)
        ex.time = float(times[-1])
        ex.deliver(k1 - k0)  # recorded; the checks read them there, the other observers get the shown columns


def deliver(obs, rows: np.ndarray) -> None:
    """Give observer ``obs`` the rows [t, values...] of consecutive steps, as ``observe`` per step would. A failure
    carries a note naming the observer and the time of its row (the run's time is the batch's end by then)."""
    from ..io.observers import Observer, note_failure

    if type(obs).observe is Observer.observe:
        try:
            obs.observe_block(rows)
        except Exception as exc:
            note_failure(exc, obs, float(rows[0, 0]), float(rows[-1, 0]))
            raise
        return
    for row in rows:
        t = float(row[0])
        try:
            obs.observe(t, row[1:].copy())
        except Exception as exc:
            note_failure(exc, obs, t)
            raise
