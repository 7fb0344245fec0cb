"""Tractor-semitrailer front tyres between road (bottom) and front axle (top):
linear spring + damper, K1 = 1.75e6 N/m, C1 = 5e3 N s/m (data/tractor-semitrailer.json)."""

from cosim_units.mechanics import LinearSpringDamper


class TsFrontTire(LinearSpringDamper):
    """Front tyres between road (bottom) and front axle (top).

    ``force``: force on the top body (N, up).
    """

    defaults = {"k": 1.75e6, "c": 5.0e3}
