"""Quarter-car tire: cubic spring eq. (4) + damper eq. (6), Table I parameters (Zhu & Liang)."""

from cosim_units.mechanics import CubicSpringDamper


class QuarterCarTire(CubicSpringDamper):
    """Tire between road (bottom) and unsprung mass (top): k_t1, k_t2, k_t3, c_t of Table I."""

    defaults = {"k1": 380.8, "k2": 19041.0, "k3": 563307.0, "c": 1.8}
