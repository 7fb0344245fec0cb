"""Tractor-semitrailer rear (drive) axle set X4, M4 = 800 kg; ports top, bottom."""

from cosim_units.mechanics import VerticalMass


class TsRearAxle(VerticalMass):
    """Rear axle set: suspension K4/C4 on ``top``, tyre K3/C3 on ``bottom``; z = X4 (m, up)."""

    mass_default = 800.0
