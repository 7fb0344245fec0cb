"""Workarounds that keep a host process sound around two lifetime bugs of the pythonfmu 0.7 C++ wrapper,
for any number of wrapper libraries (FMUs) per process.

Both were found by running the FMUs under valgrind (``PYTHONMALLOC=malloc valgrind python host.py``, and
the C host of ``tests/hosts``) and gdb, and are independent of the model code:

1. Borrowed module dictionary. Every ``fmi2Instantiate`` releases one reference to the script module's
   ``__dict__`` that it never took (``PyModule_GetDict`` is borrowed, then ``Py_DECREF``-ed). Left alone
   the namespace is freed and the host crashes on a later instantiation or at exit.
   :func:`hold_module_dict` adds the missing references.
2. Use after free at library unload. Each wrapper library keeps its interpreter guard (``PyState``) in a
   static ``std::shared_ptr``, created by ``fmi2Instantiate``. At process exit (or ``dlclose``) the C++
   static destructor releases and frees it, and then the library's ``__attribute__((destructor))`` calls
   ``finalizePythonInterpreter``, which assigns the destroyed pointer and so releases freed heap memory.
   glibc aborted with ``corrupted double-linked list``. Calling the library's exported
   ``finalizePythonInterpreter`` *before* its static destructor resets the pointer, so that both
   destructors find it empty. When it may be called depends on the host:

   * A Python host (fmpy, libcosimpy, cosim; ``sys.orig_argv`` set): every guard is reset by an
     :mod:`atexit` hook, at interpreter shutdown, which comes before any C++ static destructor. (Python was
     running when each guard was made, so releasing one only ends its idle thread.)
   * A non-Python host (C/C++ tools: the first pythonfmu library instantiated started Python): the guard
     of that library finalizes the interpreter when released. It is reset by the atexit hook, which runs
     inside that very finalization (at its static destructor), when the extra release has no effect.
     Every other guard is reset at once, at each instantiation (:func:`hold_library`), so that at exit
     its destructors find it empty whatever their order. (The former design reset all guards from the
     atexit hook; in a C host that runs inside the first library's static destructor, after the static
     destructors of the libraries loaded later, and wrote into their freed guards: 9 crashes in 10
     OMSimulator runs of the quarter car.) This costs a thread start per instantiation (the wrapper makes
     a new guard), which Python hosts, instantiating often (sweeps, fmi2Reset), do not pay.

   Which library started Python is noted when the first cosim script is imported in the process
   (:func:`note_script`, called by the first line of every bundled script): the interpreter was started
   by a wrapper if the process has no Python command line (``sys.orig_argv`` empty) and no pythonfmu FMU
   ran before (``pythonfmu`` not imported yet). Each library is also kept loaded (a host's ``dlclose``
   then unloads nothing, in particular never finalizes Python under other FMUs).

The notes are process-wide, shared by every FMU's copy of this package (copies of different versions
among them), in the module ``sys.modules["_cosim_wrapper_lifetime"]``.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import sys
import types
from pathlib import Path

_HELD_DICTS: list[object] = []
_REGISTRY = "_cosim_wrapper_lifetime"


def _registry() -> types.ModuleType:
    """The process-wide notes: ``embedded`` (no Python command line: a non-Python host), ``owner`` (path of
    the library that started Python, or None), ``libraries`` ({path: handle} kept loaded), ``at_exit``
    (guard resets left to the atexit hook, registered once)."""
    reg = sys.modules.get(_REGISTRY)
    if reg is None:
        reg = types.ModuleType(_REGISTRY, "pythonfmu wrapper libraries of cosim FMUs in this process")
        reg.embedded = not getattr(sys, "orig_argv", None)
        reg.owner = None
        reg.libraries = {}
        reg.at_exit = []
        sys.modules[_REGISTRY] = reg
        atexit.register(_reset_at_exit, reg)
    return reg


def _reset_at_exit(reg: types.ModuleType) -> None:
    """atexit hook: reset the guards left to interpreter shutdown (see the module docstring)."""
    for reset in reg.at_exit:
        reset()


def _libraries(resources: str | os.PathLike) -> list[Path]:
    """This platform's candidate wrapper libraries of the FMU whose resources folder is ``resources``."""
    return [lib for lib in sorted((Path(resources).parent / "binaries").glob("*/*"))
            if lib.suffix in (".so", ".dylib")]


def note_script(script_file: str) -> None:
    """Called by the first line of every bundled unit script at each execution. The first call of the
    process notes the wrapper library that started Python, if one did (see the module docstring). Each call
    holds the library of the FMU the script was first imported from (:func:`hold_library`), so that its
    guard is handled even when the script or the unit's ``__init__`` fails."""
    if _REGISTRY not in sys.modules:
        _note_owner(script_file)
    hold_library(os.path.dirname(os.path.abspath(script_file)))


def _note_owner(script_file: str) -> None:
    first = "pythonfmu" not in sys.modules
    reg = _registry()
    if reg.embedded and first:
        libs = _libraries(Path(script_file).resolve().parent)
        reg.owner = str(libs[0].resolve()) if len(libs) == 1 else None
        if len(libs) > 1:  # several platforms' binaries: the one that loads in this process
            for lib in libs:
                try:
                    ctypes.CDLL(str(lib))
                except OSError:
                    continue
                reg.owner = str(lib.resolve())
                break


def hold_module_dict(module_name: str) -> None:
    """Add one reference to ``sys.modules[module_name].__dict__`` for the life of the process (bug 1)."""
    module = sys.modules.get(module_name)
    if module is not None:
        _HELD_DICTS.append(vars(module))


def hold_library(resources: str | None) -> None:
    """Keep the wrapper library of the FMU unpacked around ``resources`` loaded and reset its interpreter
    guard: at interpreter exit, or now in a non-Python host unless this library started Python (bug 2).
    Called at each instantiation. Does nothing at build time (no ``resources``) or for another platform's
    binaries."""
    if not resources:
        return
    reg = _registry()
    for lib in _libraries(resources):
        key = str(lib.resolve())
        handle = reg.libraries.get(key)
        if handle is None:
            try:
                handle = ctypes.CDLL(key)
            except OSError:  # another platform's binary
                continue
            reg.libraries[key] = handle
            reset = getattr(handle, "finalizePythonInterpreter", None)
            if reset is not None:
                reset.restype = None
                reset.argtypes = []
                if not reg.embedded or key == reg.owner:
                    reg.at_exit.append(reset)
        if reg.embedded and key != reg.owner:
            reset = getattr(handle, "finalizePythonInterpreter", None)
            if reset is not None:
                reset()  # a guard made while Python ran: releasing it only ends its idle thread
