"""Workarounds that keep a host process sound around two lifetime bugs of the pythonfmu 0.7 C++ wrapper.

Both were found by running the FMUs under valgrind (``PYTHONMALLOC=malloc valgrind python host.py``)
and gdb, and are independent of the model code:

1. Borrowed module dictionary. Every ``fmi2Instantiate`` releases one reference to the script module's
   ``__dict__`` that it never took (``PyModule_GetDict`` is borrowed, then ``Py_DECREF``-ed). Left alone
   the namespace is freed and the host crashes on a later instantiation or at exit.
   :func:`hold_module_dict` adds the missing references.
2. Use after free at library unload. The wrapper keeps its interpreter guard in a static
   ``std::shared_ptr``. At process exit (or ``dlclose``) the C++ static destructor releases and frees it,
   and then the library's ``__attribute__((destructor))`` calls ``finalizePythonInterpreter``, which
   releases the same pointer again and writes into freed heap memory. glibc aborted with ``corrupted
   double-linked list`` after all results were computed, intermittently (valgrind reports it every time).
   :func:`hold_library` keeps each wrapper library loaded (a host's ``dlclose`` is then harmless) and
   registers an :mod:`atexit` hook that calls the library's own exported ``finalizePythonInterpreter``
   while the guard is still alive: that resets the static pointer, so both destructors later find it
   empty. In a Python host the hook runs at interpreter shutdown; in a C host that had the wrapper start
   Python, it runs inside the wrapper's own ``Py_Finalize``, when the guard is being destroyed and the
   extra release has no effect.
"""

from __future__ import annotations

import atexit
import ctypes
import sys
from pathlib import Path

_HELD_DICTS: list[object] = []
_LIBRARIES: dict[str, ctypes.CDLL] = {}


def hold_module_dict(module_name: str) -> None:
    """Add one reference to ``sys.modules[module_name].__dict__`` for the life of the process (bug 1)."""
    module = sys.modules.get(module_name)
    if module is not None:
        _HELD_DICTS.append(vars(module))


def hold_library(resources: str | None) -> None:
    """Keep the wrapper library of the FMU unpacked around ``resources`` loaded and have its guard reset
    at exit (bug 2). Does nothing at build time (no ``resources``) or for another platform's binaries."""
    if not resources:
        return
    for lib in sorted((Path(resources).parent / "binaries").glob("*/*")):
        key = str(lib)
        if lib.suffix not in (".so", ".dylib") or key in _LIBRARIES:
            continue
        try:
            handle = ctypes.CDLL(key)
        except OSError:  # another platform's binary
            continue
        if not _LIBRARIES:
            atexit.register(_reset_wrapper_guards)
        _LIBRARIES[key] = handle


def _reset_wrapper_guards() -> None:
    """atexit hook: reset every held wrapper's static interpreter guard through its own API."""
    for handle in _LIBRARIES.values():
        reset = getattr(handle, "finalizePythonInterpreter", None)
        if reset is not None:
            reset.restype = None
            reset.argtypes = []
            reset()
