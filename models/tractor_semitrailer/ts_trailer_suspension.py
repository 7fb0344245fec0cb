"""Tractor-semitrailer trailer springs and dampers between trailer axle (bottom) and trailer point J (top):
linear spring + damper, K6 = 1e6 N/m, C6 = 2e4 N s/m (data/tractor-semitrailer.json)."""

from cosim_units.mechanics import LinearSpringDamper


class TsTrailerSuspension(LinearSpringDamper):
    """Trailer springs and dampers between trailer axle (bottom) and trailer point J (top).

    ``force``: force on the top body (N, up).
    """

    defaults = {"k": 1.0e6, "c": 2.0e4}
