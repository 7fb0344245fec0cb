"""The command line through real processes: list, run (table, CSV, PNG), and a unit failing mid-run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest


def cosim(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_list_names_the_builtin_scenarios():
    res = cosim("list")
    assert res.returncode == 0
    assert "quarter-car" in res.stdout


def test_run_prints_table_and_writes_csv_and_png(built_fmus, tmp_path):
    out, png = tmp_path / "q.csv", tmp_path / "q.png"
    res = cosim("run", "quarter-car", "--stop-time", "0.2", "--step", "1e-3", "--set", "road.frequency=3",
                "--out", str(out), "--plot", str(png))
    assert res.returncode == 0, res.stderr
    assert "sprung.x [m]" in res.stdout and "equilibrium: suspension.delta = 0.0228410709" in res.stderr
    df = pd.read_csv(out)
    assert list(df.columns[:1]) == ["time"] and "sprung.x" in df.columns and "unsprung.x" in df.columns
    assert len(df) == 201 and df["time"].iloc[-1] == pytest.approx(0.2)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_unit_failing_mid_run_names_it_and_keeps_rows(built_fmus, tmp_path):
    fault = built_fmus["FaultInjector"].resolve()
    scenario = tmp_path / "fault.toml"
    scenario.write_text(f"""
name = "fault"
[experiment]
stop_time = 1.0
step = 0.1
[components.f]
fmu = "{fault}"
parameters = {{ u = 1.0, fault_time = 0.45 }}
""")
    out = tmp_path / "rows.csv"
    res = cosim("run", str(scenario), "--out", str(out))
    assert res.returncode == 1
    assert "Traceback" not in res.stderr
    assert "unit 'f'" in res.stderr and "t=0.4 s" in res.stderr and "injected fault" in res.stderr
    assert "5 rows computed so far kept in" in res.stderr
    rows = pd.read_csv(out)
    assert rows["time"].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert rows["f.x"].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4], abs=1e-12)


def test_scenario_aliases_set_several_parameters(built_fmus, tmp_path):
    """[aliases]: one user-facing name sets component parameters; unknown names suggest the alias."""
    import cosim

    path = tmp_path / "alias.toml"
    text = cosim.describe.scenario.builtin_path("quarter-car").read_text()
    path.write_text(text.replace("[experiment]", '[aliases]\n"excitation.hz" = ["road.frequency"]\n\n[experiment]'))
    df = cosim.simulate(str(path), stop_time=0.01, step=1e-3, parameters={"excitation.hz": 7.0}, progress=False)
    assert df.attrs["parameters"]["road.frequency"] == 7.0
    res = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(path), "--set",
                                            "excitation.hzz=3"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "did you mean excitation.hz" in res.stderr
