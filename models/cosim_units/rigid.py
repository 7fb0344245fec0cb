"""Rigid-body building blocks for hinge (constraint) coupling between FMUs.

Two bodies, both exposing what a constraint-coupling master needs at each *attachment point*:

* :class:`PointBody`: a point mass with 1, 2 or 3 translational axes (class attribute ``axes``), a linear
  spring-damper to a ground anchor on every axis, gravity along ``z`` (if ``z`` is an axis). Every
  attachment point sits at the centre of mass. Integration is exact (matrix exponential).
* :class:`PlanarBody`: a planar rigid body with fore-aft position ``x`` (m), vertical position ``z`` (m)
  and pitch ``theta`` (rad, positive counter-clockwise seen with x to the right and z up: a positive pitch
  lifts points with rx > 0). It has N attachment points (class attribute ``attachments``) given by
  body-frame coordinates ``P.rx``, ``P.rz`` (m, from the centre of mass), each either a ``"hinge"``
  point (exposes its interface inverse mass W) or a ``"force"`` port. Every attachment may also carry a
  linear spring-damper to a ground anchor (``P.kx``, ``P.kz``, ``P.cx``, ``P.cz``, ``P.anchor_x``,
  ``P.anchor_z``; all 0 by default). Gravity acts at the centre of mass.

  ``kinematics`` = ``"linear"`` (the linearized kinematics, small pitch: r_world = r + theta * perp(r),
  moment arms fixed at r) is integrated exactly by the matrix exponential of the linear ODE with
  linear-in-time forces. ``"nonlinear"`` (full rotation: r_world = R(theta) r, moment arm R(theta) r,
  centripetal terms) is integrated with classical RK4 on fixed sub-steps no longer than ``max_substep``
  (s, default 5e-4 s; local error well below 1e-9 relative per macro step for the frequencies used here,
  see tests/test_hinge.py::test_planar_nonlinear_integration_accuracy).

Variable names at attachment point ``P`` along axis ``a`` (a in x, y, z):
  outputs ``P.a`` (m, world position), ``P.va`` (m/s), ``P.aa`` (m/s2; depends on all force inputs),
  inputs ``P.fa`` (N, force on the body at P, world axes) and ``P.fa_rate`` (N/s, its slope in the step:
  the force is F(t+s) = P.fa + P.fa_rate * s for s in [0, H]),
  hinge points only: ``W.P.Q.ab`` (1/kg) = d(acceleration of P along a) / d(force at Q along b), for every
  hinge point Q of the body (Q = P: the point's own interface inverse mass; Q != P: cross terms).
Accelerations are evaluated with the force input *values* (the force at the start of the step).
Every body outputs ``energy`` (J): kinetic + spring + gravitational potential energy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import _NOT_STATE, Unit


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a degree-18 Taylor polynomial (rounding-level)."""
    norm = float(np.max(np.sum(np.abs(a), axis=0))) if a.size else 0.0
    s = max(0, int(math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0)
    b = a / (2.0 ** s)
    n = a.shape[0]
    term = np.eye(n)
    out = np.eye(n)
    for k in range(1, 19):
        term = term @ b / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def linear_step(a: np.ndarray, b0: np.ndarray, b1: np.ndarray, y: np.ndarray, h: float) -> np.ndarray:
    """Exact solution at h of y' = a y + b0 + b1 s, y(0) = y (augmented matrix exponential)."""
    return LinearPropagator(a).step(y, b0, b1, h)


_PROPAGATOR_CACHE: dict[bytes, dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}


class LinearPropagator:
    """Exact propagation of y' = A y + b0 + b1 s over [0, h]: y(h) = Phi y + Psi1 b0 + Psi2 b1.

    Phi = e^{Ah}, Psi1 = int_0^h e^{A(h-s)} ds, Psi2 = int_0^h e^{A(h-s)} s ds, all read from one
    exponential of the block matrix [[A, I, 0], [0, 0, I], [0, 0, 0]] h; cached per step size.
    """

    def __init__(self, a: np.ndarray) -> None:
        self.a = np.array(a, float)
        self.key = self.a.tobytes()

    def matrices(self, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cache = _PROPAGATOR_CACHE.setdefault(self.key, {})  # module level: not part of the FMU state
        got = cache.get(h)
        if got is None:
            n = len(self.a)
            m = np.zeros((3 * n, 3 * n))
            m[:n, :n] = self.a
            m[:n, n:2 * n] = np.eye(n)
            m[n:2 * n, 2 * n:] = np.eye(n)
            e = expm(m * h)
            got = (e[:n, :n].copy(), e[:n, n:2 * n].copy(), e[:n, 2 * n:].copy())
            if len(cache) > 8:
                cache.clear()
            cache[h] = got
        return got

    def step(self, y: np.ndarray, b0: np.ndarray, b1: np.ndarray, h: float) -> np.ndarray:
        phi, psi1, psi2 = self.matrices(h)
        return phi @ y + psi1 @ b0 + psi2 @ b1


class _FastState:
    """Rollback without deepcopy: the only mutable model state of these bodies are numpy arrays, which
    are copied; every other attribute is an immutable value or a structure fixed at initialization.
    (Rollback is per macro step on the hot path of constraint coupling; deepcopy dominated its cost.)"""

    def _get_fmu_state(self) -> dict[str, Any]:
        try:
            skip = _NOT_STATE
            return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()
                    if k not in skip}
        except Exception as exc:  # noqa: BLE001 - never escape into the host
            self._fail("get_fmu_state", exc)
            return {}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            self.__dict__.update({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in state.items()})
        except Exception as exc:  # noqa: BLE001
            self._fail("set_fmu_state", exc)


class PointBody(_FastState, Unit):
    """Point mass with axes ``axes`` and attachment points ``points`` (all at the centre of mass).

    Per axis a: ground spring ``k_a`` (N/m) and damper ``c_a`` (N.s/m) to ``anchor_a`` (m); initial
    ``a0`` (m), ``va0`` (m/s). Exact integration: the axes are decoupled linear ODEs with forces linear in
    time, solved by the matrix exponential. All points share the W block I/m (self and cross).
    """

    axes: tuple[str, ...] = ("x",)
    points: tuple[str, ...] = ("hinge",)
    mass_default = 1.0
    expose_inverse_mass = True

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("m", self.mass_default, "kg", "mass")
        self.parameter("g", 9.81 if "z" in self.axes else 0.0, "m/s2", "gravitational acceleration along -z")
        for a in self.axes:
            self.parameter(f"k_{a}", 0.0, "N/m", f"stiffness of the ground spring along {a}")
            self.parameter(f"c_{a}", 0.0, "N.s/m", f"damping of the ground damper along {a}")
            self.parameter(f"anchor_{a}", 0.0, "m", f"ground anchor of the spring along {a} (spring free there)")
            self.parameter(f"{a}0", 0.0, "m", f"initial position along {a}")
            self.parameter(f"v{a}0", 0.0, "m/s", f"initial velocity along {a}")
        self.pos = np.zeros(len(self.axes))
        self.vel = np.zeros(len(self.axes))
        self._prop: LinearPropagator | None = None
        self._cached: dict[str, np.ndarray] = {}
        self._inputs: list[tuple[str, str]] = []
        for p in self.points:
            for a in self.axes:
                self.input(f"{p}.f{a}", 0.0, "N", f"force on the body at point {p} along {a}")
                self.input(f"{p}.f{a}_rate", 0.0, "N/s", f"slope of {p}.f{a} within the step",
                           rate_of=f"{p}.f{a}")
                self._inputs.append((f"{p}_f{a}", f"{p}_f{a}_rate"))
        forces = [f"{p}.f{a}" for p in self.points for a in self.axes]
        for p in self.points:
            for i, a in enumerate(self.axes):
                self.output(f"{p}.{a}", "m", f"position of point {p} along {a}", getter=lambda i=i: self.pos[i])
                self.output(f"{p}.v{a}", "m/s", f"velocity of point {p} along {a}", getter=lambda i=i: self.vel[i])
                self.output(f"{p}.a{a}", "m/s2", f"acceleration of point {p} along {a}",
                            getter=lambda i=i: self._acc()[i], depends=forces)
                self.port(f"{p}_{a}", "body", x=f"{p}.{a}", v=f"{p}.v{a}", a=f"{p}.a{a}", f=f"{p}.f{a}")
        if self.expose_inverse_mass:
            for p in self.points:
                for q in self.points:
                    for a in self.axes:
                        for b in self.axes:
                            self.output(f"W.{p}.{q}.{a}{b}", "1/kg",
                                        f"interface inverse mass d(acc of {p} along {a})/d(force at {q} along {b})",
                                        getter=(lambda: 1.0 / self.m) if a == b else (lambda: 0.0))
        self.output("energy", "J", "kinetic + spring + gravitational potential energy", getter=self.energy)

    def _par(self, name: str) -> np.ndarray:
        cached = self._cached.get(name)
        if cached is not None:
            return cached
        return np.array([getattr(self, name.format(a=a)) for a in self.axes])

    def _forces(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.axes)
        f0, f1 = np.zeros(n), np.zeros(n)
        for j, (f, r) in enumerate(self._inputs):
            f0[j % n] += getattr(self, f)
            f1[j % n] += getattr(self, r)
        if "z" in self.axes:
            f0[self.axes.index("z")] -= self.m * self.g
        return f0, f1

    def _acc(self) -> np.ndarray:
        f0, _ = self._forces()
        k, c, anchor = self._par("k_{a}"), self._par("c_{a}"), self._par("anchor_{a}")
        return (f0 - k * (self.pos - anchor) - c * self.vel) / self.m

    def initialize(self) -> None:
        if self.m <= 0:
            raise ValueError(f"mass m must be > 0 kg, got {self.m}")
        self._cached = {}
        self.pos = self._par("{a}0").astype(float)
        self.vel = self._par("v{a}0").astype(float)
        self._cached = {key: self._par(key) for key in ("k_{a}", "c_{a}", "anchor_{a}")}
        self._prop = self._propagator()

    def energy(self) -> float:
        k, anchor = self._par("k_{a}"), self._par("anchor_{a}")
        e = 0.5 * self.m * float(self.vel @ self.vel) + 0.5 * float(k @ (self.pos - anchor) ** 2)
        if "z" in self.axes:
            e += self.m * self.g * self.pos[self.axes.index("z")]
        return e

    def step(self, t: float, h: float) -> None:
        if self._prop is None:
            self._prop = self._propagator()
        f0, f1 = self._forces()
        n = len(self.axes)
        y = np.concatenate([self.pos, self.vel])
        b0 = np.concatenate([np.zeros(n), (f0 + self._par("k_{a}") * self._par("anchor_{a}")) / self.m])
        b1 = np.concatenate([np.zeros(n), f1 / self.m])
        y = self._prop.step(y, b0, b1, h)
        self.pos, self.vel = y[:n].copy(), y[n:].copy()

    def _propagator(self) -> LinearPropagator:
        """y = [positions; velocities]: y' = [[0, I], [-K/m, -C/m]] y + forces / m."""
        n = len(self.axes)
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -np.diag(self._par("k_{a}")) / self.m
        a[n:, n:] = -np.diag(self._par("c_{a}")) / self.m
        return LinearPropagator(a)


class PlanarBody(_FastState, Unit):
    """Planar rigid body (x, z, theta) with attachment points; see the module docstring.

    Class attributes: ``attachments`` ((name, "hinge" | "force"), ...), ``geometry`` {name: (rx, rz)}
    default body-frame coordinates (m), ``mass_default`` (kg), ``inertia_default`` (kg.m2).
    """

    attachments: tuple[tuple[str, str], ...] = (("front", "hinge"), ("rear", "force"))
    geometry: dict[str, tuple[float, float]] = {"front": (1.0, 0.0), "rear": (-1.0, 0.0)}
    mass_default = 1.0
    inertia_default = 1.0
    kinematics_default = "linear"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("m", self.mass_default, "kg", "mass")
        self.parameter("J", self.inertia_default, "kg.m2", "pitch moment of inertia about the centre of mass")
        self.parameter("g", 9.81, "m/s2", "gravitational acceleration along -z")
        self.parameter("max_substep", 5e-4, "s", "longest RK4 sub-step (nonlinear kinematics only)")
        self.string_parameter("kinematics", self.kinematics_default,
                              "linear: small-pitch linearized kinematics (exact integration); "
                              "nonlinear: full rotation (RK4 sub-steps)", ("linear", "nonlinear"))
        for q, unit in (("x", "m"), ("z", "m"), ("theta", "rad")):
            self.parameter(f"{q}0", 0.0, unit, f"initial {q} of the centre of mass")
        for q, unit in (("vx", "m/s"), ("vz", "m/s"), ("omega", "rad/s")):
            self.parameter(f"{q}0", 0.0, unit, f"initial {q}")
        self.y = np.zeros(6)  # x, z, theta, vx, vz, omega
        names = [p for p, _ in self.attachments]
        self._names = names
        self._hinges = [p for p, kind in self.attachments if kind == "hinge"]
        for p, kind in self.attachments:
            if kind not in ("hinge", "force"):
                raise ValueError(f"attachment {p}: kind must be 'hinge' or 'force', got {kind!r}")
            rx, rz = self.geometry.get(p, (0.0, 0.0))
            self.parameter(f"{p}.rx", rx, "m", f"body-frame fore-aft coordinate of {p} from the centre of mass")
            self.parameter(f"{p}.rz", rz, "m", f"body-frame vertical coordinate of {p} from the centre of mass")
            for a in ("x", "z"):
                self.parameter(f"{p}.k{a}", 0.0, "N/m", f"stiffness of the ground spring at {p} along {a}")
                self.parameter(f"{p}.c{a}", 0.0, "N.s/m", f"damping of the ground damper at {p} along {a}")
                self.parameter(f"{p}.anchor_{a}", 0.0, "m", f"ground anchor of the spring at {p}, world {a}")
            for a in ("x", "z"):
                self.input(f"{p}.f{a}", 0.0, "N", f"force on the body at {p} along world {a}")
                self.input(f"{p}.f{a}_rate", 0.0, "N/s", f"slope of {p}.f{a} within the step", rate_of=f"{p}.f{a}")
        forces = [f"{p}.f{a}" for p in names for a in ("x", "z")]
        for j, p in enumerate(names):
            for i, a in enumerate(("x", "z")):
                self.output(f"{p}.{a}", "m", f"world {a} position of {p}",
                            getter=lambda j=j, i=i: self._point(j)[0][i])
                self.output(f"{p}.v{a}", "m/s", f"world {a} velocity of {p}",
                            getter=lambda j=j, i=i: self._point(j)[1][i])
                self.output(f"{p}.a{a}", "m/s2", f"world {a} acceleration of {p}",
                            getter=lambda j=j, i=i: self._point_acc(j)[i], depends=forces)
                self.port(f"{p}_{a}", "body", x=f"{p}.{a}", v=f"{p}.v{a}", a=f"{p}.a{a}", f=f"{p}.f{a}")
        for p in self._hinges:
            for q in self._hinges:
                jp, jq = names.index(p), names.index(q)
                for i, a in enumerate(("x", "z")):
                    for k, b in enumerate(("x", "z")):
                        self.output(f"W.{p}.{q}.{a}{b}", "1/kg",
                                    f"interface inverse mass d(acc of {p} along {a})/d(force at {q} along {b})",
                                    getter=lambda jp=jp, jq=jq, i=i, k=k: self._w(jp, jq)[i, k])
        for q, unit, idx in (("x", "m", 0), ("z", "m", 1), ("theta", "rad", 2), ("vx", "m/s", 3),
                             ("vz", "m/s", 4), ("omega", "rad/s", 5)):
            self.output(q, unit, f"{q} of the centre of mass", getter=lambda idx=idx: self.y[idx])
        self.output("energy", "J", "kinetic + spring + gravitational potential energy", getter=self.energy)
        self._initialized = False
        self._geometry()

    def get_real(self, vrs: list[int]) -> list[float]:
        if not self._initialized:  # initialization mode: parameters may have changed since the last call
            try:
                self._geometry()
            except Exception as exc:  # noqa: BLE001 - never escape into the host
                self._fail("get_real", exc)
        return super().get_real(vrs)

    # ---------------------------------------------------------------- geometry
    def initialize(self) -> None:
        if self.m <= 0 or self.J <= 0:
            raise ValueError(f"m and J must be > 0, got m={self.m} kg, J={self.J} kg.m2")
        if self.max_substep <= 0:
            raise ValueError(f"max_substep must be > 0 s, got {self.max_substep}")
        self._geometry()
        self._initialized = True

    def _geometry(self) -> None:
        """Initial state and geometry arrays from the parameters (also used before initialization)."""
        self.y = np.array([self.x0, self.z0, self.theta0, self.vx0, self.vz0, self.omega0], float)
        g = lambda p, s: np.array([getattr(self, f"{p}_{s}{a}") for a in ("x", "z")])  # noqa: E731
        self._r = np.array([[getattr(self, f"{p}_rx"), getattr(self, f"{p}_rz")] for p in self._names])
        self._k = np.array([g(p, "k") for p in self._names])
        self._c = np.array([g(p, "c") for p in self._names])
        self._anchor = np.array([[getattr(self, f"{p}_anchor_x"), getattr(self, f"{p}_anchor_z")]
                                 for p in self._names])
        self._fnames = [(f"{p}_fx", f"{p}_fz", f"{p}_fx_rate", f"{p}_fz_rate") for p in self._names]
        self._prop = LinearPropagator(self._linear_matrix())

    def _arms(self, theta: float) -> np.ndarray:
        """World-frame lever arms (N x 2) of the attachments: R(theta) r (nonlinear) or r (linear)."""
        if self.kinematics == "linear":
            return self._r
        c, s = math.cos(theta), math.sin(theta)
        r = self._r
        return np.column_stack([c * r[:, 0] - s * r[:, 1], s * r[:, 0] + c * r[:, 1]])

    def _points(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions and velocities (N x 2) of all attachments for state y."""
        r = self._r
        if self.kinematics == "linear":
            perp = np.column_stack([-r[:, 1], r[:, 0]])
            pos = y[:2] + r + y[2] * perp
        else:
            arm = self._arms(y[2])
            perp = np.column_stack([-arm[:, 1], arm[:, 0]])
            pos = y[:2] + arm
        vel = y[3:5] + y[5] * perp
        return pos, vel

    def _point(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        pos, vel = self._points(self.y)
        return pos[j], vel[j]

    def _input_forces(self, s: float) -> np.ndarray:
        """External forces (N x 2) at s within the step."""
        return np.array([[getattr(self, fx) + getattr(self, rx) * s, getattr(self, fz) + getattr(self, rz) * s]
                         for fx, fz, rx, rz in self._fnames])

    def _rhs(self, y: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """Nonlinear (or linear) equations of motion: [v; generalized acceleration]."""
        pos, vel = self._points(y)
        f = forces - self._k * (pos - self._anchor) - self._c * vel
        arm = self._arms(y[2])
        fx, fz = f[:, 0].sum(), f[:, 1].sum() - self.m * self.g
        moment = float(np.sum(arm[:, 0] * f[:, 1] - arm[:, 1] * f[:, 0]))
        return np.array([y[3], y[4], y[5], fx / self.m, fz / self.m, moment / self.J])

    def _linear_matrix(self) -> np.ndarray:
        """A of y' = A y + b(s) for the linearized kinematics (springs on linearized point motion)."""
        r = self._r
        # point position = L y[:3] + r, point velocity = L y[3:]; L_j = [[1, 0, -rz], [0, 1, rx]]
        m_inv = np.diag([1.0 / self.m, 1.0 / self.m, 1.0 / self.J])
        kk = np.zeros((3, 3))
        cc = np.zeros((3, 3))
        for j in range(len(r)):
            lj = np.array([[1.0, 0.0, -r[j, 1]], [0.0, 1.0, r[j, 0]]])
            kk += lj.T @ np.diag(self._k[j]) @ lj
            cc += lj.T @ np.diag(self._c[j]) @ lj
        a = np.zeros((6, 6))
        a[:3, 3:] = np.eye(3)
        a[3:, :3] = -m_inv @ kk
        a[3:, 3:] = -m_inv @ cc
        return a

    def _generalized(self, forces: np.ndarray) -> np.ndarray:
        """Generalized force [Fx, Fz, M] of point forces plus spring anchors (linear kinematics)."""
        r = self._r
        f = forces + self._k * (self._anchor - r)
        return np.array([f[:, 0].sum(), f[:, 1].sum() - self.m * self.g,
                         float(np.sum(r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]))])

    def _point_acc(self, j: int) -> np.ndarray:
        acc = self._rhs(self.y, self._input_forces(0.0))[3:]
        arm = self._arms(self.y[2])[j]
        perp = np.array([-arm[1], arm[0]])
        out = acc[:2] + acc[2] * perp
        if self.kinematics == "nonlinear":
            out = out - self.y[5] ** 2 * arm
        return out

    def _w(self, jp: int, jq: int) -> np.ndarray:
        arms = self._arms(self.y[2])
        pp = np.array([-arms[jp, 1], arms[jp, 0]])
        pq = np.array([-arms[jq, 1], arms[jq, 0]])
        return np.eye(2) / self.m + np.outer(pp, pq) / self.J

    def energy(self) -> float:
        pos, _ = self._points(self.y)
        y = self.y
        kin = 0.5 * self.m * (y[3] ** 2 + y[4] ** 2) + 0.5 * self.J * y[5] ** 2
        return float(kin + 0.5 * np.sum(self._k * (pos - self._anchor) ** 2) + self.m * self.g * y[1])

    # ---------------------------------------------------------------- integration
    def step(self, t: float, h: float) -> None:
        if self.kinematics == "linear":
            m_inv = np.array([1.0 / self.m, 1.0 / self.m, 1.0 / self.J])
            q0 = self._generalized(self._input_forces(0.0))
            q1 = self._generalized(self._input_forces(1.0)) - q0
            b0 = np.concatenate([np.zeros(3), m_inv * q0])
            b1 = np.concatenate([np.zeros(3), m_inv * q1])
            self.y = self._prop.step(self.y, b0, b1, h)
            return
        self.y = np.array(self._rk4(h))

    def _fore_aft_mass(self) -> float:
        """Mass in the x equation (kg); a subclass whose body carries extra fore-aft mass overrides it."""
        return self.m

    def _rk4(self, h: float) -> tuple[float, ...]:
        """Classical RK4 on n = ceil(h / max_substep) equal sub-steps, scalar arithmetic (no numpy on the
        hot path); forces evaluated at the RK stage times from their linear-in-time inputs."""
        n = max(1, int(math.ceil(h / self.max_substep - 1e-9)))
        dt = h / n
        att = [(r[0], r[1], k[0], k[1], c[0], c[1], a[0], a[1], getattr(self, fx), getattr(self, fz),
                getattr(self, rx), getattr(self, rz))
               for r, k, c, a, (fx, fz, rx, rz) in zip(self._r.tolist(), self._k.tolist(), self._c.tolist(),
                                                        self._anchor.tolist(), self._fnames)]
        mx, m, jj, g = self._fore_aft_mass(), self.m, self.J, self.g
        cos, sin = math.cos, math.sin

        def f(y: tuple[float, ...], s: float) -> tuple[float, ...]:
            x, z, th, vx, vz, om = y
            c, sn = cos(th), sin(th)
            fx_sum = fz_sum = mom = 0.0
            for rx, rz, kx, kz, cx, cz, ax, az, fx0, fz0, fx1, fz1 in att:
                armx, armz = c * rx - sn * rz, sn * rx + c * rz
                fx = fx0 + fx1 * s - kx * (x + armx - ax) - cx * (vx - om * armz)
                fz = fz0 + fz1 * s - kz * (z + armz - az) - cz * (vz + om * armx)
                fx_sum += fx
                fz_sum += fz
                mom += armx * fz - armz * fx
            return (vx, vz, om, fx_sum / mx, fz_sum / m - g, mom / jj)

        y = tuple(float(v) for v in self.y)
        half = 0.5 * dt
        for i in range(n):
            s = i * dt
            k1 = f(y, s)
            k2 = f(tuple(a + half * b for a, b in zip(y, k1)), s + half)
            k3 = f(tuple(a + half * b for a, b in zip(y, k2)), s + half)
            k4 = f(tuple(a + dt * b for a, b in zip(y, k3)), s + dt)
            y = tuple(a + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4))
        return y
