"""Euler-angle sets for the hanging bodies (report section 2.3, Fig. 6).

The units output ZYX angles: R = Rz(yaw) Ry(pitch) Rx(roll) (body to world; yaw about the world vertical
first). The report's set (2-8, 2-9): a rotation theta about the fixed X1 axis, then psi about the new x2',
then the spin phi about the body axis x3'': R = Rx(theta) Ry(psi) Rz(phi), and x'' = A X with
A = (Rx(theta) Ry(psi))^T, the matrix printed as (2-9). Its tilt angles theta, psi give the cable's direction
in fixed axes, whatever the spin; the ZYX roll and pitch are tilts about axes that turn with the yaw, so a
spinning body with a steady tilt shows roll and pitch oscillating at the spin rate (they trade places
every quarter turn). A third set, the classical Z-X-Z (precession, nutation, spin), is singular for a body
hanging straight down (nutation 0: precession and spin are not separable), the configuration about which
the report linearizes. Fig. 6 itself is missing from our copy of the report; these are the three sets its
text names as investigated, and the reason it gives for its choice ("convenient whenever a body has at least
one axis of symmetry").
"""

from __future__ import annotations

import numpy as np


def zyx_matrix(roll, pitch, yaw) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for arrays of angles (rad): shape (..., 3, 3)."""
    cr, sr, cp, sp, cy, sy = (f(np.asarray(a, dtype=float)) for a, f in
                              ((roll, np.cos), (roll, np.sin), (pitch, np.cos), (pitch, np.sin), (yaw, np.cos),
                               (yaw, np.sin)))
    return np.stack([np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
                     np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
                     np.stack([-sp, cp * sr, cp * cr], -1)], -2)


def report_matrix(theta, psi, phi=0.0) -> np.ndarray:
    """R = Rx(theta) Ry(psi) Rz(phi) (body to world), the report's set; its transpose without the spin is A of
    (2-9)."""
    ct, st, cp, sp, cf, sf = np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi), np.cos(phi), np.sin(phi)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ct, -st], [0.0, st, ct]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cf, -sf, 0.0], [sf, cf, 0.0], [0.0, 0.0, 1.0]])
    return rx @ ry @ rz


def report_angles(roll, pitch, yaw) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The report's (theta, psi, phi) (rad) of the attitude given by ZYX (roll, pitch, yaw): from the third
    column R e3 = (s psi, -s theta c psi, c theta c psi) and the first row (c psi c phi, -c psi s phi, s psi)
    of Rx(theta) Ry(psi) Rz(phi). The spin phi is unwrapped in time."""
    r = zyx_matrix(roll, pitch, yaw)
    psi = np.arcsin(np.clip(r[..., 0, 2], -1.0, 1.0))
    theta = np.arctan2(-r[..., 1, 2], r[..., 2, 2])
    phi = np.arctan2(-r[..., 0, 1], r[..., 0, 0])
    phi = np.unwrap(phi) if phi.ndim else phi
    return theta, psi, phi
