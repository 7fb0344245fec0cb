"""The unit form itself (cosim_units.form, .trace, .description): what the build checks, and the user
guide's example unit built for real.

Tracing tests define deliberately wrong units here and trace them in this process
(``cosim_units.description.trace_unit``). Run-time behaviour is tested on real FMU builds
(``cosim.build.build_unit`` into tmp_path, run through cosim's ``Unit``), in both runtimes.
"""

from __future__ import annotations

import inspect
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from cosim_units.description import check_exact, trace_unit
from cosim_units.form import Exact, FormUnit, Var, parameter_problem
from cosim_units.mechanics import CubicSpringDamper, LinearSpringDamper, PointMass
from cosim_units.oscillators import GroundOscillator
from cosim_units.points import PointBody
from cosim_units.trace import DimensionError, TranslationError

from cosim.build import build_unit
from cosim.errors import CosimError
from cosim.fmi.unit import ModelInfo, Unit

ROOT = Path(__file__).resolve().parents[1]
GUIDE = ROOT / "docs" / "user-guide.md"


# ------------------------------------------------------------------------------------ tracing checks
class _Spring(FormUnit):
    """Spring between two ends (the base of the broken units below)."""

    def declare(self, d):
        d.parameter("k", 100.0, "N/m", "stiffness", positive=True)
        d.parameter("m", 1.0, "kg", "mass", positive=True)
        d.input("x", 0.0, "m", "extension")
        d.output("force", "N", "spring force")


class WrongOutputDimension(_Spring):
    """force = k x^2 is in N.m, declared in N."""

    def outputs(self, v, m):
        return {"force": v.k * v.x * v.x}


class WrongSum(_Spring):
    """k x + m: adds newtons and kilograms."""

    def outputs(self, v, m):
        return {"force": v.k * v.x + v.m}


class WrongDerivative(FormUnit):
    """dv/dt = F (N), not an acceleration."""

    def declare(self, d):
        d.parameter("m", 1.0, "kg", "mass", positive=True)
        d.input("f", 0.0, "N", "force")
        d.state("x", "m", "position")
        d.state("vel", "m/s", "velocity")
        d.integrator = Exact()

    def derivatives(self, v, m):
        return {"x": v.vel, "vel": v.f}


class Branchy(_Spring):
    """A Python branch on an input value."""

    def outputs(self, v, m):
        if v.x > 0.0:
            return {"force": v.k * v.x}
        return {"force": 0.0 * v.k * v.x}


class UsesNumpy(_Spring):
    """A numpy call on a traced value."""

    def outputs(self, v, m):
        return {"force": v.k * v.x * np.cos(v.x / v.x)}


class NonAffineExact(FormUnit):
    """A cubic spring (non-affine) with the Exact integrator."""

    def declare(self, d):
        d.parameter("k3", 1.0, "N/m3", "cubic stiffness")
        d.parameter("m", 1.0, "kg", "mass", positive=True)
        d.state("x", "m", "position")
        d.state("vel", "m/s", "velocity")
        d.integrator = Exact()

    def derivatives(self, v, m):
        return {"x": v.vel, "vel": -v.k3 * v.x ** 3 / v.m}


class TimedExact(NonAffineExact):
    """Forced by an explicit function of time: not for Exact either."""

    def declare(self, d):
        super().declare(d)
        d.parameter("a", 1.0, "m/s2", "forcing amplitude")
        d.parameter("tau", 1.0, "s", "forcing time constant", positive=True)

    def derivatives(self, v, m):
        return {"x": v.vel, "vel": v.a * m.sin(v.time / v.tau)}


def _line_of(method, text: str) -> int:
    lines, start = inspect.getsourcelines(method)
    return start + next(i for i, line in enumerate(lines) if text in line)


def test_output_dimension_mismatch_names_the_variable():
    with pytest.raises(DimensionError) as err:
        trace_unit(WrongOutputDimension)
    msg = str(err.value)
    assert msg.startswith("unit WrongOutputDimension: output force is declared in N but its equation gives "
                          "N.m (kg.m2/s2)")  # as a unit declares it (N.m is common), base SI beside


def test_inconsistent_sum_names_the_line():
    with pytest.raises(DimensionError) as err:
        trace_unit(WrongSum)
    line = _line_of(WrongSum.outputs, "v.k * v.x + v.m")
    assert str(err.value).startswith("unit WrongSum: adding of N (kg.m/s2) and kg at ")  # named as declared
    assert f"test_unit_form.py:{line}: return {{\"force\": v.k * v.x + v.m}}" in str(err.value)


def test_derivative_dimension_mismatch_names_the_state():
    with pytest.raises(DimensionError, match=r"unit WrongDerivative: derivative of state vel \(m/s\) should be in "
                                             r"m/s2 but its equation gives N \(kg\.m/s2\)"):
        trace_unit(WrongDerivative)


def test_python_branch_on_a_value_names_the_source_line():
    with pytest.raises(TranslationError) as err:
        trace_unit(Branchy)
    line = _line_of(Branchy.outputs, "if v.x > 0.0")
    msg = str(err.value)
    assert msg.startswith("unit Branchy: a Python branch (if/while/and/or/not/bool) on a traced value")
    assert f"test_unit_form.py:{line}: if v.x > 0.0:" in msg and "use m.where" in msg


def test_numpy_call_rejected():
    with pytest.raises(TranslationError) as err:
        trace_unit(UsesNumpy)
    line = _line_of(UsesNumpy.outputs, "np.cos")
    assert "unit UsesNumpy: a numpy call (np.cos)" in str(err.value)
    assert f"test_unit_form.py:{line}:" in str(err.value) and "use the math namespace m" in str(err.value)


def test_exact_integrator_rejected_for_non_affine_and_timed_units():
    with pytest.raises(TranslationError, match="unit NonAffineExact: Exact.. integrator, but the derivative of vel "
                                               "is not affine in the states and inputs; use RK4"):
        check_exact(trace_unit(NonAffineExact))
    with pytest.raises(TranslationError, match="derivative of vel depends on time"):
        check_exact(trace_unit(TimedExact))
    for ok in (PointMass, PointBody):  # the built-in exact units are affine
        check_exact(trace_unit(ok))


class _ChainMid(PointBody):
    axes = ("x", "y", "z")
    points = ("top", "bottom")


class _Oscillator(GroundOscillator):
    def declare_more(self, d):
        d.input("f", 0.0, "N", "force", rate=True)

    def derivatives(self, v, m):
        return {"x": v.v, "v": (-v.k * v.x - v.c * v.v + v.f) / v.m}


def test_derived_feedthrough_equals_the_old_hand_lists():
    both = ["x_top", "v_top", "x_bottom", "v_bottom"]
    cubic = trace_unit(CubicSpringDamper).depends
    assert cubic == {"force": both, "f_top": both, "f_bottom": both, "extension": ["x_top", "x_bottom"]}
    assert trace_unit(LinearSpringDamper).depends == {"force": both, "f_bottom": both}
    assert trace_unit(PointMass).depends == {"a": ["f_bottom"], "x": [], "v": []}  # the value, not its rate
    chain = trace_unit(_ChainMid).depends
    # the old list was every force input; the equations couple the points along the same axis only
    assert chain["top.ax"] == chain["bottom.ax"] == ["top.fx", "bottom.fx"]
    assert chain["bottom.az"] == ["top.fz", "bottom.fz"]
    assert all(not chain[k] for k in chain if not re.fullmatch(r"(top|bottom)\.a[xyz]", k))
    assert trace_unit(_Oscillator).depends == {"x": [], "v": []}


def test_parameter_range_messages():
    assert parameter_problem(Var("m", "parameter", "kg", positive=True), 0.0) == "m must be > 0 kg, got 0.0"
    assert parameter_problem(Var("c", "parameter", "N.s/m", min=0.0), -2.0) == "c must be >= 0.0 N.s/m, got -2.0"
    assert parameter_problem(Var("z", "parameter", "1", max=3.0), 4.0) == "z must be <= 3.0, got 4.0"
    assert parameter_problem(Var("k", "parameter", "N/m"), float("nan")) == "k must be finite, got nan"
    assert parameter_problem(Var("k", "parameter", "N/m", positive=True), 5.0) is None


# ------------------------------------------------------------------------------------ the user guide's unit
def guide_unit_source() -> str:
    """The one Python block of the user guide's "Writing a unit" section that defines a unit."""
    text = GUIDE.read_text()
    section = text[text.index("## Writing a unit"):]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    found = [b for b in blocks if "class LiftOffSpringDamper(FormUnit)" in b]
    assert len(found) == 1
    return found[0]


def test_guide_unit_is_short():
    assert len(guide_unit_source().strip().splitlines()) < 40


@pytest.fixture(scope="module")
def liftoff(tmp_path_factory) -> dict[str, Path]:
    """The guide's code as models/<system>/liftoff.py, built for both runtimes."""
    models = tmp_path_factory.mktemp("models")
    shutil.copytree(ROOT / "models" / "cosim_units", models / "cosim_units",
                    ignore=shutil.ignore_patterns("__pycache__"))
    script = models / "demo" / "liftoff.py"
    script.parent.mkdir()
    script.write_text(guide_unit_source())
    out = tmp_path_factory.mktemp("fmus")
    fmus = {"python": build_unit(script, out)}
    try:
        from cosim.build.native.build import build_native
    except ImportError:  # the native build is not there yet
        return fmus
    fmus["native"] = build_native([script], out / "native")[0][0]
    return fmus


def _run_cases(path: Path, name: str) -> list[tuple[float, float, float]]:
    unit = Unit(path, name)
    try:
        unit.setup(0.0)
        unit.enter_initialization()
        unit.set_value("k", 1000.0)
        unit.set_value("c", 10.0)
        unit.exit_initialization()
        got = []
        # (x_top, x_bottom, v_top, v_bottom): compressed, compressed but separating fast, lifted off
        for x_top, x_bottom, v_top, v_bottom in ((0.0, 0.01, 0.0, 0.0), (0.0, 0.01, 2.0, 0.0),
                                                  (0.02, 0.0, 0.0, 0.0), (0.0, 0.002, 0.0, 0.5)):
            for n, val in (("x_top", x_top), ("x_bottom", x_bottom), ("v_top", v_top), ("v_bottom", v_bottom)):
                unit.set_value(n, val)
            got.append((unit.get_value("force"), unit.get_value("f_bottom"), unit.get_value("contact")))
            unit.do_step(0.0, 1e-3)
        unit.terminate()
        return got
    finally:
        unit.free()


def test_guide_unit_runs_in_both_runtimes(liftoff):
    expected = [(10.0, -10.0, 1.0), (0.0, -0.0, 0.0), (0.0, -0.0, 0.0), (1000.0 * 0.002 + 10.0 * 0.5, -7.0, 1.0)]
    python = _run_cases(liftoff["python"], "lift")
    assert [x for row in python for x in row] == pytest.approx([x for row in expected for x in row], rel=1e-15)
    if "native" in liftoff:
        assert _run_cases(liftoff["native"], "lift_native") == python  # the same IEEE operations
        assert ModelInfo.read(liftoff["native"]).generation_tool.endswith("(native runtime)")


def test_guide_unit_model_description(liftoff):
    info = ModelInfo.read(liftoff["python"])
    both = ["x_top", "v_top", "x_bottom", "v_bottom"]
    assert info.depends["force"] == both and info.depends["contact"] == both  # derived, not listed
    assert info.variables["k"].unit == "N/m" and info.variables["c"].unit == "N.s/m"
    assert set(info.ports) == {"top", "bottom"}


@pytest.mark.parametrize("name, value, message", [("k", -1.0, "k must be > 0 N/m, got -1.0"),
                                                  ("c", -2.0, "c must be >= 0.0 N.s/m, got -2.0")])
def test_guide_unit_parameter_range_checked_at_initialization(liftoff, name, value, message):
    unit = Unit(liftoff["python"], f"bad_{name}")
    try:
        unit.setup(0.0)
        unit.enter_initialization()
        unit.set_value(name, value)
        with pytest.raises(CosimError) as err:
            unit.exit_initialization()
        assert message in str(err.value)
    finally:
        unit.free()
