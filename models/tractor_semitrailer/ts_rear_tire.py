"""Tractor-semitrailer rear tyres between road (bottom) and rear axle (top):
linear spring + damper, K3 = 3.5e6 N/m, C3 = 1e4 N s/m (data/tractor-semitrailer.json)."""

from cosim_units.mechanics import LinearSpringDamper


class TsRearTire(LinearSpringDamper):
    """Rear tyres between road (bottom) and rear axle (top).

    ``force``: force on the top body (N, up).
    """

    defaults = {"k": 3.5e6, "c": 1.0e4}
