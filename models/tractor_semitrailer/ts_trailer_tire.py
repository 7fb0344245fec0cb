"""Tractor-semitrailer trailer tyres between road (bottom) and trailer axle (top):
linear spring + damper, K5 = 3.5e6 N/m, C5 = 1e4 N s/m (data/tractor-semitrailer.json)."""

from cosim_units.mechanics import LinearSpringDamper


class TsTrailerTire(LinearSpringDamper):
    """Trailer tyres between road (bottom) and trailer axle (top).

    ``force``: force on the top body (N, up).
    """

    defaults = {"k": 3.5e6, "c": 1.0e4}
