"""1-D point mass without interface inverse-mass outputs (a unit a signal-only master would see)."""

from cosim_units.points import PointBody


class HingeMassPlain(PointBody):
    """1-D point mass (axis x) with a point ``hinge``; exposes no W outputs (penalty-fallback tests)."""

    axes = ("x",)
    points = ("hinge",)
    expose_inverse_mass = False
