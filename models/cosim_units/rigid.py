"""Planar rigid bodies for hinge (constraint) coupling between FMUs, in the unit form.

* :class:`PlanarBody`: a planar rigid body with fore-aft position ``x`` (m), vertical position ``z`` (m)
  and pitch ``theta`` (rad, positive counter-clockwise seen with x to the right and z up: a positive pitch
  lifts points with rx > 0). It has N attachment points (class attribute ``attachments``) given by
  body-frame coordinates ``P.rx``, ``P.rz`` (m, from the centre of mass), each either a ``"hinge"``
  point (exposes its interface inverse mass W) or a ``"force"`` port. Every attachment may also carry a
  linear spring-damper to a ground anchor (``P.kx``, ``P.kz``, ``P.cx``, ``P.cz``, ``P.anchor_x``,
  ``P.anchor_z``; all 0 by default). Gravity acts at the centre of mass.
* :class:`VehicleBody`: the sprung body of a vehicle (tractor, trailer): a PlanarBody with a separate
  fore-aft mass and the report's pitch sign and named lengths.

``kinematics`` = ``"linear"`` (the linearized kinematics, small pitch: r_world = r + theta * perp(r),
moment arms fixed at r) is integrated exactly (framework ``Exact``: matrix exponential of the linear ODE
with linear-in-time forces). ``"nonlinear"`` (full rotation: r_world = R(theta) r, moment arm R(theta) r,
centripetal terms) is integrated with classical RK4 on equal sub-steps no longer than ``max_substep``
(s, default 5e-4 s; local error well below 1e-9 relative per macro step for the frequencies used here,
see tests/test_hinge.py::test_planar_nonlinear_integration_accuracy).

Variable names at attachment point ``P`` along axis ``a`` (a in x, z):
  outputs ``P.a`` (m, world position), ``P.va`` (m/s), ``P.aa`` (m/s2; depends on all force inputs,
  derived from the equations), inputs ``P.fa`` (N, force on the body at P, world axes) and ``P.fa_rate``
  (N/s, its slope in the step: the force is F(t+s) = P.fa + P.fa_rate * s for s in [0, H]); ports
  ``P_a`` (body kind); hinge points only: ``W.P.Q.ab`` (1/kg) = d(acceleration of P along a) / d(force at
  Q along b), for every hinge point Q of the body (Q = P: the point's own interface inverse mass; Q != P:
  cross terms).
Accelerations are evaluated with the force input *values* (the force at the start of the step).
Every body outputs ``energy`` (J): kinetic + spring + gravitational potential energy.
"""

from __future__ import annotations

from typing import Any

from .form import RK4, Exact, FormUnit, Select

AXES = ("x", "z")


def _pick(m: Any, cond: Any, a: Any, b: Any) -> Any:
    """``a if cond else b``: a plain branch when ``cond`` is a Python bool (a choice parameter compared in
    the Python runtime), ``m.where`` when it is traced (both branches are generated)."""
    if isinstance(cond, bool):
        return a if cond else b
    return m.where(cond, a, b)


class PlanarBody(FormUnit):
    """Planar rigid body (x, z, theta) with attachment points; see the module docstring.

    Class attributes: ``attachments`` ((name, "hinge" | "force"), ...), ``geometry`` {name: (rx, rz)}
    default body-frame coordinates (m), ``mass_default`` (kg), ``inertia_default`` (kg.m2).
    Equations of motion: m x'' = sum f_x, m z'' = sum f_z - m g, J theta'' = sum (r_x f_z - r_z f_x) with
    f = F - k (p - anchor) - c p' at each attachment of world position p.
    """

    attachments: tuple[tuple[str, str], ...] = (("front", "hinge"), ("rear", "force"))
    geometry: dict[str, tuple[float, float]] = {"front": (1.0, 0.0), "rear": (-1.0, 0.0)}
    mass_default = 1.0
    inertia_default = 1.0
    gravity_default = 9.81
    kinematics_default = "linear"

    # ---------------------------------------------------------------- declaration
    def coordinate_parameters(self) -> dict[tuple[str, str], tuple[str, float]]:
        """Body-frame coordinates given by another parameter: (point, "rx" | "rz") -> (parameter, sign)."""
        return {}

    def declare(self, d) -> None:
        names = [p for p, _ in self.attachments]
        for p, kind in self.attachments:
            if kind not in ("hinge", "force"):
                raise ValueError(f"attachment {p}: kind must be 'hinge' or 'force', got {kind!r}")
        d.parameter("m", self.mass_default, "kg", "mass", positive=True)
        d.parameter("J", self.inertia_default, "kg.m2", "pitch moment of inertia about the centre of mass",
                    positive=True)
        d.parameter("g", self.gravity_default, "m/s2", "gravitational acceleration along -z")
        d.parameter("max_substep", 5e-4, "s", "longest RK4 sub-step (nonlinear kinematics only)", positive=True)
        d.choice("kinematics", self.kinematics_default, ("linear", "nonlinear"),
                 "linear: small-pitch linearized kinematics (exact integration); "
                 "nonlinear: full rotation (RK4 sub-steps)")
        for q, unit in (("x", "m"), ("z", "m"), ("theta", "rad")):
            d.parameter(f"{q}0", 0.0, unit, f"initial {q} of the centre of mass")
        for q, unit in (("vx", "m/s"), ("vz", "m/s"), ("omega", "rad/s")):
            d.parameter(f"{q}0", 0.0, unit, f"initial {q}")
        self.declare_extra_parameters(d)
        given = self.coordinate_parameters()
        for p in names:
            rx, rz = self.geometry.get(p, (0.0, 0.0))
            for coord, value, text in (("rx", rx, "fore-aft"), ("rz", rz, "vertical")):
                if (p, coord) not in given:
                    d.parameter(f"{p}.{coord}", value, "m",
                                f"body-frame {text} coordinate of {p} from the centre of mass")
            for a in AXES:
                d.parameter(f"{p}.k{a}", 0.0, "N/m", f"stiffness of the ground spring at {p} along {a}",
                            min=0.0)
                d.parameter(f"{p}.c{a}", 0.0, "N.s/m", f"damping of the ground damper at {p} along {a}",
                            min=0.0)
                d.parameter(f"{p}.anchor_{a}", 0.0, "m", f"ground anchor of the spring at {p}, world {a}")
            for a in AXES:
                d.input(f"{p}.f{a}", 0.0, "N", f"force on the body at {p} along world {a}", rate=True)
        for q, unit in (("x", "m"), ("z", "m"), ("theta", "rad"), ("vx", "m/s"), ("vz", "m/s"),
                        ("omega", "rad/s")):
            d.state(q, unit, f"{q} of the centre of mass", start=f"{q}0")
        for p in names:
            for a in AXES:
                d.output(f"{p}.{a}", "m", f"world {a} position of {p}")
                d.output(f"{p}.v{a}", "m/s", f"world {a} velocity of {p}")
                d.output(f"{p}.a{a}", "m/s2", f"world {a} acceleration of {p}")
                d.port(f"{p}_{a}", "body", x=f"{p}.{a}", v=f"{p}.v{a}", a=f"{p}.a{a}", f=f"{p}.f{a}")
        hinges = [p for p, kind in self.attachments if kind == "hinge"]
        for p in hinges:
            for q in hinges:
                for a in AXES:
                    for b in AXES:
                        d.output(f"W.{p}.{q}.{a}{b}", "1/kg",
                                 f"interface inverse mass d(acc of {p} along {a})/d(force at {q} along {b})")
        d.output("energy", "J", "kinetic + spring + gravitational potential energy")
        for (p, coord), (name, sign) in given.items():
            d.output(f"{p}.{coord}", "m", f"body-frame coordinate of {p} from the centre of mass ({sign:+g} {name})")
        self.declare_extra_outputs(d)
        d.integrator = Select("kinematics", {"linear": Exact(), "nonlinear": RK4(max_substep="max_substep")})

    def declare_extra_parameters(self, d) -> None:
        """Hook for subclasses: parameters declared before the attachments'."""

    def declare_extra_outputs(self, d) -> None:
        """Hook for subclasses: outputs declared after the body's."""

    # ---------------------------------------------------------------- equations
    def fore_aft_mass(self, v, m) -> Any:
        """Mass in the x equation (kg); :class:`VehicleBody` adds the carried axle sets."""
        return v.m

    def body_coordinates(self, v) -> list[tuple[Any, Any]]:
        """(rx, rz) of every attachment (m): its parameters, or sign * the named parameter."""
        given = self.coordinate_parameters()
        out = []
        for p, _ in self.attachments:
            rx, rz = ((given[(p, c)][1] * v[given[(p, c)][0]]) if (p, c) in given else v[f"{p}.{c}"]
                      for c in ("rx", "rz"))
            out.append((rx, rz))
        return out

    def kinematics(self, v, m) -> dict[str, Any]:
        """Attachment arms, positions, velocities, forces and the generalized accelerations.

        linear: arm = r, position = (x, z) + r + theta perp(r); nonlinear: arm = R(theta) r, position =
        (x, z) + arm; both: velocity = (vx, vz) + omega perp(arm), perp(a) = (-a_z, a_x)."""
        linear = v.kinematics == "linear"
        c, s = m.cos(v.theta), m.sin(v.theta)
        out: dict[str, Any] = {"arms": [], "pos": [], "vel": [], "force": []}
        fx_sum = fz_sum = moment = 0.0
        for (p, _), (rx, rz) in zip(self.attachments, self.body_coordinates(v)):
            armx = _pick(m, linear, rx, c * rx - s * rz)
            armz = _pick(m, linear, rz, s * rx + c * rz)
            px = _pick(m, linear, v.x + rx - v.theta * rz, v.x + armx)
            pz = _pick(m, linear, v.z + rz + v.theta * rx, v.z + armz)
            qx = v.vx - v.omega * armz
            qz = v.vz + v.omega * armx
            fx = v[f"{p}.fx"] - v[f"{p}.kx"] * (px - v[f"{p}.anchor_x"]) - v[f"{p}.cx"] * qx
            fz = v[f"{p}.fz"] - v[f"{p}.kz"] * (pz - v[f"{p}.anchor_z"]) - v[f"{p}.cz"] * qz
            fx_sum = fx_sum + fx
            fz_sum = fz_sum + fz
            moment = moment + (armx * fz - armz * fx)
            out["arms"].append((armx, armz))
            out["pos"].append((px, pz))
            out["vel"].append((qx, qz))
        out["acc"] = (fx_sum / self.fore_aft_mass(v, m), fz_sum / v.m - v.g, moment / v.J)
        out["linear"] = linear
        return out

    def derivatives(self, v, m):
        ax, az, alpha = self.kinematics(v, m)["acc"]
        return {"x": v.vx, "z": v.vz, "theta": v.omega, "vx": ax, "vz": az, "omega": alpha}

    def outputs(self, v, m):
        k = self.kinematics(v, m)
        ax, az, alpha = k["acc"]
        out: dict[str, Any] = {}
        names = [p for p, _ in self.attachments]
        mx = self.fore_aft_mass(v, m)
        energy = 0.5 * mx * v.vx * v.vx + 0.5 * v.m * v.vz * v.vz + 0.5 * v.J * v.omega * v.omega + v.m * v.g * v.z
        for j, p in enumerate(names):
            (armx, armz), (px, pz), (qx, qz) = k["arms"][j], k["pos"][j], k["vel"][j]
            out[f"{p}.x"], out[f"{p}.z"] = px, pz
            out[f"{p}.vx"], out[f"{p}.vz"] = qx, qz
            w2 = v.omega * v.omega
            out[f"{p}.ax"] = ax - alpha * armz - _pick(m, k["linear"], 0.0, w2 * armx)
            out[f"{p}.az"] = az + alpha * armx - _pick(m, k["linear"], 0.0, w2 * armz)
            for a, pa in (("x", px), ("z", pz)):
                e = pa - v[f"{p}.anchor_{a}"]
                energy = energy + 0.5 * v[f"{p}.k{a}"] * e * e
        hinges = [j for j, (_, kind) in enumerate(self.attachments) if kind == "hinge"]
        for jp in hinges:
            ppx, ppz = -k["arms"][jp][1], k["arms"][jp][0]
            for jq in hinges:
                pqx, pqz = -k["arms"][jq][1], k["arms"][jq][0]
                w = f"W.{names[jp]}.{names[jq]}."
                out[w + "xx"] = 1.0 / mx + ppx * pqx / v.J
                out[w + "xz"] = ppx * pqz / v.J
                out[w + "zx"] = ppz * pqx / v.J
                out[w + "zz"] = 1.0 / v.m + ppz * pqz / v.J
        out["energy"] = energy
        coords = self.body_coordinates(v)
        for (p, coord) in self.coordinate_parameters():
            out[f"{p}.{coord}"] = coords[names.index(p)][0 if coord == "rx" else 1]
        self.extra_outputs(v, m, k, out)
        return out

    def extra_outputs(self, v, m, k, out) -> None:
        """Hook for subclasses: add outputs to ``out`` from the kinematics ``k``."""


class VehicleBody(PlanarBody):
    """Sprung vehicle body (tractor or trailer): a :class:`PlanarBody` with a separate fore-aft mass.

    World x forward, z up, coordinates from the static equilibrium (``g`` = 0 by default, as in the
    report). The fore-aft mass ``m_x`` (kg; 0 means ``m`` plus the carried axle masses) carries the axle
    sets, which ride along fore-aft with the body (the report's M6 = M1 + M3 + M4, M7 = M2 + M5, after
    (II-13); kinetic energy (II-9a)), while ``m`` is the sprung mass of the vertical motion.
    ``pitch`` = -theta (rad): positive lifts the rear, nose down (sign of the report's theta1, theta2).
    ``P.dx``, ``P.dz`` (m): displacement of attachment P from its rest position (both bodies at rest with
    their CGs at the origin), the positions a hinge between the two bodies' points joins ((II-5a,b)).
    Named lengths (``named_lengths``: L, N, R, S of the tractor, P, Q, T of the trailer) are parameters,
    and the attachment coordinate they stand for is sign * length in the equations (e.g. rear.rx = -N).
    """

    gravity_default = 0.0
    fore_aft_mass_default = 0.0
    #: masses riding along fore-aft with the body (axle sets): parameter name -> (default kg, description);
    #: the fore-aft mass is m + their sum unless ``m_x`` > 0 overrides it
    carried_masses: dict[str, tuple[float, str]] = {}
    #: positive named lengths (m) setting an attachment coordinate: name -> (attachment, "rx" | "rz", sign,
    #: description); the coordinate is sign * length (e.g. the rear axle point N behind the CG: rx = -N)
    named_lengths: dict[str, tuple[str, str, float, str]] = {}

    def coordinate_parameters(self):
        return {(point, coord): (name, sign) for name, (point, coord, sign, _) in self.named_lengths.items()}

    def named_length_default(self, name: str) -> float:
        point, coord, sign, _ = self.named_lengths[name]
        return sign * self.geometry[point][0 if coord == "rx" else 1]

    def declare_extra_parameters(self, d) -> None:
        d.parameter("m_x", self.fore_aft_mass_default, "kg",
                    "fore-aft mass, body plus axle sets (0: m plus the carried axle masses)", min=0.0)
        for name, (value, text) in self.carried_masses.items():
            d.parameter(name, value, "kg", f"{text} (moves fore-aft with the body)", min=0.0)
        for name, (point, coord, sign, text) in self.named_lengths.items():
            d.parameter(name, self.named_length_default(name), "m",  # horizontal distances are >= 0
                        f"{text}; {point}.{coord} = {sign:+g} * {name}", min=0.0 if coord == "rx" else None)

    def declare_extra_outputs(self, d) -> None:
        d.output("pitch", "rad", "pitch angle, positive lifts the rear (nose down)")
        d.output("pitch_rate", "rad/s", "pitch rate, positive lifts the rear")
        for p, _ in self.attachments:
            for a in AXES:
                d.output(f"{p}.d{a}", "m", f"world {a} displacement of {p} from its rest position")

    def fore_aft_mass(self, v, m):
        """Fore-aft mass (kg): ``m_x`` if > 0, else m plus the axle masses the body carries."""
        carried = v.m
        for name in self.carried_masses:
            carried = carried + v[name]
        return m.where(v.m_x > 0.0, v.m_x, carried)

    def extra_outputs(self, v, m, k, out) -> None:
        out["pitch"] = -v.theta
        out["pitch_rate"] = -v.omega
        for (p, _), (px, pz), (rx, rz) in zip(self.attachments, k["pos"], self.body_coordinates(v)):
            out[f"{p}.dx"] = px - rx
            out[f"{p}.dz"] = pz - rz
