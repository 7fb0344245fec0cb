"""The native units' exact integrator keeps the propagators (the matrix exponential of A h) it computed, per library
and (A, h) bits, for later instances (template.c: cs_prop_take / cs_prop_put): a copy must have the bits of the
computation, and a changed parameter (another A) or step (another h) must be computed anew. The references come
from fresh processes, where nothing is kept yet."""

from __future__ import annotations

import hashlib
import subprocess
import sys

import numpy as np

import cosim

RUN = ("import hashlib, sys, numpy as np, cosim\n"
       "df = cosim.simulate('tractor-semitrailer', stop_time=0.02, step=float(sys.argv[2]), runtime='native',\n"
       "                    parameters={'trailer.m': float(sys.argv[1])}, progress=False)\n"
       "print(hashlib.sha1(np.ascontiguousarray(df.to_numpy(dtype=np.float64))).hexdigest())\n")


def _digest(m: float, step: float) -> str:
    df = cosim.simulate("tractor-semitrailer", stop_time=0.02, step=step, runtime="native",
                        parameters={"trailer.m": m}, progress=False)
    return hashlib.sha1(np.ascontiguousarray(df.to_numpy(dtype=np.float64))).hexdigest()


def _fresh(m: float, step: float) -> str:
    """The digest in a new process: its propagators computed, none kept before."""
    out = subprocess.run([sys.executable, "-c", RUN, repr(m), repr(step)], capture_output=True, text=True,
                         check=True)
    return out.stdout.split()[-1]


def test_kept_propagators_are_the_computed_bits_and_follow_a_changed_parameter_and_step(native_fmus):
    cases = [(10000.0, 1e-3), (12000.0, 1e-3), (10000.0, 2e-3)]
    fresh = {case: _fresh(*case) for case in cases}
    assert len(set(fresh.values())) == 3  # the mass and the step change the result
    for _ in range(2):  # the second round copies every propagator kept by the first
        for case in cases:
            assert _digest(*case) == fresh[case]
