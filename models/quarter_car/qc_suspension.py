"""Quarter-car suspension: cubic spring eq. (3) + damper eq. (5), Table I parameters (Zhu & Liang)."""

from cosim_units.datafiles import quarter_car
from cosim_units.mechanics import CubicSpringDamper


class QuarterCarSuspension(CubicSpringDamper):
    """Suspension between unsprung mass (bottom) and sprung mass (top): k_s1, k_s2, k_s3, c_s of Table I."""

    defaults = {"k1": quarter_car("ks1"), "k2": quarter_car("ks2"), "k3": quarter_car("ks3"),
                "c": quarter_car("cs")}  # Table I, data/quarter-car.json
