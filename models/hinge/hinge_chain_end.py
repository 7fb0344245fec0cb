"""3-D hanging-chain hinge test: point mass with one spherical joint ``top``."""

from cosim_units.points import PointBody


class HingeChainEnd(PointBody):
    """3-D point mass (axes x, y, z) with one hinge point ``top``, ground springs per axis, gravity."""

    axes = ("x", "y", "z")
    points = ("top",)
