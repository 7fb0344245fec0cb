"""Triple pendulum: the fixed pivot the top link hangs from (hinge point at rest at the origin, W = 0)."""

from cosim_units.links import FixedPivot


class TriplePendulumPivot(FixedPivot):
    """Fixed pivot of the triple pendulum: hinge point ``pivot`` at the origin, infinite mass."""
