"""Triple pendulum: link 3 (lowest); carries half of bob 2 at its upper end and all of bob 3 at its lower end."""

from cosim_units.links import PendulumLink


class TriplePendulumLinkEnd(PendulumLink):
    """Lowest link of the triple pendulum: massless rod, half of bob 2 and all of bob 3."""

    index = 3
    lower_share_default = 1.0
    upper_share_default = 0.5
