"""A pythonfmu FMU written without cosim_units (a third-party unit) through cosim's master: repeated
instantiation in one process, and a clean process exit, which cosim secures itself for such FMUs
(cosim.fmi.unit._pythonfmu_exit_guard; the FMU does not carry cosim_units.wrapper_lifetime)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cosim.build import build_units

PLAIN = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


    class PlainRamp(Fmi2Slave):
        """x' = rate: a ramp, no cosim_units."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.rate = 2.0
            self.x = 0.0
            self.register_variable(Real("rate", causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
            self.register_variable(Real("x", causality=Fmi2Causality.output))

        def do_step(self, current_time, step_size):
            self.x += self.rate * step_size
            return True
''')

HOST = textwrap.dedent("""
    import sys
    from cosim.fmi.unit import Unit
    for k in range(8):  # repeated instantiation: the wrapper releases the module dict each time
        u = Unit(sys.argv[1], f"ramp{k}")
        u.setup(0.0); u.enter_initialization(); u.exit_initialization()
        for i in range(10):
            u.do_step(0.1 * i, 0.1)
        print(u.block(["x"]).get()[0])
        u.free()
""")


@pytest.fixture(scope="module")
def plain_fmu(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("plain_src")
    script = src / "plain_ramp_unit.py"
    script.write_text(PLAIN)
    return build_units([script], tmp_path_factory.mktemp("plain_fmu"))[0]


def test_plain_pythonfmu_fmu_instantiated_repeatedly_by_cosim(plain_fmu):
    res = subprocess.run([sys.executable, "-c", HOST, str(plain_fmu)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert [float(v) for v in res.stdout.split()] == pytest.approx([2.0] * 8, rel=1e-12)


@pytest.mark.long  # 90-105 s under valgrind: make test-long
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_plain_pythonfmu_fmu_exits_cleanly_under_valgrind(plain_fmu):
    """The exit-time use after free of the wrapper (see cosim_units.wrapper_lifetime) is prevented by cosim
    for FMUs that do not carry the fix themselves (without cosim's exit guard valgrind reports an invalid
    read in finalizePythonInterpreter: checked by disabling it)."""
    env = {**os.environ, "PYTHONMALLOC": "malloc"}
    res = subprocess.run(["valgrind", "--num-callers=20", sys.executable, "-c", HOST, str(plain_fmu)],
                         capture_output=True, text=True, timeout=600, env=env)
    assert res.returncode == 0 and len(res.stdout.split()) == 8, res.stderr[-3000:]
    blocks = re.split(r"^==\d+== *$", res.stderr, flags=re.M)
    in_fmu = [b for b in blocks if re.search(r"== (Invalid|Mismatched)", b) and "binaries/linux64" in b]
    assert not in_fmu, "\n".join(in_fmu)[:3000]
    assert "finalizePythonInterpreter" not in res.stderr
