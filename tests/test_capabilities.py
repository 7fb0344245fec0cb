"""Capability flags honoured (issue 22, section 4), with the hand-built C FMU tests/c_fmus/conce: an integrator
dx/dt = u whose state is process-wide, which declares canBeInstantiatedOnlyOncePerProcess="true" (a second
live instance aborts the process) and canHandleVariableCommunicationStepSize="false".

Runs go through child processes: the FMU aborts the process it is wrongly instantiated in.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.build.cfmu import build_all_c_fmus

SCRIPT = """
import json, sys
import cosim
from cosim.describe.scenario import from_dict
from pathlib import Path
fmu, method = sys.argv[1], sys.argv[2]
data = {"name": "once", "experiment": {"stop_time": 1.0, "step": 0.1, "method": method},
        "components": {"a": {"fmu": fmu, "parameters": {"x0": 1.0, "u": 3.0}}, "b": {"fmu": fmu}},
        "connections": [{"from": "a.x", "to": "b.u", "gain": 2.0}]}  # 2 1/s
df = cosim.simulate(from_dict(data, Path(fmu).parent / "once.toml"), progress=False)
print(json.dumps({"a": df["a.x"].tolist(), "b": df["b.x"].tolist(), "t": df.index.tolist(),
                  "isolated": df.attrs.get("isolated_once", [])}))
"""


@pytest.fixture(scope="module")
def conce(tmp_path_factory) -> Path:
    return build_all_c_fmus(tmp_path_factory.mktemp("c_fmus"))["conce"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=300)


def test_second_instance_in_one_process_aborts_without_isolation(conce):
    """The FMU really refuses a second live instance: two Units in one process end it with SIGABRT."""
    code = ("import sys; from cosim.fmi.unit import Unit; a = Unit(sys.argv[1], 'a'); b = Unit(sys.argv[1], 'b'); "
            "print('both')")
    res = _run("-c", code, str(conce))
    assert res.returncode == -6 and "both" not in res.stdout, (res.returncode, res.stderr[-500:])
    assert "second instance in one process" in res.stderr


def test_second_instance_runs_isolated_automatically(conce):
    """Two components of the FMU in one run: the second is isolated in a worker (attrs['isolated_once']), the
    run exits 0 and both agree with the closed form: a.x = 1 + 3 t; b.u = 2 a.x held over each step (Jacobi), so
    b.x(t_n) = sum_k 2 (1 + 3 t_k) H = 2 t_n + 3 (t_n^2 - t_n H) (gain 2 1/s), to 1e-12."""
    res = _run("-c", SCRIPT, str(conce), "jacobi")
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["isolated"] == ["b"]
    h = 0.1
    for t, a, b in zip(out["t"], out["a"], out["b"]):
        assert a == pytest.approx(1 + 3 * t, abs=1e-12)
        assert b == pytest.approx(2 * t + 3 * (t * t - t * h), abs=1e-12)


def test_variable_step_method_refuses_a_fixed_step_fmu_in_one_line(conce):
    """Method 'adaptive' changes the communication step: refused before anything runs, naming the component,
    the flag and the methods that can run it; exit 2 from the command line."""
    res = _run("-c", SCRIPT, str(conce), "adaptive")
    assert res.returncode != 0
    line = [x for x in res.stderr.splitlines() if "canHandleVariableCommunicationStepSize" in x]
    assert line and "method 'adaptive' varies the communication step" in line[0] and "a (conce.fmu)" in line[0]
    toml = conce.parent / "once.toml"
    toml.write_text(f'name = "once"\n[experiment]\nstop_time = 1.0\nstep = 0.1\nmethod = "adaptive"\n'
                    f'[components.a]\nfmu = "{conce}"\n')
    cli = _run("-m", "cosim.cli", "run", str(toml))
    assert cli.returncode == 2 and "Traceback" not in cli.stderr
    assert len([x for x in cli.stderr.splitlines() if "canHandleVariableCommunicationStepSize" in x]) == 1


SWEEP = """
import json, sys
import cosim
from cosim.describe.scenario import from_dict
from pathlib import Path
fmu, out = sys.argv[1], sys.argv[2]
data = {"name": "once-sweep", "experiment": {"stop_time": 1.0, "step": 0.1},
        "components": {"a": {"fmu": fmu, "parameters": {"x0": 1.0}}, "b": {"fmu": fmu}},
        "connections": [{"from": "a.x", "to": "b.u", "gain": 2.0}]}
system = from_dict(data, Path(fmu).parent / "once-sweep.toml")
df = cosim.sweep(system, grid={"a.u": [1.0, 2.0, 3.0]}, metrics=["b.x:max"], workers=1, out=out, progress=False)
print(json.dumps({"u": df["a.u"].tolist(), "bmax": df["b.x:max"].tolist(), "status": df["status"].tolist()}))
"""


def test_sweep_process_isolates_the_second_instance_in_every_run(conce, tmp_path):
    """Three runs in one sweep worker (units kept between runs): every run completes and gives the closed form
    max b.x = b.x(1 s) = sum_k 2 (1 + u t_k) H = 2 + 0.9 u (H = 0.1 s, t_k = 0 .. 0.9 s), to 1e-12."""
    res = _run("-c", SWEEP, str(conce), str(tmp_path / "sweep"))
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["status"] == ["ok"] * 3, out
    for u, b in zip(out["u"], out["bmax"]):
        assert b == pytest.approx(2 + 0.9 * u, abs=1e-12)
