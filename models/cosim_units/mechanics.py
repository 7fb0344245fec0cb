"""1-D translational building blocks of the quarter car (Zhu & Liang, eqs. (1)-(6)).

Coordinates are measured from the static equilibrium, positive up, in metres. Gravity acts on the
masses; the springs carry their static preload through the static deflection ``delta`` (the paper's
delta_s, delta_u), which the master's equilibrium solve sets at initialization.
"""

from __future__ import annotations

import math
from typing import Any

from .base import Unit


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
        forces = []
        for p in self.port_names:
            self.input(f"f_{p}", 0.0, "N", f"force on the mass at port {p}, positive up")
            self.input(f"f_{p}_rate", 0.0, "N/s", f"slope of f_{p} within the step", rate_of=f"f_{p}")
            forces.append(f"f_{p}")
        self._forces = forces
        self.output("x", "m", "position from static equilibrium, positive up", getter=lambda: self.x)
        self.output("v", "m/s", "velocity, positive up", getter=lambda: self.v)
        self.output("a", "m/s2", "acceleration, positive up (eq. (1)/(2))", getter=self.acceleration,
                    depends=forces)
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
