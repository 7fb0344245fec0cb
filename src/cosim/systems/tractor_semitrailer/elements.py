"""Monolithic reference of the tractor-semitrailer with nonlinear tyres and suspensions (Potts, Ch. IV goals):
the linear kinematics of (II-13) with each of the six spring/damper pairs replaced by a force law of its own
(progressive or tabulated spring, bump stop, digressive or tabulated damper, Coulomb friction, wheel hop),
integrated by solve_ivp at tight tolerance with *event handling*: every kink of a force law (bump stop
engaging, damper knee, tyre lifting off or landing) is a terminal event, located to the integrator's
tolerance, and the integration restarts there, so no step straddles a discontinuity of the force slope.

Element forces: F_j(d_j, d_j') with the compression d_j = G_j - r_j . y (r_j the deflection gradient of
(II-7a,b,c) through the kingpin constraint (II-6) and X6 (II-11c); G_j the road input of a tyre, 0 for a
suspension); generalized forces Q = sum_j F_j r_j, and M y'' = Q (M of (II-13)). With linear laws
F = K d + C d' this is (II-13) itself (tested). The force laws are written here from their definition
(docstring of the units' cosim_units/suspension.py), independently of the unit's code; SI units.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from . import reference as ref

#: The six elements in the order of reference._elements (K1, K2, ... K6) and their scenario components.
ELEMENTS = ("front_tire", "front_suspension", "rear_tire", "rear_suspension", "trailer_tire", "trailer_suspension")
TYRES = ("front_tire", "rear_tire", "trailer_tire")
#: Element options of the units (cosim_units/suspension.py) the reference reads from settings.
OPTIONS = ("spring", "spring_coefficients", "spring_table", "bump_gap", "bump_stiffness", "damper",
           "knee_velocity", "high_damping", "damper_table", "table_interpolation", "friction", "friction_velocity",
           "liftoff", "preload")


def read_table(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Two-column CSV (x, value); lines that are not two numbers (a header) are skipped."""
    rows = []
    for line in Path(path).read_text(encoding="utf-8").replace(";", ",").splitlines():
        parts = line.split(",")
        try:
            rows.append((float(parts[0]), float(parts[1])))
        except (ValueError, IndexError):
            continue
    x, f = np.array(rows, float).T
    return x, f


@dataclasses.dataclass(frozen=True)
class Law:
    """Force law of one element (compression d in m, rate in m/s, force in N pushing the top body up)."""

    k: float
    c: float
    spring: str = "linear"
    coefficients: tuple[float, ...] = (0.0,)
    spring_table: tuple[np.ndarray, np.ndarray] | None = None
    bump_gap: float = 0.05
    bump_stiffness: float = 0.0
    damper: str = "linear"
    knee_velocity: float = 0.1
    high_damping: float = 0.0
    damper_table: tuple[np.ndarray, np.ndarray] | None = None
    pchip: bool = False
    friction: float = 0.0
    friction_velocity: float = 0.01
    liftoff: bool = False
    preload: float = 0.0

    @property
    def linear(self) -> bool:
        return (self.spring == "linear" and self.damper == "linear" and self.bump_stiffness == 0.0
                and self.friction == 0.0 and not self.liftoff)

    def _tab(self, table: tuple[np.ndarray, np.ndarray], x: float) -> float:
        xs, fs = table
        if self.pchip:
            from scipy.interpolate import PchipInterpolator

            return float(PchipInterpolator(xs, fs)(np.clip(x, xs[0], xs[-1])))
        return float(np.interp(x, xs, fs))  # end values held, as the unit

    def smooth_force(self, d: float, rate: float) -> float:
        """The force before the lift-off clip."""
        if self.spring == "linear":
            fs = self.k * d
        elif self.spring == "polynomial":
            fs = self.k * d + float(np.polynomial.polynomial.polyval(d, self.coefficients))
        else:
            fs = self._tab(self.spring_table, d)
        if self.damper == "linear":
            fd = self.c * rate
        elif self.damper == "digressive":
            v = abs(rate)
            fd = self.c * rate if v <= self.knee_velocity else np.sign(rate) * (
                self.c * self.knee_velocity + self.high_damping * (v - self.knee_velocity))
        else:
            fd = self._tab(self.damper_table, rate)
        fb = self.bump_stiffness * max(d - self.bump_gap, 0.0)
        ff = self.friction * np.tanh(rate / self.friction_velocity)
        return fs + fd + fb + ff

    def force(self, d: float, rate: float) -> float:
        f = self.smooth_force(d, rate)
        return -self.preload if self.liftoff and self.preload + f < 0.0 else f

    def switches(self, d: float, rate: float) -> list[float]:
        """Functions that change sign where the law has a kink (the events of the reference)."""
        out = []
        if self.bump_stiffness > 0.0:
            out.append(d - self.bump_gap)
        if self.damper == "digressive":
            out += [rate - self.knee_velocity, rate + self.knee_velocity]
        if self.liftoff:
            out.append(self.preload + self.smooth_force(d, rate))
        return out


def laws_from_settings(p: ref.TractorParams, settings: dict | None = None) -> dict[str, Law]:
    """The six laws of scenario settings (``front_tire.liftoff``, ``rear_suspension.friction`` ...; the
    stiffness and damping from ``p``: K1, C1 ... of the report's names)."""
    settings = dict(settings or {})
    kc = {"front_tire": (p.K1, p.C1), "front_suspension": (p.K2, p.C2), "rear_tire": (p.K3, p.C3),
          "rear_suspension": (p.K4, p.C4), "trailer_tire": (p.K5, p.C5), "trailer_suspension": (p.K6, p.C6)}
    laws = {}
    for name in ELEMENTS:
        opt = {o: settings[f"{name}.{o}"] for o in OPTIONS if f"{name}.{o}" in settings}
        kw: dict = {}
        for key in ("bump_gap", "bump_stiffness", "knee_velocity", "high_damping", "friction", "friction_velocity",
                    "preload"):
            if key in opt:
                kw[key] = float(opt[key])
        for key in ("spring", "damper"):
            if key in opt:
                kw[key] = str(opt[key])
        if "spring_coefficients" in opt:
            kw["coefficients"] = tuple(float(c) for c in str(opt["spring_coefficients"]).replace(";", ",").split(",")
                                       if c.strip())
        for key in ("spring_table", "damper_table"):
            if opt.get(key):
                kw[key] = read_table(opt[key])
        kw["pchip"] = opt.get("table_interpolation", "linear") == "pchip"
        kw["liftoff"] = float(opt.get("liftoff", 0.0)) > 0.5
        laws[name] = Law(*kc[name], **kw)
    return laws


def static_element_loads(p: ref.TractorParams, g: float = 9.81) -> dict[str, float]:
    """Static compression force (N) of every element: the tyre loads of report.static_tyre_loads, the
    suspension loads without the axle set's weight."""
    from .report import static_tyre_loads

    tyres = static_tyre_loads(p, g)
    axles = np.array([p.M3, p.M4, p.M5]) * g
    return {"front_tire": tyres[0], "front_suspension": tyres[0] - axles[0], "rear_tire": tyres[1],
            "rear_suspension": tyres[1] - axles[1], "trailer_tire": tyres[2], "trailer_suspension": tyres[2] - axles[2]}


def deflection_gradients(p: ref.TractorParams) -> tuple[np.ndarray, np.ndarray]:
    """R (6 elements x 6 coordinates): extension of element j = R[j] . y (+ the road), and the road column
    of each element (-1 for a suspension), for y of ref.COORDINATES (linear kinematics (II-6), (II-11c))."""
    keep = [j for j in range(7) if j != ref._W_X6]
    E = np.zeros((7, 6))
    E[keep, range(6)] = 1.0
    E[ref._W_X6] = ref._x6_row(p)
    Z = ref._constraint_matrix(p) @ E
    R = np.zeros((6, 6))
    road = np.full(6, -1)
    for j, (_k, _c, coef, r) in enumerate(ref._elements(p)):
        for i, v in coef.items():
            R[j] += v * Z[i]
        road[j] = -1 if r is None else r
    return R, road


def simulate(p: ref.TractorParams, laws: dict[str, Law], road: ref.RoadLike, speed: float,
             t_eval: Sequence[float] | np.ndarray, *, s0: float = 0.0, x0: Sequence[float] | np.ndarray | None = None,
             rtol: float = 1e-10, atol: float = 1e-12, max_step: float | None = None) -> pd.DataFrame:
    """Integrate the vehicle with the element ``laws`` over ``road``; every kink is a terminal event.

    x0 = (y, y') at t_eval[0] (default: at rest, y = 0: the static position on a flat start). Returns the
    columns of ref.RESULT_NAMES (tyre forces: the laws' dynamic forces) and ``<tyre>.contact``, the number
    of events in ``attrs["events"]``.
    """
    M, _, _, _ = ref.matrices(p)
    Minv = np.linalg.inv(M)
    R, road_col = deflection_gradients(p)
    law = [laws[n] for n in ELEMENTS]
    t = np.asarray(t_eval, float)
    step = 0.25 / speed if max_step is None else max_step

    def compressions(tt: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g, gd = ref.road_inputs(p, road, speed, tt, s0)
        gj = np.array([g[r] if r >= 0 else 0.0 for r in road_col])
        gdj = np.array([gd[r] if r >= 0 else 0.0 for r in road_col])
        return gj - R @ x[:6], gdj - R @ x[6:]

    def rhs(tt: float, x: np.ndarray) -> np.ndarray:
        d, rate = compressions(tt, x)
        f = np.array([lw.force(a, b) for lw, a, b in zip(law, d, rate)])
        return np.concatenate((x[6:], Minv @ (R.T @ f)))

    def switch_values(tt: float, x: np.ndarray) -> list[float]:
        d, rate = compressions(tt, x)
        return [s for lw, a, b in zip(law, d, rate) for s in lw.switches(a, b)]

    n_events = len(switch_values(t[0], np.zeros(12)))
    def event(i: int):
        def ev(tt: float, x: np.ndarray) -> float:
            return switch_values(tt, x)[i]

        ev.terminal = True
        return ev

    events = [event(i) for i in range(n_events)]
    x = np.zeros(12) if x0 is None else np.asarray(x0, float)
    t_now, out_t, out_x, count = t[0], [], [], 0
    while True:
        sel = t[(t >= t_now) & (t <= t[-1])]
        sol = solve_ivp(rhs, (t_now, t[-1]), x, method="DOP853", t_eval=sel, rtol=rtol, atol=atol, max_step=step,
                        events=events or None)
        if sol.status < 0:
            raise RuntimeError(f"tractor-semitrailer element reference failed: {sol.message}")
        out_t.append(sol.t)
        out_x.append(np.asarray(sol.y, float).reshape(12, -1).T)
        if sol.status == 0:
            break
        hit = [te for te in sol.t_events if te.size]
        t_now = float(min(te[0] for te in hit))
        x = sol.y_events[[k for k, te in enumerate(sol.t_events) if te.size and te[0] == t_now][0]][0]
        count += 1
        t_next = t[t > t_now]
        if t_next.size == 0:
            break
        # restart just past the event, so that the same zero is not found again at the initial point
        nudge = min(1e-12, 0.5 * (t_next[0] - t_now))
        x = x + nudge * rhs(t_now, x)
        t_now += nudge
    tt = np.concatenate(out_t)
    xs = np.concatenate(out_x)
    tt, idx = np.unique(tt, return_index=True)
    xs = xs[idx]
    Cq, Cv, _, _ = ref.output_matrices(p)
    cols = xs[:, :6] @ Cq[:9].T + xs[:, 6:] @ Cv[:9].T
    forces, contact = [], []
    for k in range(tt.size):
        d, rate = compressions(tt[k], xs[k])
        f = [law[j].force(d[j], rate[j]) for j in (0, 2, 4)]
        forces.append(f)
        contact.append([0.0 if law[j].liftoff and law[j].preload + law[j].smooth_force(d[j], rate[j]) < 0.0 else 1.0
                        for j in (0, 2, 4)])
    df = pd.DataFrame(np.column_stack((cols, np.array(forces), np.array(contact))), index=pd.Index(tt, name="time"),
                      columns=[*ref.RESULT_NAMES, *(f"{n}.contact" for n in TYRES)])
    df.attrs["units"] = dict(ref.UNITS, time="s", **{f"{n}.contact": "1" for n in TYRES})
    df.attrs["model"] = "nonlinear elements (linear kinematics (II-13)), events"
    df.attrs["events"] = count
    return df
