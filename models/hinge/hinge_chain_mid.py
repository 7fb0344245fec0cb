"""3-D hanging-chain hinge test: point mass between two spherical joints ``top`` and ``bottom``."""

from cosim_units.points import PointBody


class HingeChainMid(PointBody):
    """3-D point mass with hinge points ``top`` and ``bottom`` (exposes the cross terms W.top.bottom)."""

    axes = ("x", "y", "z")
    points = ("top", "bottom")
