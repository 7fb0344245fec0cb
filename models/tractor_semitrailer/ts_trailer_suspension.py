"""Tractor-semitrailer trailer springs and dampers: spring K6 (N/m) and damper C6 (N s/m),
force terms K6 d + C6 d'
of the potential and dissipation functions (II-9c), (II-9b); defaults from cosim_units/data/tractor-semitrailer.json."""

from cosim_units.datafiles import tractor_defaults, tractor_static_load
from cosim_units.suspension import NonlinearSpringDamper


class TsTrailerSuspension(NonlinearSpringDamper):
    """Trailer springs and dampers between trailer axle (bottom) and trailer point J (top).

    ``force``: force on the top body (N, up); k = K6, c = C6. Nonlinear options (Potts Ch. IV, off by
    default): cosim_units.suspension.
    """

    preload_default = tractor_static_load("trailer_suspension")  # N, the lift-off threshold of the default vehicle

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, k="K6", c="C6"))
