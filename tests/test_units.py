"""Unit-level properties: exact internal integration, bit-identical rollback, exception safety."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import cosim
from cosim.describe.scenario import load
from cosim.fmi.unit import Unit
from cosim.run.execution import Execution


def test_point_mass_integration_error_below_1e9_per_step(built_fmus):
    """PointMass integrates exactly for linear-in-time force; checked against DOP853 at rtol 1e-13."""
    m, f0, f1, h = 0.694, 3.0, -250.0, 0.01
    unit = Unit(built_fmus["QuarterCarSprung"], "m")
    unit.setup(0.0)
    unit.enter_initialization()
    unit.set_value("v0", 0.3)
    unit.exit_initialization()
    unit.set_value("f_bottom", f0)
    unit.set_value("f_bottom_rate", f1)
    unit.do_step(0.0, h)
    x, v = unit.get_value("x"), unit.get_value("v")
    unit.terminate()
    unit.free()
    ref = solve_ivp(lambda t, y: [y[1], (f0 + f1 * t) / m - 9.81], (0, h), [0.0, 0.3], rtol=1e-13, atol=1e-16,
                    method="DOP853")
    assert abs(x - ref.y[0, -1]) <= 1e-9 * abs(ref.y[0, -1])
    assert abs(v - ref.y[1, -1]) <= 1e-9 * abs(ref.y[1, -1])


def test_rollback_of_whole_execution_is_bit_identical(built_fmus):
    """Save every unit's state (and the master's extrapolation history) mid-run, continue, restore,
    continue again: the two continuations agree bit for bit."""
    import copy

    h = 1e-3
    with Execution(load("quarter-car"), stop_time=0.2, step=h) as ex:
        ex.initialize()
        alg = ex.algorithm
        for k in range(50):
            alg.step(k * h, h)
        states = [u.get_state() for u in ex.units.values()]
        history = copy.deepcopy((alg.extrapolation.times, alg.extrapolation.history))

        def continuation() -> list[np.ndarray]:
            rows = []
            for k in range(50, 100):
                alg.step(k * h, h)
                rows.append(ex.wiring.values.copy())
            return rows

        first = continuation()
        for u, s in zip(ex.units.values(), states):
            u.set_state(s, 50 * h)
        alg.extrapolation.times, alg.extrapolation.history = copy.deepcopy(history)
        ex.wiring.exchange(50 * h)
        second = continuation()
    assert all(np.array_equal(a, b) for a, b in zip(first, second))
    assert not np.array_equal(first[0], first[-1])


def test_unit_exception_is_reported_not_crashing(built_fmus):
    """An invalid road setting: the master refuses it from the declared range before any FMU runs. Set on the
    FMU directly, as another host could, it raises inside the FMU's initialization: the host survives and the
    error names the unit and the Python message logged by the FMU."""
    with pytest.raises(cosim.errors.UserError, match=r"parameter road\.duration = 0\.0 s .*must be > 0"):
        cosim.simulate("quarter-car", stop_time=0.01, step=1e-3, progress=False,
                       parameters={"road.kind": "bump", "road.duration": 0.0})
    unit = Unit(built_fmus["QuarterCarRoad"], "road")
    try:
        unit.setup(0.0)
        unit.set_value("kind", "bump")
        unit.set_value("duration", 0.0)
        with pytest.raises(cosim.errors.CosimError) as err:
            unit.enter_initialization()
            unit.exit_initialization()
            unit.get_value("x")
    finally:
        unit.free()
    msg = str(err.value)
    assert "road" in msg and "duration must be > 0 s" in msg


def test_bad_string_choice_is_reported(built_fmus):
    with pytest.raises(cosim.errors.CosimError) as err:
        cosim.simulate("quarter-car", stop_time=0.01, step=1e-3, progress=False, parameters={"road.kind": "wave"})
    assert "kind='wave' is not one of sine, step, bump" in str(err.value)


def test_wrong_type_calls_are_errors_not_crashes(built_fmus):
    """A host asking a Real through fmi2GetInteger/GetBoolean (a host bug) gets an error status; the FMU
    logs the Python exception and the process survives."""
    import ctypes


    unit = Unit(built_fmus["QuarterCarRoad"], "r")
    unit.setup(0.0)
    unit.enter_initialization()
    unit.exit_initialization()
    vr = (ctypes.c_uint * 1)(unit.info.variables["x"].vr)
    out = (ctypes.c_int * 1)()
    before = unit.errors_logged
    unit._lib.fmi2GetInteger(unit._c, vr, 1, out)
    unit._lib.fmi2GetBoolean(unit._c, vr, 1, out)
    assert unit.errors_logged == before + 2
    assert "get_integer: TypeError" in unit.messages[-2] and "get_boolean: TypeError" in unit.messages[-1]
    assert unit.get_value("x") == 0.0  # the process and the unit still answer
    unit.terminate()
    unit.free()
