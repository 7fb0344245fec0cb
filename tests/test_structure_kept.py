"""What a call derives from the model descriptions alone, kept per description (cosim.fmi.unit.ModelInfo):
the same answers as computed anew, for every unit of models/ and for a description that lists an input twice."""

import dataclasses

from cosim.fmi.unit import ModelInfo


def _dependents_anew(info: ModelInfo, inp: str) -> tuple[str, ...]:
    return tuple(o for o in info.outputs() if inp in info.output_depends(o))


def test_dependents_equal_the_scan_over_every_output(built_fmus):
    checked = 0
    for path in built_fmus.values():
        info = ModelInfo.read(path)
        for inp in info.inputs() + ["no such input"]:
            assert info.dependents(inp) == _dependents_anew(info, inp)
            checked += 1
    assert checked > 50  # every unit's inputs (the tractor's 12 FMUs alone have more)


def test_dependents_of_an_input_listed_twice_and_of_undeclared_dependencies(built_fmus):
    info = ModelInfo.read(built_fmus["TsTractor"])
    outs, ins = info.outputs(), info.inputs()
    depends = {outs[0]: [ins[0], ins[0]], outs[1]: None}  # twice; None: depends on every input
    twisted = dataclasses.replace(info, depends={**info.depends, **depends})
    assert twisted.dependents(ins[0])[:2] == (outs[0], outs[1])
    for inp in ins:
        assert twisted.dependents(inp) == _dependents_anew(twisted, inp)


LOOP = """
name = "loop"
[experiment]
stop_time = 0.003
step = 1e-3
[components.a]
fmu = "QuarterCarTire.fmu"
[components.b]
fmu = "QuarterCarTire.fmu"
[[connections]]
from = "a.force"
to = "b.x_top"
gain = 1e-3
[[connections]]
from = "b.force"
to = "a.x_top"
gain = 1e-3
DELAY
"""


def _wiring(tmp_path, name: str, delay: str):
    from cosim.describe.scenario import load
    from cosim.run.execution import Execution

    path = tmp_path / f"{name}.toml"
    path.write_text(LOOP.replace("DELAY", delay))
    with Execution(load(path)) as ex:
        ex.initialize()
        return ex.wiring.loops, dict(ex.wiring.level)


def test_levels_and_loops_kept_per_structure_follow_a_changed_link(built_fmus, tmp_path):
    """The levels and algebraic loops of Wiring._levels, kept per structure in one process, equal those derived
    anew, and a delay on one link (another structure) removes the loop."""
    from cosim.run.coupling import wiring

    wiring._LEVELS.clear()
    fresh = _wiring(tmp_path, "a", "")
    assert fresh[0] == [["a.force", "b.x_top", "b.force", "a.x_top"]]
    assert _wiring(tmp_path, "b", "") == fresh  # kept: the same answer
    delayed = _wiring(tmp_path, "c", "delay = 1e-3")
    assert delayed[0] == [] and delayed[1] == fresh[1]  # no loop; a delayed link orders the plan alike
    assert _wiring(tmp_path, "d", "") == fresh
    wiring._LEVELS.clear()
    assert _wiring(tmp_path, "e", "delay = 1e-3") == delayed


def test_layout_kept_per_names_gives_the_types_and_value_references(built_fmus):
    import numpy as np

    info = ModelInfo.read(built_fmus["TsTractor"])
    names = info.outputs()[:3] + info.inputs()[:2]
    kinds, vrs = info.layout(names)
    assert kinds == tuple(sorted({info.variables[n].type for n in names}))
    assert np.frombuffer(vrs, dtype=np.uintc).tolist() == [info.variables[n].vr for n in names]
    assert info.layout(list(names)) is info.layout(names)  # kept
    assert info.layout(names[::-1])[1] != vrs or len(set(names)) == 1  # another order: another array
    assert info.layout([]) == ((), bytes(np.zeros(1, dtype=np.uintc)))


def test_links_kept_per_structure_take_the_delays_names_and_gains_of_each_call(built_fmus, tmp_path):
    """resolve_links' kept links: a delay expression evaluated over each call's names, a changed gain or a
    -0.0 offset (equal to 0.0, other bits) is another structure, and a delay problem is reported in full."""
    import math

    import pytest

    from cosim.describe.scenario import load
    from cosim.errors import UserError
    from cosim.fmi.unit import ModelInfo
    from cosim.run.coupling import wiring

    def links(delay: str, names: dict, gain: str = "1e-3", offset: str = "0.0"):
        path = tmp_path / "l.toml"
        path.write_text(LOOP.replace("DELAY", f"delay = {delay}").replace("gain = 1e-3\n[[", f"gain = {gain}\n"
                                                                           f"offset = {offset}\n[[", 1))
        system = load(path)
        infos = {n: ModelInfo.read(built_fmus["QuarterCarTire"]) for n in system.components}
        return wiring.resolve_links(system, infos, names)

    wiring._LINKS.clear()
    first, problems = links('"2 * lag"', {"lag": 1e-3})
    assert not problems and [ln.delay for ln in first] == [0.0, 2e-3] and len(wiring._LINKS) == 1
    again, _ = links('"2 * lag"', {"lag": 4e-3})  # kept structure, new names
    assert [ln.delay for ln in again] == [0.0, 8e-3] and again[0] is not first[0] and len(wiring._LINKS) == 1
    bad, problems = links('"2 * lag"', {"lag": -1.0})
    assert problems == ["connection b.force -> a.x_top: delay -2.0 s must be finite and >= 0"]
    with pytest.raises(UserError, match="unknown name 'lag'"):
        links('"2 * lag"', {})
    gains, _ = links('"2 * lag"', {"lag": 1e-3}, gain="2e-3")
    assert gains[0].gain == 2e-3 and len(wiring._LINKS) == 2
    signed, _ = links('"2 * lag"', {"lag": 1e-3}, offset="-0.0")
    assert math.copysign(1.0, signed[0].offset) == -1.0 and len(wiring._LINKS) == 3
    fresh = wiring._resolve_links(load(tmp_path / "l.toml"), {n: ModelInfo.read(built_fmus["QuarterCarTire"])
                                                               for n in ("a", "b")}, {"lag": 1e-3})[0]
    assert [vars(a) for a in fresh] == [vars(b) for b in signed]
