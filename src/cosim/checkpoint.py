"""Checkpoint and restart of a fixed-step run: ``cosim run ... --checkpoint FILE --checkpoint-every S``,
then ``cosim run ... --resume FILE`` continues bit-identically to an uninterrupted run.

A checkpoint is taken between macro steps (the compiled loop returns to Python after every batch, so the
Python objects hold the whole master state there) and holds:

* every unit's FMU state, serialized by the FMU (fmi2GetFMUstate + fmi2SerializeFMUstate), its time and
  call counts;
* the master's state: clock, wiring values and delay lines, the coupling method with its extrapolation
  histories, hinge/constraint state and Broyden Jacobians, the power monitor (pickled, with the units,
  their value blocks, model descriptions and the system referred to by name);
* the rows recorded so far and the observation count (decimation);
* what the run was started with (the ``simulate`` arguments), the scenario name and the SHA-256 of every
  FMU file, so a resume with other settings or rebuilt FMUs is refused in one line.

Resume: the execution is built and initialized as at the start (units loaded, instantiated, parameters set,
equilibrium solved), then the FMU states are deserialized into the units and the master's state is grafted
into the new objects *in place* (arrays copied into the arrays the compiled loop and the value blocks share,
lists and dictionaries refilled), the rows so far are given back to the recorder and replayed into the result
files, and the run goes on from the checkpoint's step. The file is written to ``FILE.part`` and renamed, so a
process killed while writing leaves the previous checkpoint intact.
"""

from __future__ import annotations

import ctypes
import hashlib
import io
import os
import pickle
import time as _time
from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import UserError
from .system import System
from .unit import ModelInfo, RealBlock, TypedBlock, Unit

if TYPE_CHECKING:
    from .execution import Execution

FORMAT = "cosim-checkpoint-1"
# Execution attributes not in the snapshot: rebuilt by the resumed execution, or handled apart
_NOT_STATE = {"observers", "recorder", "units", "pool", "system", "infos", "checkpoint"}


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


class _Pickler(pickle.Pickler):
    """Units, value blocks, model descriptions and the system are referred to by name, not copied."""

    def persistent_id(self, obj: object) -> tuple | None:
        if isinstance(obj, Unit):
            return ("unit", obj.name)
        if isinstance(obj, RealBlock):
            return ("block", obj.unit.name, tuple(obj.names), obj.values.copy())
        if isinstance(obj, TypedBlock):
            return ("typed-block", obj.unit.name, tuple(obj.names), obj.type)
        if isinstance(obj, _CTYPES):
            return ("ctypes",)  # FMI call buffers: the resumed execution has its own
        if isinstance(obj, ModelInfo):
            return ("info", obj.model_name)
        if isinstance(obj, System):
            return ("system",)
        return None


class _Unpickler(pickle.Unpickler):
    def __init__(self, data: bytes, ex: Execution) -> None:
        super().__init__(io.BytesIO(data))
        self.ex = ex
        self.infos = {i.model_name: i for i in ex.infos.values()}

    def persistent_load(self, pid: tuple) -> object:
        kind = pid[0]
        if kind == "unit":
            return self.ex.units[pid[1]]
        if kind == "block":
            block = RealBlock(self.ex.units[pid[1]], list(pid[2]))
            block.values[:] = pid[3]
            return block
        if kind == "typed-block":
            return TypedBlock(self.ex.units[pid[1]], list(pid[2]), pid[3])
        if kind == "ctypes":
            return None
        if kind == "info":
            return self.infos[pid[1]]
        return self.ex.system


_CTYPES = (ctypes._SimpleCData, ctypes.Array, ctypes.Structure, ctypes._Pointer)
_KEEP = (Unit, RealBlock, TypedBlock, ModelInfo, System)


def graft(fresh: Any, saved: Any, seen: dict[int, Any]) -> Any:
    """``saved``'s values put into ``fresh`` where both have the same shape (arrays copied in place, lists,
    dicts, deques refilled, object attributes grafted one by one), so every reference the new execution
    holds to ``fresh`` (views, the compiled loop's pointers) sees the checkpoint's values. Returns what the
    owner should hold: ``fresh`` (updated) or ``saved`` where no in-place update is possible."""
    if fresh is saved or isinstance(fresh, _CTYPES) or (isinstance(fresh, _KEEP) and type(fresh) is type(saved)):
        return fresh  # structural: the resumed execution's own units, blocks, descriptions, ctypes buffers
    if id(saved) in seen:
        return seen[id(saved)]
    if isinstance(saved, np.ndarray):
        if (isinstance(fresh, np.ndarray) and fresh.shape == saved.shape and fresh.dtype == saved.dtype
                and fresh.flags.writeable):
            fresh[...] = saved
            seen[id(saved)] = fresh
            return fresh
        return saved
    if type(fresh) is not type(saved) or isinstance(saved, (int, float, complex, str, bytes, bool, type(None))):
        return saved
    seen[id(saved)] = fresh
    if isinstance(saved, list):
        if len(fresh) == len(saved):
            fresh[:] = [graft(f, s, seen) for f, s in zip(fresh, saved)]
        else:
            fresh[:] = saved
        return fresh
    if isinstance(saved, deque):
        fresh.clear()
        fresh.extend(saved)
        return fresh
    if isinstance(saved, dict):
        for key in [k for k in fresh if k not in saved]:
            del fresh[key]
        for key, value in saved.items():
            fresh[key] = graft(fresh[key], value, seen) if key in fresh else value
        return fresh
    if isinstance(saved, (set, frozenset)):
        return saved
    if isinstance(saved, tuple):
        if len(fresh) != len(saved):
            return saved
        items = [graft(f, s, seen) for f, s in zip(fresh, saved)]
        same = all(a is b for a, b in zip(items, fresh))
        return fresh if same else type(saved)(items) if type(saved) is tuple else saved
    names = list(getattr(saved, "__dict__", {}))
    for slots in (getattr(c, "__slots__", ()) for c in type(saved).__mro__):
        names += [slots] if isinstance(slots, str) else list(slots)
    for name in names:
        if name in ("__dict__", "__weakref__") or not hasattr(saved, name):
            continue
        value = getattr(saved, name)
        old = getattr(fresh, name, _MISSING)
        new = value if old is _MISSING else graft(old, value, seen)
        if new is not old:
            setattr(fresh, name, new)
    return fresh


_MISSING = object()


class Checkpointer:
    """Writes checkpoints of one execution to ``path`` every ``every`` s of wall-clock time (and at none
    other time); ``arguments`` are the ``simulate`` arguments the run was started with, ``out`` its result file
    (a resume writes there unless told otherwise)."""

    def __init__(self, path: str | Path, every: float = 60.0, arguments: dict | None = None,
                 out: str | Path | None = None) -> None:
        if not every > 0:
            raise UserError(f"--checkpoint-every {every}: expected a positive number of seconds")
        self.path = Path(path)
        self.every = float(every)
        self.arguments = dict(arguments or {})
        self.out = None if out is None else str(out)
        self.written = 0
        self.restart_clock()

    def check(self, ex: Execution) -> None:
        """Refuse, in one line, a run whose state cannot be checkpointed (before anything is loaded)."""
        if ex.capabilities.variable_step:
            raise UserError(f"--checkpoint: method {ex.algorithm.name} takes variable steps; checkpoints are "
                            "written for fixed-step methods")
        for name, info in ex.infos.items():
            if name in getattr(ex, "isolated", ()):
                raise UserError(f"--checkpoint: component {name} runs in a worker process (isolate); checkpoints "
                                "are written for units in the master's process")
            if not info.fmi_version.startswith("2."):
                raise UserError(f"--checkpoint: FMU {info.path} (component {name}) is FMI {info.fmi_version}; "
                                "checkpoints serialize FMI 2.0 states only")
            if getattr(info, "interface", "cs") == "me":
                raise UserError(f"--checkpoint: component {name} is a Model Exchange unit (FMU {info.path}); its "
                                "event bookkeeping is not part of the FMU state, so checkpoints are not written")
            if not (info.can_serialize_state and info.can_get_set_state):
                raise UserError(f"--checkpoint: FMU {info.path} (component {name}) cannot serialize its state "
                                "(canSerializeFMUstate is false); run without --checkpoint")

    def restart_clock(self) -> None:
        """The interval counts from the first macro step (not from loading)."""
        self._last = self._seg_start = _time.monotonic()
        self._rate = None

    def segment(self, batch: int) -> int:
        """Steps for the compiled loop's next segment: about a quarter of the interval at the measured rate."""
        self._seg_start = _time.monotonic()
        if self._rate is None:
            return 16
        return int(min(batch, max(16, self._rate * self.every / 4)))

    def advanced(self, steps: int) -> None:
        """``steps`` were taken since :meth:`segment`: update the measured rate (steps per second)."""
        dt = _time.monotonic() - self._seg_start
        if steps > 0 and dt > 0:
            self._rate = steps / dt

    def due(self) -> bool:
        return _time.monotonic() - self._last >= self.every

    def write(self, ex: Execution, step: int) -> None:
        """Write the state of ``ex`` before macro step ``step`` (atomically: ``FILE.part``, renamed)."""
        units = {}
        for name, unit in ex.units.items():
            if not unit.can_serialize:
                raise UserError(f"--checkpoint: FMU {unit.info.path} (component {name}) does not export the "
                                "state serialization functions; run without --checkpoint")
            units[name] = {"state": unit.serialize_state(), "time": unit.time, "fmi_calls": dict(unit.fmi_calls)}
        master = io.BytesIO()
        _Pickler(master, protocol=pickle.HIGHEST_PROTOCOL).dump(
            {k: v for k, v in ex.__dict__.items() if k not in _NOT_STATE})
        rec = ex.recorder
        data = {
            "format": FORMAT, "scenario": ex.system.name, "arguments": self.arguments, "out": self.out, "step": step,
            "time": ex.time, "fmus": {n: file_digest(i.path) for n, i in ex.infos.items()}, "units": units,
            "master": master.getvalue(), "rows": rec.rows(), "count": rec._count,
        }
        data["digest"] = _payload_digest(data)
        part = self.path.with_name(self.path.name + ".part")
        with open(part, "wb") as f:
            pickle.dump(data, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(part, self.path)
        self.written += 1
        self._last = _time.monotonic()

    def maybe_write(self, ex: Execution, step: int) -> None:
        if self.due():
            self.write(ex, step)


def _payload_digest(data: dict) -> str:
    """SHA-256 over the FMU states, the master's state and the rows of a checkpoint."""
    h = hashlib.sha256()
    for name in sorted(data["units"]):
        h.update(name.encode() + b"\0" + data["units"][name]["state"])
    h.update(data["master"])
    h.update(np.ascontiguousarray(data["rows"]).tobytes())
    return h.hexdigest()


def read(path: str | Path) -> dict:
    """A checkpoint file's contents; one-line UserError if it is missing or not a cosim checkpoint."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = pickle.load(f)
    except FileNotFoundError:
        raise UserError(f"--resume {path}: checkpoint file not found") from None
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError) as exc:
        raise UserError(f"--resume {path}: not a readable cosim checkpoint ({type(exc).__name__})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise UserError(f"--resume {path}: not a cosim checkpoint of format {FORMAT}")
    if data.get("digest") != _payload_digest(data):  # never hand damaged bytes to an FMU
        raise UserError(f"--resume {path}: the checkpoint is damaged (its SHA-256 does not match)")
    data["path"] = str(path)
    return data


def same(a: object, b: object) -> bool:
    """Whether two run arguments are equal (tables and other values without a plain ``==``: by their pickles)."""
    a, b = (None if isinstance(x, (dict, list, tuple)) and not x else x for x in (a, b))  # {} is no parameters
    if a is b:
        return True
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return pickle.dumps(a) == pickle.dumps(b)


def merge_arguments(ck: dict, given: dict) -> dict:
    """The checkpoint's run arguments, with ``given`` ones (not None) allowed only where they agree."""
    merged = dict(ck["arguments"])
    for key, value in given.items():
        if value is None or key not in merged:
            continue
        if not same(value, merged[key]):
            raise UserError(f"--resume {ck['path']}: {key} = {value!r} differs from the checkpointed run's "
                            f"{merged[key]!r}; resume with the same settings")
    return merged


def verify(ex: Execution, ck: dict) -> None:
    """Refuse, in one line, a checkpoint of another scenario or of other FMU files than ``ex`` has."""
    where = f"--resume {ck['path']}"
    if ck["scenario"] != ex.system.name:
        raise UserError(f"{where}: a checkpoint of scenario {ck['scenario']!r}, not {ex.system.name!r}")
    for name, info in ex.infos.items():
        if ck["fmus"].get(name) != file_digest(info.path):
            raise UserError(f"{where}: FMU {info.path} (component {name}) differs from the one checkpointed "
                            "(rebuilt or replaced); resume with the same FMUs")


def restore(ex: Execution, ck: dict) -> int:
    """Put the initialized execution ``ex`` (checked by :func:`verify`) into the checkpoint's state; returns
    the next macro step."""
    for name, saved in ck["units"].items():
        unit = ex.units[name]
        unit.deserialize_state(saved["state"], saved["time"])
        unit.fmi_calls.update(saved["fmi_calls"])
    state = _Unpickler(ck["master"], ex).load()
    seen: dict[int, Any] = {}
    for key, value in state.items():
        old = ex.__dict__.get(key, _MISSING)
        ex.__dict__[key] = value if old is _MISSING else graft(old, value, seen)
    rows = np.asarray(ck["rows"], dtype=float)
    ex.recorder.record_block(rows)
    for obs in ex.observers:
        if obs is not ex.recorder:
            for row in rows:
                obs.record(float(row[0]), row[1:])
        obs._count = ck["count"]
    return int(ck["step"])
