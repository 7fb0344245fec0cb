"""Tractor-semitrailer trailer tyres: spring K5 (N/m) and damper C5 (N s/m),
force terms K5 d + C5 d'
of the potential and dissipation functions (II-9c), (II-9b); defaults from cosim_units/data/tractor-semitrailer.json."""

from cosim_units.datafiles import tractor_defaults, tractor_static_load
from cosim_units.suspension import NonlinearSpringDamper


class TsTrailerTire(NonlinearSpringDamper):
    """Trailer tyres between road (bottom) and trailer axle (top).

    ``force``: force on the top body (N, up); k = K5, c = C5. Nonlinear options (Potts Ch. IV, off by
    default): cosim_units.suspension.
    """

    preload_default = tractor_static_load("trailer_tire")  # N, the lift-off threshold of the default vehicle

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, k="K5", c="C5"))
