"""1-D translational building blocks of the quarter car (Zhu & Liang, eqs. (1)-(6)).

Coordinates are measured from the static equilibrium, positive up, in metres. Gravity acts on the
masses; the springs carry their static preload through the static deflection ``delta`` (the paper's
delta_s, delta_u), which the master's equilibrium solve sets at initialization.
"""

from __future__ import annotations

import math
from typing import Any

from .base import Unit


def force_inputs(unit: Unit, port_names: tuple[str, ...]) -> list[str]:
    """Declare ``f_p`` (N, force on the body at port p, positive up) and its rate input ``f_p_rate`` (N/s)
    for every port; returns the force input names."""
    forces = []
    for p in port_names:
        unit.input(f"f_{p}", 0.0, "N", f"force on the mass at port {p}, positive up")
        unit.input(f"f_{p}_rate", 0.0, "N/s", f"slope of f_{p} within the step", rate_of=f"f_{p}")
        forces.append(f"f_{p}")
    return forces


class PointMass(Unit):
    """Point mass under gravity with force inputs at its ports (eqs. (1), (2)).

    Each port ``p`` has inputs ``f_p`` (N, force on the mass, positive up) and ``f_p_rate`` (N/s, its
    slope within the step). Integration is exact: with F(s) = F0 + F1 s the mass's position and
    velocity at t+h are closed-form polynomials in h, so the unit adds no integration error.
    """

    mass_default = 1.0
    port_names: tuple[str, ...] = ("bottom",)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("m", self.mass_default, "kg", "mass")
        self.parameter("g", 9.81, "m/s2", "gravitational acceleration")
        self.parameter("x0", 0.0, "m", "initial position from static equilibrium, positive up")
        self.parameter("v0", 0.0, "m/s", "initial velocity, positive up")
        self.x = 0.0
        self.v = 0.0
        self._forces = force_inputs(self, self.port_names)
        self.output("x", "m", "position from static equilibrium, positive up", getter=lambda: self.x)
        self.output("v", "m/s", "velocity, positive up", getter=lambda: self.v)
        self.output("a", "m/s2", "acceleration, positive up (eq. (1)/(2))", getter=self.acceleration,
                    depends=self._forces)
        for p in self.port_names:
            self.port(p, "body", x="x", v="v", a="a", f=f"f_{p}")

    def _force(self) -> tuple[float, float]:
        f0 = sum(getattr(self, f) for f in self._forces)
        f1 = sum(getattr(self, f + "_rate") for f in self._forces)
        return f0, f1

    def acceleration(self) -> float:
        """Eq. (1)/(2): sum of port forces over mass, minus g (m/s^2)."""
        return self._force()[0] / self.m - self.g

    def initialize(self) -> None:
        self.x, self.v = self.x0, self.v0

    def step(self, t: float, h: float) -> None:
        f0, f1 = self._force()
        a0, j = f0 / self.m - self.g, f1 / self.m
        self.x += self.v * h + a0 * h * h / 2.0 + j * h ** 3 / 6.0
        self.v += a0 * h + j * h * h / 2.0


class CubicSpringDamper(Unit):
    """Massless cubic spring and linear damper between a top and a bottom port.

    Extension e = x_top - x_bottom - delta (delta: static compression, m). Spring force eqs. (3)/(4):
    f_k = k1 e + k2 e^2 + k3 e^3; damper eqs. (5)/(6): f_c = c (v_top - v_bottom). ``force`` = f_k + f_c
    (N, tension positive: the paper's f_ks + f_cs). The force on the top body is -force, on the bottom +force.
    Stateless: its outputs are algebraic in its inputs (direct feedthrough), and do_step does nothing.
    """

    defaults = {"k1": 1.0, "k2": 0.0, "k3": 0.0, "c": 0.0}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        d = self.defaults
        self.parameter("k1", d["k1"], "N/m", "linear stiffness")
        self.parameter("k2", d["k2"], "N/m2", "quadratic stiffness")
        self.parameter("k3", d["k3"], "N/m3", "cubic stiffness")
        self.parameter("c", d["c"], "N.s/m", "viscous damping")
        self.parameter("delta", 0.0, "m", "static compression at equilibrium (set by the equilibrium solve)")
        ins = {}
        for side in ("top", "bottom"):
            self.input(f"x_{side}", 0.0, "m", f"position of the {side} end, positive up")
            self.input(f"v_{side}", 0.0, "m/s", f"velocity of the {side} end, positive up")
            ins[side] = [f"x_{side}", f"v_{side}"]
        both = ins["top"] + ins["bottom"]
        self.output("force", "N", "spring + damper force, tension positive (eqs. (3)+(5) or (4)+(6))",
                    getter=self.force, depends=both)
        self.output("f_top", "N", "force on the top body, positive up", getter=lambda: -self.force(), depends=both)
        self.output("f_bottom", "N", "force on the bottom body, positive up", getter=self.force, depends=both)
        self.output("extension", "m", "spring extension e = x_top - x_bottom - delta",
                    getter=self.extension, depends=["x_top", "x_bottom"])
        self.port("top", "element", x="x_top", v="v_top", f="f_top")
        self.port("bottom", "element", x="x_bottom", v="v_bottom", f="f_bottom")

    def extension(self) -> float:
        return self.x_top - self.x_bottom - self.delta

    def force(self) -> float:
        """Tension (N): eq. (3)/(4) cubic spring plus eq. (5)/(6) damper."""
        e = self.extension()
        return self.k1 * e + self.k2 * e * e + self.k3 * e ** 3 + self.c * (self.v_top - self.v_bottom)

    def step(self, t: float, h: float) -> None:
        """Massless element: nothing to integrate."""


class RoadProfile(Unit):
    """Prescribed road displacement x_r(t) under the tire (eqs. (4), (6)).

    ``kind`` "sine": x_r = amplitude sin(2 pi frequency t) (the paper's A sin(omega t); its text says
    A cos(omega t), but eqs. (4) and (6) use sin and cos consistently with sine), 2 = raised-cosine step
    of height ``amplitude`` starting at ``start`` lasting ``duration``, 3 = single raised-cosine bump of
    height ``amplitude`` and length ``duration`` starting at ``start``. Exact analytic values.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("amplitude", 0.01, "m", "road amplitude A (sine) or height (step, bump)")
        self.parameter("frequency", 2.0, "Hz", "sine frequency f = omega / (2 pi)")
        self.string_parameter("kind", "sine", "road profile", ("sine", "step", "bump"))
        self.parameter("start", 0.0, "s", "start time of step or bump")
        self.parameter("duration", 0.05, "s", "rise time of the step, length of the bump")
        self.output("x", "m", "road displacement x_r, positive up", getter=lambda: self._profile(self.time)[0])
        self.output("v", "m/s", "road velocity dx_r/dt", getter=lambda: self._profile(self.time)[1])
        self.port("surface", "body", x="x", v="v")

    def initialize(self) -> None:
        if self.kind != "sine" and self.duration <= 0.0:
            raise ValueError(f"duration must be > 0 s, got {self.duration}")

    def _profile(self, t: float) -> tuple[float, float]:
        a, kind = self.amplitude, self.kind
        if kind == "sine":
            w = 2.0 * math.pi * self.frequency
            return a * math.sin(w * t), a * w * math.cos(w * t)
        if self.duration <= 0.0:  # invalid; initialize() reports it
            return 0.0, 0.0
        s = (t - self.start) / self.duration
        if s <= 0.0:
            return 0.0, 0.0
        if kind == "step":
            if s >= 1.0:
                return a, 0.0
            return a * 0.5 * (1.0 - math.cos(math.pi * s)), a * 0.5 * math.pi / self.duration * math.sin(math.pi * s)
        if s >= 1.0:
            return 0.0, 0.0
        w = 2.0 * math.pi / self.duration
        return a * 0.5 * (1.0 - math.cos(2.0 * math.pi * s)), a * 0.5 * w * math.sin(2.0 * math.pi * s)

    def step(self, t: float, h: float) -> None:
        """Nothing to integrate: the profile is evaluated at the unit's time."""


class VerticalMass(Unit):
    """Point mass moving vertically (an axle set), ports ``top`` and ``bottom`` (outputs z, v, a).

    Like :class:`PointMass` but for vehicle models whose coordinates are measured from the static
    equilibrium (gravity ``g`` defaults to 0, as in the tractor-semitrailer report). The initial position
    ``z0`` and velocity ``v0`` show in the outputs already in initialization mode, so an equilibrium solve
    may use ``z0`` as an unknown. Integration is exact for forces linear in time within the step.
    """

    mass_default = 1.0
    port_names: tuple[str, ...] = ("top", "bottom")

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("m", self.mass_default, "kg", "mass")
        self.parameter("g", 0.0, "m/s2", "gravitational acceleration (0: coordinates from static equilibrium)")
        from pythonfmu import Fmi2Causality, Fmi2Variability

        par, fixed = Fmi2Causality.parameter, Fmi2Variability.fixed
        self._declare("z0", par, "m", "initial position, positive up", 0.0, fixed, None, self._set_z0)
        self._declare("v0", par, "m/s", "initial velocity, positive up", 0.0, fixed, None, self._set_v0)
        self.z = 0.0
        self.v = 0.0
        forces = force_inputs(self, self.port_names)
        self._forces = tuple(forces)
        self._rates = tuple(f + "_rate" for f in forces)
        self.output("z", "m", "vertical position, positive up", getter=lambda: self.z)
        self.output("v", "m/s", "vertical velocity, positive up", getter=lambda: self.v)
        self.output("a", "m/s2", "vertical acceleration, positive up", getter=self.acceleration, depends=forces)
        for p in self.port_names:
            self.port(p, "body", x="z", v="v", a="a", f=f"f_{p}")

    def _set_z0(self, value: float) -> None:
        self.z0 = self.z = float(value)

    def _set_v0(self, value: float) -> None:
        self.v0 = self.v = float(value)

    def acceleration(self) -> float:
        """Sum of the port forces over the mass, minus g (m/s^2)."""
        return sum(getattr(self, f) for f in self._forces) / self.m - self.g

    def initialize(self) -> None:
        self.z, self.v = self.z0, self.v0

    def step(self, t: float, h: float) -> None:
        a0 = sum(getattr(self, f) for f in self._forces) / self.m - self.g
        j = sum(getattr(self, f) for f in self._rates) / self.m
        self.z += self.v * h + a0 * h * h / 2.0 + j * h ** 3 / 6.0
        self.v += a0 * h + j * h * h / 2.0


class LinearSpringDamper(Unit):
    """Massless linear spring k and damper c between a top and a bottom port (tyre or suspension).

    Compression d = x_bottom - x_top + delta (delta: static compression, m, 0 when coordinates are measured
    from the static equilibrium). ``force`` = k d + c (v_bottom - v_top) is the force the element pushes
    the top body up with (N, compression positive; for a tyre: the dynamic tyre force on the axle,
    K (G - X) + C (G' - X') of the tractor-semitrailer report). Top body gets +force, bottom body -force.
    Stateless (outputs algebraic in the inputs).
    """

    defaults = {"k": 1.0, "c": 0.0}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("k", self.defaults["k"], "N/m", "stiffness")
        self.parameter("c", self.defaults["c"], "N.s/m", "viscous damping")
        self.parameter("delta", 0.0, "m", "static compression (0: coordinates from static equilibrium)")
        for side in ("top", "bottom"):
            self.input(f"x_{side}", 0.0, "m", f"position of the {side} end, positive up")
            self.input(f"v_{side}", 0.0, "m/s", f"velocity of the {side} end, positive up")
        both = ["x_top", "v_top", "x_bottom", "v_bottom"]
        self.output("force", "N", "force on the top body, positive up (compression positive)",
                    getter=self.force, depends=both)
        self.output("f_bottom", "N", "force on the bottom body, positive up", getter=lambda: -self.force(),
                    depends=both)
        self.port("top", "element", x="x_top", v="v_top", f="force")
        self.port("bottom", "element", x="x_bottom", v="v_bottom", f="f_bottom")

    def force(self) -> float:
        """k (x_bottom - x_top + delta) + c (v_bottom - v_top), N."""
        return self.k * (self.x_bottom - self.x_top + self.delta) + self.c * (self.v_bottom - self.v_top)

    def step(self, t: float, h: float) -> None:
        """Massless element: nothing to integrate."""


def _planar_body():
    from .rigid import PlanarBody

    return PlanarBody


class VehicleBody(_planar_body()):
    """Sprung vehicle body (tractor or trailer): a ``rigid.PlanarBody`` with a separate fore-aft mass.

    World x forward, z up, coordinates from the static equilibrium (``g`` = 0 by default). The fore-aft
    mass ``m_x`` (kg; 0 means ``m``) carries the axle sets, which ride along fore-aft with the body (the
    report's M6 = M1 + M3 + M4, M7 = M2 + M5), while ``m`` is the sprung mass of the vertical motion.
    ``pitch`` = -theta (rad): positive lifts the rear, nose down (sign of the tractor-semitrailer report).
    ``P.dx``, ``P.dz`` (m): displacement of attachment P from its rest position (both bodies at rest with
    their CGs at the origin), the positions a hinge between the two bodies' points joins.
    """

    fore_aft_mass_default = 0.0
    #: masses riding along fore-aft with the body (axle sets): parameter name -> (default kg, description);
    #: the fore-aft mass is m + their sum unless ``m_x`` > 0 overrides it
    carried_masses: dict[str, tuple[float, str]] = {}
    #: positive named lengths (m) setting an attachment coordinate: name -> (attachment, "rx" | "rz", sign,
    #: description); the coordinate is sign * length (e.g. the rear axle point N behind the CG: rx = -N)
    named_lengths: dict[str, tuple[str, str, float, str]] = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.g = 0.0
        self.parameter("m_x", self.fore_aft_mass_default, "kg",
                       "fore-aft mass, body plus axle sets (0: m plus the carried axle masses)")
        for name, (value, text) in self.carried_masses.items():
            self.parameter(name, value, "kg", f"{text} (moves fore-aft with the body)")
        from pythonfmu import Fmi2Causality, Fmi2Variability

        for name, (point, coord, sign, text) in self.named_lengths.items():
            default = sign * self.geometry[point][0 if coord == "rx" else 1]

            def setter(value, name=name, attr=f"{point}_{coord}", sign=sign):
                setattr(self, name, float(value))
                setattr(self, attr, sign * float(value))

            setattr(self, name, default)
            self._declare(name, Fmi2Causality.parameter, "m", f"{text}; sets {point}.{coord} = {sign:+g} * {name}",
                          default, Fmi2Variability.fixed, None, setter)
        self.output("pitch", "rad", "pitch angle, positive lifts the rear (nose down)", getter=lambda: -self.y[2])
        self.output("pitch_rate", "rad/s", "pitch rate, positive lifts the rear", getter=lambda: -self.y[5])
        for j, p in enumerate(self._names):
            for i, a in enumerate(("x", "z")):
                self.output(f"{p}.d{a}", "m", f"world {a} displacement of {p} from its rest position",
                            getter=lambda j=j, i=i: self._point(j)[0][i] - self._r[j][i])

    # Output getters ask for one component at a time (x, z of every point, their accelerations, W entries);
    # the caches below compute each quantity once per state instead of once per output.
    def _points(self, y):
        key = (y.tobytes(), self._r.tobytes(), self.kinematics)
        cache = self.__dict__.get("_points_cache")
        if cache is not None and cache[0] == key:
            return cache[1]
        out = super()._points(y)
        self._points_cache = (key, out)
        return out

    def _point_acc(self, j):
        key = (self.y.tobytes(), self._r.tobytes(), self.kinematics,
               tuple(getattr(self, f) for names in self._fnames for f in names[:2]))
        cache = self.__dict__.get("_acc_cache")
        if cache is None or cache[0] != key:
            cache = (key, {})
            self._acc_cache = cache
        if j not in cache[1]:
            cache[1][j] = super()._point_acc(j)
        return cache[1][j]

    def _w(self, jp, jq):
        key = (float(self.y[2]), self._r.tobytes(), self.kinematics, self._fore_aft_mass(), self.m, self.J, jp, jq)
        cache = self.__dict__.setdefault("_w_cache", {})
        w = cache.get(key)
        if w is None:
            if len(cache) > 64:
                cache.clear()
            w = cache[key] = self._w_uncached(jp, jq)
        return w

    def _w_uncached(self, jp, jq):
        w = super()._w(jp, jq)
        w[0, 0] += 1.0 / self._fore_aft_mass() - 1.0 / self.m
        return w

    def _fore_aft_mass(self) -> float:
        """Fore-aft mass (kg): ``m_x`` if > 0, else m plus the axle masses the body carries."""
        mx = getattr(self, "m_x", 0.0)
        if mx > 0.0:
            return mx
        return self.m + sum(getattr(self, name, 0.0) for name in self.carried_masses)

    def _rhs(self, y, forces):
        out = super()._rhs(y, forces)
        out[3] *= self.m / self._fore_aft_mass()
        return out

    def _linear_matrix(self):
        a = super()._linear_matrix()
        a[3] *= self.m / self._fore_aft_mass()
        return a

    def _generalized(self, forces):
        q = super()._generalized(forces)
        q[0] *= self.m / self._fore_aft_mass()
        return q

    def energy(self) -> float:
        return super().energy() + 0.5 * (self._fore_aft_mass() - self.m) * self.y[3] ** 2

    def initialize(self) -> None:
        super().initialize()
        self._a_lin = self._linear_matrix()
