"""Triple pendulum: link 2 (middle); carries half of bob 1 at its upper end and half of bob 2 at its lower end."""

from cosim_units.links import PendulumLink


class TriplePendulumLinkMid(PendulumLink):
    """Middle link of the triple pendulum: massless rod, bobs 1 and 2 shared with its neighbours."""

    index = 2
    lower_share_default = 0.5
    upper_share_default = 0.5
