"""The balloon chain in the x-z plane (x horizontal, z up from the balloon centre's float point, m) displaced
by the x-z pendulation and bounce mode shapes, for the modes report's animated mode shapes
(``cosim modes balloon --html``).

Shape coordinates :data:`XZ` = (x, z, pitch1, pitch2, pitch3) of the Lagrangian (reference.COORDS, roll and
yaw 0). Drawn with the exact kinematics of (3-3): bob i (1 load bar, 2 package, 3 gondola) at
c_i = c_{i-1} - r_i (sin pitch_i, cos pitch_i), c_0 = (x, z) the balloon centre; the balloon a circle of its
radius r0 about c_0, cable 1 leaving it at c_0 - r0 (sin pitch1, cos pitch1) (the balloon turns with cable 1,
(3-1)). The shapes are the eigenvectors of the x-z pendulation block (x, pitch1..3) and of the bounce block
(z) of reference.matrices, scaled so the point (balloon centre or bob) that moves most moves 1 m.
"""

from __future__ import annotations

import math

import numpy as np

from . import reference as ref

XZ = ("x", "z", "pitch1", "pitch2", "pitch3")
SEGMENTS = 48  # of the balloon's circle


def draw(p: ref.BalloonParams, shape) -> list[tuple[list[float], list[float]]]:
    """Polylines (xs, zs) (m): the balloon's circle, then the chain attachment -> load bar -> package ->
    gondola, at ``shape`` = (x, z, pitch1, pitch2, pitch3) (m, m, rad, rad, rad)."""
    x, z, *pitch = (float(v) for v in shape)
    r0 = float(p.derived["radius"])
    circle = ([x + r0 * math.cos(2 * math.pi * k / SEGMENTS) for k in range(SEGMENTS + 1)],
              [z + r0 * math.sin(2 * math.pi * k / SEGMENTS) for k in range(SEGMENTS + 1)])
    xs, zs = [x - r0 * math.sin(pitch[0])], [z - r0 * math.cos(pitch[0])]
    cx, cz = x, z
    for r, th in zip(p.cables, pitch):  # (3-3)
        cx, cz = cx - r * math.sin(th), cz - r * math.cos(th)
        xs.append(cx)
        zs.append(cz)
    return [circle, (xs, zs)]


def _points(p: ref.BalloonParams, q: np.ndarray) -> np.ndarray:
    """Linear displacements (dx of c_0..c_3, dz of c_0) of shape q over XZ: the scale of a drawn shape."""
    dx = [q[0]]
    for r, th in zip(p.cables, q[2:]):
        dx.append(dx[-1] - r * th)
    return np.array([*dx, q[1]])


def shapes(p: ref.BalloonParams, second: bool = False, held: bool = False) -> dict[str, np.ndarray]:
    """Complex shapes over XZ by mode label (reference._classify's labels): "pendulation x-z k" (k-th
    oscillatory root by |lambda|, "(balloon held)" appended when held) and, for the free balloon, "bounce";
    scaled so the largest linear point displacement (:func:`_points`) is 1 (m), real there."""
    mass, damp, stiff = ref.matrices(p, second, held)
    out = {}
    for block in ("pendulation x-z", "bounce"):
        names = [n for n in ref.BLOCKS[block] if not (held and n in ("x", "y", "z"))]
        if not names:
            continue
        idx = [ref.COORDS.index(n) for n in names]
        mb, cb, kb = (a[np.ix_(idx, idx)] for a in (mass, damp, stiff))
        n = len(idx)
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(mb, kb), -np.linalg.solve(mb, cb)]])
        lam, vec = np.linalg.eig(a)
        osc = [j for j in np.argsort(np.abs(lam)) if abs(lam[j]) >= 1e-9 and lam[j].imag > 1e-12]
        for k, j in enumerate(osc, start=1):
            q = np.zeros(len(XZ), complex)
            for name, v in zip(names, vec[:n, j]):
                q[XZ.index(name)] = v
            pts = _points(p, q)
            q = q / pts[int(np.argmax(np.abs(pts)))]
            label = "bounce" if block == "bounce" else f"{block} {k}" + (" (balloon held)" if held else "")
            out[label] = q
    return out
