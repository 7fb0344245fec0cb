"""Gondola of the balloon system (report's subsystem 3, mass m3, the research payload with the rate gyros):
rigid body on the 15 m cable from the package, spherical hinge ``top``. Outputs the attitude ``roll``,
``pitch``, ``yaw`` (rad, ZYX Euler angles of the gondola frame, body z along the cable) and the body rates
``p``, ``q``, ``r`` (rad/s) that three orthogonal rate gyros fixed to the gondola measure. SI units; see
cosim_units.hanging. Its top carries the share of the package's bob that the package does not (the
report's I_31 = 0, (3-6)); spin-lock point ``spin_up`` (phi3 = phi2, 4.2(c))."""

from cosim_units.hanging import HangingBody


class BalloonGondola(HangingBody):
    """Gondola on its cable; hinge top (package); attitude roll/pitch/yaw and gyro rates p/q/r."""

    points = ("top",)
    what = "gondola"
    mass_key = "mass_gondola_kg"
    cable_key = "cable_package_to_gondola_m"
    tilt_key = "inertia_gondola_tilt_kg_m2"
    spin_key = "inertia_gondola_spin_kg_m2"
    spin_points = ("spin_up",)  # spin lock (3-1), 4.2(c)
    upper_mass_key = "mass_package_kg"  # the package's bob shared at this cable's top
    lower_share_default = 1.0  # the last body carries its whole bob
    float_geometry = True  # top hinge at rest: r1(altitude) + the package cable below the balloon centre
    cables_above = ("cable_load_bar_to_package_m",)
