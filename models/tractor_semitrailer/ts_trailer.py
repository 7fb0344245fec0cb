"""Trailer sprung body of the tractor-semitrailer (X7, X2, theta2): planar rigid body, SI units.

Mass M2, pitch inertia J2 (kinetic energy (II-9a)); fore-aft mass M7 = M2 + M5 (m + M5, the axle set rides
along fore-aft). Attachment points (body frame, x forward, z up, from the CG): kingpin A (P ahead, T below,
(II-5a,b)): a hinge point; trailer spring point J (Q behind, (II-7c)). Defaults:
cosim_units/data/tractor-semitrailer.json.
"""

from cosim_units.datafiles import tractor_defaults
from cosim_units.rigid import VehicleBody


class TsTrailer(VehicleBody):
    """Trailer body; outputs x = X7, z = X2, pitch = theta2 (m, m, rad); port axle_z."""

    attachments = (("kingpin", "hinge"), ("axle", "force"))
    geometry = {"kingpin": (0.0, 0.0), "axle": (0.0, 0.0)}  # rx, rz: the named lengths
    carried_masses = {"M5": (0.0, "trailer axle set M5")}
    named_lengths = {"P": ("kingpin", "rx", 1.0, "kingpin A ahead of the CG"),
                     "T": ("kingpin", "rz", -1.0, "kingpin A below the CG"),
                     "Q": ("axle", "rx", -1.0, "trailer axle point J behind the CG")}

    def declare(self, d) -> None:
        super().declare(tractor_defaults(d, m="M2", J="J2", M5="M5", P="P", T="T", Q="Q"))
