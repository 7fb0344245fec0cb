"""Specialisation of the traced equations on their static conditions (cosim_units.pycode): a ``m.where`` on
choices and fixed parameters computes only its chosen branch, in the Python runtime (one compiled variant per
key) and in the generated C (if blocks). Checked against the full equations (every branch computed, the
behaviour before specialisation): the same bits for every non-default option of the tractor-semitrailer's road
and spring-damper units, each option still changing the result; both runtimes' FMUs give the same bits; a
tunable parameter set during the run still takes effect."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from cosim_units import primitives
from cosim_units.description import trace_unit
from cosim_units.pycode import Specialised, _compile, source

ROOT = Path(__file__).resolve().parents[1]


def unit_class(module: str, name: str):
    path = ROOT / "models" / "tractor_semitrailer" / f"{module}.py"
    spec = importlib.util.spec_from_file_location(f"_test_special_{module}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return getattr(mod, name)


def _tables(tmp_path: Path) -> tuple[str, str, str]:
    """A road height table and spring / damper force tables (CSV: x, y), SI units (m, N; m/s, N)."""
    road, spring, damper = tmp_path / "road.csv", tmp_path / "spring.csv", tmp_path / "damper.csv"
    s = np.linspace(0.0, 200.0, 81)
    road.write_text("".join(f"{a!r},{0.01 * math.sin(0.3 * a)!r}\n" for a in s.tolist()))
    d = np.linspace(-0.1, 0.1, 41)
    spring.write_text("".join(f"{a!r},{3e5 * a + 4e8 * a ** 3!r}\n" for a in d.tolist()))
    v = np.linspace(-1.0, 1.0, 41)
    damper.write_text("".join(f"{a!r},{1e4 * a - 2e3 * a ** 3!r}\n" for a in v.tolist()))
    return str(road), str(spring), str(damper)


ROAD_CASES = [{}, {"kind": "parabola", "strip_width": 0.5, "concave": "up"},
              {"kind": "polynomial", "coefficients": "0.01, -0.002, 0.003", "basis": "chebyshev", "length": 50.0},
              {"kind": "table", "table_file": "@road", "interpolation": "pchip", "periodic": 1.0},
              {"kind": "iso8608", "road_class": "D", "length": 100.0}, {"kind": "bump", "bump_start": 0.2},
              {"contact_length": 0.3}, {"fade_in": 5.0}, {"kind": "bump", "bump_start": 0.2, "contact_length": 0.3,
                                                          "fade_in": 2.0}]
ELEMENT_CASES = [{}, {"spring": "polynomial", "spring_coefficients": "0, 0, 0, 4e8"},
                 {"spring": "table", "spring_table": "@spring"},
                 {"spring": "table", "spring_table": "@spring", "table_interpolation": "pchip"},
                 {"bump_gap": 0.01, "bump_stiffness": 2e6}, {"damper": "digressive", "knee_velocity": 0.05,
                                                             "high_damping": 5e3},
                 {"damper": "table", "damper_table": "@damper"}, {"friction": 300.0, "friction_velocity": 0.01},
                 {"liftoff": 1.0, "preload": 500.0}]


def _setting(cls, case: dict, files: dict[str, str]) -> tuple[list, list, list]:
    """(r, C, T) of the compiled equations for ``case`` over the unit's start values (tables built)."""
    spec = cls.spec()
    names = [v.name for v in spec.reals]
    r = [v.start if v.kind != "output" else 0.0 for v in spec.reals]
    strings = {v.name: str(v.start) for v in spec.strings}
    for name, value in case.items():
        value = files.get(value, value) if isinstance(value, str) else value
        if name in strings:
            strings[name] = value
        else:
            r[names.index(name)] = float(value)
    c = [float(v.choices.index(strings[v.name])) if v.kind == "choice" else 0.0 for v in spec.strings]
    p = {**{n: r[i] for i, n in enumerate(names)}, **strings}
    t = [primitives.BUILDERS[tab.builder](*[p[a] for a in tab.args], resources="") for tab in spec.tables]
    return r, c, t


def _compare(cls, cases: list[dict], files: dict[str, str], inputs) -> None:
    """Each case: the specialised variant's outputs are the full equations' bit for bit at every input row;
    each non-default case differs from the default somewhere."""
    ug = trace_unit(cls)
    full, _ = _compile(source(ug), "full", "_outputs", "_derivs")
    special = Specialised(ug)
    results = []
    for case in cases:
        r, c, t = _setting(cls, case, files)
        fn, _ = special.variant(special.key(r, c))
        got = []
        for row in inputs:
            a, b = list(r), list(r)
            row(a)
            row(b)
            full(a, [], row.time, c, t)
            fn(b, [], row.time, c, t)
            outs = [a[i] for i in ug.outputs]
            assert [x.hex() for x in outs] == [b[i].hex() for i in ug.outputs], (cls.__name__, case)
            got.append(outs)
        results.append(np.array(got))
    for case, res in zip(cases[1:], results[1:]):
        assert not np.array_equal(res, results[0]), (cls.__name__, case, "option without effect")


class _Row:
    """Inputs of one evaluation: ``values`` by real index, at ``time`` (s)."""

    def __init__(self, values: dict[int, float], time: float) -> None:
        self.values, self.time = values, time

    def __call__(self, r: list) -> None:
        for i, v in self.values.items():
            r[i] = v


def test_road_variants_give_the_full_equations_bits(tmp_path) -> None:
    """TsRoad, every profile kind, enveloping and fade-in: 60 times over 0-3 s, all 8 outputs identical bits
    (float.hex) to the unspecialised equations, and each option changes them. The default variant computes
    the sine at 3 centre points only: under 10 % of the full equations' lines (1439 -> 69 measured)."""
    cls = unit_class("ts_road", "TsRoad")
    road, _, _ = _tables(tmp_path)
    rows = [_Row({}, t) for t in np.linspace(0.0, 3.0, 60).tolist()]
    _compare(cls, ROAD_CASES, {"@road": road}, rows)
    ug = trace_unit(cls)
    special = Specialised(ug)
    r, c, _ = _setting(cls, {}, {})
    outcome = dict(zip(special.conditions, special.key(r, c)))
    assert source(ug, outcome).count("\n") < 0.1 * source(ug).count("\n")


def test_element_variants_give_the_full_equations_bits(tmp_path) -> None:
    """TsFrontSuspension, every spring / damper choice, pchip, bump stop, friction and lift-off: 200 random
    states of the two bodies, all outputs identical bits to the unspecialised equations, each option effective."""
    cls = unit_class("ts_front_suspension", "TsFrontSuspension")
    _, spring, damper = _tables(tmp_path)
    names = [v.name for v in cls.spec().reals]
    idx = [names.index(n) for n in ("x_top", "x_bottom", "v_top", "v_bottom")]
    rng = np.random.default_rng(5)
    rows = [_Row(dict(zip(idx, row)), 0.0) for row in (rng.standard_normal((200, 4)) * [0.03, 0.03, 0.3, 0.3])
            .tolist()]
    _compare(cls, ELEMENT_CASES, {"@spring": spring, "@damper": damper}, rows)


def _road_run(path: str, case: dict, steps: int, static_at: int | None = None) -> np.ndarray:
    """Outputs of the road FMU (fmpy) after each of ``steps`` 1 ms steps; ``static_at``: the step at which the
    tunable ``static`` is set to 1 (rates 0)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="special")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in case.items():
        if isinstance(value, str):
            fmu.setString([vr[name]], [value])
        else:
            fmu.setReal([vr[name]], [float(value)])
    fmu.exitInitializationMode()
    got = []
    for i in range(steps):
        if i == static_at:
            fmu.setReal([vr["static"]], [1.0])
        fmu.doStep(i * 1e-3, 1e-3)
        got.append(fmu.getReal(outs))
    fmu.terminate()
    fmu.freeInstance()
    return np.array(got)


@pytest.mark.parametrize("case", ROAD_CASES[1:], ids=lambda c: ",".join(c))
def test_road_options_both_runtimes_same_bits(built_fmus, native_fmus, tmp_path, case) -> None:
    """The road FMU with each non-default option: pythonfmu and native give identical outputs over 100 steps
    of 1 ms, different from the default's; the tunable ``static`` set at step 50 zeroes the rates from there
    (a tunable parameter is not specialised on)."""
    road, _, _ = _tables(tmp_path)
    case = {k: (road if v == "@road" else v) for k, v in case.items()}
    py = _road_run(str(built_fmus["TsRoad"]), case, 100, static_at=50)
    nat = _road_run(str(native_fmus["TsRoad"]), case, 100, static_at=50)
    assert np.array_equal(py, nat), case
    default = _road_run(str(native_fmus["TsRoad"]), {}, 100, static_at=50)
    assert not np.array_equal(nat, default), case
    rates = [1, 3, 5]  # front_v, rear_v, trailer_v (outputs in declaration order)
    assert np.all(nat[50:, rates] == 0.0) and np.any(nat[:50, rates] != 0.0), case
