"""3-D hanging-chain hinge test: point mass with one spherical joint ``bottom``."""

from cosim_units.points import PointBody


class HingeChainTop(PointBody):
    """3-D point mass (axes x, y, z) with one hinge point ``bottom``, ground springs per axis, gravity."""

    axes = ("x", "y", "z")
    points = ("bottom",)
