"""Tractor-semitrailer rear springs and dampers between rear axle (bottom) and tractor point I (top):
linear spring + damper, K4 = 1e6 N/m, C4 = 2e4 N s/m (data/tractor-semitrailer.json)."""

from cosim_units.mechanics import LinearSpringDamper


class TsRearSuspension(LinearSpringDamper):
    """Rear springs and dampers between rear axle (bottom) and tractor point I (top).

    ``force``: force on the top body (N, up).
    """

    defaults = {"k": 1.0e6, "c": 2.0e4}
