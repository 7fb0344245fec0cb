"""The results of an execution: what is recorded, the result metadata (columns, SI units, FMI types, the run's
settings and how its solves ended), the check of every communication point (a non-finite value fails the run
naming the unit and output) and the DataFrame with its ``attrs``.

:class:`Recording` is a part of :class:`cosim.run.execution.Execution`; the compiled loop (:mod:`cosim.run.fastloop`)
reads :attr:`Recording.record_slots` and :attr:`Recording.row_columns`, writes its rows into the result storage
(:meth:`Recording.row_room`: the run's :class:`~cosim.io.observers.Recorder`; for a decimated run one batch's rows,
whose checked columns are then kept at every point) and records them with :meth:`Recording.deliver`; the checks
read them there.
"""

from __future__ import annotations

import functools
import math
import os
import sys
from pathlib import Path

import numpy as np

from ..describe.checks import recorded
from ..errors import CosimError, SimulationError
from ..io.observers import Recorder, note_failure
from .coupling.wiring import split

RESERVE_ROWS = 1 << 18  # rows a run's storage always may preallocate (untouched pages cost no memory)


@functools.cache
def _reserve_bytes() -> int:
    """The address space one result storage may reserve ahead (B): an eighth of the physical memory, at most 4 GiB
    (its pages cost memory only once written; an allocation far beyond the memory would be refused)."""
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        physical = 1 << 33
    return int(min(physical // 8, 1 << 32))


def reserved_rows(points: int, width: int) -> int:
    """Rows to preallocate for a run's ``points`` communication points in a storage of ``width`` values a row:
    all of them where they fit :func:`_reserve_bytes` (a long run then never copies its rows to grow, nor holds
    two copies while it does), else as many as fit, at least :data:`RESERVE_ROWS`; a longer run doubles it."""
    return int(min(points, max(RESERVE_ROWS, _reserve_bytes() // (8 * max(1, width)))))


class Recording:
    """The recorded columns, their metadata and the observers' view of each communication point."""

    def _checks_setup(self) -> None:
        """What the result's plausibility checks need (:mod:`cosim.run.invariants`): the energy function and
        modelling limits the scenario's system registers, and the outputs they read that the run does not
        record (read as hidden columns)."""
        from ..describe.registry import checks_for

        found = checks_for(self.system.name)
        self._energy, self._limits = found["energy"], found["limits"]
        wanted = [*getattr(self._energy, "outputs", []),
                  *(c for fn in self._limits for c in getattr(fn, "outputs", []))]
        self._hidden: list[tuple[str, str]] = []
        self._check_outputs = list(wanted)
        for name in wanted:
            comp, var = split(name)
            if comp in self.infos and var in self.infos[comp].variables and (comp, var) not in self.record \
                    and (comp, var) not in self._hidden:
                self._hidden.append((comp, var))

    # -------------------------------------------------------------- what the compiled loop reads (cosim.run.fastloop)
    @property
    def record_slots(self) -> np.ndarray:
        """Slots of the exchange plan's values recorded per step, in column order (visible, then hidden)."""
        return self._record_idx

    @property
    def row_columns(self) -> np.ndarray:
        """The storage row (of :meth:`row_room`'s array) of each value of a step's row [t, recorded (visible,
        hidden), power columns, the method's extra columns]: the shown columns first, in the result's order, then
        the hidden ones the checks read; the values nothing reads (hidden bond columns) all to one last row."""
        return self._dest

    def row_room(self, m: int) -> tuple[int, int]:
        """Room for ``m`` rows in the result storage: (the address of the next row's time, the length of each
        storage row in values); the compiled loop writes row value i of its j-th row at address + 8 (j +
        row_columns[i] length). Valid until the next call."""
        store = self._store
        data = store.room(m)
        return data.ctypes.data + 8 * len(store), data.shape[1]

    def written_times(self, m: int) -> np.ndarray:
        """The times (s) of the ``m`` rows written after the recorded ones (a view)."""
        n = len(self._store)
        return self._store.room(0)[0, n:n + m]

    def observe(self, t: float) -> None:
        """Check and record the communication point ``t`` (s) the values now hold."""
        self._observe(t)

    def deliver(self, m: int) -> None:
        """Record the ``m`` rows the compiled loop wrote into the storage (:meth:`row_room`); the checks read
        them there, every other observer gets a read-only view of their shown columns."""
        store = self._store
        n = len(store)
        store.wrote(m)
        fed = [obs for obs in self.observers if obs is not store]  # as they are now (a Stepper replaces them)
        if fed:
            from .fastloop import deliver

            rows = store.room(0)[: self._n_shown + 1, n:n + m].T
            rows.flags.writeable = False
            for obs in fed:
                deliver(obs, rows)
        if self._kept is not None:
            self._keep_checked(n, m)

    def _keep_checked(self, n: int, m: int) -> None:
        """A decimated result: the checked columns of the ``m`` rows from row ``n`` of the batch storage appended
        to the checks' own storage (every point), then the batch storage emptied for the next rows."""
        kept, store = self._kept, self._store
        if self._checked_rows is not None:
            kept.room(m)[:, len(kept):len(kept) + m] = store.room(0)[self._checked_rows, n:n + m]
            kept.wrote(m)
        store.clear()
        if self._plans is not None:  # as grown to the batch: what the pool's next run writes into
            self._plans["rows", "batch"] = store.room(0)

    def _record_list(self, outputs: list[str], problems: list[str]) -> list[tuple[str, str]]:
        """The recorded variables: ``outputs`` (any variable of any type, then ``record``), or every output."""
        return recorded(self.infos, outputs, self._extra_record, problems)

    def _layout(self) -> dict:
        """What the result's columns are and where each is stored: names, SI units, FMI types, enumerations, the
        shown / hidden / power / method columns, the checked ones, the storage row of each. A function of the
        recorded and hidden variables, the model descriptions, the power monitor's columns, ``power`` and the
        method's extra columns alone: with a pool it is kept for the runs where all of these are equal (the
        model descriptions the very same objects) and served as copies of what a run may change."""
        extra = self.algorithm.extra_columns()  # e.g. hinge power bonds (constraint.py)
        inputs = (list(self.record), list(self._hidden), list(self._check_outputs), self.power,
                  list(self.monitor.columns) if self.monitor is not None else None,
                  dict(self.monitor.units) if self.monitor is not None else None, extra)
        kept = self._plans.get(("layout",)) if self._plans is not None else None
        if kept is not None and kept["infos"] is self.infos and kept["inputs"] == inputs:
            return kept
        columns = [f"{u}.{v}" for u, v in self.record]
        units = {f"{u}.{v}": self.infos[u].variables[v].unit for u, v in self.record}
        types = {f"{u}.{v}": self.infos[u].variables[v].type for u, v in self.record}
        enums = {f"{u}.{v}": {value: name for name, value in self.infos[u].variables[v].items}
                 for u, v in self.record if self.infos[u].variables[v].type == "Enumeration"}
        hidden = [f"{u}.{v}" for u, v in self._hidden]
        every = columns + hidden
        shown = list(range(len(columns)))
        if self.monitor is not None:
            if self.power:
                shown += range(len(every), len(every) + len(self.monitor.columns))
                columns += self.monitor.columns
                units.update(self.monitor.units)
            every += self.monitor.columns
        shown += range(len(every), len(every) + len(extra))
        every += list(extra)
        columns += list(extra)
        units.update(extra)
        checked = [c for c in every if c.startswith("hinge.") and c.endswith(".gap")] + self._check_outputs
        # the result storage: [t, the shown columns, the others, a sink] (row 1 + shown[i] is the i-th shown column).
        # The bond columns a run does not show go to the sink, one row they all overwrite: nothing reads them (the
        # bond check takes the monitor's sums), and the storage is a third smaller for the tractor
        in_result, read = set(shown), set(checked)
        order = [*shown, *(i for i in range(len(every)) if i not in in_result and every[i] in read)]
        dest = np.full(len(every) + 1, len(order) + 1, dtype=np.int64)  # the sink: the storage row after the others
        dest[0] = 0
        dest[[1 + i for i in order]] = np.arange(1, len(order) + 1)
        layout = {"infos": self.infos, "inputs": inputs, "columns": columns, "units": units, "types": types,
                  "enums": enums, "extra": bool(extra), "every": len(every),
                  "stored": len(order) + (len(order) < len(every)), "n_shown": len(shown),
                  "shown": None if len(shown) == len(every) else np.array(shown, dtype=int), "checked": checked,
                  "dest": dest, "rows": {every[i]: 1 + k for k, i in enumerate(order)}}
        for array in (dest, layout["shown"]):
            if array is not None:
                array.flags.writeable = False  # read by every run of the pool
        if self._plans is not None:
            self._plans["layout",] = layout
        return layout

    def _start_observers(self) -> None:
        """The columns (recorded, hidden for the checks, power bonds, the method's extra ones), their SI units,
        FMI types and the run's metadata (:meth:`_layout`); the plausibility checks and every observer started
        on them."""
        layout = self._layout()
        columns, units, types = list(layout["columns"]), dict(layout["units"]), dict(layout["types"])
        enums = {c: dict(names) for c, names in layout["enums"].items()}
        self._record_idx = np.array([self.wiring.slots[r] for r in self.record + self._hidden], dtype=int)
        self._extra, self._shown, self._dest = layout["extra"], layout["shown"], layout["dest"]
        from .invariants import InvariantRecorder

        self._checker = InvariantRecorder(layout["checked"])
        self._n_shown = layout["n_shown"]
        meta = {"scenario": self.system.name, "method": self.algorithm.describe(), "step": self.step_size,
                "equilibrium": self.equilibrium, "parameters": dict(self.parameters),
                "parameter_sources": dict(self.parameter_sources), "source": str(self.system.source),
                "runtime": self.runtime, "runtimes": dict(self.runtimes), "runtime_requested": self.runtime_requested,
                "unconnected_inputs": dict(self.unconnected_inputs),
                "types": types, "strings": self.wiring.texts.texts}
        if enums:
            meta["enumerations"] = enums
        if getattr(self, "equilibrium_solve", None):
            meta["equilibrium_solve"] = dict(self.equilibrium_solve)
        if self.runtime_notes:  # why a cosim unit ran its pythonfmu build under a native runtime
            meta["runtime_notes"] = dict(self.runtime_notes)
        if self.input is not None:
            meta["input"] = {"table": str(self.input) if isinstance(self.input, (str, Path)) else "DataFrame",
                             "inputs": [f"{x.component}.{x.variable}" for x in self.input_signals]}
        meta.update(self.algorithm.extra_meta())
        # room for the fixed-step run's communication points (a longer run's capacity doubles as it goes)
        points = int(math.ceil((self.stop_time - self.start_time) / self.step_size)) + 1
        rows = layout["rows"]  # column -> its storage row
        spare = layout["stored"] - layout["n_shown"]
        self._kept = self._checked_rows = None
        if self.recorder.every == 1 and self.recorder in self.observers:  # the recorder is the storage
            store = self._store = self.recorder
            store.reserve(reserved_rows(points, 1 + layout["stored"]), spare, _unheld(self._plans, ("rows",)))
        else:  # a decimated (or no) result: one batch's rows at a time; the checks keep their columns at every point
            # (with a pool: into the last run's three arrays where they fit and nothing else holds them)
            every = max(1, self.recorder.every)  # the decimated result's rows: one in ``every``
            self.recorder.reserve(every * reserved_rows(-(-points // every), 1 + layout["n_shown"]), 0,
                                  _unheld(self._plans, ("rows", "decimated")))
            store = self._store = Recorder(1)
            store.reserve(1, spare, _unheld(self._plans, ("rows", "batch")))  # grows to the compiled loop's batch
            store.start(columns, {}, {})
            names = [c for c in self._checker.wanted if c in rows]
            kept = self._kept = Recorder(1)
            kept.reserve(reserved_rows(points, 1 + len(names)) if names else 1, 0,
                         _unheld(self._plans, ("rows", "checked")))
            kept.start(names, {}, {})
            if names:
                self._checked_rows = np.array([0, *(rows[c] for c in names)], dtype=np.intp)
            rows = {c: 1 + k for k, c in enumerate(names)}
        for obs in self.observers:
            obs.start(columns, units, meta)
        if self._plans is not None and self._kept is None:
            self._plans["rows",] = store.room(0)
        elif self._plans is not None:
            self._plans["rows", "checked"] = self._kept.room(0)
            if self.recorder in self.observers:
                self._plans["rows", "decimated"] = self.recorder.room(0)
        self._checker.bind(store if self._kept is None else self._kept, rows)
        self._row = np.empty(layout["every"] + 1)

    def _observe(self, t: float) -> None:
        values = self.wiring.values
        probe = self.__dict__.get("_zeros")
        if probe is None or probe.shape != values.shape:
            probe = self._zeros = np.zeros(values.shape)
        # values . 0 is NaN exactly when a value is not finite (0 * inf = NaN), one cheap call per step
        if not math.isfinite(values @ probe) and not np.all(np.isfinite(values)):
            bad = sorted(((u, v) for (u, v), i in self.wiring.slots.items() if not math.isfinite(values[i])),
                         key=lambda uv: self.wiring.level.get(uv, 0))
            u, v = bad[0]
            more = f"; then also {', '.join(f'{a}.{b}' for a, b in bad[1:5])}" if len(bad) > 1 else ""
            raise SimulationError(f"unit '{u}' returned {values[self.wiring.slots[(u, v)]]} for output '{v}' "
                                  f"at t={t:.9g} s{more}")
        rec = values[self._record_idx]
        if self.monitor is not None:
            rec = np.concatenate([rec, self.monitor.update(t)])
        if self._extra:
            rec = np.concatenate([rec, self.algorithm.extra_values()])
        row = self._row
        row[0] = t
        row[1:] = rec
        store = self._store
        n = len(store)
        store.room(1)[self._dest, n] = row
        store.wrote(1)
        if self._shown is not None:
            rec = rec[self._shown]
        for obs in self.observers:
            if obs is not store:
                try:
                    obs.observe(t, rec)
                except Exception as exc:
                    note_failure(exc, obs, t)
                    raise
        if self._kept is not None:
            self._keep_checked(n, 1)

    def result(self):
        """The recorded DataFrame so far; ``attrs["terminated"]`` names the unit that ended the run early."""
        df = self.recorder.frame()
        checker = self.__dict__.get("_checker")
        if checker is not None:
            from .invariants import attach, evaluate

            bonds = self._bonds() if self.time > self.start_time else {}  # from the first step on (2 points)
            attach(df.attrs, evaluate(checker.values(), df.attrs.get("hinges", {}), bonds, self._energy,
                                      self._limits, dict(self.parameters)))
        if self.terminated is not None:
            df.attrs["terminated"] = dict(self.terminated)
        if self.retries:
            df.attrs["retried_steps"] = self.retries
        if self.isolated_once:  # canBeInstantiatedOnlyOncePerProcess: these ran in a worker process
            df.attrs["isolated_once"] = list(self.isolated_once)
        me = self._me_reports()
        if me:
            df.attrs["model_exchange"] = me
        if self.pacer is not None:
            df.attrs["real_time"] = self.pacer.report()
        return df

    def _bonds(self) -> dict[str, tuple[float, float]]:
        """Per power bond its residual work and the energy through it so far (J each; the monitor's)."""
        mon = self.monitor
        if mon is None:
            return {}
        return {b.name: (res, moved) for b, res, moved in zip(mon.bonds, mon.residual.tolist(), mon.through.tolist())}

    def _me_reports(self) -> dict:
        """Solver, tolerance, work and events of every Model Exchange unit (cosim.fmi.me), kept after close."""
        live = {n: u.report() for n, u in self.units.items() if getattr(u.info, "interface", "cs") == "me"
                and u.alive}
        if live:
            self._me_saved = live
        return live or getattr(self, "_me_saved", {})

    def _finish_observers(self, error: BaseException | None) -> None:
        """Finish every observer, each on its own; then raise the first failure (a SimulationError holding the
        rows so far, chained to ``error``, the run's own failure, whose message it adds) if there was one."""
        failures = []
        for obs in self.observers:
            try:
                obs.finish()
            except Exception as exc:  # noqa: BLE001 - the other observers are finished first
                failures.append(exc)
        if not failures:
            return
        first = failures[0]
        message = str(first) if isinstance(first, CosimError) else f"{type(first).__name__}: {first}"
        if len(failures) > 1:
            message += f" (and {len(failures) - 1} more result file failure(s))"
        if error is not None:
            message += f"; the run had failed before: {error}"
        raise SimulationError(message, partial=self.result()) from (error or first)


def _unheld(plans: dict | None, key: tuple) -> np.ndarray | None:
    """A pooled run's kept result storage, when nothing but the pool holds it (no frame, view or recorder of an
    earlier run: its reference count is that of an object held by one dict and one local name), else None."""
    kept = plans.get(key) if plans is not None else None
    probe = {key: object()}
    alone = probe[key]
    return kept if kept is not None and sys.getrefcount(kept) == sys.getrefcount(alone) else None

