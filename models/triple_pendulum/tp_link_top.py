"""Triple pendulum: link 1 (top), hanging from the pivot; carries half of bob 1 at its lower end."""

from cosim_units.links import PendulumLink


class TriplePendulumLinkTop(PendulumLink):
    """Top link of the triple pendulum: massless rod, bob 1 shared with link 2 (hinges top, bottom)."""

    index = 1
    lower_share_default = 0.5
    upper_share_default = 0.5  # the mass lumped at the pivot: no effect on the chain
