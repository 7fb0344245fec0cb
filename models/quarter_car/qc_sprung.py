"""Quarter-car sprung mass M_s = 0.694 kg (Table I), eq. (1) (Zhu & Liang)."""

from cosim_units.datafiles import quarter_car
from cosim_units.mechanics import PointMass


class QuarterCarSprung(PointMass):
    """Sprung mass with one port, ``bottom`` (suspension)."""

    mass_default = quarter_car("Ms")  # Table I, data/quarter-car.json
    gravity_default = quarter_car("g")
    port_names = ("bottom",)
