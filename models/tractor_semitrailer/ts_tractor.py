"""Tractor sprung body of the tractor-semitrailer (X6, X1, theta1): planar rigid body, SI units.

Mass M1, pitch inertia J1 (kinetic energy (II-9a)); fore-aft mass M6 = M1 + M3 + M4 (m + M3 + M4, the axle
sets ride along fore-aft). Attachment points (body frame, x forward, z up, from the CG): front spring point
H (L ahead, (II-7a)), rear spring point I (N behind, (II-7b)), kingpin A (R behind, S above, (II-5a,b)): a
hinge point. Defaults: cosim_units/data/tractor-semitrailer.json.
"""

from cosim_units.datafiles import tractor_defaults
from cosim_units.rigid import VehicleBody


class TsTractor(VehicleBody):
    """Tractor body; outputs x = X6, z = X1, pitch = theta1 (m, m, rad); ports front_z, rear_z."""

    attachments = (("front", "force"), ("rear", "force"), ("kingpin", "hinge"))
    geometry = {"front": (0.0, 0.0), "rear": (0.0, 0.0), "kingpin": (0.0, 0.0)}  # rx, rz: the named lengths
    carried_masses = {"M3": (0.0, "front axle set M3"), "M4": (0.0, "rear axle set M4")}
    named_lengths = {"L": ("front", "rx", 1.0, "front axle point H ahead of the CG"),
                     "N": ("rear", "rx", -1.0, "rear axle point I behind the CG"),
                     "R": ("kingpin", "rx", -1.0, "kingpin A behind the CG"),
                     "S": ("kingpin", "rz", 1.0, "kingpin A above the CG")}

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, m="M1", J="J1", M3="M3", M4="M4", L="L", N="N", R="R", S="S"))
