"""Trailer sprung body of the tractor-semitrailer (X7, X2, theta2): planar rigid body, SI units.

M2 = 10000 kg, J2 = 123000 kg m^2, fore-aft mass M7 = M2 + M5 = 10800 kg (m + M5) (data/tractor-semitrailer.json).
Attachment points (body frame, x forward, z up, from the CG): kingpin A (P = 5.0 m ahead, T = 0.875 m
below): a hinge point; trailer spring point J (Q = 2.2 m behind).
"""

from cosim_units.mechanics import VehicleBody


class TsTrailer(VehicleBody):
    """Trailer body; outputs x = X7, z = X2, pitch = theta2 (m, m, rad); port axle_z."""

    attachments = (("kingpin", "hinge"), ("axle", "force"))
    geometry = {"kingpin": (5.0, -0.875), "axle": (-2.2, 0.0)}
    mass_default = 10000.0
    inertia_default = 123000.0
    fore_aft_mass_default = 0.0  # m + M5
    carried_masses = {"M5": (800.0, "trailer axle set M5")}
    named_lengths = {"P": ("kingpin", "rx", 1.0, "kingpin A ahead of the CG"),
                     "T": ("kingpin", "rz", -1.0, "kingpin A below the CG"),
                     "Q": ("axle", "rx", -1.0, "trailer axle point J behind the CG")}
