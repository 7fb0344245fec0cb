"""Package of the balloon system (report's subsystem 2, mass m2): rigid body on the 30 m cable from the
load bar, spherical hinges ``top`` (load bar) and ``bottom`` (gondola cable). SI units; see
cosim_units.hanging (the rest position follows the float altitude). Its top carries the share of the load
bar's bob that the load bar does not (with the report's I_21 = 0, (3-6), a cable needs a second mass);
spin-lock points ``spin_up`` (phi2 = phi1, (3-1)) and ``spin_down`` (phi3 = phi2, 4.2(c))."""

from cosim_units.hanging import HangingBody


class BalloonPackage(HangingBody):
    """Package on its cable; hinges top (load bar) and bottom (gondola cable)."""

    points = ("top", "bottom")
    what = "package"
    mass_key = "mass_package_kg"
    cable_key = "cable_load_bar_to_package_m"
    tilt_key = "inertia_package_tilt_kg_m2"
    spin_key = "inertia_package_spin_kg_m2"
    spin_points = ("spin_up", "spin_down")  # spin lock (3-1), 4.2(c)
    upper_mass_key = "mass_load_bar_kg"  # the load bar's bob shared at this cable's top
    float_geometry = True  # top hinge at rest: r1 = cable_extra + r0(altitude) below the balloon centre
