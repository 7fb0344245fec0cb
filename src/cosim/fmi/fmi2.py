"""Thin ctypes layer over an FMI 2.0 shared library (Co-Simulation; the Model Exchange functions for cosim.fmi.me).

Faithful to the C API: each method is one FMI call returning its status. Functions are looked up
lazily on first use, so an FMU that lacks an optional function (state get/set, status inquiry, input
derivatives) still loads and runs; calling a missing function raises :class:`MissingFunction`.
Arrays for value references and values are built once by the caller (:mod:`cosim.fmi.unit`) and reused.

fmpy is used for what it does well (model description parsing, extraction, the logger proxy that formats
variadic log messages); its own ``FMU2Slave`` binds every function at construction and would refuse
FMUs missing optional functions.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

from fmpy import calloc, free, sharedLibraryExtension
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2EventInfo,
)

_ARRAY_TYPES: dict[tuple[type, int], type] = {}


def carray(ctype: type, n: int) -> type:
    """``ctype * n``, the one type kept for the process: ctypes keeps an array type only while an array of it
    lives, so each run made its ~20 types anew (15 us each) and left them, cycles as every type is, to the cyclic
    garbage collector. Bounded: a process of many structures starts again past 4096 kinds."""
    kind = _ARRAY_TYPES.get((ctype, n))
    if kind is None:
        if len(_ARRAY_TYPES) >= 4096:
            _ARRAY_TYPES.clear()
        kind = _ARRAY_TYPES[ctype, n] = ctype * n
    return kind


OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = range(4)

_SIGNATURES: dict[str, tuple[type | None, list]] = {
    "fmi2GetVersion": (c_char_p, []),
    "fmi2GetTypesPlatform": (c_char_p, []),
    "fmi2Instantiate": (c_void_p, [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]),
    "fmi2FreeInstance": (None, [c_void_p]),
    "fmi2SetDebugLogging": (c_int, [c_void_p, c_int, c_size_t, c_void_p]),
    "fmi2SetupExperiment": (c_int, [c_void_p, c_int, c_double, c_double, c_int, c_double]),
    "fmi2EnterInitializationMode": (c_int, [c_void_p]),
    "fmi2ExitInitializationMode": (c_int, [c_void_p]),
    "fmi2Terminate": (c_int, [c_void_p]),
    "fmi2Reset": (c_int, [c_void_p]),
    "fmi2GetReal": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]),
    "fmi2SetReal": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_double)]),
    "fmi2GetInteger": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2SetInteger": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2GetBoolean": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2SetBoolean": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_int)]),
    "fmi2GetString": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_char_p)]),
    "fmi2SetString": (c_int, [c_void_p, POINTER(c_uint), c_size_t, POINTER(c_char_p)]),
    "fmi2GetFMUstate": (c_int, [c_void_p, POINTER(c_void_p)]),
    "fmi2SetFMUstate": (c_int, [c_void_p, c_void_p]),
    "fmi2FreeFMUstate": (c_int, [c_void_p, POINTER(c_void_p)]),
    "fmi2SerializedFMUstateSize": (c_int, [c_void_p, c_void_p, POINTER(c_size_t)]),
    "fmi2SerializeFMUstate": (c_int, [c_void_p, c_void_p, c_void_p, c_size_t]),
    "fmi2DeSerializeFMUstate": (c_int, [c_void_p, c_void_p, c_size_t, POINTER(c_void_p)]),
    "fmi2DoStep": (c_int, [c_void_p, c_double, c_double, c_int]),
    "fmi2CancelStep": (c_int, [c_void_p]),
    "fmi2GetBooleanStatus": (c_int, [c_void_p, c_int, POINTER(c_int)]),
    "fmi2GetRealStatus": (c_int, [c_void_p, c_int, POINTER(c_double)]),
    # Model Exchange (cosim.fmi.me)
    "fmi2EnterEventMode": (c_int, [c_void_p]),
    "fmi2NewDiscreteStates": (c_int, [c_void_p, POINTER(fmi2EventInfo)]),
    "fmi2EnterContinuousTimeMode": (c_int, [c_void_p]),
    "fmi2CompletedIntegratorStep": (c_int, [c_void_p, c_int, POINTER(c_int), POINTER(c_int)]),
    "fmi2SetTime": (c_int, [c_void_p, c_double]),
    "fmi2SetContinuousStates": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
    "fmi2GetDerivatives": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
    "fmi2GetEventIndicators": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
    "fmi2GetContinuousStates": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
    "fmi2GetNominalsOfContinuousStates": (c_int, [c_void_p, POINTER(c_double), c_size_t]),
}


class MissingFunction(AttributeError):
    """The FMU's shared library does not export an FMI function that was called."""


class FmiLibrary:
    """An FMU's shared library with lazily bound FMI functions (attribute access by C name). Subclasses give
    the version's function ``prefix``, ``signatures`` and platform folder."""

    prefix = "fmi2"
    signatures: dict = _SIGNATURES

    def __init__(self, unzip_dir: Path, model_identifier: str) -> None:
        self.path = Path(unzip_dir) / "binaries" / self.platform() / (model_identifier + sharedLibraryExtension)
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path}: no binary for this platform in the FMU")
        self._addresses: dict[str, int] = {}
        cwd = os.getcwd()
        try:  # some FMUs load dependencies relative to their binary folder
            os.chdir(self.path.parent)
            self.dll = ctypes.CDLL(str(self.path))
        finally:
            os.chdir(cwd)

    @staticmethod
    def platform() -> str:
        return platform_folder()

    def has(self, name: str) -> bool:
        """True if the library exports the function ``name`` of its FMI version (never another version's)."""
        return name.startswith(self.prefix) and hasattr(self.dll, name)

    def address(self, name: str) -> int:
        """The address of the FMI function ``name`` (kept: the library stays loaded while this object lives)."""
        found = self._addresses.get(name)
        if found is None:
            found = self._addresses[name] = ctypes.cast(getattr(self, name), ctypes.c_void_p).value
        return found

    def __getattr__(self, name: str) -> Callable:
        if not name.startswith(self.prefix):
            raise AttributeError(name)
        try:
            func = getattr(self.dll, name)
        except AttributeError:
            raise MissingFunction(f"{self.path.name} does not export {name}") from None
        restype, argtypes = self.signatures[name]
        func.restype = restype
        func.argtypes = argtypes
        self.__dict__[name] = func
        return func


class Fmi2Library(FmiLibrary):
    """The FMU's shared library with lazily bound FMI 2.0 functions."""


def load_failure(message: str, library: Path) -> str:
    """The cause of a failed dlopen of ``library`` in words, from the loader's message (glibc:
    ``FILE: cannot open shared object file: ...``, ``FILE: invalid ELF header``, ``FILE: undefined symbol: X``)."""
    message = " ".join(message.split())
    culprit, sep, reason = message.partition(": ")
    if not sep:
        return message
    if Path(culprit) != library and Path(culprit).name != library.name:
        if reason.startswith("cannot open shared object file"):
            return (f"missing dependency {culprit} (not found by the dynamic loader: install it or add its "
                    "folder to LD_LIBRARY_PATH)")
        return f"its dependency {culprit} cannot be loaded: {reason}"
    if "ELF" in reason:
        return f"{reason} (not a shared library for this platform: the binary is corrupt or foreign; rebuild the FMU)"
    return reason


def platform_folder() -> str:
    """The FMI 2.0 binaries folder name of this platform (linux64, win64, darwin64, ...)."""
    import platform

    machine = platform.machine().lower()
    if os.name == "nt":
        return "win64"
    if platform.system() == "Darwin":
        return "darwin64"
    return "linux64" if machine in ("x86_64", "amd64") else f"{machine}-linux"


LogSink = Callable[[str, int, str, str], None]
_SINKS: dict[int, LogSink] = {}


def _dispatch(env: int | None, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    try:
        sink = _SINKS.get(env or 0)
        if sink is not None:
            sink((instance or b"").decode("utf-8", "replace"), int(status),
                 (category or b"").decode("utf-8", "replace"), (message or b"").decode("utf-8", "replace"))
    except Exception:  # noqa: BLE001 - a callback from C must never raise
        pass


# One logger for all instances: fmpy's proxy (which formats printf-style arguments) keeps a single
# global target, so messages are routed to their unit by the componentEnvironment key instead.
_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
_KEYS = iter(range(1, 1 << 62))


_CALLOC = fmi2CallbackAllocateMemoryTYPE(calloc)  # the C library's calloc and free, shared by every instance
_FREE = fmi2CallbackFreeMemoryTYPE(free)


def make_callbacks(sink: LogSink) -> tuple[fmi2CallbackFunctions, int]:
    """FMI callback struct whose log messages reach ``sink(instance, status, category, message)``.

    Returns the struct (keep it alive while the instance lives) and its routing key; call
    :func:`release_callbacks` with the key after fmi2FreeInstance.
    """
    key = next(_KEYS)
    _SINKS[key] = sink
    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER
    cb.allocateMemory = _CALLOC
    cb.freeMemory = _FREE
    cb.componentEnvironment = key
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(cb))
    except Exception:  # noqa: BLE001 - the proxy only formats printf-style arguments
        pass
    return cb, key


def release_callbacks(key: int) -> None:
    """Stop routing messages for a freed instance."""
    _SINKS.pop(key, None)
