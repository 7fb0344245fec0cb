"""Tractor-semitrailer front axle set X3, mass M3 (kg, default from cosim_units/data/tractor-semitrailer.json);
ports top, bottom. Its equation is the M3 row of (II-12) (inertia M3 X'', suspension and tyre forces)."""

from cosim_units.datafiles import tractor_defaults
from cosim_units.mechanics import VerticalMass


class TsFrontAxle(VerticalMass):
    """Front axle set: suspension K2/C2 on ``top``, tyre K1/C1 on ``bottom``; z = X3 (m, up)."""

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, m="M3"))
