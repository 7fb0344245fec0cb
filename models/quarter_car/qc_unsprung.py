"""Quarter-car unsprung mass M_u = 0.353 kg (Table I), eq. (2) (Zhu & Liang)."""

from cosim_units.datafiles import quarter_car
from cosim_units.mechanics import PointMass


class QuarterCarUnsprung(PointMass):
    """Unsprung mass with ports ``top`` (suspension) and ``bottom`` (tire)."""

    mass_default = quarter_car("Mu")  # Table I, data/quarter-car.json
    gravity_default = quarter_car("g")
    port_names = ("top", "bottom")
