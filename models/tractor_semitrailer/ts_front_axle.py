"""Tractor-semitrailer front axle set X3, M3 = 550 kg (data/tractor-semitrailer.json); ports top, bottom."""

from cosim_units.mechanics import VerticalMass


class TsFrontAxle(VerticalMass):
    """Front axle set: suspension K2/C2 on ``top``, tyre K1/C1 on ``bottom``; z = X3 (m, up)."""

    mass_default = 550.0
