"""The compiled loop's direct path (src/cosim/build/native/cosim_direct.h): the blocks of cosim's own native units
move their Reals on the unit's own memory with fmi2GetReal's / fmi2SetReal's operations; every other block (a
third-party FMU beside them, a block the unit refuses, ``COSIM_DIRECT=0``) takes the FMI call. Results keep every
bit against the FMI calls and the Python loop; refusals and failures report what the FMI calls report."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from cosim.describe.scenario import load
from cosim.errors import FmuError
from cosim.fmi.unit import Unit
from cosim.run import fastloop
from cosim.run.coupling.wiring import Link, Wiring
from cosim.run.execution import Execution
from tests.shared import reference_fmu

pytestmark = pytest.mark.skipif(fastloop.load() is None, reason="compiled loop unavailable (no gcc)")


def _run(monkeypatch, scenario, direct: str, fast: str = "1", **options):
    """(frame, per FastRunner its blocks as (unit, kind, direct)) of one run of ``scenario``."""
    monkeypatch.setenv("COSIM_DIRECT", direct)
    monkeypatch.setenv("COSIM_FASTLOOP", fast)
    seen = []
    real = fastloop.FastRunner.__init__

    def spy(self, ex, n, *structure):
        real(self, ex, n, *structure)
        ops = ex.wiring.plan.ops
        blocks = [(op.block.unit.name, op.kind, bool(c.direct)) for op, c in zip(ops, self._cops)]
        blocks += [(e.block.unit.name, "rate", bool(c.direct)) for e, c in zip(self.ext.entries, self._crates)]
        seen.append(blocks)

    monkeypatch.setattr(fastloop.FastRunner, "__init__", spy)
    with Execution(load(scenario), runtime="native", **options) as ex:
        ex.initialize()
        ex.run()
        return ex.result(), seen


def _same(a, b) -> None:
    assert list(a.columns) == list(b.columns)
    assert a.index.values.tobytes() == b.index.values.tobytes()
    assert a.values.tobytes() == b.values.tobytes()


@pytest.mark.parametrize("step", [1e-3, 2e-3])
def test_tractor_direct_path_keeps_every_bit(monkeypatch, step):
    """The tractor (hinge trials, rate inputs, power bonds): every exchange block and rate input direct, the
    results the FMI calls' and the Python loop's, bit for bit, the power columns and checks included."""
    opts = {"stop_time": 0.3, "step": step, "power": True}
    with monkeypatch.context() as m:
        direct, seen = _run(m, "tractor-semitrailer", "1", **opts)
    with monkeypatch.context() as m:
        plain, seen_plain = _run(m, "tractor-semitrailer", "0", **opts)
    with monkeypatch.context() as m:
        python, _ = _run(m, "tractor-semitrailer", "1", fast="0", **opts)
    assert len(seen) == 1 and len(seen[0]) == 23 + 5 and all(d for _, _, d in seen[0])
    assert not any(d for _, _, d in seen_plain[0])
    assert direct.attrs["checks"] == plain.attrs["checks"] == python.attrs["checks"]
    _same(direct, plain)
    _same(direct, python)


def _mixed(folder):
    """A native mass driving the FMI 2.0 Reference FMU Feedthrough (third-party), which drives a native spring-mass
    whose force acts back on the mass: 0.5 s at 1 ms, first-order rate extrapolation."""
    (folder / "Feedthrough2.fmu").write_bytes(reference_fmu(2, "Feedthrough").read_bytes())
    path = folder / "mixed.toml"
    path.write_text("""name = "mixed"
outputs = ["mass1.x", "mass1.v", "mass2.x", "mass2.f", "ft.Float64_continuous_output"]
[experiment]
stop_time = 0.5
step = 1e-3
extrapolation = 1
[components.mass1]
fmu = "SignalMass.fmu"
parameters = { m = 1.0, k = 100.0, c = 0.2, v0 = 0.5 }
[components.ft]
fmu = "Feedthrough2.fmu"
[components.mass2]
fmu = "SignalSpringMass.fmu"
parameters = { m = 2.0, k = 150.0, c = 0.3, kc = 40.0 }
[[connections]]
from = "mass1.v"
to = "ft.Float64_continuous_input"
[[connections]]
from = "ft.Float64_continuous_output"
to = "mass2.v_in"
[[connections]]
from = "mass2.f"
to = "mass1.f"
""")
    return path


def test_third_party_fmu_beside_takes_the_fmi_calls(monkeypatch, tmp_path):
    """In one run, the Reference FMU's blocks take fmi2GetReal / fmi2SetReal and the native units' blocks the
    direct path; the same bits as every block on its FMI call and as the Python loop. The Feedthrough passes its
    input through, so its output is the mass's velocity of the same exchange, exactly."""
    path = _mixed(tmp_path)
    with monkeypatch.context() as m:
        direct, seen = _run(m, path, "1", discard="fail")
    with monkeypatch.context() as m:
        plain, _ = _run(m, path, "0", discard="fail")
    with monkeypatch.context() as m:
        python, _ = _run(m, path, "1", fast="0", discard="fail")
    assert len(seen) == 1
    by_unit = {(u, k): d for u, k, d in seen[0]}
    assert by_unit[("ft", "get")] is False and by_unit[("ft", "set")] is False
    assert all(d for (u, _), d in by_unit.items() if u != "ft") and len(by_unit) >= 5
    _same(direct, plain)
    _same(direct, python)
    # Feedthrough's output is its input, the mass's velocity got in the same exchange: equal bits in every row
    assert direct["ft.Float64_continuous_output"].values.tobytes() == direct["mass1.v"].values.tobytes()
    assert abs(direct["mass1.x"].iloc[-1]) < 0.05  # damped by the coupling spring from 0.5 m/s: |x| well under 5 cm


def _native(native_fmus, name: str) -> Unit:
    u = Unit(native_fmus[name], name.lower())
    u.setup(0.0, 1.0, None)
    u.enter_initialization()
    return u


def _block_of(lib, unit: Unit, names: list[str], for_set: bool):
    """(accepted, Real indices, output groups) of cosim_direct_block for ``names`` of ``unit``."""
    block = unit.block(names)
    room = (ctypes.c_char * lib.cosim_direct_size())()
    index, need = np.full(len(names), -1, dtype=np.int64), ctypes.c_int64(-1)
    sym = lib.cosim_direct_find(unit.c_function(unit.fmi.set_real if for_set else unit.fmi.get_real))
    if not sym:  # not one of cosim's own native units
        return None, index, need.value
    ok = lib.cosim_direct_block(sym, unit.c_instance, int(for_set), block.vr_address, len(names), room,
                                index.ctypes.data, ctypes.byref(need))
    return ok, index, need.value


def test_refused_blocks_keep_the_fmi_call(native_fmus):
    """A native unit accepts gets of any Real and sets of its inputs only (an output, a fixed parameter: refused);
    a third-party FMU has no direct path. The indices are the value references minus one."""
    lib = fastloop.load()
    u = _native(native_fmus, "SignalSpringMass")
    ref = Unit(reference_fmu(2, "Feedthrough"), "ft")
    try:
        vr = {v.name: v.vr for v in u.info.variables.values()} if hasattr(u.info, "variables") else None
        ok, index, need = _block_of(lib, u, ["x", "f"], for_set=False)
        assert ok == 1 and need >= 1
        if vr:
            assert list(index) == [vr["x"] - 1, vr["f"] - 1]
        assert _block_of(lib, u, ["v_in"], for_set=True)[0] == 1
        assert _block_of(lib, u, ["f"], for_set=True)[0] == 0   # an output
        assert _block_of(lib, u, ["m"], for_set=True)[0] == 0   # a fixed parameter
        ref.setup(0.0, 1.0, None)
        assert _block_of(lib, ref, ["Float64_continuous_output"], for_set=False)[0] is None  # no cosim_direct_v1
    finally:
        u.free()
        ref.free()


def test_refused_set_reports_what_the_fmi_call_reports(monkeypatch, native_fmus):
    """A link into an output (which the pre-run checks would reject): with the compiled loop's tables the get is
    direct and the set, refused by the unit, takes fmi2SetReal, which stops the exchange with the unit's message;
    the Python plan raises the FmuError of that message."""
    lib = fastloop.load()
    monkeypatch.setenv("COSIM_FASTLOOP", "0")
    units = {n: Unit(native_fmus["SignalSpringMass"], n) for n in ("a", "b")}
    try:
        for u in units.values():
            u.setup(0.0, 1.0, None)
            u.enter_initialization()
            u.exit_initialization()
        wiring = Wiring(units, [Link(("a", "f"), ("b", "f"))], [("b", "f")])
        with pytest.raises(FmuError) as info:
            wiring.exchange(0.0)
        ops = wiring.plan.ops
        cops, keep = (fastloop._COp * len(ops))(), []
        for c, op in zip(cops, ops):
            fastloop._fill_op(c, op, keep, direct=True)
        assert [bool(c.direct) for c in cops] == [op.kind == "get" for op in ops]  # the set refused
        refused = next(j for j, op in enumerate(ops) if op.kind == "set")
        values = np.zeros(max(1, wiring.values.size))
        ctx = fastloop._CCtx(ops=ctypes.addressof(cops), n_ops=len(ops), values=values.ctypes.data,
                             n_values=values.size, loops=0)
        res = fastloop._CResult()
        lib.cosim_exchange(ctx, 0.0, res)
        assert (res.where, res.index, res.status) == (fastloop.FAILED_EXCHANGE, refused, 3)
        assert "is an output and cannot be set" in units["b"].messages[-1]
        assert units["b"].messages[-1].split("] ", 1)[-1] in str(info.value)
    finally:
        for u in units.values():
            u.free()


def test_failed_direct_get_reports_what_the_fmi_call_reports(native_fmus):
    """A get on the direct path whose output evaluation fails (in initialization, a fixed parameter out of its
    range: the unit's parameter check) stops the compiled exchange with fmi2Error and the unit's logged message,
    exactly as the same op on fmi2GetReal does."""
    lib = fastloop.load()
    seen = []
    for direct in (True, False):
        units = {n: _native(native_fmus, "SignalSpringMass") for n in ("a", "b")}
        try:
            units["a"].set_value("kc", -5.0)  # the coupling stiffness has min 0
            wiring = Wiring(units, [Link(("a", "f"), ("b", "v_in"))], [("b", "f")])
            op = next(o for o in wiring.plan.ops if o.kind == "get" and o.block.unit is units["a"])
            c, keep = fastloop._COp(), []
            fastloop._fill_op(c, op, keep, direct=direct)
            assert bool(c.direct) == direct
            values = np.zeros(max(1, wiring.values.size))
            ctx = fastloop._CCtx(ops=ctypes.addressof(c), n_ops=1, values=values.ctypes.data, n_values=values.size,
                                 loops=0)
            res = fastloop._CResult()
            before = units["a"].errors_logged
            lib.cosim_exchange(ctx, 0.0, res)
            seen.append((res.where, res.status, units["a"].errors_logged - before, units["a"].messages[-1]))
        finally:
            for u in units.values():
                u.free()
    assert seen[0] == seen[1]
    assert seen[0][:3] == (fastloop.FAILED_EXCHANGE, 3, 1) and "kc must be >= 0" in seen[0][3]


def _pairs(folder, n: int):
    """n pairs of native SignalMass / SignalSpringMass instances (two libraries, n instances of each, whose
    blocks have the same value references), 0.2 s at 1 ms, Jacobi with first-order extrapolation."""
    lines = ['name = "pairs"', "[experiment]", "stop_time = 0.2", "step = 1e-3", "extrapolation = 1"]
    for i in range(n):
        lines += [f"[components.a{i}]", 'fmu = "SignalMass.fmu"',
                  f"parameters = {{ m = 1.0, k = 10.0, x0 = {0.01 * (i + 1)} }}",
                  f"[components.b{i}]", 'fmu = "SignalSpringMass.fmu"',
                  f"parameters = {{ m = 2.0, k = 5.0, kc = {3.0 + i} }}"]
        lines += ["[[connections]]", f'from = "a{i}.v"', f'to = "b{i}.v_in"',
                  "[[connections]]", f'from = "b{i}.f"', f'to = "a{i}.f"']
    path = folder / f"pairs{n}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_several_instances_of_one_unit_share_a_block_answer_across_runs(monkeypatch, tmp_path, native_fmus):
    """Three instances of each of two native units, run three times in one process (new instances, addresses
    reused): the blocks with the same value references share one kept answer, which a later instance's fill must
    not replace (the C blocks of the earlier ones point at its index array: a replaced one was freed, and the runs
    read freed memory; this crashed the random systems of tests/test_properties.py). Each run direct, bit for bit
    the run with the FMI calls; beside it one pair and two pairs."""
    for name in ("SignalMass", "SignalSpringMass"):
        (tmp_path / f"{name}.fmu").write_bytes(native_fmus[name].read_bytes())
    for n in (3, 1, 2):
        path = _pairs(tmp_path, n)
        with monkeypatch.context() as m:
            plain, seen_plain = _run(m, str(path), "0")
        for _ in range(3):
            with monkeypatch.context() as m:
                direct, seen = _run(m, str(path), "1")
            assert all(d for _, _, d in seen[0]) and not any(d for _, _, d in seen_plain[0])
            _same(direct, plain)
