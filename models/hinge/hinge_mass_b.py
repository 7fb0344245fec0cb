"""Mass B of the 1-D hinge test (2 unit masses rigidly joined, each on its own spring to ground)."""

from cosim_units.points import PointBody


class HingeMassB(PointBody):
    """1-D point mass (axis x) with one hinge point ``hinge`` and a ground spring-damper along x."""

    axes = ("x",)
    points = ("hinge",)
