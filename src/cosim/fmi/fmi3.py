"""Thin ctypes layer over an FMI 3.0 shared library (beside :mod:`cosim.fmi.fmi2`): Co-Simulation, and the Model
Exchange functions that :mod:`cosim.fmi.me` calls.

Faithful to the C API: each method is one FMI call returning its status; functions are looked up lazily on
first use (a missing one raises :class:`cosim.fmi.fmi2.MissingFunction` when called). Scheduled Execution
functions are not bound. The log callback of FMI 3.0 is not
variadic (``logMessage(instanceEnvironment, status, category, message)``), so no formatting proxy is needed.
"""

from __future__ import annotations

from collections.abc import Callable
from ctypes import (
    CFUNCTYPE,
    POINTER,
    c_bool,
    c_char_p,
    c_double,
    c_float,
    c_int,
    c_int8,
    c_int16,
    c_int32,
    c_int64,
    c_size_t,
    c_uint,
    c_uint8,
    c_uint16,
    c_uint32,
    c_uint64,
    c_void_p,
)

from fmpy import platform_tuple

from .fmi2 import FmiLibrary

OK, WARNING, DISCARD, ERROR, FATAL = range(5)

# FMI 3.0 variable types -> ctypes element type (Binary is a pointer plus a size, String a char pointer)
CTYPES: dict[str, type] = {
    "Float64": c_double, "Float32": c_float, "Int8": c_int8, "UInt8": c_uint8, "Int16": c_int16,
    "UInt16": c_uint16, "Int32": c_int32, "UInt32": c_uint32, "Int64": c_int64, "UInt64": c_uint64,
    "Boolean": c_bool, "Enumeration": c_int64, "String": c_char_p, "Binary": POINTER(c_uint8),
}
# the C function suffix of each type (Enumeration values travel as Int64)
CALL_TYPE = {t: ("Int64" if t == "Enumeration" else t) for t in CTYPES}

LogMessageCallback = CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)
_VR = POINTER(c_uint)

_SIGNATURES: dict[str, tuple[type | None, list]] = {
    "fmi3GetVersion": (c_char_p, []),
    "fmi3SetDebugLogging": (c_int, [c_void_p, c_bool, c_size_t, POINTER(c_char_p)]),
    "fmi3InstantiateCoSimulation": (c_void_p, [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_bool, c_bool, _VR,
                                               c_size_t, c_void_p, LogMessageCallback, c_void_p]),
    "fmi3FreeInstance": (None, [c_void_p]),
    "fmi3EnterInitializationMode": (c_int, [c_void_p, c_bool, c_double, c_double, c_bool, c_double]),
    "fmi3ExitInitializationMode": (c_int, [c_void_p]),
    "fmi3Terminate": (c_int, [c_void_p]),
    "fmi3Reset": (c_int, [c_void_p]),
    "fmi3GetBinary": (c_int, [c_void_p, _VR, c_size_t, POINTER(c_size_t), POINTER(POINTER(c_uint8)), c_size_t]),
    "fmi3SetBinary": (c_int, [c_void_p, _VR, c_size_t, POINTER(c_size_t), POINTER(POINTER(c_uint8)), c_size_t]),
    "fmi3GetFMUState": (c_int, [c_void_p, POINTER(c_void_p)]),
    "fmi3SetFMUState": (c_int, [c_void_p, c_void_p]),
    "fmi3FreeFMUState": (c_int, [c_void_p, POINTER(c_void_p)]),
    "fmi3SerializedFMUStateSize": (c_int, [c_void_p, c_void_p, POINTER(c_size_t)]),
    "fmi3SerializeFMUState": (c_int, [c_void_p, c_void_p, c_void_p, c_size_t]),
    "fmi3DeserializeFMUState": (c_int, [c_void_p, c_void_p, c_size_t, POINTER(c_void_p)]),
    "fmi3DoStep": (c_int, [c_void_p, c_double, c_double, c_bool, POINTER(c_bool), POINTER(c_bool), POINTER(c_bool),
                           POINTER(c_double)]),
    # Model Exchange (cosim.fmi.me)
    "fmi3InstantiateModelExchange": (c_void_p, [c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_void_p,
                                                LogMessageCallback]),
    "fmi3EnterEventMode": (c_int, [c_void_p]),
    "fmi3UpdateDiscreteStates": (c_int, [c_void_p, *[POINTER(c_bool)] * 5, POINTER(c_double)]),
    "fmi3EnterContinuousTimeMode": (c_int, [c_void_p]),
    "fmi3CompletedIntegratorStep": (c_int, [c_void_p, c_bool, POINTER(c_bool), POINTER(c_bool)]),
    "fmi3SetTime": (c_int, [c_void_p, c_double]),
    "fmi3SetContinuousStates": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
    "fmi3GetContinuousStateDerivatives": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
    "fmi3GetEventIndicators": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
    "fmi3GetContinuousStates": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
    "fmi3GetNominalsOfContinuousStates": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
    "fmi3GetNumberOfContinuousStates": (c_int, [c_void_p, POINTER(c_size_t)]),
    "fmi3GetNumberOfEventIndicators": (c_int, [c_void_p, POINTER(c_size_t)]),
}
for _t in sorted(set(CALL_TYPE.values()) - {"Binary"}):
    _SIGNATURES[f"fmi3Get{_t}"] = (c_int, [c_void_p, _VR, c_size_t, POINTER(CTYPES[_t]), c_size_t])
    _SIGNATURES[f"fmi3Set{_t}"] = (c_int, [c_void_p, _VR, c_size_t, POINTER(CTYPES[_t]), c_size_t])


def platform_folder() -> str:
    """The FMI 3.0 platform tuple of this machine's binaries folder (``x86_64-linux``, ...)."""
    return platform_tuple


class Fmi3Library(FmiLibrary):
    """The FMU's shared library with lazily bound FMI 3.0 functions (binaries in ``x86_64-linux`` style)."""

    prefix = "fmi3"
    signatures = _SIGNATURES

    @staticmethod
    def platform() -> str:
        return platform_folder()


LogSink = Callable[[int, str, str], None]
_SINKS: dict[int, LogSink] = {}


def _dispatch(env: int | None, status: int, category: bytes | None, message: bytes | None) -> None:
    try:
        sink = _SINKS.get(env or 0)
        if sink is not None:
            sink(int(status), (category or b"").decode("utf-8", "replace"),
                 (message or b"").decode("utf-8", "replace"))
    except Exception:  # noqa: BLE001 - a callback from C must never raise
        pass


LOGGER = LogMessageCallback(_dispatch)  # one callback for all instances, routed by instanceEnvironment
_KEYS = iter(range(1, 1 << 62))


def register_sink(sink: LogSink) -> int:
    """A routing key (pass it as ``instanceEnvironment``) whose messages reach ``sink(status, category,
    message)``; :func:`release_sink` after fmi3FreeInstance."""
    key = next(_KEYS)
    _SINKS[key] = sink
    return key


def release_sink(key: int) -> None:
    """Stop routing messages for a freed instance."""
    _SINKS.pop(key, None)
