"""Beam A of the planar pitch hinge test: rigid beam, spring mount at the rear, pin at the front."""

from cosim_units.rigid import PlanarBody


class HingeBeamA(PlanarBody):
    """Planar rigid beam (x, z, theta): ``mount`` force port at rx = -1 m, ``pin`` hinge at rx = +1 m."""

    attachments = (("mount", "force"), ("pin", "hinge"))
    geometry = {"mount": (-1.0, 0.0), "pin": (1.0, 0.0)}
    mass_default = 2.0
    inertia_default = 0.7
