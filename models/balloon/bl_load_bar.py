"""Load bar of the balloon system (report's subsystem 1, mass m1): rigid body on the cable from the balloon
centre (r1 = ``cable_extra`` (5 m) + the balloon's equivalent-sphere radius r0 at the float altitude, report
figure 4; r0 computed in the unit from ``altitude`` by the balloon's own float_state, so ``--set
balloon.altitude=...`` moves the chain with the balloon's surface), spherical hinges ``top`` (to the balloon
centre) and ``bottom`` (the package cable). The balloon is tied to this cable, omega0 = omega1 (3-1): its
tilt and spin inertias I01, I03 (3-4), the buoyancy torque (3-12) and the drag torques (3-16)-(3-19) act on
this body, whose attitude and rates are the balloon's; ``held`` (alias of ``balloon.held``) drops them.
Spin-lock point ``spin_down`` (phi1 = phi2). SI units; see cosim_units.hanging."""

from cosim_units.hanging import HangingBody


class BalloonLoadBar(HangingBody):
    """Load bar on its cable with the balloon's rotation; hinges top (balloon centre) and bottom (package cable)."""

    points = ("top", "bottom")
    what = "load bar"
    mass_key = "mass_load_bar_kg"
    tilt_key = "inertia_load_bar_tilt_kg_m2"
    spin_key = "inertia_load_bar_spin_kg_m2"
    spin_points = ("spin_down",)  # spin lock (3-1), 4.2(c)
    balloon_rotation = True  # the balloon tilts and spins with cable 1, omega0 = omega1 (3-1)
    float_geometry = True
    from_balloon = True
