"""Quarter-car suspension: cubic spring eq. (3) + damper eq. (5), Table I parameters (Zhu & Liang)."""

from cosim_units.mechanics import CubicSpringDamper


class QuarterCarSuspension(CubicSpringDamper):
    """Suspension between unsprung mass (bottom) and sprung mass (top): k_s1, k_s2, k_s3, c_s of Table I."""

    defaults = {"k1": 517.8, "k2": 26028.0, "k3": 718349.0, "c": 1.35}
