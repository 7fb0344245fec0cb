"""Side view of the tractor-semitrailer (x forward, z up, m) displaced by a linear mode shape, for the modes
report's animated mode shapes (``cosim modes tractor-semitrailer --html``).

Undeformed layout from the parameters (reference.TractorParams; x = 0 below the tractor CG, z = 0 the road):
tractor CG (0, H - S), kingpin A (-R, H), trailer CG (-(R + P), H + T), axles at (L, r), (-N, r),
(-(R + P + Q), r). H = 1.25 m is the fifth-wheel height the data file assumes (its CG heights 1.175 m and
2.125 m are H - S and H + T); the tyre radius r and the body outlines are for display only.

Displacement (the linear kinematics of reference.py, (II-6a,b), (II-7), (II-11c)): a tractor point at
(a, b) from its CG moves by (X6 + b theta1, X1 - a theta1), a trailer point by (X7 + b theta2, X2 - a theta2)
(theta + lifts the rear: nose down), the tractor's axles by (X6, X3), (X6, X4), the trailer's by (X7, X5)
with their tyres. X2, X6, X7 follow from the six independent coordinates (reference.output_matrices), so
the two bodies stay joined at the kingpin in every frame.
"""

from __future__ import annotations

import math

import numpy as np

from . import reference as ref

FIFTH_WHEEL_HEIGHT = 1.25  # m, kingpin above the road (the data file's assumption for S and T)
TYRE_RADIUS = 0.5  # m, display only
CAB_HEIGHT = 3.0  # m, display only
TRAILER_HEIGHT = 2.6  # m, box height above the kingpin, display only
TYRE_SEGMENTS = 24


def layout(p: ref.TractorParams) -> dict:
    """The undeformed side view: named polylines [(x, z), ...] (m) and, per polyline, the body it moves with
    ("tractor", "trailer", "front_axle", "rear_axle", "trailer_axle", "road") and that body's reference point."""
    H, r = FIFTH_WHEEL_HEIGHT, TYRE_RADIUS
    front, back = p.L + 0.6, -max(p.N, p.R) - 0.6  # tractor bumper and frame end
    nose, tail = -p.R + 1.0, -(p.R + p.P + p.Q) - 1.5  # trailer box ends
    axles = {"front_axle": p.L, "rear_axle": -p.N, "trailer_axle": -(p.R + p.P + p.Q)}
    tractor_cg, trailer_cg = (0.0, H - p.S), (-(p.R + p.P), H + p.T)
    low = r + 0.2
    parts = {
        "tractor body": ("tractor", tractor_cg, [(front, low), (front, CAB_HEIGHT), (front - 2.2, CAB_HEIGHT),
                                                 (front - 2.2, H), (back, H), (back, low), (front, low)]),
        "trailer body": ("trailer", trailer_cg, [(nose, H), (nose, H + TRAILER_HEIGHT), (tail, H + TRAILER_HEIGHT),
                                                 (tail, H), (nose, H)]),
        "kingpin": ("tractor", tractor_cg, [(-p.R, H)]),
        "road": ("road", (0.0, 0.0), [(tail - 1.0, 0.0), (front + 1.0, 0.0)]),
    }
    for axle, x in axles.items():
        parts[f"{axle}"] = (axle, (x, r), [(x, r)])
        parts[f"{axle} tyre"] = (axle, (x, r), [(x + r * math.cos(2 * math.pi * k / TYRE_SEGMENTS),
                                                 r + r * math.sin(2 * math.pi * k / TYRE_SEGMENTS))
                                                for k in range(TYRE_SEGMENTS + 1)])
    return parts


def displaced(p: ref.TractorParams, shape) -> list[tuple[list[float], list[float]]]:
    """The side view's polylines (xs, zs) (m) displaced by ``shape`` = (X1, X3, X4, X5, theta1, theta2)
    (m, rad; the linear displacement of the module docstring)."""
    y = np.asarray(shape, float)
    Cq = ref.output_matrices(p)[0]
    full = dict(zip(ref.RESULT_NAMES[:9], Cq[:9] @ y))
    x1, x2, x6, x7 = full["tractor.z"], full["trailer.z"], full["tractor.x"], full["trailer.x"]
    th1, th2 = full["tractor.pitch"], full["trailer.pitch"]
    motion = {"tractor": (x6, x1, th1), "trailer": (x7, x2, th2), "road": (0.0, 0.0, 0.0),
              "front_axle": (x6, full["front_axle.z"], 0.0), "rear_axle": (x6, full["rear_axle.z"], 0.0),
              "trailer_axle": (x7, full["trailer_axle.z"], 0.0)}
    out = []
    for body, (cx, cz), points in layout(p).values():
        dx, dz, th = motion[body]
        out.append(([x + dx + (z - cz) * th for x, z in points], [z + dz - (x - cx) * th for x, z in points]))
    return out
