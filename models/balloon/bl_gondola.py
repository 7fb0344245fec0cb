"""Gondola of the balloon system (report's subsystem 3, mass m3, the research payload with the rate gyros):
rigid body on the 15 m cable from the package, spherical hinge ``top``. Outputs the attitude ``roll``,
``pitch``, ``yaw`` (rad, ZYX Euler angles of the gondola frame, body z along the cable) and the body rates
``p``, ``q``, ``r`` (rad/s) that three orthogonal rate gyros fixed to the gondola measure. SI units; see
cosim_units.hanging."""

from cosim_units.balloon import data, load_bar_cable
from cosim_units.hanging import HangingBody


class BalloonGondola(HangingBody):
    """Gondola on its cable; hinge top (package); attitude roll/pitch/yaw and gyro rates p/q/r."""

    points = ("top",)
    what = "gondola"
    mass_key = "mass_gondola_kg"
    cable_key = "cable_package_to_gondola_m"
    tilt_key = "inertia_gondola_tilt_kg_m2"
    spin_key = "inertia_gondola_spin_kg_m2"

    def top_z_default(self) -> float:
        return -load_bar_cable() - data("cable_load_bar_to_package_m")
