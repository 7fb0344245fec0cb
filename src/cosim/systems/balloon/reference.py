"""Monolithic linear model of the balloon system, derived from the Lagrangian with sympy (report ch. III-IV).

Generalized coordinates (the co-simulated model's, see docs/models/balloon.md): balloon centre x, y, z
(from the float point); per cable i = 1 (load bar), 2 (package), 3 (gondola) the ZYX Euler angles roll_i,
pitch_i, yaw_i of the rigid body made of the cable and its bob. The bob of cable i is at
c_i = c_{i-1} - R_i (0, 0, r_i) with c_0 the balloon centre (report (3-3)). The balloon is tied to cable 1,
omega^0 = omega^1 (3-1): its rotation is body 1's (no coordinate of its own; its spin is yaw_1).

T = 1/2 (m0 + m_a) |v0|^2 + 1/2 [I01 (w1x^2 + w1y^2) + I03 w1z^2] (3-4)
    + sum_i [1/2 m_i |c_i'|^2 + 1/2 (I_i1 (wix^2 + wiy^2) + I_i3 wiz^2)]   (3-5); I_i1 = 0 by default (3-6)
V = 1/2 K0 z^2 (3-9) + sum_i m_i g c_i,z (3-8) + w d cos(roll_1) cos(pitch_1)   (the buoyancy torque's
    potential: Q = -dV/dq = w d s(theta1), w d s(psi1) at first order, (3-12); the balloon's weight and F0
    cancel at float)

with the added mass m_a = (1/2 rho_a + rho_H) V_H of (2-16, 2-17) and K0 of (A-5). As in the report's first
approximation (section 4.2) the model is the second-order expansion of L about the float point,
M q'' + K q = 0 with M = d2T/dq'2 and K = d2V/dq2 at q = 0. The second approximation adds the linear
parts of the aerodynamic reactions at rest: Stokes drag 6 pi mu_a r0 on the translations (the Re -> 0
limit of (2-18) with C_D = 24/Re), the low-Re viscous torques (2-21, 2-22) on the balloon's three rates,
(3-17), and the inertia drag torque's coefficient (2-24, 2-25) added to I01 and I03, (3-19) (Re = 0 at
rest: low regime). ``spin_lock``: the report's phi1 = phi2 = phi3 (first approximation 4.2(c); the second
neglects the relative spin too, 4.3): yaw_2 = yaw_3 = yaw_1, ``"all"`` (the default); ``"12"``: phi1 = phi2
only, as (3-1) states for the general model; ``"none"``: every spin free (spherical hinges). The spin
block does not couple to the others at first order, so the lock moves only the spin modes.

Values come from the same data file and the same physics module as the units (cosim_units.balloon,
loaded by path under a private name: the master never imports cosim_units).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from ...build.units_support import units_module


def physics():
    """The units' physics module cosim_units.balloon (and its math namespace), loaded by path."""
    return units_module("balloon"), units_module("mathns").m


BODIES = ("load_bar", "package", "gondola")


@dataclass
class BalloonParams:
    """Parameters of the linear model (SI units); defaults from cosim_units/data/balloon.json."""

    altitude: float = 0.0
    m0: float = 0.0
    masses: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cables: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: tilt inertias I_i1 = I_i2 of the hanging bodies; the report neglects them (3-6), cosim's estimates:
    #: :data:`TILT_ESTIMATES`
    tilt: tuple[float, float, float] = (0.0, 0.0, 0.0)
    spin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: d of (2-14, 3-12), the centre of buoyancy below the balloon centre along its axis (m)
    buoyancy_offset: float = 0.0
    g: float = 0.0
    #: the solid mass carried at float (fixes the helium volume; None: m0 + the three masses), kg
    solid_mass: float | None = None
    #: shell spin inertia I03 = factor m0 r0^2 (1), helium ratio of specific heats (1), added-mass
    #: coefficient (1), frequency of the rotational oscillation of (2-21, 2-22, 2-24, 2-25) (rad/s), the
    #: gravity of the lift spring (A-5) (m/s2, the aerodynamics unit's; None: ``g``)
    shell_factor: float = 2.0 / 3.0
    n_h: float | None = None
    k_added: float | None = None
    omega_rot: float | None = None
    g_lift: float | None = None
    #: atmosphere and gas constants by name (cosim_units.balloon.ATMOSPHERE_PARAMETERS; missing: the data file's)
    atmosphere: dict = field(default_factory=dict)
    derived: dict = field(default_factory=dict)

    @classmethod
    def default(cls, altitude: float | None = None, **over) -> BalloonParams:
        bl, m = physics()
        alt = bl.data("float_altitude_m") if altitude is None else float(altitude)
        p = cls(
            altitude=alt,
            m0=bl.data("mass_balloon_shell_kg"),
            masses=tuple(bl.data(f"mass_{b}_kg") for b in BODIES),
            cables=(bl.load_bar_cable(alt), bl.data("cable_load_bar_to_package_m"),
                    bl.data("cable_package_to_gondola_m")),
            spin=tuple(bl.data(f"inertia_{b}_spin_kg_m2") for b in BODIES),
            g=bl.data("us1976_g0_m_s2"),
        )
        for k, v in over.items():
            setattr(p, k, v)
        p.derived = aero_constants(p)
        return p

    @classmethod
    def from_values(cls, v: dict) -> BalloonParams:
        """The linear model of the scenario's units as set: ``v`` maps 'component.name' to every parameter's
        value (unit defaults, scenario file and user settings applied: cosim.analysis.modes.parameter_values).
        The load-bar cable is the load bar's ``cable_extra`` + r0 at its float state; the float state and
        the atmosphere are the balloon unit's, the shell inertia factor and the buoyancy offset the load
        bar's; the lift spring and the aerodynamic coefficients the aerodynamics unit's; g of the pendulum
        potential is the load bar's."""
        bl, _m = physics()
        p = cls(
            altitude=float(v["balloon.altitude"]),
            m0=float(v["balloon.m"]),
            masses=tuple(float(v[f"{b}.m"]) for b in BODIES),
            cables=(0.0, float(v["package.cable"]), float(v["gondola.cable"])),
            tilt=tuple(float(v[f"{b}.I1"]) for b in BODIES),
            spin=tuple(float(v[f"{b}.I3"]) for b in BODIES),
            g=float(v["load_bar.g"]),
            solid_mass=float(v["balloon.solid_mass"]),
            shell_factor=float(v["load_bar.shell_inertia_factor"]),
            buoyancy_offset=float(v["load_bar.buoyancy_offset"]),
            n_h=float(v["aero.n_h"]), k_added=float(v["aero.k_added"]), omega_rot=float(v["aero.Omega"]),
            g_lift=float(v["aero.g"]),
            atmosphere={name: float(v[f"balloon.{name}"]) for name, *_ in bl.ATMOSPHERE_PARAMETERS},
        )
        p.derived = aero_constants(p)
        p.cables = (float(v["load_bar.cable_extra"]) + p.derived["radius"], *p.cables[1:])
        return p


def aero_constants(p: BalloonParams) -> dict[str, float]:
    """Float state and the linear aerodynamic coefficients at rest (floats, from cosim_units.balloon)."""
    bl, m = physics()
    c = bl.Constants(**p.atmosphere)
    solid = p.m0 + sum(p.masses) if p.solid_mass is None else p.solid_mass
    fs = bl.float_state(p.altitude, solid, c, m)
    t, pr, rho_a, mu_a = bl.us1976(p.altitude, c, m)
    rho_h, mu_h = bl.helium(t, pr, c, m)
    r0 = fs["radius"]
    big_omega = bl.data("rotation_oscillation_frequency_rad_s") if p.omega_rot is None else p.omega_rot
    n_h = bl.data("helium_ratio_of_specific_heats") if p.n_h is None else p.n_h
    k_added = bl.data("added_mass_coefficient_sphere") if p.k_added is None else p.k_added
    return {
        **fs, "mu_a": mu_a, "rho_h": rho_h, "mu_h": mu_h,
        "K0": bl.lift_spring(fs["helium_mass"], p.g if p.g_lift is None else p.g_lift, rho_a, rho_h, pr, n_h),
        "added_mass": bl.added_mass(fs["volume"], rho_a, fs["helium_mass"], k_added),
        "shell_inertia": p.shell_factor * p.m0 * r0 * r0,
        "stokes": 6.0 * math.pi * mu_a * r0,
        "spin_damping": bl.torque_viscous_low_coefficient(r0, rho_a, mu_a, rho_h, mu_h, big_omega, m),
        "spin_added_inertia": bl.inertia_torque_low_coefficient(r0, rho_a, mu_a, rho_h, mu_h, big_omega, m),
    }


def tilt_estimates() -> tuple[float, float, float]:
    """cosim's estimated tilt inertias I_i1 of load bar, package, gondola (kg m2; data file), not the default."""
    bl, _m = physics()
    return tuple(bl.data(f"inertia_{b}_tilt_kg_m2") for b in BODIES)


COORDS = ("x", "y", "z", "roll1", "pitch1", "yaw1", "roll2", "pitch2", "yaw2", "roll3", "pitch3", "yaw3")


@cache
def _symbolic():
    """M = d2T/dq'2, K = d2V/dq2 at q = 0 as sympy expressions of the parameter symbols (the Lagrangian)."""
    import sympy as sp

    q = sp.symbols(" ".join(COORDS))
    qd = sp.symbols(" ".join(f"d{c}" for c in COORDS))
    mb, k0, g = sp.symbols("M_b K_0 g", positive=True)
    i01, i03, wd = sp.symbols("I_01 I_03 wd")
    ms = sp.symbols("m1:4", positive=True)
    rs = sp.symbols("r1:4", positive=True)
    i1 = sp.symbols("I1_1:4")
    i3 = sp.symbols("I3_1:4", positive=True)
    t = sp.Symbol("t")
    funcs = [sp.Function(c)(t) for c in COORDS]
    sub_q = dict(zip(funcs, q))
    sub_qd = {sp.diff(f, t): d for f, d in zip(funcs, qd)}

    def rot(roll, pitch, yaw):
        cr, sr, cp, spp, cy, sy = sp.cos(roll), sp.sin(roll), sp.cos(pitch), sp.sin(pitch), sp.cos(yaw), sp.sin(yaw)
        return sp.Matrix([[cy * cp, cy * spp * sr - sy * cr, cy * spp * cr + sy * sr],
                          [sy * cp, sy * spp * sr + cy * cr, sy * spp * cr - cy * sr],
                          [-spp, cp * sr, cp * cr]])

    x, y, z = funcs[:3]
    c = sp.Matrix([x, y, z])
    zero_q = {v: 0 for v in q}

    def at_rest(expr):
        """An expression of the coordinates' functions and rates in the symbols, at q = 0: the velocities are
        linear in q', so T at q = 0 (hence M = d2T/dq'2 at q = 0) needs them there only."""
        return expr.subs(sub_qd).subs(sub_q).subs(zero_q)

    kin = mb / 2 * (qd[0] ** 2 + qd[1] ** 2 + qd[2] ** 2)
    pot = k0 / 2 * z ** 2  # (3-9)
    for i in range(3):
        roll, pitch, yaw = funcs[3 + 3 * i: 6 + 3 * i]
        r = rot(roll, pitch, yaw)
        c = c - r * sp.Matrix([0, 0, rs[i]])  # (3-3)
        vc = [at_rest(e) for e in sp.diff(c, t)]
        # body rates of the ZYX angles: w = (roll' - yaw' sin pitch, pitch' cos roll + yaw' cos pitch sin roll,
        #                                      -pitch' sin roll + yaw' cos pitch cos roll)
        dr, dp, dy = sp.diff(roll, t), sp.diff(pitch, t), sp.diff(yaw, t)
        w = [at_rest(e) for e in (dr - dy * sp.sin(pitch), dp * sp.cos(roll) + dy * sp.cos(pitch) * sp.sin(roll),
                                  -dp * sp.sin(roll) + dy * sp.cos(pitch) * sp.cos(roll))]
        kin += ms[i] / 2 * sum(e * e for e in vc) + i1[i] / 2 * (w[0] ** 2 + w[1] ** 2) + i3[i] / 2 * w[2] ** 2  # (3-5)
        pot += ms[i] * g * c[2]  # (3-8)
        if i == 0:  # the balloon turns with cable 1, omega0 = omega1 (3-1): its (3-4) and the torque of (3-12)
            kin += i01 / 2 * (w[0] ** 2 + w[1] ** 2) + i03 / 2 * w[2] ** 2
            pot += wd * sp.cos(roll) * sp.cos(pitch)
    pot = pot.subs(sub_q)
    mass = sp.Matrix(len(q), len(q), lambda a, b: sp.diff(kin, qd[a], qd[b]))
    stiff = sp.Matrix(len(q), len(q), lambda a, b: sp.diff(pot, q[a], q[b]).subs(zero_q))
    symbols = (mb, k0, g, i01, i03, wd, *ms, *rs, *i1, *i3)
    return sp.lambdify(symbols, mass, "numpy"), sp.lambdify(symbols, stiff, "numpy")


SPIN_LOCKS = ("all", "12", "none")


def balloon_terms(p: BalloonParams, second: bool = False, held: bool = False) -> dict[str, float]:
    """The balloon's terms on cable 1 (omega0 = omega1, (3-1)): tilt and spin inertias I01, I03 (kg m2, (3-4),
    + the inertia drag coefficient of (2-24, 2-25) in the second approximation, (3-19)), the buoyancy torque's
    w d (N m, (3-12), w the weight carried at float) and the viscous torque coefficient (N m s, (3-17)); all
    zero when the balloon is ``held`` (the triple-pendulum check)."""
    d = p.derived
    if held:
        return {"I01": 0.0, "I03": 0.0, "wd": 0.0, "viscous": 0.0}
    added = d["spin_added_inertia"] if second else 0.0
    solid = p.m0 + sum(p.masses) if p.solid_mass is None else p.solid_mass
    return {"I01": d["shell_inertia"] + added, "I03": d["shell_inertia"] + added,
            "wd": solid * p.g * p.buoyancy_offset, "viscous": d["spin_damping"] if second else 0.0}


def matrices(p: BalloonParams | None = None, second: bool = False, held: bool = False
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, C, K) of M q'' + C q' + K q = 0 over :data:`COORDS`; ``second``: the second approximation;
    ``held``: no balloon inertia or torques (the x, y, z rows are then dropped by the caller)."""
    p = p or BalloonParams.default()
    d = p.derived
    b = balloon_terms(p, second, held)
    args = (p.m0 + d["added_mass"], d["K0"], p.g, b["I01"], b["I03"], b["wd"], *p.masses, *p.cables, *p.tilt,
            *p.spin)
    fm, fk = _symbolic()
    mass, stiff = np.array(fm(*args), dtype=float), np.array(fk(*args), dtype=float)
    damp = np.zeros_like(mass)
    if second:
        for i in range(3):
            damp[i, i] = d["stokes"]
        for name in ("roll1", "pitch1", "yaw1"):  # (3-17): -C (theta1' + ...), -C psi1', -C (phi1' + ...)
            k = COORDS.index(name)
            damp[k, k] = b["viscous"]
    return mass, damp, stiff


BLOCKS = {
    "bounce": ("z",),
    "pendulation x-z": ("x", "pitch1", "pitch2", "pitch3"),
    "pendulation y-z": ("y", "roll1", "roll2", "roll3"),
    "spin": ("yaw1", "yaw2", "yaw3"),
}


def spin_groups(spin_lock: str) -> list[tuple[str, ...]]:
    """The spin coordinates tied together by ``spin_lock`` (one coordinate per group)."""
    if spin_lock not in SPIN_LOCKS:
        raise ValueError(f"spin_lock: expected one of {', '.join(SPIN_LOCKS)}, got {spin_lock!r}")
    return {"all": [("yaw1", "yaw2", "yaw3")], "12": [("yaw1", "yaw2"), ("yaw3",)],
            "none": [("yaw1",), ("yaw2",), ("yaw3",)]}[spin_lock]


def mode(lam: complex, label: str, **extra) -> dict:
    """A mode dict from a continuous-time eigenvalue (1/s)."""
    wn = abs(lam)
    if wn < 1e-12 or abs(lam.imag) < 1e-12:
        # rigid-body zero mode (lam = 0) or a real (non-oscillating) decay
        out = {"frequency_hz": 0.0, "period_s": math.inf, "damping_ratio": 1.0 if wn > 1e-12 else 0.0,
               "label": label, **extra}
        if wn > 1e-12:
            out["time_constant_s"] = -1.0 / lam.real
        return out
    return {"frequency_hz": wn / (2.0 * math.pi), "period_s": 2.0 * math.pi / abs(lam.imag),
            "damping_ratio": -lam.real / wn, "label": label, **extra}


def block_eigenvalues(mass, damp, stiff, names: tuple[str, ...], groups=None) -> np.ndarray:
    """Eigenvalues (1/s) of the block ``names``; ``groups``: coordinates tied equal (the spin lock), each group
    one coordinate q = T q_r, M_r = T^T M T."""
    idx = [COORDS.index(n) for n in names]
    mb, cb, kb = (a[np.ix_(idx, idx)] for a in (mass, damp, stiff))
    if groups:
        tie = np.zeros((len(names), len(groups)))
        for j, group in enumerate(groups):
            for n in group:
                tie[names.index(n), j] = 1.0
        mb, cb, kb = (tie.T @ a @ tie for a in (mb, cb, kb))
    n = mb.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(mb, kb), -np.linalg.solve(mb, cb)]])
    lam = np.linalg.eigvals(a)
    return lam[np.argsort(np.abs(lam))]


def modes(held: bool = False, second: bool = False, p: BalloonParams | None = None, spin_lock: str = "all"
          ) -> list[dict]:
    """Modes of the monolithic linear model, sorted by frequency: bounce (free balloon only), pendulation
    (x-z and y-z planes; balloon free or ``held``), spin (``spin_lock``: :func:`spin_groups`), rigid-body
    zero modes labelled as such."""
    mass, damp, stiff = matrices(p, second, held)
    out = []
    for block, names in BLOCKS.items():
        if held:
            names = tuple(n for n in names if n not in ("x", "y", "z"))
            if not names:
                continue
        groups = spin_groups(spin_lock) if block == "spin" else None
        lam = block_eigenvalues(mass, damp, stiff, names, groups)
        out += _classify(lam, block, held)
    return sorted(out, key=lambda d: d["frequency_hz"])


def _classify(lam: np.ndarray, block: str, held: bool) -> list[dict]:
    """Mode dicts of one block's eigenvalues: zero modes, real decays, oscillations."""
    out = []
    zero = lam[np.abs(lam) < 1e-9]
    real = lam[(np.abs(lam) >= 1e-9) & (np.abs(lam.imag) < 1e-12)]
    osc = sorted(lam[(np.abs(lam) >= 1e-9) & (lam.imag > 1e-12)], key=abs)
    for _ in range((len(zero) + 1) // 2):  # a free coordinate: a double zero eigenvalue
        what = "free rotation about the vertical" if block == "spin" else "free horizontal translation"
        out.append(mode(0j, f"{block}: rigid-body zero mode ({what})"))
    for value in real:
        what = "spin decay (aerodynamic torques)" if block == "spin" else "horizontal drift decay (drag)"
        out.append(mode(complex(value), f"{block}: {what}"))
    for k, value in enumerate(osc, start=1):
        label = "bounce" if block == "bounce" else f"{block} {k}" + (" (balloon held)" if held else "")
        out.append(mode(complex(value), label))
    return out


def bounce_frequency(p: BalloonParams | None = None) -> float:
    """Closed form: omega = sqrt(K0 / (m0 + m_a + m1 + m2 + m3)) (rad/s), the report's a11^3 (Appendix J)."""
    p = p or BalloonParams.default()
    return math.sqrt(p.derived["K0"] / (p.m0 + p.derived["added_mass"] + sum(p.masses)))
