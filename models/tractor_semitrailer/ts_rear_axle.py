"""Tractor-semitrailer rear (drive) axle set X4, mass M4 (kg, default from cosim_units/data/tractor-semitrailer.json);
ports top, bottom. Its equation is the M4 row of (II-12) (inertia M4 X'', suspension and tyre forces)."""

from cosim_units.datafiles import tractor_defaults
from cosim_units.mechanics import VerticalMass


class TsRearAxle(VerticalMass):
    """Rear axle set: suspension K4/C4 on ``top``, tyre K3/C3 on ``bottom``; z = X4 (m, up)."""

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, m="M4"))
