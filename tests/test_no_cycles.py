"""A finished run leaves nothing for the cyclic garbage collector: its method, context, units, blocks and compiled
tables are freed by reference counting when the call returns. A native tractor call left about 600 objects in
cycles (the constraint hinge method and its forces object, every ctypes array type made anew), and the young
collections they caused, with a full one every ~100 calls (40-110 ms on this machine), cost about 1.4 ms a call
on average."""

from __future__ import annotations

import ctypes
import gc

import cosim
from cosim.fmi.fmi2 import carray

ISO = {"road.kind": "iso8608", "road.road_class": "C", "road.seed": 1.0, "road.n_waves": 0.0, "road.length": 1000.0,
       "vehicle.speed": 20.0, "road.fade_in": 0.0}


def _garbage_of(run) -> list[str]:
    """The types of the objects ``run()`` leaves in reference cycles (collected with DEBUG_SAVEALL)."""
    gc.collect()
    enabled = gc.isenabled()
    gc.disable()
    try:
        run()
        gc.set_debug(gc.DEBUG_SAVEALL)
        gc.collect()
        found = [f"{type(o).__module__}.{type(o).__qualname__}" for o in gc.garbage]
    finally:
        gc.set_debug(0)
        gc.garbage.clear()
        if enabled:
            gc.enable()
    return found


def _tractor() -> None:
    df = cosim.simulate("tractor-semitrailer", stop_time=2e-3, step=1e-3, parameters=ISO, runtime="native",
                        progress=False)
    assert len(df) == 3


def test_a_native_tractor_call_leaves_no_reference_cycle(native_fmus):
    _tractor()  # first call: builds, imports, caches
    assert _garbage_of(_tractor) == []


def test_a_python_loop_tractor_call_leaves_no_reference_cycle(native_fmus, monkeypatch):
    """The Python loop (``COSIM_FASTLOOP=0``) passes the hinge forces object to the signal coupling every step."""
    monkeypatch.setenv("COSIM_FASTLOOP", "0")
    _tractor()
    assert _garbage_of(_tractor) == []


def test_array_types_are_kept_and_behave_as_ctypes_own():
    kind = carray(ctypes.c_uint, 3)
    assert kind is carray(ctypes.c_uint, 3) and kind is not carray(ctypes.c_uint, 4)
    assert kind._type_ is ctypes.c_uint and kind._length_ == 3
    assert ctypes.sizeof(kind) == 3 * ctypes.sizeof(ctypes.c_uint)
    assert list(kind(1, 2, 3)) == [1, 2, 3] and list(carray(ctypes.c_double, 2)()) == [0.0, 0.0]
