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
