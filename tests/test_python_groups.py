"""Output groups of the Python runtime (cosim_units.form.FormUnit, cosim_units.pycode.output_groups): a unit's
outputs are computed per group (those reading no input, the others), each only when read and out of date; a
set invalidates the groups reading what it changes, a step those reading the states or the time, a restored
FMU state every group. Checked through the real pythonfmu FMUs (fmpy, in a child process) against an
independent reference: after every read, the unit's own ``outputs`` function as written (no tracing, no groups,
no specialisation) on the values the instance holds then. A stale group (a missed invalidation, or a read the
grouping did not see) shows as a difference, in any unit; the native-runtime counterpart is
test_native.py::test_outputs_after_any_call_sequence_are_the_python_runtimes_bits."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import call_sequences
import pytest

SEQUENCE = textwrap.dedent("""
    import gc, json, sys
    sys.path.insert(0, sys.argv[1])
    from call_sequences import run_random_calls
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    out = {}
    for path in sys.argv[2:]:
        md = read_model_description(path)
        reals = [v for v in md.modelVariables if v.type == 'Real']
        ins = [v.valueReference for v in reals if v.causality == 'input' or v.variability == 'tunable']
        outs = [v.valueReference for v in reals if v.causality == 'output']
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName='groups')
        fmu.instantiate(); fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode(); fmu.exitInitializationMode()
        (slave,) = [o for o in gc.get_objects() if type(o).__name__ == md.modelName and hasattr(o, '_groups')]
        form = sys.modules[next(c for c in type(slave).__mro__ if c.__name__ == 'FormUnit').__module__]
        spec = slave._spec
        state_of = {s.name: k for k, s in enumerate(spec.states)}

        def reference(vrs):
            # an input or parameter: the value last set; an output: the unit's own functions as written, on the
            # values the instance holds now
            got = slave.outputs(slave._values(slave._x, slave._r, slave.time), form.MATH)
            row = []
            for vr in vrs:
                var = spec.reals[vr - form.REAL_VR0]
                if var.kind != 'output':
                    row.append(now[vr])
                else:
                    row.append(slave._x[state_of[var.state]] if var.state else float(got[var.name]))
            return [x.hex() for x in row]

        now = {v.valueReference: float(v.start) for v in reals if v.valueReference in ins}
        res = {'reads': 0, 'differ': [], 'distinct': set(), 'groups': slave._groups.all}

        def read(k, vrs, values):
            got, want = [x.hex() for x in values], reference(vrs)
            res['reads'] += 1
            res['distinct'].add(tuple(got))
            if got != want:
                res['differ'].append([k, vrs, got, want])

        run_random_calls(fmu, ins, outs, now, 11, read)
        res['distinct'] = len(res['distinct'])
        res['differ'] = res['differ'][:3]
        out[md.modelName] = res
        fmu.terminate(); fmu.freeInstance()
    print(json.dumps(out))
""")

# two groups and exact states; stateless, one group a step leaves valid; the time and a tunable parameter; two
# groups without states; two groups, RK4 and rate inputs
MODELS = ["TsTractor", "TsFrontTire", "TsRoad", "TsGround", "TriplePendulumLinkMid"]


@pytest.fixture(scope="module")
def sequences(built_fmus) -> dict:
    res = subprocess.run([sys.executable, "-c", SEQUENCE, call_sequences.FOLDER, *(str(built_fmus[m]) for m in MODELS)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("model", MODELS)
def test_grouped_outputs_are_the_unit_functions_bits_after_any_call_sequence(sequences, model):
    """400 random calls (inputs and tunable parameters set to new values, the same values or signed zeros;
    outputs and inputs read in random subsets; steps; states saved and restored): every output read gives the
    bits of the unit's own ``outputs`` on the instance's current values, every input the bits last set
    (float.hex), and the values do change."""
    got = sequences[model]
    assert got["differ"] == [], got["differ"]
    assert got["reads"] > 100 and got["distinct"] > 50, got


def test_the_sequences_cover_one_and_two_groups(sequences):
    """Beside the tested path: units with one group (bit mask 1) and with two (3) are among those checked."""
    assert {sequences[m]["groups"] for m in MODELS} == {1, 3}


def test_bundled_units_trace_tables_and_propagators_once_per_process():
    """cosim_units.shared: a second pythonfmu tractor call in the process (its modules imported again) finds every
    unit's compiled equations and the exact steps of the first call (no entry added) and gives the first call's
    bits; the caches are keyed by the bundled package's content-hashed name."""
    import cosim

    par = {"road.kind": "iso8608", "road.length": 200.0}
    first = cosim.simulate("tractor-semitrailer", stop_time=0.02, parameters=par, runtime="python", progress=False)
    reg = sys.modules["_cosim_units_shared"]
    sizes = {key: len(store) for key, store in reg.caches.items()}
    kinds = {kind for _, kind in sizes}
    assert {"compiled", "exact"} <= kinds, sizes
    assert sum(n for (_, kind), n in sizes.items() if kind == "compiled") >= 12
    assert all(package.startswith("cosim_units_") and len(package) == len("cosim_units_") + 12
               for package, _ in sizes)
    again = cosim.simulate("tractor-semitrailer", stop_time=0.02, parameters=par, runtime="python", progress=False)
    assert {key: len(store) for key, store in reg.caches.items()} == sizes
    assert first.equals(again) and first.shape[0] == 21


def test_remember_keeps_the_newest_entries():
    from cosim_units.shared import remember

    store: dict = {}
    for k in range(6):
        remember(store, k, k * k, 4)
    assert store == {2: 4, 3: 9, 4: 16, 5: 25}
