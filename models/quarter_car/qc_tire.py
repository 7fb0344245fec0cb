"""Quarter-car tire: cubic spring eq. (4) + damper eq. (6), Table I parameters (Zhu & Liang)."""

from cosim_units.datafiles import quarter_car
from cosim_units.mechanics import CubicSpringDamper


class QuarterCarTire(CubicSpringDamper):
    """Tire between road (bottom) and unsprung mass (top): k_t1, k_t2, k_t3, c_t of Table I."""

    defaults = {"k1": quarter_car("kt1"), "k2": quarter_car("kt2"), "k3": quarter_car("kt3"),
                "c": quarter_car("ct")}  # Table I, data/quarter-car.json
