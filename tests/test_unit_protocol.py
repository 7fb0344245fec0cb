"""One unit interface (issue 23): every unit kind implements :class:`cosim.fmi.protocol.UnitProtocol` with the
protocol's signatures, the FMI 2.0 / 3.0 adapters define no public method of the base again, and the master's
modules call nothing on a unit outside the protocol (an AST scan)."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest
from shared import reference_fmu

from cosim.fmi.isolation.proxy import IsolatedUnit
from cosim.fmi.me import MeUnit2, MeUnit3
from cosim.fmi.protocol import MEMBERS, UnitProtocol
from cosim.fmi.unit import ModelInfo, Unit, Unit2
from cosim.fmi.unit3 import Unit3

SRC = Path(__file__).resolve().parents[1] / "src" / "cosim"
RUN = SRC / "run"
MASTER = [*(RUN / f"{m}.py" for m in ("execution", "stepping", "recording", "preflight", "session", "equilibrium")),
          SRC / "io" / "checkpoint.py", SRC / "io" / "observers.py",
          *sorted((RUN / "algorithms").glob("*.py")), *sorted((RUN / "coupling").glob("*.py"))]
KINDS = [Unit2, Unit3, MeUnit2, MeUnit3, IsolatedUnit]
DATA = set(UnitProtocol.__annotations__)  # plain attributes (checked on instances)


def _shape(fn) -> list[tuple[str, object, object]]:
    """A callable's parameters as (name, kind, default): what a caller relies on."""
    return [(p.name, p.kind, p.default) for p in inspect.signature(fn).parameters.values()]


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.__name__)
def test_every_kind_has_every_protocol_member_with_its_signature(kind):
    for name in MEMBERS:
        if name in DATA and not isinstance(getattr(UnitProtocol, name, None), property):
            continue
        want = inspect.getattr_static(UnitProtocol, name)
        have = inspect.getattr_static(kind, name, None)
        assert have is not None, f"{kind.__name__} lacks {name}"
        if isinstance(want, property):
            assert isinstance(have, property), f"{kind.__name__}.{name} is not a property"
        else:
            assert _shape(have) == _shape(want), f"{kind.__name__}.{name}{inspect.signature(have)}"


def test_the_fmi_adapters_define_no_public_method_again():
    """Each public member exists once, in the base: Unit2 and Unit3 add private FMI calls only."""
    methods = [n for n in MEMBERS if n not in DATA]
    assert len(methods) == 25  # 5 properties, 20 methods
    for name in methods:
        assert [c.__name__ for c in (Unit, Unit2, Unit3) if name in vars(c)] == ["Unit"], name
    assert not [n for n in (*vars(Unit2), *vars(Unit3)) if not n.startswith("_") and n != "fmi"]


def test_real_instances_of_every_kind_satisfy_the_runtime_protocol():
    """Instances (real Reference FMUs, one worker process) pass ``isinstance(u, UnitProtocol)``, which checks
    every member, plain attributes included; and a unit missing one fails it."""
    made = [Unit(reference_fmu(2, "Dahlquist"), "a"), Unit(reference_fmu(3, "Dahlquist"), "b"),
            Unit(None, "c", ModelInfo.read(reference_fmu(2, "BouncingBall"), "me")),
            Unit(None, "d", ModelInfo.read(reference_fmu(3, "BouncingBall"), "me")),
            IsolatedUnit(reference_fmu(3, "Dahlquist"), "e")]
    try:
        assert [type(u) for u in made] == KINDS
        for u in made:
            u.setup(0.0, 1.0)
            u.enter_initialization()
            u.exit_initialization()
            u.do_step(0.0, 0.1)
            assert u.time == pytest.approx(0.1, abs=1e-15) and u.fmi_calls["doStep"] == 1
            assert isinstance(u, UnitProtocol), type(u).__name__  # reads the properties: an initialized unit
        del made[0].fmi_calls
        assert not isinstance(made[0], UnitProtocol)
    finally:
        for u in made:
            u.free()
    assert not any(u.alive for u in made)


def _is_unit(node: ast.expr) -> bool:
    """An expression that names a unit in the master's code: ``u``, ``unit``, ``*_unit``, ``x.unit``,
    ``units[k]`` / ``x.units[k]``."""
    if isinstance(node, ast.Name):
        return node.id in ("u", "unit") or node.id.endswith("_unit")
    if isinstance(node, ast.Attribute):
        return node.attr == "unit" or node.attr.endswith("_unit")
    if isinstance(node, ast.Subscript):
        v = node.value
        return (isinstance(v, ast.Name) and v.id == "units") or (isinstance(v, ast.Attribute) and v.attr == "units")
    return False


def unit_calls_outside_protocol(source: str, where: str) -> list[str]:
    """``where:line unit.attr`` for every attribute read on a unit that is no protocol member."""
    return [f"{where}:{n.lineno} {n.attr}" for n in ast.walk(ast.parse(source))
            if isinstance(n, ast.Attribute) and _is_unit(n.value) and n.attr not in MEMBERS]


NOT_UNITS = {"preflight.py": {"start"}}  # ``u`` of ``{u.name: u.start for u in unconnected_inputs(...)}``


def test_the_master_calls_no_unit_member_outside_the_protocol():
    found = [hit for path in MASTER for hit in unit_calls_outside_protocol(path.read_text(), path.name)
             if hit.split()[1] not in NOT_UNITS.get(path.name, ())]
    assert found == []
    seen = {n.attr for path in MASTER for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.Attribute) and _is_unit(n.value)}
    assert len(seen) >= 20  # the scan sees the master's unit calls (do_step, save_state, ...)
    assert unit_calls_outside_protocol("def f(unit, ex):\n    unit._lib.x()\n    ex.units['a'].reset()\n"
                                       "    unit.do_step(0, 1)\n", "t.py") == ["t.py:2 _lib"]
