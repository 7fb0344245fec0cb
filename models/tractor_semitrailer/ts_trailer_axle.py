"""Tractor-semitrailer trailer axle set X5, mass M5 (kg, default from cosim_units/data/tractor-semitrailer.json);
ports top, bottom. Its equation is the M5 row of (II-12) (inertia M5 X'', suspension and tyre forces)."""

from cosim_units.datafiles import tractor_defaults
from cosim_units.mechanics import VerticalMass


class TsTrailerAxle(VerticalMass):
    """Trailer axle set: suspension K6/C6 on ``top``, tyre K5/C5 on ``bottom``; z = X5 (m, up)."""

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, m="M5"))
