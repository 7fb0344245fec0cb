"""1-D translational building blocks of the quarter car (Zhu & Liang, eqs. (1)-(6)).

Coordinates are measured from the static equilibrium, positive up, in metres. Gravity acts on the
masses; the springs carry their static preload through the static deflection ``delta`` (the paper's
delta_s, delta_u), which the master's equilibrium solve sets at initialization.
"""

from __future__ import annotations

from .form import Exact, FormUnit, NoStates


class PointMass(FormUnit):
    """Point mass under gravity with force inputs at its ports (eqs. (1), (2)).

    Each port ``p`` has inputs ``f_p`` (N, force on the mass, positive up) and ``f_p_rate`` (N/s, its
    slope within the step). Integration is exact (framework ``Exact``): with F(s) = F0 + F1 s the
    position and velocity at t+h follow from the matrix exponential, so the unit adds no integration error.
    """

    mass_default = 1.0
    gravity_default = 9.81
    gravity_text = "gravitational acceleration"
    port_names: tuple[str, ...] = ("bottom",)
    coordinate = "x"  # name of the position state and output (its start parameter: <coordinate>0)
    position_text = "position from static equilibrium, positive up"
    velocity_text = "velocity, positive up"
    equilibrium_at_init = True  # in initialization mode show x = v = 0 (the equilibrium), not the start values

    def declare(self, d) -> None:
        q = self.coordinate
        d.parameter("m", self.mass_default, "kg", "mass", positive=True)
        d.parameter("g", self.gravity_default, "m/s2", self.gravity_text)
        d.parameter(f"{q}0", 0.0, "m", f"initial {self.position_text}")
        d.parameter("v0", 0.0, "m/s", f"initial {self.velocity_text}")
        for p in self.port_names:
            d.input(f"f_{p}", 0.0, "N", f"force on the mass at port {p}, positive up", rate=True)
        at_init = 0.0 if self.equilibrium_at_init else None  # the equilibrium solve's view of the mass
        d.state(q, "m", self.position_text, start=f"{q}0", init_mode=at_init)
        d.state("v", "m/s", self.velocity_text, start="v0", init_mode=at_init)
        d.output("a", "m/s2", "acceleration, positive up (eq. (1)/(2))")
        for p in self.port_names:
            d.port(p, "body", x=q, v="v", a="a", f=f"f_{p}")
        d.integrator = Exact()

    def acceleration(self, v):
        """Eq. (1)/(2): sum of port forces over mass, minus g (m/s^2)."""
        return sum(v[f"f_{p}"] for p in self.port_names) / v.m - v.g

    def derivatives(self, v, m):
        return {self.coordinate: v.v, "v": self.acceleration(v)}

    def outputs(self, v, m):
        return {"a": self.acceleration(v)}


class CubicSpringDamper(FormUnit):
    """Massless cubic spring and linear damper between a top and a bottom port.

    Extension e = x_top - x_bottom - delta (delta: static compression, m). Spring force eqs. (3)/(4):
    f_k = k1 e + k2 e^2 + k3 e^3; damper eqs. (5)/(6): f_c = c (v_top - v_bottom). ``force`` = f_k + f_c
    (N, tension positive: the paper's f_ks + f_cs). The force on the top body is -force, on the bottom +force.
    ``liftoff`` = 1 clips the force at 0 N in tension (the element only pushes: a tyre that lifts off).
    Stateless: its outputs are algebraic in its inputs (direct feedthrough derived from the equations).
    """

    defaults = {"k1": 1.0, "k2": 0.0, "k3": 0.0, "c": 0.0}

    def declare(self, d) -> None:
        k = self.defaults
        d.parameter("k1", k["k1"], "N/m", "linear stiffness", min=0.0)
        d.parameter("k2", k["k2"], "N/m2", "quadratic stiffness")
        d.parameter("k3", k["k3"], "N/m3", "cubic stiffness")
        d.parameter("c", k["c"], "N.s/m", "viscous damping", min=0.0)
        d.parameter("delta", 0.0, "m", "static compression at equilibrium (set by the equilibrium solve)")
        d.parameter("liftoff", 0.0, "1", "1: the element only pushes (force clipped at 0 N when it would pull: "
                    "a tyre lifting off the road); 0: polynomial force in tension too", min=0.0, max=1.0)
        for side in ("top", "bottom"):
            d.input(f"x_{side}", 0.0, "m", f"position of the {side} end, positive up")
            d.input(f"v_{side}", 0.0, "m/s", f"velocity of the {side} end, positive up")
        d.output("force", "N", "spring + damper force, tension positive (eqs. (3)+(5) or (4)+(6))")
        d.output("f_top", "N", "force on the top body, positive up")
        d.output("f_bottom", "N", "force on the bottom body, positive up")
        d.output("extension", "m", "spring extension e = x_top - x_bottom - delta")
        d.port("top", "element", x="x_top", v="v_top", f="f_top")
        d.port("bottom", "element", x="x_bottom", v="v_bottom", f="f_bottom")
        d.integrator = NoStates()

    def outputs(self, v, m):
        e = v.x_top - v.x_bottom - v.delta
        f = v.k1 * e + v.k2 * e * e + v.k3 * e ** 3 + v.c * (v.v_top - v.v_bottom)  # eqs. (3)+(5) / (4)+(6)
        f = m.where(v.liftoff > 0.5, m.min(f, 0.0), f)  # lift-off: no tension (force > 0 would pull)
        return {"force": f, "f_top": -f, "f_bottom": f, "extension": e}


class RoadProfile(FormUnit):
    """Prescribed road displacement x_r(t) under the tire (eqs. (4), (6)).

    ``kind`` "sine": x_r = amplitude sin(2 pi frequency t) (the paper's A sin(omega t); its text says
    A cos(omega t), but eqs. (4) and (6) use sin and cos consistently with sine), "step": raised-cosine
    step of height ``amplitude`` starting at ``start`` lasting ``duration``, "bump": single raised-cosine
    bump of height ``amplitude`` and length ``duration`` starting at ``start``. Exact analytic values.
    """

    amplitude_default = 0.01
    frequency_default = 2.0

    def declare(self, d) -> None:
        d.parameter("amplitude", self.amplitude_default, "m", "road amplitude A (sine) or height (step, bump)")
        d.parameter("frequency", self.frequency_default, "Hz", "sine frequency f = omega / (2 pi)", min=0.0)
        d.choice("kind", "sine", ("sine", "step", "bump"), "road profile")
        d.parameter("start", 0.0, "s", "start time of step or bump")
        d.parameter("duration", 0.05, "s", "rise time of the step, length of the bump", positive=True)
        d.output("x", "m", "road displacement x_r, positive up")
        d.output("v", "m/s", "road velocity dx_r/dt")
        d.port("surface", "body", x="x", v="v")
        d.integrator = NoStates()

    def outputs(self, v, m):
        a, t = v.amplitude, v.time
        w = 2.0 * m.pi * v.frequency
        sine_x, sine_v = a * m.sin(w * t), a * w * m.cos(w * t)
        s = (t - v.start) / v.duration
        before, after = s <= 0.0, s >= 1.0
        step_x = m.where(before, 0.0, m.where(after, a, a * 0.5 * (1.0 - m.cos(m.pi * s))))
        step_v = m.where(m.logical_or(before, after), 0.0, a * 0.5 * m.pi / v.duration * m.sin(m.pi * s))
        outside = m.logical_or(before, after)
        bump_x = m.where(outside, 0.0, a * 0.5 * (1.0 - m.cos(2.0 * m.pi * s)))
        bump_v = m.where(outside, 0.0, a * 0.5 * (2.0 * m.pi / v.duration) * m.sin(2.0 * m.pi * s))
        is_sine, is_step = v.kind == "sine", v.kind == "step"
        return {"x": m.where(is_sine, sine_x, m.where(is_step, step_x, bump_x)),
                "v": m.where(is_sine, sine_v, m.where(is_step, step_v, bump_v))}


class VerticalMass(PointMass):
    """Point mass moving vertically (an axle set), ports ``top`` and ``bottom`` (outputs z, v, a).

    Like :class:`PointMass` but for vehicle models whose coordinates are measured from the static
    equilibrium (gravity ``g`` defaults to 0, as in the tractor-semitrailer report). The outputs show the
    initial position ``z0`` and velocity ``v0`` already in initialization mode, so an equilibrium solve
    may use ``z0`` as an unknown. Integration is exact for forces linear in time within the step.
    """

    gravity_default = 0.0
    gravity_text = "gravitational acceleration (0: coordinates from static equilibrium)"
    port_names: tuple[str, ...] = ("top", "bottom")
    coordinate = "z"
    position_text = "vertical position, positive up"
    velocity_text = "vertical velocity, positive up"
    equilibrium_at_init = False  # z0 is an unknown of the equilibrium solve: show it


class LinearSpringDamper(FormUnit):
    """Massless linear spring k and damper c between a top and a bottom port (tyre or suspension).

    Compression d = x_bottom - x_top + delta (delta: static compression, m, 0 when coordinates are measured
    from the static equilibrium). ``force`` = k d + c (v_bottom - v_top) is the force the element pushes
    the top body up with (N, compression positive; for a tyre: the dynamic tyre force on the axle,
    K (G - X) + C (G' - X') of the tractor-semitrailer report). Top body gets +force, bottom body -force.
    Stateless (outputs algebraic in the inputs).
    """

    defaults = {"k": 1.0, "c": 0.0}

    def declare(self, d) -> None:
        d.parameter("k", self.defaults["k"], "N/m", "stiffness", min=0.0)
        d.parameter("c", self.defaults["c"], "N.s/m", "viscous damping", min=0.0)
        d.parameter("delta", 0.0, "m", "static compression (0: coordinates from static equilibrium)")
        for side in ("top", "bottom"):
            d.input(f"x_{side}", 0.0, "m", f"position of the {side} end, positive up")
            d.input(f"v_{side}", 0.0, "m/s", f"velocity of the {side} end, positive up")
        d.output("force", "N", "force on the top body, positive up (compression positive)")
        d.output("f_bottom", "N", "force on the bottom body, positive up")
        d.port("top", "element", x="x_top", v="v_top", f="force")
        d.port("bottom", "element", x="x_bottom", v="v_bottom", f="f_bottom")
        d.integrator = NoStates()

    def outputs(self, v, m):
        f = v.k * (v.x_bottom - v.x_top + v.delta) + v.c * (v.v_bottom - v.v_top)
        return {"force": f, "f_bottom": -f}
