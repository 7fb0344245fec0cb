"""Tractor-semitrailer front tyres: spring K1 (N/m) and damper C1 (N s/m),
force terms K1 d + C1 d'
of the potential and dissipation functions (II-9c), (II-9b); defaults from cosim_units/data/tractor-semitrailer.json."""

from cosim_units.datafiles import tractor_defaults, tractor_static_load
from cosim_units.suspension import NonlinearSpringDamper


class TsFrontTire(NonlinearSpringDamper):
    """Front tyres between road (bottom) and front axle (top).

    ``force``: force on the top body (N, up); k = K1, c = C1. Nonlinear options (Potts Ch. IV, off by
    default): cosim_units.suspension.
    """

    preload_default = tractor_static_load("front_tire")  # N, the lift-off threshold of the default vehicle

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, k="K1", c="C1"))
