"""Compiled inner loop for fixed-step Jacobi runs (``_fastloop.c``), with the Python loop as fallback.

The C loop performs whole batches of macro steps: every unit's ``fmi2DoStep`` through the FMU's own
function pointer, the exchange plan of :class:`~cosim.coupling.wiring.Wiring` (value references, slots,
gains and offsets resolved once), the finiteness check, and the recorded row of every step into a
preallocated array. The rows are then handed to the observers (the :class:`~cosim.observers.Recorder`
takes a whole batch at once). Results are bit-identical to the Python loop: same calls in the same order,
same IEEE arithmetic (compiled with ``-ffp-contract=off``).

Used automatically by :meth:`Execution._run_fixed` when the run is a plain Jacobi run: no transport
delays, no algebraic loops, no rate inputs to extrapolate, no corrector passes, no sub-steps, no power
monitor, no discard retry. Anything else, or no C compiler, or ``COSIM_FASTLOOP=0`` in the environment,
runs the Python loop. The library is compiled with gcc on first use into ``$COSIM_CACHE`` (default
``~/.cache/cosim``) under a name hashed from the source, so an edited source is recompiled.

A failing FMI call stops the batch; the Python side then raises exactly what the Python loop raises:
a failed ``fmi2DoStep`` is handed back to :class:`~cosim.algorithms.fixed_step.Jacobi` (which raises it
and steps the remaining units as usual), a failed get/set raises the unit's :class:`~cosim.errors.FmuError`,
a non-finite value is reported by :meth:`Execution._observe`.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from ctypes import POINTER, Structure, c_double, c_int64, c_void_p
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .execution import Execution

SOURCE = Path(__file__).with_name("_fastloop.c")
DONE, FAILED_DO_STEP, FAILED_EXCHANGE, NON_FINITE, FAILED_APPLY = range(5)

_lib: ctypes.CDLL | None = None
_load_error: str | None = None


class _CUnit(Structure):
    _fields_ = [("do_step", c_void_p), ("component", c_void_p), ("errors", c_void_p)]


class _COp(Structure):
    _fields_ = [("kind", c_int64), ("fn", c_void_p), ("component", c_void_p), ("vr", c_void_p), ("n", c_int64),
                ("slot", c_void_p), ("gain", c_void_p), ("offset", c_void_p), ("buf", c_void_p), ("errors", c_void_p)]


class _CRate(Structure):
    _fields_ = [("fn", c_void_p), ("component", c_void_p), ("vr", c_void_p), ("m", c_int64), ("buf", c_void_p),
                ("errors", c_void_p), ("slot", c_void_p), ("gain", c_void_p), ("offset", c_void_p),
                ("hist", c_void_p)]


class _CResult(Structure):
    _fields_ = [("step", c_int64), ("where", c_int64), ("index", c_int64), ("status", c_int64),
                ("errors_before", c_int64)]


def cache_dir() -> Path:
    """Where the compiled library is kept: $COSIM_CACHE, else $XDG_CACHE_HOME/cosim or ~/.cache/cosim."""
    if os.environ.get("COSIM_CACHE"):
        return Path(os.environ["COSIM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cosim"


def _compile(target: Path) -> None:
    cc = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise RuntimeError("no C compiler (gcc) on PATH")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=target.parent)
    os.close(fd)
    cmd = [cc, "-O2", "-shared", "-fPIC", "-ffp-contract=off", "-fno-fast-math", "-o", tmp, str(SOURCE), "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {proc.stderr.strip()[:500]}")
        os.replace(tmp, target)  # atomic: concurrent processes never load a half-written file
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def load() -> ctypes.CDLL | None:
    """The compiled loop (compiled and cached on first use), or None if disabled or not buildable."""
    global _lib, _load_error
    if os.environ.get("COSIM_FASTLOOP", "1").strip().lower() in ("0", "no", "false", "off"):
        return None
    if _lib is not None or _load_error is not None:
        return _lib
    try:
        if not sys.platform.startswith(("linux", "darwin")):
            raise RuntimeError(f"not built on {sys.platform}")
        key = hashlib.sha1(SOURCE.read_bytes() + platform.machine().encode() + sys.platform.encode()).hexdigest()
        target = cache_dir() / f"_fastloop-{key[:16]}.so"
        if not target.exists():
            _compile(target)
        lib = ctypes.CDLL(str(target))  # CDLL releases the GIL; pythonfmu FMUs take it back in their calls
        if lib.cosim_fastloop_version() != 3:
            raise RuntimeError("version mismatch")
        lib.cosim_run.restype = None
        lib.cosim_run.argtypes = [POINTER(_CUnit), c_int64, POINTER(_COp), c_int64, c_void_p, c_int64, c_void_p,
                                  c_int64, c_double, c_double, c_double, c_int64, c_int64, c_int64, c_void_p,
                                  POINTER(_CResult), POINTER(_CRate), c_int64, c_int64, c_void_p, c_void_p]
        _lib = lib
    except Exception as exc:  # noqa: BLE001 - any failure means: use the Python loop
        _load_error = f"{type(exc).__name__}: {exc}"
    return _lib


def why_not(ex: Execution) -> str | None:
    """None if ``ex`` can use the compiled loop, else the reason it cannot."""
    alg = ex.algorithm
    if not alg.capabilities.compiled:
        return f"method {alg.name}"
    if alg.iterations and alg.can_rollback:
        return "corrector iterations"
    if ex.substeps:
        return "sub-steps"
    if ex.monitor is not None:
        return "power monitor"
    if ex._save_for_retry:
        return "discard retry (states saved every step)"
    if not all(hasattr(u, "_errors_c") for u in alg.units):
        return "units without an error counter"
    plan = ex.wiring.plan
    if plan.loops:
        return "algebraic loops"
    if plan.delays:
        return "transport delays"
    for op in plan.ops:
        if op.kind not in ("get", "set") or (op.kind == "set" and op.delayed):
            return "unsupported exchange operation"
    if load() is None:
        return "compiled loop unavailable" + (f" ({_load_error})" if _load_error else "")
    return None


def runner(ex: Execution, n_total: int) -> FastRunner | None:
    """A :class:`FastRunner` for the fixed-step run of ``ex`` over ``n_total`` steps, or None."""
    if why_not(ex) is not None:
        return None
    return FastRunner(ex, n_total)


class FastRunner:
    """Runs batches of macro steps of one execution in C and keeps the Python objects in step."""

    def __init__(self, ex: Execution, n_total: int) -> None:
        self.ex = ex
        self.n = int(n_total)
        self.lib = load()
        units = list(ex.algorithm.units)
        self.units = units
        self._cunits = (_CUnit * max(1, len(units)))()
        for j, u in enumerate(units):
            self._cunits[j].do_step = ctypes.cast(u._lib.fmi2DoStep, c_void_p).value
            self._cunits[j].component = u._c.value
            self._cunits[j].errors = ctypes.addressof(u._errors_c)
        ops = ex.wiring.plan.ops
        self._keep: list[object] = []
        self._op_units = []
        self._op_calls = []
        self._cops = (_COp * max(1, len(ops)))()
        for j, op in enumerate(ops):
            block = op.block
            unit = block.unit
            c = self._cops[j]
            c.component = unit._c.value
            c.vr = ctypes.addressof(block._vr)
            c.n = block._n
            c.buf = ctypes.addressof(block._buf)
            c.errors = ctypes.addressof(unit._errors_c)
            slot = np.ascontiguousarray(op.slots, dtype=np.int64)
            self._keep.append(slot)
            c.slot = slot.ctypes.data
            if op.kind == "get":
                c.kind, c.fn = 0, ctypes.cast(unit._lib.fmi2GetReal, c_void_p).value
                self._op_calls.append("fmi2GetReal")
            else:
                gain = np.ascontiguousarray(op.gains, dtype=np.float64)
                off = np.ascontiguousarray(op.offsets, dtype=np.float64)
                self._keep += [gain, off]
                c.kind, c.fn = 1, ctypes.cast(unit._lib.fmi2SetReal, c_void_p).value
                c.gain, c.offset = gain.ctypes.data, off.ctypes.data
                self._op_calls.append("fmi2SetReal")
            self._op_units.append(unit)
        ext = self.ext = ex.algorithm.extrapolation
        self.n_hist = ext.order + 1
        self._crates = (_CRate * max(1, len(ext.entries)))()
        self._hist = []
        for j, e in enumerate(ext.entries):
            block, unit, c = e.block, e.block.unit, self._crates[j]
            c.fn = ctypes.cast(unit._lib.fmi2SetReal, c_void_p).value
            c.component, c.vr, c.m = unit._c.value, ctypes.addressof(block._vr), len(e.slots)
            c.buf, c.errors = ctypes.addressof(block._buf), ctypes.addressof(unit._errors_c)
            arrays = [np.ascontiguousarray(e.slots, dtype=np.int64), np.ascontiguousarray(e.gains, dtype=np.float64),
                      np.ascontiguousarray(e.offsets, dtype=np.float64), np.zeros((self.n_hist, len(e.slots)))]
            self._keep += arrays
            c.slot, c.gain, c.offset, c.hist = (a.ctypes.data for a in arrays)
            self._hist.append(arrays[3])
        self._hist_t = np.zeros(self.n_hist)
        self._w = np.zeros((2, self.n_hist))
        self._rec = np.ascontiguousarray(ex._record_idx, dtype=np.int64)
        self.batch = int(max(16, min(4096, 200_000 // max(1, len(units) + len(ops)))))
        self._rows = np.empty((self.batch, len(self._rec) + 1))
        self._res = _CResult()

    # ---------------------------------------------------------------------------------------------
    def advance(self, k: int) -> int:
        """Run steps k, k+1, ... in C; returns the first step not completed (``n`` when all are done).

        A step the C loop started but could not finish (a failed fmi2DoStep) is left to the Python loop,
        which raises the unit's error; other failures raise here.
        """
        ex, res = self.ex, self._res
        values = ex.wiring.values
        if values.dtype != np.float64 or not values.flags.c_contiguous:
            raise TypeError("wiring.values must be a contiguous float64 array")
        start, h, stop = ex.start_time, ex.step_size, ex.stop_time
        ext, rates = self.ext, len(self.ext.entries)
        n_c = self.n
        if rates and min(h, stop - (start + (self.n - 1) * h)) != h:
            n_c = self.n - 1  # a shortened last step has other weights: the Python loop takes it
        while k < n_c:
            if rates:
                # the start-up steps (history shorter than order + 1, start-up window) run in Python; then
                # every step of the fixed grid has the same weights (RateExtrapolator.weights, cached)
                if len(ext.times) != self.n_hist or ext.future_times:
                    return k
                w = ext.weights(start + k * h, h)
                if w.shape != self._w.shape:
                    return k
                self._w[:] = w
                self._hist_t[:] = ext.times
                for buf, hist in zip(self._hist, ext.history):
                    buf[:] = hist
            k1 = min(n_c, k + self.batch)
            self.lib.cosim_run(self._cunits, len(self.units), self._cops, len(self._op_units), values.ctypes.data,
                               values.size, self._rec.ctypes.data, self._rec.size, start, h, stop, self.n, k, k1,
                               self._rows.ctypes.data, ctypes.byref(res), self._crates, rates, self.n_hist,
                               self._w.ctypes.data, self._hist_t.ctypes.data)
            if rates:
                ex.algorithm.signals.load_history(self._hist_t.tolist(), [list(b.copy()) for b in self._hist])
            done = int(res.step)
            if done > k:
                self._completed(k, done, self.units)
            if res.where == DONE:
                k = done
                continue
            t = start + done * h
            hk = min(h, stop - t)
            t_next = start + (done + 1) * h if done + 1 < self.n else stop
            if res.where == FAILED_DO_STEP:  # units before the failed one stepped; Jacobi raises and goes on
                self._stepped(self.units[: res.index], t, hk, 1)
                ex.algorithm.signals.resume_failed(res.index, res.status, res.errors_before)
                return done
            if res.where == FAILED_APPLY:  # setting the rate inputs failed, before any unit stepped
                e = ext.entries[res.index]
                e.block.unit._raise("fmi2SetReal", int(res.status), int(res.errors_before))
            self._stepped(self.units, t, hk, 1)
            if res.where == FAILED_EXCHANGE:
                self._op_units[res.index]._raise(self._op_calls[res.index], int(res.status), int(res.errors_before))
            # NON_FINITE: the step is complete; the observation reports the offending unit
            if not rates:
                ext.record(t_next)
            ex.time = t_next
            ex._observe(t_next)
            k = done + 1
        return k

    def _stepped(self, units: list, t: float, hk: float, count: int) -> None:
        for u in units:
            u.fmi_calls["doStep"] += count
            u.time = t + hk

    def _completed(self, k0: int, k1: int, units: list) -> None:
        """Bring units, extrapolation history, execution time and observers up to steps [k0, k1)."""
        ex = self.ex
        h = ex.step_size
        t = ex.start_time + (k1 - 1) * h
        self._stepped(units, t, min(h, ex.stop_time - t), k1 - k0)
        rows = self._rows[: k1 - k0]
        if not self.ext.entries:
            for tn in rows[-(self.n_hist):, 0]:
                self.ext.record(float(tn))
        ex.time = float(rows[-1, 0])
        for obs in ex.observers:
            deliver(obs, rows)


def deliver(obs, rows: np.ndarray) -> None:
    """Give observer ``obs`` the rows [t, values...] of consecutive steps, as ``observe`` per step would."""
    from .observers import Observer, Recorder

    if type(obs).observe is Observer.observe and isinstance(obs, Recorder) and type(obs).record is Recorder.record:
        m = len(rows)
        first = obs._count  # rows get counts first+1 ... first+m; a row is kept when (count - 1) % every == 0
        obs._count += m
        if obs.every == 1:
            obs.record_block(rows)
        else:
            obs.record_block(rows[(-first) % obs.every::obs.every])
        return
    for row in rows:
        obs.observe(float(row[0]), row[1:].copy())
