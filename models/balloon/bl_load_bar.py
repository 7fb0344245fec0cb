"""Load bar of the balloon system (report's subsystem 1, mass m1): rigid body on the cable from the balloon
centre (r1 = 5 m + the balloon's equivalent-sphere radius at float, report figure 4), spherical hinges
``top`` (to the balloon) and ``bottom`` (the package cable). SI units; see cosim_units.hanging."""

from cosim_units.balloon import load_bar_cable
from cosim_units.hanging import HangingBody


class BalloonLoadBar(HangingBody):
    """Load bar on its cable; hinges top (balloon centre) and bottom (package cable)."""

    points = ("top", "bottom")
    what = "load bar"
    mass_key = "mass_load_bar_kg"
    tilt_key = "inertia_load_bar_tilt_kg_m2"
    spin_key = "inertia_load_bar_spin_kg_m2"

    def cable_default(self) -> float:
        return load_bar_cable()
