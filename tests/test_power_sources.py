"""The compiled loop's power monitor takes a bond's applied input and rate from the rate input's buffer that set them
just before (units that give back the bits set, ModelInfo.inputs_read_back) instead of an fmi2GetReal: the results
keep every bit, against the gets and against the Python loop."""

from __future__ import annotations

import pytest

from cosim.describe.scenario import load
from cosim.fmi.unit import ModelInfo
from cosim.run import fastloop
from cosim.run.execution import Execution


def _run(monkeypatch, fast: bool, read_back: bool, step: float = 1e-3, stop: float = 0.3):
    """The tractor-semitrailer over ``stop`` s with the bonds' power columns: (frame, the power sources the compiled
    loop used, or None)."""
    monkeypatch.setenv("COSIM_FASTLOOP", "1" if fast else "0")
    if not read_back:  # as for a third-party unit: every bond's input read by fmi2GetReal
        monkeypatch.setattr(ModelInfo, "inputs_read_back", property(lambda self: False))
    seen = []
    real = fastloop.FastRunner._power_sources

    def spy(self, bonds):
        out = real(self, bonds)
        seen.append(out)
        return out

    monkeypatch.setattr(fastloop.FastRunner, "_power_sources", spy)
    with Execution(load("tractor-semitrailer"), stop_time=stop, step=step, runtime="native", power=True) as ex:
        ex.initialize()
        ex.run()
        return ex.result(), seen


def _same(a, b) -> None:
    assert list(a.columns) == list(b.columns)
    assert a.index.values.tobytes() == b.index.values.tobytes()
    assert a.values.tobytes() == b.values.tobytes()  # every bit, the bonds' power and residual work included


@pytest.mark.parametrize("step", [1e-3, 2e-3])
def test_bond_inputs_from_the_rate_buffers_keep_every_bit(monkeypatch, step):
    if fastloop.load() is None:
        pytest.skip("compiled loop unavailable (no gcc)")
    with monkeypatch.context() as m:
        df_copy, seen_copy = _run(m, True, read_back=True, step=step)
    with monkeypatch.context() as m:
        df_get, seen_get = _run(m, True, read_back=False, step=step)
    with monkeypatch.context() as m:
        df_py, _ = _run(m, False, read_back=True, step=step)
    # the tractor's 9 bonds (3 axles x 2, tractor x 2, trailer): each a value and a rate from a rate input
    assert len(seen_copy) == 1 and seen_copy[0] is not None
    assert int((seen_copy[0][0::2] != 0).sum()) == 9 and int((seen_copy[0][1::2] != 0).sum()) == 9
    assert seen_get == [None]
    assert sum(c.endswith((".power", ".residual")) and c.startswith("bond.") for c in df_copy.columns) == 18
    assert df_copy.attrs["checks"] == df_get.attrs["checks"] == df_py.attrs["checks"]
    _same(df_copy, df_get)
    _same(df_copy, df_py)
