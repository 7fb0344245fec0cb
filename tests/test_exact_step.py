"""The compiled exact step of the Python runtime (cosim_units.pycode.propagation): Phi y + Psi1 b0 + Psi2 (f1 - b0)
as straight-line sums with the propagators' entries as literals, the zero entries left out when every operand is
finite. Checked bit for bit against the loops of the C twin (cs_exact, the Python runtime's loops before the
compiled step) on random operands that include signed zeros, subnormals, huge values, infinities and NaNs."""

from __future__ import annotations

import math
import random

from cosim_units.form import propagators
from cosim_units.pycode import propagation

SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e308, -1e308, math.inf, -math.inf, math.nan, 1.0, -2.5]


def _loops(phi, psi1, psi2, y, b0, f1) -> list[float]:
    """cs_exact's loops: acc = 0.0; acc += Phi[i][j] y[j]; then Psi1 b0; then Psi2 b1, b1 = f1 - b0."""
    b1 = [a - b for a, b in zip(f1, b0)]
    out = []
    for prow, p1row, p2row in zip(phi, psi1, psi2):
        acc = 0.0
        for vec, row in ((y, prow), (b0, p1row), (b1, p2row)):
            for a, b in zip(row, vec):
                acc += a * b
        out.append(acc)
    return out


def _matrices() -> list[list[list[float]]]:
    """A free body (integrator chain: sparse propagators), a damped oscillator pair (dense) and one state."""
    chain = [[1.0 if j == i + 3 else 0.0 for j in range(6)] for i in range(6)]
    osc = [[0.0, 1.0, 0.0, 0.0], [-400.0, -3.0, 50.0, 0.0], [0.0, 0.0, 0.0, 1.0], [60.0, 0.0, -900.0, -0.5]]
    return [chain, osc, [[-2.0]]]


def test_compiled_exact_step_gives_the_loops_bits_for_any_operands():
    """18000 random (y, b0, f1) over three systems and two step sizes (1 ms and twice it): identical float.hex
    of every state; the sparse path is taken (finite operands) and so is the full one (a non-finite operand)."""
    rng = random.Random(23)
    checked = {"finite": 0, "not finite": 0}
    for a in _matrices():
        n = len(a)
        for h in (1e-3, 2e-3):
            phi, psi1, psi2 = propagators(a, h)
            step = propagation(phi, psi1, psi2)
            for _ in range(3000):
                ops = [[rng.choice(SPECIAL) if rng.random() < 0.3 else rng.uniform(-10.0, 10.0) for _ in range(n)]
                       for _ in range(3)]
                got = [x.hex() for x in step(*ops)]
                want = [x.hex() for x in _loops(phi, psi1, psi2, *ops)]
                assert got == want, (a, h, ops)
                finite = all(math.isfinite(v) for vec in ops for v in vec)
                checked["finite" if finite else "not finite"] += 1
    assert min(checked.values()) > 1000, checked
    assert sum(1 for row in propagators(_matrices()[0], 1e-3)[0] for c in row if c == 0.0) > 20  # zeros left out
