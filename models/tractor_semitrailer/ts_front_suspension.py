"""Tractor-semitrailer front springs and dampers: spring K2 (N/m) and damper C2 (N s/m),
force terms K2 d + C2 d'
of the potential and dissipation functions (II-9c), (II-9b); defaults from cosim_units/data/tractor-semitrailer.json."""

from cosim_units.datafiles import tractor_defaults, tractor_static_load
from cosim_units.suspension import NonlinearSpringDamper


class TsFrontSuspension(NonlinearSpringDamper):
    """Front springs and dampers between front axle (bottom) and tractor point H (top).

    ``force``: force on the top body (N, up); k = K2, c = C2. Nonlinear options (Potts Ch. IV, off by
    default): cosim_units.suspension.
    """

    preload_default = tractor_static_load("front_suspension")  # N, the lift-off threshold of the default vehicle

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, k="K2", c="C2"))
