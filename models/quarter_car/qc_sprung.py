"""Quarter-car sprung mass M_s = 0.694 kg (Table I), eq. (1) (Zhu & Liang)."""

from cosim_units.mechanics import PointMass


class QuarterCarSprung(PointMass):
    """Sprung mass with one port, ``bottom`` (suspension)."""

    mass_default = 0.694
    port_names = ("bottom",)
