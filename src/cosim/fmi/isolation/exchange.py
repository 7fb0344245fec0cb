"""A whole exchange in the worker process that serves every unit it reads and sets (``isolate_shared``).

The master's exchange (:meth:`cosim.run.coupling.wiring.Wiring.exchange`) moves values level by level: the gets
of a dependency level, then the sets they feed. Through a shared worker each level is one round trip (its gets
wait), three per macro step in the quarter car. :class:`WorkerExchange` hands the worker the plan once (which
block's outputs go to which slots, which slots feed which inputs with which gain and offset) and then runs each
exchange as one frame: the units' queued sets, read-back checks and deferred steps first (in the plan's unit
order), then the exchange record, for which the worker makes the gets and sets in the plan's order with the same
numpy operations (the same bits); the slot values come back in the shared memory. One frame, one wake of the
worker and one wait of the master per exchange.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...errors import WorkerFailure
from .protocol import EXCHANGE, OP_BATCH, REC_EXCHANGE, RECORD

if TYPE_CHECKING:
    from .proxy import IsolatedUnit


class WorkerExchange:
    """The exchange ``ops`` (kinds "get" and "set", no delayed link) over blocks of one shared worker, over
    ``n`` slot values; called with the wiring's values array, it leaves them as the master's plan would."""

    def __init__(self, ops: list, n: int) -> None:
        units: dict[IsolatedUnit, list[np.ndarray]] = {}
        spec = []
        for op in ops:
            block = op.block
            inputs = units.setdefault(block.unit, [])
            if op.kind == "get":
                spec.append(("get", block.handle, op.slots))
            else:
                spec.append(("set", block.handle, op.slots, op.gains, op.offsets))
                inputs.append(block._inputs[1])
        self.units = list(units)
        self.owner = self.units[0]  # the exchange frame is sent as this unit's (its reply, its deadline)
        self.inputs = [np.concatenate(x).astype(int) if x else np.zeros(0, dtype=int) for x in units.values()]
        offset = self.owner._allocate(n)
        self.values = np.frombuffer(self.owner._process.shm, dtype=np.float64, count=n, offset=offset)
        handle = self.owner._call("plan", (spec, n, offset), "fmi2GetReal")
        self.record = RECORD.pack(REC_EXCHANGE, handle)

    def __call__(self, values: np.ndarray) -> None:
        """One exchange: one frame with every unit's queued records and the exchange record, one wait. The
        worker stops at the first failing record; its error names that record's unit, FMI call and time. The
        replies of frames posted before (their errors first) are read before the frame's own."""
        records = [unit._into_exchange(inputs) for unit, inputs in zip(self.units, self.inputs)]
        self.values[:] = values
        owner = self.owner
        records.append(self.record)
        owner._send(OP_BATCH, b"".join(records), EXCHANGE)
        first = None
        for unit in self.units:  # the replies of the frames ahead first (read all even after an error)
            if unit._pending:
                try:
                    unit._drain()
                except WorkerFailure:
                    raise
                except Exception as exc:  # noqa: BLE001 - raised below, after the exchange's reply is read
                    first = first or exc
        try:
            owner._wait(EXCHANGE, owner.call_timeout)
        except WorkerFailure:
            raise
        except Exception as exc:  # noqa: BLE001 - a failed step of a unit comes first
            first = first or exc
        if first is not None:
            raise first
        values[:] = self.values


def plan(ops: list, n: int) -> WorkerExchange | None:
    """The exchange ``ops`` run by one worker (:class:`WorkerExchange`) when every op is a Real get or an
    undelayed Real set of a block of one worker serving several units; else None (the master runs it)."""
    if not ops or any(op.kind not in ("get", "set") or (op.kind == "set" and op.delayed) for op in ops):
        return None
    units = [getattr(op.block, "unit", None) for op in ops]
    process = getattr(units[0], "_process", None)
    if process is None or not process.coalesce or any(getattr(u, "_process", None) is not process for u in units):
        return None
    return WorkerExchange(ops, n)
