"""The constraint hinge's restore of the joined units skips the exchange at t and the rate inputs when the restored
states hold the inputs (HingeCoupling.restore_exchange): the results keep every bit, compiled and in Python."""

from __future__ import annotations

import pytest

from cosim.describe.scenario import load
from cosim.fmi.unit import ModelInfo
from cosim.run import fastloop
from cosim.run.execution import Execution


def _run(monkeypatch, fast: bool, holds: bool, runtime: str = "native", stop: float = 0.3):
    """The tractor-semitrailer over ``stop`` s: (frame, restore_exchange, FMI call counts per unit)."""
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
    if not holds:  # as for a third-party unit: every restore followed by the exchange at t and the rate inputs
        monkeypatch.setattr(ModelInfo, "state_holds_inputs", property(lambda self: False))
    with Execution(load("tractor-semitrailer"), stop_time=stop, runtime=runtime) as ex:
        ex.initialize()
        assert (fastloop.why_not(ex) is None) == fast
        ex.run()
        calls = {n: dict(u.fmi_calls) for n, u in ex.units.items()}
        return ex.result(), ex.algorithm.restore_exchange, calls


def _same(a, b) -> None:
    assert list(a.columns) == list(b.columns)
    assert a.index.values.tobytes() == b.index.values.tobytes()
    assert a.values.tobytes() == b.values.tobytes()  # every bit, signed zeros included
    assert a.attrs["hinge"] == b.attrs["hinge"]


@pytest.mark.parametrize("fast", [True, False])
def test_skipped_exchange_keeps_every_bit(monkeypatch, fast):
    if fast and fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    with monkeypatch.context() as m:
        df_skip, skip_flag, calls_skip = _run(m, fast, holds=True)
    with monkeypatch.context() as m:
        df_full, full_flag, calls_full = _run(m, fast, holds=False)
    assert (skip_flag, full_flag) == (False, True)  # cosim's native units: their states hold the inputs
    _same(df_skip, df_full)
    assert calls_skip == calls_full  # the same doStep, getState and setState calls


def test_compiled_and_python_agree_without_the_exchange(monkeypatch):
    if fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    with monkeypatch.context() as m:
        fast = _run(m, True, holds=True)
    with monkeypatch.context() as m:
        slow = _run(m, False, holds=True)
    _same(fast[0], slow[0])
    assert fast[2] == slow[2]


def test_python_runtime_units_hold_their_inputs(monkeypatch):
    """cosim's Python-runtime units (pythonfmu: every instance attribute in the state) skip it too."""
    with monkeypatch.context() as m:
        df_skip, flag, _ = _run(m, False, holds=True, runtime="python", stop=0.02)
    with monkeypatch.context() as m:
        df_full, _, _ = _run(m, False, holds=False, runtime="python", stop=0.02)
    assert flag is False
    _same(df_skip, df_full)
