"""Tractor-semitrailer front springs and dampers between front axle (bottom) and tractor point H (top):
linear spring + damper, K2 = 4e5 N/m, C2 = 1e4 N s/m (data/tractor-semitrailer.json)."""

from cosim_units.mechanics import LinearSpringDamper


class TsFrontSuspension(LinearSpringDamper):
    """Front springs and dampers between front axle (bottom) and tractor point H (top).

    ``force``: force on the top body (N, up).
    """

    defaults = {"k": 4.0e5, "c": 1.0e4}
