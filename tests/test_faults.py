"""Failure handling of the master with real FMUs: discard retry, errors, termination, NaN, Python faults.

C FMUs (tests/c_fmus, compiled at test time) and the pythonfmu unit models/bench/fault_unit.py (FaultInjector)
run through cosim.simulate on TOML scenarios written to tmp_path. Analytic expectations: integrators of
constant inputs give x = x0 + u t to rounding (1e-12).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cosim
from cosim.build.cfmu import build_all_c_fmus
from cosim.errors import SimulationError


@pytest.fixture(scope="module")
def cf(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return build_all_c_fmus(tmp_path_factory.mktemp("c_fmus"))


def scenario(path: Path, components: dict[str, tuple[Path | str, dict]], connections=(), stop=1.0, step=0.1,
             method="jacobi") -> Path:
    """Write a TOML scenario; components name -> (fmu path, parameters)."""
    lines = ['name = "faults"', "[experiment]", f"stop_time = {stop}", f"step = {step}", f'method = "{method}"']
    for name, (fmu, params) in components.items():
        lines += [f"[components.{name}]", f'fmu = "{fmu}"']
        if params:
            items = ", ".join(f'"{k}" = {v!r}' if not isinstance(v, str) else f'"{k}" = "{v}"'
                              for k, v in params.items())
            lines.append(f"parameters = {{ {items} }}")
    for c in connections:
        lines += ["[[connections]]", f'from = "{c[0]}"', f'to = "{c[1]}"']
        if len(c) > 2:
            lines.append(f"gain = {c[2]}")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def fault_fmu(built_fmus) -> Path:
    return built_fmus["FaultInjector"].resolve()


def test_discard_is_retried_with_rollback_of_all_units(cf, tmp_path):
    """cdiscard refuses steps > 0.01 s; H = 0.05 s: each macro step is redone as halved sub-steps after
    rolling back both units, so both integrators stay exact (x = u t) on the 0.05 s grid."""
    s = scenario(tmp_path / "d.toml", {"d": (cf["cdiscard"], {"u": 2.0, "max_step": 0.01}),
                                       "i": (cf["cintegrator"], {"u": 1.0, "x0": 0.5})}, stop=0.5, step=0.05)
    df = cosim.simulate(str(s), progress=False)
    t = df.index.values
    assert np.allclose(t, np.linspace(0, 0.5, 11), atol=1e-12)
    np.testing.assert_allclose(df["d.x"], 2.0 * t, atol=1e-12)
    np.testing.assert_allclose(df["i.x"], 0.5 + t, atol=1e-12)  # rolled back too: not advanced twice
    assert df.attrs["retried_steps"] >= 10 * 4  # 0.05 -> 0.025 (discarded) -> 0.0125 (discarded) -> 0.00625


def test_discard_that_cannot_be_made_smaller_names_unit_time_and_message(cf, tmp_path):
    s = scenario(tmp_path / "d.toml", {"d": (cf["cdiscard"], {"u": 2.0, "max_step": 0.001})}, stop=0.5, step=0.05)
    with pytest.raises(SimulationError) as info:
        cosim.simulate(str(s), progress=False, min_step=0.01)
    msg = str(info.value)
    print("\n" + msg)
    assert "'d'" in msg and "t=0 s" in msg and "exceeds max_step" in msg and "min_step" in msg
    assert len(info.value.partial) == 1  # only t = 0


def test_discard_without_rollback_stops_and_says_why(cf, tmp_path):
    """cgain cannot restore its state, so a discard elsewhere cannot be retried."""
    s = scenario(tmp_path / "d.toml", {"g": (cf["cgain"], {"u": 1.0}),
                                       "d": (cf["cdiscard"], {"max_step": 0.01})},
                 connections=[("g.y", "d.u", 2.0)], stop=0.5, step=0.05)
    with pytest.raises(SimulationError) as info:
        cosim.simulate(str(s), progress=False)
    msg = str(info.value)
    assert "'d'" in msg and "discard" in msg and "cannot be retried" in msg and "g" in msg


def test_discard_fail_policy(cf, tmp_path):
    s = scenario(tmp_path / "d.toml", {"d": (cf["cdiscard"], {"u": 2.0, "max_step": 0.01})}, stop=0.5, step=0.05)
    with pytest.raises(SimulationError, match="discard handling is 'fail'"):
        cosim.simulate(str(s), progress=False, discard="fail")


def test_terminate_on_grid_ends_result_there(cf, tmp_path):
    s = scenario(tmp_path / "t.toml", {"t": (cf["cterminate"], {"u": 1.0, "stop_at": 0.5}),
                                       "i": (cf["cintegrator"], {"u": 3.0})}, stop=1.0, step=0.1)
    df = cosim.simulate(str(s), progress=False)
    assert df.index[-1] == pytest.approx(0.5, abs=1e-12)
    assert df.attrs["terminated"]["unit"] == "t"
    assert df.attrs["terminated"]["time"] == pytest.approx(0.5, abs=1e-12)
    assert "stop_at" in df.attrs["terminated"]["message"]
    assert df["t.x"].iloc[-1] == pytest.approx(0.5, abs=1e-12)
    assert df["i.x"].iloc[-1] == pytest.approx(1.5, abs=1e-12)


def test_terminate_between_grid_points_rolls_back_to_the_requested_time(cf, tmp_path):
    """stop_at = 0.45 s inside the step [0.4, 0.5]: all units are rolled back and stepped to 0.45 s."""
    s = scenario(tmp_path / "t.toml", {"t": (cf["cterminate"], {"u": 1.0, "stop_at": 0.45}),
                                       "i": (cf["cintegrator"], {"u": 3.0})}, stop=1.0, step=0.1)
    df = cosim.simulate(str(s), progress=False)
    assert df.index[-1] == pytest.approx(0.45, abs=1e-12)
    assert df["t.x"].iloc[-1] == pytest.approx(0.45, abs=1e-12)
    assert df["i.x"].iloc[-1] == pytest.approx(1.35, abs=1e-12)
    assert df.attrs["terminated"]["unit"] == "t"


def test_fmi_error_stops_naming_unit_time_and_message(cf, tmp_path):
    """coscillator rejects m <= 0 with fmi2Error at initialization; m = 0 is inside its declared range [0, inf),
    so only the FMU can refuse it."""
    s = scenario(tmp_path / "e.toml", {"osc": (cf["coscillator"], {"m": 0.0})})
    with pytest.raises(SimulationError) as info:
        cosim.simulate(str(s), progress=False)
    msg = str(info.value)
    assert "'osc'" in msg and "t=0 s" in msg and "error" in msg and "mass m must be > 0" in msg


def test_python_exception_in_unit_keeps_partial_results_and_csv(fault_fmu, tmp_path):
    s = scenario(tmp_path / "p.toml", {"f": (fault_fmu, {"u": 1.0, "fault_time": 0.3}),
                                       "g": (fault_fmu, {"mode": "none", "gain": 2.0})},
                 connections=[("f.x", "g.u")])
    out = tmp_path / "rows.csv"
    with pytest.raises(SimulationError) as info:
        cosim.simulate(str(s), progress=False, out=out)
    msg = str(info.value)
    print("\n" + msg)
    assert "'f'" in msg and "t=0.3 s" in msg and "RuntimeError: injected fault" in msg
    partial = info.value.partial
    np.testing.assert_allclose(partial.index.values, [0.0, 0.1, 0.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(partial["f.x"], [0.0, 0.1, 0.2, 0.3], atol=1e-12)
    csv = pd.read_csv(out, index_col="time")
    np.testing.assert_allclose(csv.values, partial.values, rtol=0, atol=0)
    # the host survived: the same process runs the unit again
    ok = cosim.simulate(str(s), progress=False, parameters={"f.mode": "none"})
    assert ok["f.x"].iloc[-1] == pytest.approx(1.0, abs=1e-12)


def test_nan_output_names_unit_and_variable(fault_fmu, tmp_path):
    s = scenario(tmp_path / "n.toml", {"f": (fault_fmu, {"u": 1.0, "fault_time": 0.3, "mode": "nan"}),
                                       "g": (fault_fmu, {"mode": "none", "gain": 2.0})},
                 connections=[("f.x", "g.u")])
    with pytest.raises(SimulationError) as info:
        cosim.simulate(str(s), progress=False)
    msg = str(info.value)
    assert msg.startswith("unit 'f' returned nan for output 'x' at t=0.4 s")  # the source, not g.y
    assert len(info.value.partial) == 4


def test_gauss_seidel_also_retries_discards(cf, tmp_path):
    s = scenario(tmp_path / "d.toml", {"d": (cf["cdiscard"], {"u": 2.0, "max_step": 0.01}),
                                       "i": (cf["cintegrator"], {"u": 1.0})}, stop=0.5, step=0.05,
                 method="gauss-seidel")
    df = cosim.simulate(str(s), progress=False)
    np.testing.assert_allclose(df["d.x"], 2.0 * df.index.values, atol=1e-12)
    np.testing.assert_allclose(df["i.x"], df.index.values, atol=1e-12)
