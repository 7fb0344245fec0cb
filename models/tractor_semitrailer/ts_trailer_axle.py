"""Tractor-semitrailer trailer axle set X5, M5 = 800 kg; ports top, bottom."""

from cosim_units.mechanics import VerticalMass


class TsTrailerAxle(VerticalMass):
    """Trailer axle set: suspension K6/C6 on ``top``, tyre K5/C5 on ``bottom``; z = X5 (m, up)."""

    mass_default = 800.0
