"""The native units' hoisted terms (codegen ``_hoisted``, template.c ``cs_hoist``): the nodes reading only numbers,
choices and fixed parameters (and, for the exact integrator's derivatives at x = 0, the states) are computed where
the parameters change, not in every call. A stale hoisted value would give another unit's numbers, so every place
where the fixed parameters or the choice change is run here against a fresh process and the Python runtime.

The tractor body (TsTractor) in two configurations: A ``kinematics`` linear (exact integrator: cs_derivs0) with the
default parameters, B nonlinear (RK4 over cs_derivs) with other mass, inertia, gravity and front suspension. In one
child process through fmpy: two instances A and B stepped in turns; an instance reset (fmi2Reset) from A to B and
back; B's state (deserialized from bytes, and the state object itself) set into the instance running A, and
A's into B's; A at twice the step.
Each must give the bits of the same configuration run alone in a fresh process, and the Python runtime's numbers.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import zipfile

import numpy as np

REL_TOL = 1e-12  # the two runtimes (tests/test_native.py REL_TOL)
A = {"params": {}, "kinematics": "linear"}
B = {"params": {"m": 3500.0, "J": 4200.0, "g": 9.81, "front.kz": 2.0e5, "front.cz": 3.0e3, "max_substep": 2.5e-4},
     "kinematics": "nonlinear"}
INPUTS = {"front.fz": 9000.0, "front.fz_rate": 400.0, "rear.fz": 12000.0, "rear.fx": -300.0,
          "kingpin.fz": -5000.0, "kingpin.fx_rate": 50.0}
OUTPUTS = ["x", "z", "theta", "vx", "vz", "omega", "front.z", "front.az", "kingpin.vz", "kingpin.az", "energy"]

CHILD = textwrap.dedent("""
    import json, math, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path, mode, spec = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins = [vr[n] for n in spec['inputs']]; outs = [vr[n] for n in spec['outputs']]
    folder = extract(path)
    def new(name):
        f = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        f.instantiate()
        return f
    def configure(f, cfg):
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        if cfg['params']:
            f.setReal([vr[n] for n in cfg['params']], list(cfg['params'].values()))
        f.setString([vr['kinematics']], [cfg['kinematics']])
        f.exitInitializationMode()
    def steps(f, k0, n, h):
        rows = []
        for k in range(k0, k0 + n):
            f.setReal(ins, [a * (1.0 + math.sin(0.3 * k)) for a in spec['inputs'].values()])
            f.doStep(k * h, h)
            rows.append([x.hex() for x in f.getReal(outs)])
        return rows
    n, h, out = spec['n'], spec['h'], {}
    if mode == 'alone':  # one configuration, its own process
        f = new('alone'); configure(f, spec['cfg'])
        out['run'] = steps(f, 0, n, spec['h_alone'])
    else:
        a, b = new('a'), new('b')
        configure(a, spec['A']); configure(b, spec['B'])
        ra, rb = [], []
        for k in range(n):  # two instances in turns
            ra += steps(a, k, 1, h); rb += steps(b, k, 1, h)
        out['A_turns'], out['B_turns'] = ra, rb
        a.reset(); configure(a, spec['B']); out['B_reset'] = steps(a, 0, n, h)
        a.reset(); configure(a, spec['A']); out['A_reset'] = steps(a, 0, n, h)
        # a state of the other configuration, set into a running instance (serialized, deserialized)
        a.reset(); configure(a, spec['A']); b.reset(); configure(b, spec['B'])
        steps(a, 0, n // 2, h); steps(b, 0, n // 2, h)
        sa, sb = a.serializeFMUstate(a.getFMUstate()), b.serializeFMUstate(b.getFMUstate())
        a.setFMUstate(a.deSerializeFMUstate(sb)); b.setFMUstate(b.deSerializeFMUstate(sa))
        out['B_state_in_a'] = steps(a, n // 2, n - n // 2, h)
        out['A_state_in_b'] = steps(b, n // 2, n - n // 2, h)
        # the same with the state objects themselves (another instance's saved state, not serialized)
        a.reset(); configure(a, spec['A']); b.reset(); configure(b, spec['B'])
        steps(a, 0, n // 2, h); steps(b, 0, n // 2, h)
        oa, ob = a.getFMUstate(), b.getFMUstate()
        a.setFMUstate(ob); out['B_object_in_a'] = steps(a, n // 2, n - n // 2, h)
        a.setFMUstate(oa); out['A_object_back'] = steps(a, n // 2, n - n // 2, h)
        a.reset(); configure(a, spec['A']); out['A_2h'] = steps(a, 0, n, 2 * h)
        for f in (a, b):
            f.terminate(); f.freeInstance()
    print(json.dumps(out))
""")


def _child(path, mode: str, spec: dict) -> dict:
    res = subprocess.run([sys.executable, "-c", CHILD, str(path), mode, json.dumps(spec)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def _floats(rows: list[list[str]]) -> np.ndarray:
    return np.array([[float.fromhex(x) for x in row] for row in rows])


def test_hoisted_terms_follow_every_parameter_and_choice_change(built_fmus, native_fmus):
    """Native TsTractor: two instances in turns, reset to another configuration, a state of the other
    configuration set (deserialized) into a running instance, twice the step: the bits of the same configuration
    alone in a fresh process, and within REL_TOL of the Python runtime (pythonfmu)."""
    n, h = 40, 1e-3
    spec = {"inputs": INPUTS, "outputs": OUTPUTS, "n": n, "h": h, "A": A, "B": B}
    mixed = _child(native_fmus["TsTractor"], "mixed", spec)
    alone = {}
    for runtime, path in (("native", native_fmus["TsTractor"]), ("python", built_fmus["TsTractor"])):
        for name, cfg, step in (("A", A, h), ("B", B, h), ("A_2h", A, 2 * h)):
            alone[runtime, name] = _child(path, "alone", {**spec, "cfg": cfg, "h_alone": step})["run"]
    nat = {name: alone["native", name] for name in ("A", "B", "A_2h")}
    assert mixed["A_turns"] == mixed["A_reset"] == nat["A"]
    assert mixed["B_turns"] == mixed["B_reset"] == nat["B"]
    assert mixed["B_state_in_a"] == nat["B"][n // 2:]
    assert mixed["A_state_in_b"] == nat["A"][n // 2:]
    assert mixed["B_object_in_a"] == nat["B"][n // 2:] and mixed["A_object_back"] == nat["A"][n // 2:]
    assert mixed["A_2h"] == nat["A_2h"]
    assert nat["A"] != nat["B"] and nat["A"] != nat["A_2h"]  # the configurations do differ
    for name in ("A", "B", "A_2h"):
        py, na = _floats(alone["python", name]), _floats(nat[name])
        scale = np.abs(py).max(axis=0)
        assert np.all(np.abs(py - na) <= REL_TOL * np.where(scale > 0, scale, 1.0)), name


def test_generated_unit_reads_hoisted_terms(native_fmus):
    """The generated TsTractor source reads hoisted terms in its outputs and both derivative functions, more in
    the derivatives at x = 0 (the terms of the states too), and cs_hoist_values reads no table."""
    with zipfile.ZipFile(native_fmus["TsTractor"]) as z:
        src = z.read("sources/model.c").decode()
    hoist = src[src.index("static void cs_hoist_values"):src.index("static void cs_outputs")]
    assert "M->hv[" in hoist and "M->tables" not in hoist
    body = src[src.index("static void cs_outputs"):src.index("static int cs_integrator_of")]
    outputs = body[:body.index("static void cs_derivs(")]
    derivs = body[body.index("static void cs_derivs("):body.index("static void cs_derivs0")]
    derivs0 = body[body.index("static void cs_derivs0"):]
    assert all("M->hv[" in part for part in (outputs, derivs, derivs0))
    assert derivs0.count("M->hv[") > derivs.count("M->hv[")
