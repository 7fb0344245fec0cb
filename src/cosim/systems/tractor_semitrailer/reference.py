"""Monolithic reference model of the 3-axle tractor-semitrailer (Potts, "Interim report of a vibrational
analysis of a 3-axle, fully articulated, highway vehicle", Kansas State Univ.).

Coordinates and sign conventions (those of (II-6)), SI units:

    X1 tractor bounce, X2 trailer bounce, X3 front axle, X4 rear (drive) axle, X5 trailer axle: m, up +;
    X6 tractor fore-aft, X7 trailer fore-aft: m, forward +, relative to the mean travel at speed V;
    theta1 tractor pitch, theta2 trailer pitch: rad, + lifts the rear (nose down).

All coordinates are measured from the static equilibrium (gravity does not appear, as in the report).
The kingpin A is a horizontal distance R behind and S *above* the tractor CG, and P ahead of and
T *below* the trailer CG (S and T as in the data file: fifth wheel 1.25 m, CG heights 1.175 m and 2.125 m).

Independent coordinates of (II-13), in this order: y = (X1, X3, X4, X5, theta1, theta2). The dependent
ones follow from the kingpin constraint and the ignorable coordinate X6:

    X2 = X1 + R theta1 + P theta2                       (II-6a)
    X7 = X6 + S theta1 + T theta2                       (II-6b, corrected, see below)
    X6 = -M7 / (M6 + M7) (S theta1 + T theta2)          (II-11c, corrected sign of T)
    with M6 = M1 + M3 + M4 and M7 = M2 + M5 (fore-aft masses).

Road input: G(t) at the front axle, G(t - tau1) at the rear axle, G(t - tau2) at the trailer axle with
tau1 = (L + N) / V and tau2 = (L + R + P + Q) / V; G(t) = road.height(s0 + V t).

Typos and errors of the report found while re-deriving the equations (all fixed here):

1. Nomenclature, tau1: printed "distance of the tractor wheelbase (L + R)". The wheelbase (front axle to
   rear axle) is L + N, so tau1 = (L + N) / V. (tau2 = (R + P + Q + L) / V is printed correctly.)
2. Nomenclature: the rear-tyre spring is labelled K2 (is K3), the trailer dampers C2 (are C6), and
   C1 is "tractor tires" (is the front tyres; C3 is the rear tyres).
3. Chapter II, Fig. 3 text: arc AA' printed "R^2 + S^2 (theta1)"; it is sqrt(R^2 + S^2) theta1.
4. (II-2b): printed cos(x + y) = cos x cos y + sin x sin y; correct is cos(x + y) = cos x cos y
   - sin x sin y (the printed form is cos(x - y), which is what the derivation actually uses).
5. (II-4a,b), (II-5a,b), (II-6b), (II-8b), (II-9a), (II-11), (II-12e,f), (II-13): Fig. 4 draws the kingpin
   *above* the trailer CG (the angle rho decreases with theta2), which gives the printed
   S_A,vert = X2 - P sin theta2 + T(cos theta2 - 1) and S_A,horiz = X7 + T sin theta2 + P(cos theta2 - 1).
   For the real geometry (kingpin below the trailer CG by T > 0) these are
   S_A,vert = X2 - P sin theta2 + T(1 - cos theta2) and S_A,horiz = X7 - T sin theta2 + P(cos theta2 - 1),
   so (II-5a) has -T(1 - cos theta2), (II-5b) and (II-6b) have +T sin theta2 (+T theta2), and every printed
   S*T product (the theta1-theta2 inertia coupling, (II-11), the "-(M7 - M7^2/(M6 + M7)) S T" terms of
   (II-12e,f)) changes sign. Equivalently the report's T is minus the T used here. Terms in T^2 agree.
6. The X6 Lagrange equation after (II-10) is printed with dT'/dX6 and dD/dX6 in place of dT'/d(dX6/dt) and
   dD/d(dX6/dt) in the first and third terms.
7. (II-12d): printed "K5 X5''" for the inertia term (is M5 X5''), and "- C6 X1' - K6 X0" repeated in place of
   the pitch terms "- C6 R theta1' - K6 R theta1" (dD/dX5' and dV/dX5 printed just above contain them).
8. (II-12e): the theta1-theta2 inertia term is printed multiplying theta1'' (is theta2'').
9. (II-12f): the terms "- C6 (P + Q) X5' - K6 (P + Q) X5" are missing (they follow from dD/dtheta2' and
   dV/dtheta2 printed just above, and appear in the matrices (II-13) as -C3', -K3').
10. (II-13): the mass matrix is printed with 5 rows (the theta2 row [M2 P, 0, 0, 0, M7', M8'] is missing),
    the damping matrix multiplies {X1'', X3', ...} (is X1'), its entry (theta1, theta2) is printed C3 R
    (is C3' R = C6 R (P + Q)), and the stiffness matrix is garbled (repeated rows; its theta2 row must read
    [K3', 0, 0, -K3', K3' R, K8'] with K3' = K6 (P + Q), K8' = K6 (P + Q)^2). The definitions of the primed
    symbols are missing; from (II-12): M1' = M1 + M2, M6' = M2 R^2 + mu S^2 + J1, M7' = M2 R P + mu S T,
    M8' = M2 P^2 + mu T^2 + J2 (mu = M6 M7 / (M6 + M7), sign of S T per item 5), C1' = C2 + C4 + C6,
    C2' = C4 N + C6 R - C2 L, C3' = C6 (P + Q), C4' = C1 + C2, C5' = C3 + C4, C6' = C5 + C6,
    C7' = C2 L^2 + C4 N^2 + C6 R^2, C8' = C6 (P + Q)^2 (K likewise).
11. (III-6): printed (K){q} = lambda (M){q} + sqrt(lambda) (C){q}; from (III-3a) with lambda = beta^2 it is
    (K){q} = -lambda (M){q} - sqrt(lambda) (C){q}.
12. (III-12a): the lower-left block is printed -omega^2 (M) + (K); it is +omega (C) (from the cos omega t
    balance omega (C){A} + [-omega^2 (M) + (K)]{B} = {F2} printed just above).

The linear model assembles M, C, K from the energy functions (II-9) through the constraint (II-6) and the
elimination of X6 (II-11); the nonlinear model keeps the exact kinematics (II-5) (full sin/cos at the
kingpin and at the spring attachment points H, I, J) and the same energy functions.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Protocol

import numpy as np
import pandas as pd

from ...build.units_support import units_dir, units_module

#: The one parameter file of the tractor-semitrailer (the units read their defaults from it too).
DATA_FILE = units_dir() / "data" / "tractor-semitrailer.json"


def roads_module():
    """cosim_units.roads: the road profiles evaluated through the same primitives as the road unit."""
    return units_module("roads")

#: Independent coordinates of (II-13): X1, X3, X4, X5, theta1, theta2.
COORDINATES = (
    "tractor.z",
    "front_axle.z",
    "rear_axle.z",
    "trailer_axle.z",
    "tractor.pitch",
    "trailer.pitch",
)
#: Output columns of the simulations (all nine coordinates, then the dynamic tyre forces on the axles).
RESULT_NAMES = (
    "tractor.z",
    "tractor.x",
    "tractor.pitch",
    "trailer.z",
    "trailer.x",
    "trailer.pitch",
    "front_axle.z",
    "rear_axle.z",
    "trailer_axle.z",
    "front_tire.force",
    "rear_tire.force",
    "trailer_tire.force",
)
UNITS = {name: "rad" if name.endswith("pitch") else "N" if name.endswith("force") else "m" for name in RESULT_NAMES}

# Full coordinate vector z = (X1, X2, X3, X4, X5, X6, X7, theta1, theta2) of the energy functions (II-9).
_X1, _X2, _X3, _X4, _X5, _X6, _X7, _TH1, _TH2 = range(9)
# Independent coordinates before eliminating X6: w = (X1, X3, X4, X5, X6, theta1, theta2).
_W_OF_Z = (_X1, _X3, _X4, _X5, _X6, _TH1, _TH2)
_W_X6 = 4


@dataclasses.dataclass(frozen=True)
class TractorParams:
    """Parameters of the report's nomenclature, SI units.

    M1, M2 sprung tractor / trailer mass (kg); M3, M4, M5 front, rear, trailer axle sets (kg);
    J1, J2 pitch inertias of the sprung masses about their CGs (kg m^2);
    K1 front tyres, K2 front springs, K3 rear tyres, K4 rear springs, K5 trailer tyres, K6 trailer springs
    (N/m); C1..C6 the matching tyre damping and dampers (N s/m);
    L front axle to tractor CG, N tractor CG to rear axle, R tractor CG to kingpin, P kingpin to trailer CG,
    Q trailer CG to trailer axle (horizontal, m); S kingpin height above the tractor CG, T kingpin depth
    below the trailer CG (vertical, m).
    """

    M1: float
    M2: float
    M3: float
    M4: float
    M5: float
    J1: float
    J2: float
    K1: float
    K2: float
    K3: float
    K4: float
    K5: float
    K6: float
    C1: float
    C2: float
    C3: float
    C4: float
    C5: float
    C6: float
    L: float
    N: float
    R: float
    P: float
    Q: float
    S: float
    T: float

    @classmethod
    def from_json(cls, path: str | Path | None = None) -> TractorParams:
        """Read the parameter keys from a JSON file (default: cosim_units/data/tractor-semitrailer.json).

        Other keys (descriptions, sources) are ignored; a missing key raises ValueError naming the file.
        """
        path = DATA_FILE if path is None else Path(path)
        data = json.loads(path.read_text(encoding="utf-8"))
        names = [f.name for f in dataclasses.fields(cls)]
        missing = [n for n in names if n not in data]
        if missing:
            raise ValueError(f"{path}: missing tractor-semitrailer parameter(s) {', '.join(missing)}")
        return cls(**{n: float(data[n]) for n in names})

    def replace(self, **changes: float) -> TractorParams:
        """A copy with some parameters changed."""
        return dataclasses.replace(self, **changes)

    @property
    def M6(self) -> float:
        """Fore-aft mass of the tractor with its axles, M1 + M3 + M4 (kg) (report, after (II-13))."""
        return self.M1 + self.M3 + self.M4

    @property
    def M7(self) -> float:
        """Fore-aft mass of the trailer with its axle, M2 + M5 (kg) (report, after (II-13))."""
        return self.M2 + self.M5

    @property
    def mu(self) -> float:
        """Reduced fore-aft mass M6 M7 / (M6 + M7) = M7 - M7^2 / (M6 + M7) (kg), from (II-11)."""
        return self.M6 * self.M7 / (self.M6 + self.M7)


def axle_distances(p: TractorParams) -> np.ndarray:
    """Distances (m) of the front, rear and trailer axles behind the front axle: 0, L + N, L + R + P + Q."""
    return np.array([0.0, p.L + p.N, p.L + p.R + p.P + p.Q])


def axle_delays(p: TractorParams, speed: float) -> np.ndarray:
    """Road input delays (s) of the three axles at ``speed`` (m/s): 0, tau1, tau2 (nomenclature, corrected)."""
    if not speed > 0.0:
        raise ValueError(f"speed must be > 0 m/s, got {speed!r}")
    return axle_distances(p) / speed


def _elements(p: TractorParams) -> list[tuple[float, float, dict[int, float], int | None]]:
    """Spring/damper pairs of (II-9b,c): (K, C, deflection coefficients over z, road input index).

    Deflection d = sum(coef * z) - G_j, linear attachment points (II-7a,b,c).
    """
    return [
        (p.K1, p.C1, {_X3: 1.0}, 0),  # front tyre: X3 - G(t)
        (p.K2, p.C2, {_X1: 1.0, _X3: -1.0, _TH1: -p.L}, None),  # front spring: X1 - X3 - L theta1
        (p.K3, p.C3, {_X4: 1.0}, 1),  # rear tyre: X4 - G(t - tau1)
        (p.K4, p.C4, {_X1: 1.0, _X4: -1.0, _TH1: p.N}, None),  # rear spring: X1 - X4 + N theta1
        (p.K5, p.C5, {_X5: 1.0}, 2),  # trailer tyre: X5 - G(t - tau2)
        (p.K6, p.C6, {_X2: 1.0, _X5: -1.0, _TH2: p.Q}, None),  # trailer spring: X2 - X5 + Q theta2
    ]


def _constraint_matrix(p: TractorParams) -> np.ndarray:
    """z = A w: the linearized kingpin constraint (II-6a,b) as a 9 x 7 matrix."""
    A = np.zeros((9, 7))
    for j, i in enumerate(_W_OF_Z):
        A[i, j] = 1.0
    A[_X2, [0, 5, 6]] = 1.0, p.R, p.P  # (II-6a) X2 = X1 + R theta1 + P theta2
    A[_X7, [4, 5, 6]] = 1.0, p.S, p.T  # (II-6b) X7 = X6 + S theta1 + T theta2 (T below trailer CG)
    return A


def _energy_matrices(p: TractorParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Quadratic forms of (II-9a,b,c) in w = (X1, X3, X4, X5, X6, theta1, theta2).

    Returns Mw, Cw, Kw (7 x 7) and Bw0, Bw1 (7 x 3): dV/dw = Kw w - Bw0 g, dD/dw' = Cw w' - Bw1 g'.
    """
    A = _constraint_matrix(p)
    # (II-9a) before substitution: T' = 1/2 sum M_i X_i'^2 + J_i theta_i'^2, M6 and M7 fore-aft masses
    Mz = np.diag([p.M1, p.M2, p.M3, p.M4, p.M5, p.M6, p.M7, p.J1, p.J2])
    Kz, Cz = np.zeros((9, 9)), np.zeros((9, 9))
    Bz0, Bz1 = np.zeros((9, 3)), np.zeros((9, 3))
    for k, c, coef, road in _elements(p):
        e = np.zeros(9)
        for i, v in coef.items():
            e[i] = v
        Kz += k * np.outer(e, e)  # V = 1/2 K d^2
        Cz += c * np.outer(e, e)  # D = 1/2 C d'^2
        if road is not None:
            Bz0[:, road] += k * e
            Bz1[:, road] += c * e
    # (II-9a,b,c): substitute the constraint (II-6), (II-8)
    return A.T @ Mz @ A, A.T @ Cz @ A, A.T @ Kz @ A, A.T @ Bz0, A.T @ Bz1


def _x6_row(p: TractorParams) -> np.ndarray:
    """X6 = x6_row @ y from the zero fore-aft momentum of the ignorable X6 (II-11c)."""
    Mw = _energy_matrices(p)[0]
    keep = [j for j in range(7) if j != _W_X6]
    return -Mw[_W_X6, keep] / Mw[_W_X6, _W_X6]


def matrices(p: TractorParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    """M, C, K of (II-13) for y = (X1, X3, X4, X5, theta1, theta2), SI units, and the coordinate names.

    Built from the energy functions (II-9) with the constraint (II-6); X6 is ignorable (II-10), so its
    momentum is zero and X6 = -Mw[6,y] y / Mw[6,6] (II-11c), which reduces the mass matrix to the Schur
    complement (the "M7 - M7^2/(M6 + M7)" terms of (II-12e,f)). X2, X6, X7 follow from ``output_matrices``.
    """
    Mw, Cw, Kw, _, _ = _energy_matrices(p)
    keep = [j for j in range(7) if j != _W_X6]
    if np.any(Kw[_W_X6]) or np.any(Cw[_W_X6]):
        raise AssertionError("X6 must not appear in V or D (II-10)")
    m6 = Mw[keep, _W_X6]
    M = Mw[np.ix_(keep, keep)] - np.outer(m6, m6) / Mw[_W_X6, _W_X6]  # (II-11a) substituted
    return M, Cw[np.ix_(keep, keep)], Kw[np.ix_(keep, keep)], COORDINATES


def road_input_matrices(p: TractorParams) -> tuple[np.ndarray, np.ndarray]:
    """B0, B1 (6 x 3) of the forcing of (II-13): F = B0 g + B1 g', g = (G(t), G(t - tau1), G(t - tau2)).

    From the right-hand sides of (II-12b,c,d): K1 G(t) + C1 G'(t) on X3, K3, C3 on X4, K5, C5 on X5 (SI).
    """
    _, _, _, B0, B1 = _energy_matrices(p)
    keep = [j for j in range(7) if j != _W_X6]
    return B0[keep], B1[keep]


def output_matrices(p: TractorParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cq, Cv (12 x 6) and D0, D1 (12 x 3): outputs r = Cq y + Cv y' + D0 g + D1 g' in RESULT_NAMES order.

    Dependent coordinates from (II-6a,b) and (II-11c); tyre forces on the axles, upward +:
    F1 = K1 (G - X3) + C1 (G' - X3'), likewise K3, C3 at X4 and K5, C5 at X5 (dynamic part only).
    """
    E = np.zeros((7, 6))  # w = E y
    keep = [j for j in range(7) if j != _W_X6]
    E[keep, range(6)] = 1.0
    E[_W_X6] = _x6_row(p)
    Z = _constraint_matrix(p) @ E  # z = Z y
    rows = {
        "tractor.z": _X1,
        "tractor.x": _X6,
        "tractor.pitch": _TH1,
        "trailer.z": _X2,
        "trailer.x": _X7,
        "trailer.pitch": _TH2,
        "front_axle.z": _X3,
        "rear_axle.z": _X4,
        "trailer_axle.z": _X5,
    }
    Cq, Cv = np.zeros((12, 6)), np.zeros((12, 6))
    D0, D1 = np.zeros((12, 3)), np.zeros((12, 3))
    for r, name in enumerate(RESULT_NAMES[:9]):
        Cq[r] = Z[rows[name]]
    tyres = ((p.K1, p.C1, 1), (p.K3, p.C3, 2), (p.K5, p.C5, 3))  # (K, C, column of the axle in y)
    for j, (k, c, col) in enumerate(tyres):
        r = 9 + j
        Cq[r, col], Cv[r, col], D0[r, j], D1[r, j] = -k, -c, k, c
    return Cq, Cv, D0, D1


class Road(Protocol):
    """A road profile: height(s) in m and slope(s) = dh/ds, s = distance along the road in m."""

    def height(self, s: float | np.ndarray) -> float | np.ndarray: ...

    def slope(self, s: float | np.ndarray) -> float | np.ndarray: ...


RoadLike = Road | tuple[Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray], np.ndarray]]


def road_inputs(
    p: TractorParams, road: RoadLike, speed: float, t: float | np.ndarray, s0: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """g = (G(t), G(t - tau1), G(t - tau2)) in m and g' in m/s at times t; front axle at s0 + V t.

    ``road`` is an object with height(s) and slope(s), or a pair (height, slope) of callables.
    Shapes: (3,) for scalar t, (len(t), 3) for arrays.
    """
    height, slope = (road.height, road.slope) if hasattr(road, "height") else road
    s = np.add.outer(s0 + speed * np.asarray(t, float), -axle_distances(p))
    return np.asarray(height(s), float), speed * np.asarray(slope(s), float)


def linear_rhs(
    p: TractorParams, road: RoadLike, speed: float, s0: float = 0.0
) -> Callable[[float, np.ndarray], np.ndarray]:
    """Right-hand side of (II-13) as a first-order system in x = (y, y'), for solve_ivp (SI units)."""
    M, C, K, _ = matrices(p)
    B0, B1 = road_input_matrices(p)
    Minv = np.linalg.inv(M)
    A21, A22, G0, G1 = -Minv @ K, -Minv @ C, Minv @ B0, Minv @ B1
    axle_delays(p, speed)  # validates the speed

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        g, gd = road_inputs(p, road, speed, t, s0)
        return np.concatenate((x[6:], A21 @ x[:6] + A22 @ x[6:] + G0 @ g + G1 @ gd))  # (II-13a)

    return rhs


def _integrate(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    x0: np.ndarray,
    t_eval: np.ndarray,
    speed: float,
    method: str,
    rtol: float,
    atol: float,
    max_step: float | None,
) -> np.ndarray:
    """solve_ivp over t_eval; returns the states (len(t_eval), 12)."""
    from scipy.integrate import solve_ivp  # here: the module is imported by every tractor result's checks (0.3 s)

    t_eval = np.asarray(t_eval, float)
    if t_eval.ndim != 1 or t_eval.size < 2 or np.any(np.diff(t_eval) <= 0.0):
        raise ValueError("t_eval must be a strictly increasing 1-D array of at least 2 times (s)")
    step = 0.25 / speed if max_step is None else max_step  # at most 0.25 m of road per step
    sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), x0, method=method, t_eval=t_eval, rtol=rtol, atol=atol, max_step=step)
    if not sol.success:
        raise RuntimeError(f"tractor-semitrailer integration failed: {sol.message}")
    return sol.y.T


def _frame(t: np.ndarray, values: np.ndarray, model: str) -> pd.DataFrame:
    df = pd.DataFrame(values, index=pd.Index(t, name="time"), columns=list(RESULT_NAMES))
    df.attrs["units"] = dict(UNITS, time="s")
    df.attrs["model"] = model
    return df


def static_equilibrium_linear(p: TractorParams, g: np.ndarray) -> np.ndarray:
    """y with K y = B0 g: the linear static position on constant road heights g (m) at the three axles."""
    _, _, K, _ = matrices(p)
    B0, _ = road_input_matrices(p)
    return np.linalg.solve(K, B0 @ np.asarray(g, float))


def simulate_linear(
    p: TractorParams,
    road: RoadLike,
    speed: float,
    t_eval: Sequence[float] | np.ndarray,
    *,
    s0: float = 0.0,
    x0: Sequence[float] | np.ndarray | None = None,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-13,
    max_step: float | None = None,
) -> pd.DataFrame:
    """Integrate the linear model (II-13) over a road at constant ``speed`` (m/s).

    The front axle is at distance s0 + V t (m). x0 = (y, y') at t_eval[0] (SI); default: at rest in the
    static position on the road heights at t_eval[0]. ``max_step`` (s) defaults to 0.25 m / V so that short
    bumps are not stepped over. Returns a DataFrame indexed by ``time`` (s) with RESULT_NAMES columns;
    units in ``df.attrs["units"]``.
    """
    t = np.asarray(t_eval, float)
    if x0 is None:
        g, _ = road_inputs(p, road, speed, t[0], s0)
        x0 = np.concatenate((static_equilibrium_linear(p, g), np.zeros(6)))
    x = _integrate(linear_rhs(p, road, speed, s0), np.asarray(x0, float), t, speed, method, rtol, atol, max_step)
    Cq, Cv, D0, D1 = output_matrices(p)
    g, gd = road_inputs(p, road, speed, t, s0)
    out = x[:, :6] @ Cq.T + x[:, 6:] @ Cv.T + g @ D0.T + gd @ D1.T
    return _frame(t, out, "linear (II-13)")


# ---------------------------------------------------------------------------------------------------------
# Nonlinear kinematics (II-5): exact kingpin constraint, full sin/cos at the attachment points.


def hinge_kinematics(
    p: TractorParams, th1: float | np.ndarray, th2: float | np.ndarray
) -> tuple[float | np.ndarray, np.ndarray, np.ndarray, float | np.ndarray, np.ndarray, np.ndarray]:
    """Exact kingpin constraint (II-5a,b) (kingpin S above the tractor CG, T below the trailer CG).

    Pitch angles in rad, scalars or arrays (results broadcast).

    Returns f, df, d2f, g, dg, d2g with X2 = X1 + f(theta1, theta2) and X7 - X6 = g(theta1, theta2):
        f = R sin th1 - S (1 - cos th1) + P sin th2 - T (1 - cos th2)      (II-5a, corrected sign of T)
        g = S sin th1 + R (1 - cos th1) + T sin th2 + P (1 - cos th2)      (II-5b, corrected sign of T)
    df, dg: gradients (d/dth1, d/dth2); d2f, d2g: second derivatives (the Hessians are diagonal).
    """
    s1, c1, s2, c2 = np.sin(th1), np.cos(th1), np.sin(th2), np.cos(th2)
    f = p.R * s1 - p.S * (1.0 - c1) + p.P * s2 - p.T * (1.0 - c2)
    df = np.array([p.R * c1 - p.S * s1, p.P * c2 - p.T * s2])
    d2f = np.array([-p.R * s1 - p.S * c1, -p.P * s2 - p.T * c2])
    g = p.S * s1 + p.R * (1.0 - c1) + p.T * s2 + p.P * (1.0 - c2)
    dg = np.array([p.S * c1 + p.R * s1, p.T * c2 + p.P * s2])
    d2g = np.array([-p.S * s1 + p.R * c1, -p.T * s2 + p.P * c2])
    return f, df, d2f, g, dg, d2g


def _deflections(p: TractorParams, y: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nonlinear deflections d (6,) of the six spring/damper pairs and their Jacobian dd/dy (6 x 6).

    Attachment points H, I, J on the chassis above the axles: X1 - L sin th1, X1 + N sin th1,
    X2 + Q sin th2 ((II-7a,b,c) without the small-angle step); the road enters as d1 = X3 - G etc.
    """
    x1, x3, x4, x5, th1, th2 = y
    f, df, *_ = hinge_kinematics(p, th1, th2)
    s1, c1, s2, c2 = np.sin(th1), np.cos(th1), np.sin(th2), np.cos(th2)
    d = np.array(
        [
            x3 - g[0],
            x1 - p.L * s1 - x3,
            x4 - g[1],
            x1 + p.N * s1 - x4,
            x5 - g[2],
            x1 + f + p.Q * s2 - x5,
        ]
    )
    J = np.zeros((6, 6))
    J[0, 1] = 1.0
    J[1, [0, 1, 4]] = 1.0, -1.0, -p.L * c1
    J[2, 2] = 1.0
    J[3, [0, 2, 4]] = 1.0, -1.0, p.N * c1
    J[4, 3] = 1.0
    J[5, [0, 3, 4, 5]] = 1.0, -1.0, df[0], df[1] + p.Q * c2
    return d, J


def _gradients(p: TractorParams, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Gradients over y of X2 and of X7 - X6, and the diagonal pitch second derivatives of both."""
    _, df, d2f, _, dg, d2g = hinge_kinematics(p, y[4], y[5])
    grad_x2 = np.array([1.0, 0.0, 0.0, 0.0, df[0], df[1]])
    grad_g = np.array([0.0, 0.0, 0.0, 0.0, dg[0], dg[1]])
    return grad_x2, d2f, grad_g, d2g


def energies(
    p: TractorParams, y: np.ndarray, ydot: np.ndarray, g: np.ndarray, gdot: np.ndarray
) -> tuple[float, float, float]:
    """Kinetic energy T', potential V and dissipation D (J, J, W) of (II-9) with the exact kinematics (II-5).

    X6 is eliminated by its zero momentum (II-11a): X6' = -M7/(M6 + M7) (X7 - X6)'. y and ydot in the order
    of COORDINATES; g, gdot the road heights (m) and rates (m/s) at the three axles.
    """
    y, ydot = np.asarray(y, float), np.asarray(ydot, float)
    grad_x2, _, grad_g, _ = _gradients(p, y)
    x2dot, gd = grad_x2 @ ydot, grad_g @ ydot
    x6dot = -p.M7 / (p.M6 + p.M7) * gd  # (II-11a)
    x7dot = x6dot + gd
    x1d, x3d, x4d, x5d, th1d, th2d = ydot
    kin = 0.5 * (
        p.M1 * x1d**2
        + p.M2 * x2dot**2
        + p.M3 * x3d**2
        + p.M4 * x4d**2
        + p.M5 * x5d**2
        + p.M6 * x6dot**2
        + p.M7 * x7dot**2
        + p.J1 * th1d**2
        + p.J2 * th2d**2
    )  # (II-9a)
    d, J = _deflections(p, y, np.asarray(g, float))
    ddot = J @ ydot - np.array([gdot[0], 0.0, gdot[1], 0.0, gdot[2], 0.0])
    k = np.array([p.K1, p.K2, p.K3, p.K4, p.K5, p.K6])
    c = np.array([p.C1, p.C2, p.C3, p.C4, p.C5, p.C6])
    return float(kin), float(0.5 * k @ d**2), float(0.5 * c @ ddot**2)  # (II-9a,c,b)


def nonlinear_rhs(
    p: TractorParams, road: RoadLike, speed: float, s0: float = 0.0
) -> Callable[[float, np.ndarray], np.ndarray]:
    """Right-hand side of the Lagrange equations (II-10) with the exact kinematics, x = (y, y') (SI).

    With X2 = X1 + f and X7 - X6 = g, the reduced kinetic energy is 1/2 y'^T M(y) y' with
    M(y) = diag(M1, M3, M4, M5, J1, J2) + M2 grad(X2) grad(X2)^T + mu grad(g) grad(g)^T, and (II-10) gives
    M(y) y'' = -M2 grad(X2) (y'^T H(X2) y') - mu grad(g) (y'^T H(g) y') - J^T (K d + C d').
    """
    base = np.diag([p.M1, p.M3, p.M4, p.M5, p.J1, p.J2])
    k = np.array([p.K1, p.K2, p.K3, p.K4, p.K5, p.K6])
    c = np.array([p.C1, p.C2, p.C3, p.C4, p.C5, p.C6])
    mu = p.mu
    axle_delays(p, speed)  # validates the speed

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        y, v = x[:6], x[6:]
        g, gd = road_inputs(p, road, speed, t, s0)
        grad_x2, d2f, grad_g, d2g = _gradients(p, y)
        d, J = _deflections(p, y, g)
        ddot = J @ v - np.array([gd[0], 0.0, gd[1], 0.0, gd[2], 0.0])
        M = base + p.M2 * np.outer(grad_x2, grad_x2) + mu * np.outer(grad_g, grad_g)
        curv_x2 = d2f[0] * v[4] ** 2 + d2f[1] * v[5] ** 2
        curv_g = d2g[0] * v[4] ** 2 + d2g[1] * v[5] ** 2
        force = -J.T @ (k * d + c * ddot) - p.M2 * curv_x2 * grad_x2 - mu * curv_g * grad_g
        return np.concatenate((v, np.linalg.solve(M, force)))

    return rhs


def static_equilibrium_nonlinear(p: TractorParams, g: np.ndarray, tol: float = 1e-14, max_iter: int = 50) -> np.ndarray:
    """y with dV/dy = 0 (exact kinematics) on constant road heights g (m); Newton with the linear K."""
    _, _, K, _ = matrices(p)
    k = np.array([p.K1, p.K2, p.K3, p.K4, p.K5, p.K6])
    g = np.asarray(g, float)
    y = static_equilibrium_linear(p, g)
    for _ in range(max_iter):
        d, J = _deflections(p, y, g)
        step = np.linalg.solve(K, J.T @ (k * d))
        y = y - step
        if np.max(np.abs(step)) <= tol * max(1.0, np.max(np.abs(y))):
            return y
    raise RuntimeError("nonlinear static equilibrium did not converge")


def simulate_nonlinear(
    p: TractorParams,
    road: RoadLike,
    speed: float,
    t_eval: Sequence[float] | np.ndarray,
    *,
    s0: float = 0.0,
    x0: Sequence[float] | np.ndarray | None = None,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-13,
    max_step: float | None = None,
) -> pd.DataFrame:
    """Integrate the nonlinear model (exact kinematics (II-5)); arguments and columns as simulate_linear.

    X2 = X1 + f, X6 = -M7/(M6 + M7) g (II-11c with exact g), X7 = X6 + g.
    """
    t = np.asarray(t_eval, float)
    if x0 is None:
        g0, _ = road_inputs(p, road, speed, t[0], s0)
        x0 = np.concatenate((static_equilibrium_nonlinear(p, g0), np.zeros(6)))
    x = _integrate(nonlinear_rhs(p, road, speed, s0), np.asarray(x0, float), t, speed, method, rtol, atol, max_step)
    g, gd = road_inputs(p, road, speed, t, s0)
    y, v = x[:, :6], x[:, 6:]
    f, _, _, gk, _, _ = hinge_kinematics(p, y[:, 4], y[:, 5])
    x6 = -p.M7 / (p.M6 + p.M7) * gk
    tyre_k = np.array([p.K1, p.K3, p.K5])
    tyre_c = np.array([p.C1, p.C3, p.C5])
    forces = tyre_k * (g - y[:, 1:4]) + tyre_c * (gd - v[:, 1:4])
    out = np.column_stack((y[:, 0], x6, y[:, 4], y[:, 0] + f, x6 + gk, y[:, 5], y[:, 1], y[:, 2], y[:, 3], forces))
    return _frame(t, out, "nonlinear (II-5)")
