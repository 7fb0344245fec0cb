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
    port_names: tuple[str, ...] = ("bottom",)

    def declare(self, d) -> None:
        d.parameter("m", self.mass_default, "kg", "mass", positive=True)
        d.parameter("g", 9.81, "m/s2", "gravitational acceleration")
        d.parameter("x0", 0.0, "m", "initial position from static equilibrium, positive up")
        d.parameter("v0", 0.0, "m/s", "initial velocity, positive up")
        for p in self.port_names:
            d.input(f"f_{p}", 0.0, "N", f"force on the mass at port {p}, positive up", rate=True)
        # in initialization mode (the equilibrium solve) the mass shows the equilibrium, x = v = 0
        d.state("x", "m", "position from static equilibrium, positive up", start="x0", init_mode=0.0)
        d.state("v", "m/s", "velocity, positive up", start="v0", init_mode=0.0)
        d.output("a", "m/s2", "acceleration, positive up (eq. (1)/(2))")
        for p in self.port_names:
            d.port(p, "body", x="x", v="v", a="a", f=f"f_{p}")
        d.integrator = Exact()

    def acceleration(self, v):
        """Eq. (1)/(2): sum of port forces over mass, minus g (m/s^2)."""
        return sum(v[f"f_{p}"] for p in self.port_names) / v.m - v.g

    def derivatives(self, v, m):
        return {"x": v.v, "v": self.acceleration(v)}

    def outputs(self, v, m):
        return {"a": self.acceleration(v)}


class CubicSpringDamper(FormUnit):
    """Massless cubic spring and linear damper between a top and a bottom port.

    Extension e = x_top - x_bottom - delta (delta: static compression, m). Spring force eqs. (3)/(4):
    f_k = k1 e + k2 e^2 + k3 e^3; damper eqs. (5)/(6): f_c = c (v_top - v_bottom). ``force`` = f_k + f_c
    (N, tension positive: the paper's f_ks + f_cs). The force on the top body is -force, on the bottom +force.
    Stateless: its outputs are algebraic in its inputs (direct feedthrough derived from the equations).
    """

    defaults = {"k1": 1.0, "k2": 0.0, "k3": 0.0, "c": 0.0}

    def declare(self, d) -> None:
        k = self.defaults
        d.parameter("k1", k["k1"], "N/m", "linear stiffness")
        d.parameter("k2", k["k2"], "N/m2", "quadratic stiffness")
        d.parameter("k3", k["k3"], "N/m3", "cubic stiffness")
        d.parameter("c", k["c"], "N.s/m", "viscous damping", min=0.0)
        d.parameter("delta", 0.0, "m", "static compression at equilibrium (set by the equilibrium solve)")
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
        return {"force": f, "f_top": -f, "f_bottom": f, "extension": e}


class RoadProfile(FormUnit):
    """Prescribed road displacement x_r(t) under the tire (eqs. (4), (6)).

    ``kind`` "sine": x_r = amplitude sin(2 pi frequency t) (the paper's A sin(omega t); its text says
    A cos(omega t), but eqs. (4) and (6) use sin and cos consistently with sine), "step": raised-cosine
    step of height ``amplitude`` starting at ``start`` lasting ``duration``, "bump": single raised-cosine
    bump of height ``amplitude`` and length ``duration`` starting at ``start``. Exact analytic values.
    """

    def declare(self, d) -> None:
        d.parameter("amplitude", 0.01, "m", "road amplitude A (sine) or height (step, bump)")
        d.parameter("frequency", 2.0, "Hz", "sine frequency f = omega / (2 pi)")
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


class VerticalMass(FormUnit):
    """Point mass moving vertically (an axle set), ports ``top`` and ``bottom`` (outputs z, v, a).

    Like :class:`PointMass` but for vehicle models whose coordinates are measured from the static
    equilibrium (gravity ``g`` defaults to 0, as in the tractor-semitrailer report). The outputs show the
    initial position ``z0`` and velocity ``v0`` already in initialization mode, so an equilibrium solve
    may use ``z0`` as an unknown. Integration is exact for forces linear in time within the step.
    """

    mass_default = 1.0
    port_names: tuple[str, ...] = ("top", "bottom")

    def declare(self, d) -> None:
        d.parameter("m", self.mass_default, "kg", "mass", positive=True)
        d.parameter("g", 0.0, "m/s2", "gravitational acceleration (0: coordinates from static equilibrium)")
        d.parameter("z0", 0.0, "m", "initial position, positive up")
        d.parameter("v0", 0.0, "m/s", "initial velocity, positive up")
        for p in self.port_names:
            d.input(f"f_{p}", 0.0, "N", f"force on the mass at port {p}, positive up", rate=True)
        d.state("z", "m", "vertical position, positive up", start="z0")
        d.state("v", "m/s", "vertical velocity, positive up", start="v0")
        d.output("a", "m/s2", "vertical acceleration, positive up")
        for p in self.port_names:
            d.port(p, "body", x="z", v="v", a="a", f=f"f_{p}")
        d.integrator = Exact()

    def acceleration(self, v):
        """Sum of the port forces over the mass, minus g (m/s^2)."""
        return sum(v[f"f_{p}"] for p in self.port_names) / v.m - v.g

    def derivatives(self, v, m):
        return {"z": v.v, "v": self.acceleration(v)}

    def outputs(self, v, m):
        return {"a": self.acceleration(v)}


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
