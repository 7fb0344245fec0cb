"""Beam B of the planar pitch hinge test: rigid beam, pin at the rear, spring mount at the front."""

from cosim_units.rigid import PlanarBody


class HingeBeamB(PlanarBody):
    """Planar rigid beam (x, z, theta): ``pin`` hinge at rx = -0.8 m, ``mount`` force port at rx = +0.8 m."""

    attachments = (("pin", "hinge"), ("mount", "force"))
    geometry = {"pin": (-0.8, 0.0), "mount": (0.8, 0.0)}
    mass_default = 1.5
    inertia_default = 0.35
