"""The explicit state interface of the master's pieces (coupling methods, signal coupling, extrapolation,
wiring, power monitor), and its encoding as JSON plus plain arrays.

A piece with state between two macro steps implements :class:`Stateful`: ``get_state()`` returns a
:data:`State` (a dict of plain values: None, bool, int, float, str, numpy arrays, and lists and dicts of
these), ``set_state(state)`` puts such a state back into a piece set up the same way (same system, same
options), writing arrays *in place* where the compiled loop or a value block holds a pointer to them.
The checkpoint format (:mod:`cosim.io.checkpoint`) stores it as JSON (:func:`encode`: every array replaced by
``{"$array": KEY}``) with the arrays in an ``.npz`` read with ``allow_pickle=False``; floats go through
JSON's shortest round-trip text, so a decoded state is bit-identical to the one encoded.
"""

from __future__ import annotations

from typing import Protocol, Union, runtime_checkable

import numpy as np

StateValue = Union[None, bool, int, float, str, np.ndarray, list["StateValue"], dict[str, "StateValue"]]  # noqa: UP007 - a runtime alias (3.10)
State = dict[str, StateValue]


@runtime_checkable
class Stateful(Protocol):
    """A piece whose state between macro steps can be read and restored (see the module docstring)."""

    def get_state(self) -> State: ...

    def set_state(self, state: State) -> None: ...


def encode(value: StateValue, arrays: dict[str, np.ndarray]) -> object:
    """``value`` as JSON-ready data; every numpy array goes to ``arrays`` (key ``a<N>``) and is replaced by
    ``{"$array": key}``. Tuples become lists; numpy scalars become Python numbers."""
    if isinstance(value, np.ndarray):
        key = f"a{len(arrays)}"
        arrays[key] = np.ascontiguousarray(value)
        return {"$array": key}
    if isinstance(value, dict):
        return {str(k): encode(v, arrays) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [encode(v, arrays) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"state value of type {type(value).__name__} is not a plain value")


def decode(data: object, arrays: dict[str, np.ndarray]) -> StateValue:
    """The inverse of :func:`encode` (arrays looked up in ``arrays``)."""
    if isinstance(data, dict):
        if set(data) == {"$array"}:
            return np.array(arrays[data["$array"]])
        return {k: decode(v, arrays) for k, v in data.items()}
    if isinstance(data, list):
        return [decode(v, arrays) for v in data]
    return data


def put(target: np.ndarray, value: StateValue, what: str) -> None:
    """Copy a saved array into ``target`` in place (same shape), else a ValueError naming ``what``."""
    value = np.asarray(value, dtype=target.dtype)
    if value.shape != target.shape:
        raise ValueError(f"{what}: saved shape {value.shape}, expected {target.shape}")
    target[...] = value


def arrays_of(items: list[np.ndarray], width: int | None = None) -> np.ndarray:
    """A list of equal-length 1-D arrays as one 2-D array (0 rows: shape (0, width))."""
    if not items:
        return np.zeros((0, width or 0))
    return np.array([np.asarray(x, dtype=float) for x in items])
