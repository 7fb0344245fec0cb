"""Transport delays: DelayLine interpolation, initial history, bounded memory, and a delayed connection
through the master (road sine -> gain unit) against the analytic delayed signal."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cosim
from cosim.run.coupling.delay import DelayLine


def test_delay_not_multiple_of_step_is_accurate_to_fourth_order():
    errs = []
    for h in (1e-2, 5e-3, 2.5e-3):
        line, d, worst = DelayLine(0.0123), 0.0123, 0.0
        for k in range(int(1.0 / h) + 1):
            t = k * h
            y = line.value(t, math.sin(2 * math.pi * 2 * t))
            if t > d + 4 * h:
                worst = max(worst, abs(y - math.sin(2 * math.pi * 2 * (t - d))))
        errs.append(worst)
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    print("\ndelay interpolation errors", errs, "orders", orders)
    assert errs[-1] < 1e-7
    assert min(orders) > 3.0  # cubic (4-point Lagrange) interpolation


def test_initial_history_is_the_first_value_and_memory_is_bounded():
    line = DelayLine(0.5)
    assert line.value(0.0, 3.0) == 3.0
    assert line.value(0.1, 4.0) == 3.0  # t - d < t0: initial history u(t0)
    sizes = []
    for k in range(2, 20001):
        line.value(k * 1e-3 * 1.0, float(k))
        if k in (2000, 20000):
            sizes.append(len(line))
    assert sizes[0] == sizes[1] <= 0.5 / 1e-3 + 4  # samples within the delay window only


def test_delayed_connection_through_the_master(built_fmus, tmp_path):
    path = tmp_path / "delayed.toml"
    path.write_text("""
name = "delayed"
[experiment]
stop_time = 1.0
step = 1e-3
[constants]
L = 3.7
speed = 20.0
[components.road]
fmu = "QuarterCarRoad.fmu"
parameters = { amplitude = 0.01, frequency = 2.0 }
[components.g]
fmu = "BenchGain.fmu"
[[connections]]
from = "road.x"
to = "g.u"
gain = 100.0   # m -> dimensionless input: a declared conversion
delay = "L / speed"
""")
    df = cosim.simulate(str(path), progress=False, outputs=["g.y", "road.x"])
    t = df.index.values
    d = 3.7 / 20.0
    expect = np.where(t >= d, 1.0 * np.sin(2 * np.pi * 2 * (t - d)), 0.0)
    assert np.max(np.abs(df["g.y"].values - expect)) < 1e-7
    assert df["g.y"].iloc[0] == pytest.approx(0.0)
