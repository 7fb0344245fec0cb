"""Tractor sprung body of the tractor-semitrailer (X6, X1, theta1): planar rigid body, SI units.

M1 = 3200 kg, J1 = 4000 kg m^2, fore-aft mass M6 = M1 + M3 + M4 = 4550 kg (m + M3 + M4) (data/tractor-semitrailer.json).
Attachment points (body frame, x forward, z up, from the CG): front spring point H (L = 1.0 m ahead),
rear spring point I (N = 3.5 m behind), kingpin A (R = 4.0 m behind, S = 0.075 m above): a hinge point.
"""

from cosim_units.mechanics import VehicleBody


class TsTractor(VehicleBody):
    """Tractor body; outputs x = X6, z = X1, pitch = theta1 (m, m, rad); ports front_z, rear_z."""

    attachments = (("front", "force"), ("rear", "force"), ("kingpin", "hinge"))
    geometry = {"front": (1.0, 0.0), "rear": (-3.5, 0.0), "kingpin": (-4.0, 0.075)}
    mass_default = 3200.0
    inertia_default = 4000.0
    fore_aft_mass_default = 0.0  # m + M3 + M4
    carried_masses = {"M3": (550.0, "front axle set M3"), "M4": (800.0, "rear axle set M4")}
    named_lengths = {"L": ("front", "rx", 1.0, "front axle point H ahead of the CG"),
                     "N": ("rear", "rx", -1.0, "rear axle point I behind the CG"),
                     "R": ("kingpin", "rx", -1.0, "kingpin A behind the CG"),
                     "S": ("kingpin", "rz", 1.0, "kingpin A above the CG")}
