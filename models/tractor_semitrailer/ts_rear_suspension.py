"""Tractor-semitrailer rear springs and dampers: spring K4 (N/m) and damper C4 (N s/m),
force terms K4 d + C4 d'
of the potential and dissipation functions (II-9c), (II-9b); defaults from cosim_units/data/tractor-semitrailer.json."""

from cosim_units.datafiles import tractor_defaults, tractor_static_load
from cosim_units.suspension import NonlinearSpringDamper


class TsRearSuspension(NonlinearSpringDamper):
    """Rear springs and dampers between rear axle (bottom) and tractor point I (top).

    ``force``: force on the top body (N, up); k = K4, c = C4. Nonlinear options (Potts Ch. IV, off by
    default): cosim_units.suspension.
    """

    preload_default = tractor_static_load("rear_suspension")  # N, the lift-off threshold of the default vehicle

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, k="K4", c="C4"))
