"""Tractor-semitrailer rear tyres: spring K3 (N/m) and damper C3 (N s/m),
force terms K3 d + C3 d'
of the potential and dissipation functions (II-9c), (II-9b); defaults from cosim_units/data/tractor-semitrailer.json."""

from cosim_units.datafiles import tractor_defaults, tractor_static_load
from cosim_units.suspension import NonlinearSpringDamper


class TsRearTire(NonlinearSpringDamper):
    """Rear tyres between road (bottom) and rear axle (top).

    ``force``: force on the top body (N, up); k = K3, c = C3. Nonlinear options (Potts Ch. IV, off by
    default): cosim_units.suspension.
    """

    preload_default = tractor_static_load("rear_tire")  # N, the lift-off threshold of the default vehicle

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, k="K3", c="C3"))
