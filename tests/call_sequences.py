"""One random FMI 2.0 call sequence, shared by the tests that check cached outputs after any call order.

Run in a child process on an fmpy ``FMU2Slave`` (tests/test_native.py: native against pythonfmu bits;
tests/test_python_groups.py: the Python runtime's output groups against the unit's own functions). A child
script imports it after ``sys.path.insert(0, <this folder>)``; ``FOLDER`` is the folder to pass.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from pathlib import Path

FOLDER = str(Path(__file__).resolve().parent)


def run_random_calls(fmu, ins: list[int], outs: list[int], now: dict[int, float], seed: int,
                     read: Callable[[int, list[int], list[float]], None], n: int = 400, dt: float = 1e-3) -> None:
    """``n`` random calls on an initialized ``fmu``: 35 % set some of ``ins`` (new values in [-50, 50], the
    values held again, or a signed zero), 35 % get a random subset of ``outs + ins`` and pass it to
    ``read(k, vrs, values)``, 20 % a step of ``dt`` (s), 5 % save a new FMU state (freeing the last), 5 %
    restore the saved one. ``now`` (value reference -> value last set) is kept up to date in place, also
    through a restore, so that ``read`` may compare with it."""
    rng, t, state = random.Random(seed), 0.0, None
    for k in range(n):
        op = rng.random()
        if op < 0.35 and ins:
            vrs = rng.sample(ins, rng.randint(1, len(ins)))
            vals = [rng.choice([now.get(v, 0.0), rng.uniform(-50.0, 50.0), -0.0, 0.0]) for v in vrs]
            fmu.setReal(vrs, vals)
            now.update(zip(vrs, vals))
        elif op < 0.7:
            vrs = rng.sample(outs + ins, rng.randint(1, len(outs)))
            read(k, vrs, fmu.getReal(vrs))
        elif op < 0.9:
            fmu.doStep(t, dt)
            t += dt
        elif op < 0.95 or state is None:
            if state is not None:
                fmu.freeFMUstate(state[0])
            state = (fmu.getFMUstate(), t, dict(now))
        else:
            fmu.setFMUstate(state[0])
            t = state[1]
            now.clear()
            now.update(state[2])
    if state is not None:
        fmu.freeFMUstate(state[0])
