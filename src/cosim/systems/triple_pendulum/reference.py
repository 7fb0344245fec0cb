"""Monolithic references for the triple pendulum, and the paper's stability analysis as printed.

Paper: "On the Stability Analysis of a Coupled Rigid Body" (three equal point masses m on three massless
rods of equal length l, hinged in the vertical plane, the top rod hanging from a fixed pivot; generalized
coordinates theta_1..3 from the downward vertical, x_i, y_i of eqs. (1)-(6)).

* :func:`equations` derives the equations of motion with sympy from the Lagrangian L = T - V of
  eqs. (13)-(19) (T and V of the paper are right), through the Euler-Lagrange equations (20):
  M(theta) theta'' = f(theta, theta'). This is what the paper's (21)-(26) should read.
* :func:`simulate`: the nonlinear monolithic solution (scipy ``solve_ivp``, DOP853, rtol 1e-11).
* :func:`linear_model`, :func:`linear_modes`, :func:`modes`: M theta'' + K theta = 0 about the hanging
  equilibrium, its frequencies and mode shapes.
* :func:`paper_jacobian`, :func:`paper_polynomial`, :func:`paper_roots`: the paper's Jacobian (41), its
  characteristic polynomial as printed in (42) and as the coefficient vector (43), and the roots (44).
  (43) is the characteristic polynomial of (41) and gives the published roots; (42) has a misprint.
* :func:`paper_equations_linear`: the linear part of the paper's model (33)/(37)-(39), written as
  theta'' + C theta' + (g/l) theta = 0 with the coupling matrix C that should have been a mass matrix.

sympy is imported only inside :func:`equations` (cached).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

G_DEFAULT = 9.8  # m/s2, the paper's g
L_DEFAULT = 1.0  # m, the paper's l (section 1.3: "we take l = 1")
M_DEFAULT = 1.0  # kg (cancels out of the motion)
N_LINKS = 3


# ---------------------------------------------------------------------------------------------- equations
@functools.cache
def equations(n: int = N_LINKS):
    """Equations of motion of the n-link point-mass chain derived with sympy from L = T - V.

    Returns ``(mass_matrix, forcing, symbols)``: sympy matrices with M(q) q'' = forcing(q, q'), and the
    symbols dict with keys ``q``, ``qd`` (lists), ``m``, ``l`` (lists) and ``g``.
    x_i = sum_{j<=i} l_j sin q_j, y_i = -sum_{j<=i} l_j cos q_j (eqs. (1)-(6)).
    """
    import sympy as sp

    t = sp.symbols("t")
    g = sp.symbols("g", positive=True)
    ms = sp.symbols(f"m1:{n + 1}", positive=True)
    ls = sp.symbols(f"l1:{n + 1}", positive=True)
    qf = [sp.Function(f"theta{i + 1}")(t) for i in range(n)]
    x = y = 0
    T = V = 0
    for i in range(n):
        x = x + ls[i] * sp.sin(qf[i])
        y = y - ls[i] * sp.cos(qf[i])
        T = T + ms[i] * (sp.diff(x, t) ** 2 + sp.diff(y, t) ** 2) / 2  # (13)-(17)
        V = V + ms[i] * g * y  # (18)
    L = T - V  # (19)
    q = sp.symbols(f"q1:{n + 1}")
    qd = sp.symbols(f"qd1:{n + 1}")
    qdd = sp.symbols(f"qdd1:{n + 1}")
    subs = {}
    for i in range(n):
        subs[sp.diff(qf[i], t, 2)] = qdd[i]
    for i in range(n):
        subs[sp.diff(qf[i], t)] = qd[i]
    for i in range(n):
        subs[qf[i]] = q[i]
    el = [sp.diff(sp.diff(L, sp.diff(qf[i], t)), t) - sp.diff(L, qf[i]) for i in range(n)]  # (20)
    el = [sp.expand(sp.simplify(e.subs(subs))) for e in el]
    mass = sp.Matrix(n, n, lambda i, j: sp.simplify(sp.diff(el[i], qdd[j])))
    rest = sp.Matrix([sp.simplify(el[i] - sum(mass[i, j] * qdd[j] for j in range(n))) for i in range(n)])
    return mass, -rest, {"q": list(q), "qd": list(qd), "m": list(ms), "l": list(ls), "g": g}


@functools.cache
def _numeric(n: int = N_LINKS):
    import sympy as sp

    mass, forcing, s = equations(n)
    args = [*s["q"], *s["qd"], *s["m"], *s["l"], s["g"]]
    return sp.lambdify(args, mass, "numpy"), sp.lambdify(args, forcing, "numpy")


def _full(value: float | Sequence[float], n: int) -> list[float]:
    return [float(value)] * n if np.isscalar(value) else [float(v) for v in value]


@dataclass
class Chain:
    """Parameters of the chain: masses m (kg), lengths ``length`` (m), g (m/s2); scalars mean all equal."""

    m: float | Sequence[float] = M_DEFAULT
    length: float | Sequence[float] = L_DEFAULT
    g: float = G_DEFAULT
    n: int = N_LINKS

    def args(self) -> list[float]:
        return [*_full(self.m, self.n), *_full(self.length, self.n), float(self.g)]

    def accelerations(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """theta'' (rad/s2) of the nonlinear equations M(q) q'' = f(q, q')."""
        mass_f, force_f = _numeric(self.n)
        args = [*q, *qd, *self.args()]
        return np.linalg.solve(np.asarray(mass_f(*args), float), np.asarray(force_f(*args), float).ravel())

    def energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Total energy T + V (J), V = 0 at the pivot height; q, qd arrays (n,) or (n, samples)."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        ms, ls = _full(self.m, self.n), _full(self.length, self.n)
        x = y = vx = vy = 0.0
        e = 0.0
        for i in range(self.n):
            x = x + ls[i] * np.sin(q[i])
            y = y - ls[i] * np.cos(q[i])
            vx = vx + ls[i] * np.cos(q[i]) * qd[i]
            vy = vy + ls[i] * np.sin(q[i]) * qd[i]
            e = e + 0.5 * ms[i] * (vx * vx + vy * vy) + ms[i] * self.g * y
        return e

    def positions(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bob positions x_i, y_i (m), eqs. (1)-(6): arrays (n, samples)."""
        q = np.atleast_2d(np.asarray(q, float).T).T if np.ndim(q) == 1 else np.asarray(q, float)
        ls = np.array(_full(self.length, self.n))[:, None]
        return np.cumsum(ls * np.sin(q), axis=0), -np.cumsum(ls * np.cos(q), axis=0)


def simulate(theta0: Sequence[float], omega0: Sequence[float] | None = None, t_eval: np.ndarray | None = None,
             stop_time: float = 10.0, chain: Chain | None = None, rtol: float = 1e-11, atol: float = 1e-13):
    """Monolithic nonlinear solution (DOP853). Returns (t, theta (n, samples), omega (n, samples))."""
    from scipy.integrate import solve_ivp

    chain = chain or Chain()
    n = chain.n
    y0 = np.r_[np.asarray(theta0, float), np.zeros(n) if omega0 is None else np.asarray(omega0, float)]
    if t_eval is None:
        t_eval = np.linspace(0.0, stop_time, 1001)

    def rhs(_t, y):
        return np.r_[y[n:], chain.accelerations(y[:n], y[n:])]

    sol = solve_ivp(rhs, (float(t_eval[0]), float(t_eval[-1])), y0, method="DOP853", t_eval=t_eval, rtol=rtol,
                    atol=atol)
    if not sol.success:
        raise RuntimeError(f"triple-pendulum reference failed: {sol.message}")
    return sol.t, sol.y[:n], sol.y[n:]


# ---------------------------------------------------------------------------------------------- linear model
def linear_model(chain: Chain | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(M, K) of M theta'' + K theta = 0 about theta = 0 (kg m2, N m/rad), from the sympy equations.

    Equal masses and lengths: M = m l^2 [[3, 2, 1], [2, 2, 1], [1, 1, 1]], K = m g l diag(3, 2, 1)."""
    chain = chain or Chain()
    n = chain.n
    mass_f, force_f = _numeric(n)
    zeros = [0.0] * (2 * n)
    M = np.asarray(mass_f(*zeros, *chain.args()), float)
    K = np.zeros((n, n))
    h = 1e-6
    for j in range(n):  # f is odd in q: a central difference of sin q is exact to O(h^2) ~ 1e-13
        qp, qm = np.zeros(n), np.zeros(n)
        qp[j], qm[j] = h, -h
        fp = np.asarray(force_f(*qp, *np.zeros(n), *chain.args()), float).ravel()
        fm = np.asarray(force_f(*qm, *np.zeros(n), *chain.args()), float).ravel()
        K[:, j] = -(fp - fm) / (2 * h)
    return M, K


def linear_model_exact(chain: Chain | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(M, K) by sympy differentiation at theta = 0 (exact rationals times m, l, g)."""
    chain = chain or Chain()
    mass, forcing, s = equations(chain.n)
    zero = {**{q: 0 for q in s["q"]}, **{qd: 0 for qd in s["qd"]}}
    values = dict(zip([*s["m"], *s["l"], s["g"]], chain.args()))
    M = np.array(mass.subs(zero).subs(values), float)
    K = -np.array(forcing.jacobian(s["q"]).subs(zero).subs(values), float)
    return M, K


@dataclass
class LinearModes:
    """omega (rad/s), frequency (Hz), period (s), shapes (n x modes, largest |component| = 1, theta_1 > 0)."""

    omega: np.ndarray
    frequency_hz: np.ndarray
    period_s: np.ndarray
    shapes: np.ndarray


def linear_modes(chain: Chain | None = None) -> LinearModes:
    """Undamped modes of the correct linear model: K phi = omega^2 M phi (generalized symmetric problem)."""
    from scipy.linalg import eigh

    M, K = linear_model_exact(chain)
    w2, phi = eigh(K, M)
    omega = np.sqrt(w2)
    shapes = np.array(phi, float)
    for j in range(shapes.shape[1]):
        k = int(np.argmax(np.abs(shapes[:, j])))
        shapes[:, j] /= shapes[k, j]
        if shapes[0, j] < 0:
            shapes[:, j] = -shapes[:, j]
    return LinearModes(omega, omega / (2 * math.pi), 2 * math.pi / omega, shapes)


MODE_LABELS = ("pendulum 1: all links in phase", "pendulum 2: one node", "pendulum 3: two nodes")


def modes(chain: Chain | None = None) -> list[dict]:
    """The correct linear model's modes as dicts ``{"frequency_hz", "period_s", "damping_ratio", "label"}``,
    sorted by frequency (for ``cosim modes``); also ``omega_rad_s`` and ``shape`` (theta_1..3)."""
    lm = linear_modes(chain)
    out = []
    for j in range(len(lm.omega)):
        signs = "".join("+" if s > 0 else "-" for s in lm.shapes[:, j])
        label = MODE_LABELS[j] if j < len(MODE_LABELS) else f"pendulum {j + 1}"
        out.append({"frequency_hz": float(lm.frequency_hz[j]), "period_s": float(lm.period_s[j]),
                    "damping_ratio": 0.0, "label": f"{label} ({signs})", "omega_rad_s": float(lm.omega[j]),
                    "shape": [float(s) for s in lm.shapes[:, j]]})
    return out


# ---------------------------------------------------------------------------------------------- the paper
#: The paper's printed roots (44) (three decimals).
PAPER_ROOTS_44 = np.array([-0.703 - 3.051j, -0.703 + 3.051j, 0.282 + 3.118j, 0.282 - 3.118j, 0.421 - 3.102j,
                           0.421 + 3.102j])


def paper_equations_linear(g: float = G_DEFAULT, length: float = L_DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """Linear part of the paper's model (33)/(37)-(39): theta'' + C theta' + (g/l) theta = 0.

    C = [[0, 2/3, 1/3], [1, 0, 1/2], [1, 1, 0]]: the off-diagonal terms of the mass matrix, divided by
    its diagonal, that the paper's d/dt of dL/dtheta'_j turned into first derivatives (eq. (21): the
    derivative of l1 l2 (m2 + m3) theta'_2 cos(theta_1 - theta_2) written as itself). Returns (C, K/l-scaled).
    """
    C = np.array([[0.0, 2 / 3, 1 / 3], [1.0, 0.0, 0.5], [1.0, 1.0, 0.0]])
    return C, (g / length) * np.eye(3)


def paper_jacobian(g: float = G_DEFAULT, length: float = L_DEFAULT) -> np.ndarray:
    """The paper's Jacobian (41) at the critical point, u = (theta_1..3, theta'_1..3)."""
    C, K = paper_equations_linear(g, length)
    J = np.zeros((6, 6))
    J[:3, 3:] = np.eye(3)
    J[3:, :3] = -K
    J[3:, 3:] = -C
    return J


def paper_polynomial(g: float = G_DEFAULT, length: float = L_DEFAULT, as_printed: str = "43") -> np.ndarray:
    """Coefficients (highest power first) of the paper's characteristic polynomial, alpha = -g/l.

    ``"43"``: the coefficient vector (43), [-a^3, 0, 3a^2 + 3a/2, 2/3, -3a - 3/2, 0, 1] from the constant
    term up: this is det(J - lambda I) of (41) and gives the roots (44).
    ``"42"``: eq. (42) as printed, with (3a^2 - 3a/2) lambda (a misprint of (3a^2 + 3a/2) lambda^2)."""
    a = -g / length
    if as_printed == "43":
        v = [-a ** 3, 0.0, 3 * a * a + 1.5 * a, 2 / 3, -3 * a - 1.5, 0.0, 1.0]
    elif as_printed == "42":
        v = [-a ** 3, 3 * a * a - 1.5 * a, 0.0, 2 / 3, -3 * a - 1.5, 0.0, 1.0]
    else:
        raise ValueError("as_printed must be '42' or '43'")
    return np.array(v[::-1])


def paper_roots(g: float = G_DEFAULT, length: float = L_DEFAULT, as_printed: str = "43") -> np.ndarray:
    """Roots of the paper's polynomial (sorted by real part, then imaginary part)."""
    r = np.roots(paper_polynomial(g, length, as_printed))
    return r[np.lexsort((r.imag, r.real))]


def correct_roots(chain: Chain | None = None) -> np.ndarray:
    """Eigenvalues of the correct linearization [[0, I], [-M^-1 K, 0]] (1/s): +-i omega_k."""
    M, K = linear_model_exact(chain)
    n = len(M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.linalg.solve(M, K)
    r = np.linalg.eigvals(A)
    return r[np.lexsort((r.imag, r.real))]


def paper_energy_rate_matrix() -> np.ndarray:
    """Symmetric part of the paper's velocity coupling C (the part that does work): not zero, so the
    paper's linear model is not conservative (a mechanical system without dampers has no such term)."""
    C, _ = paper_equations_linear()
    return 0.5 * (C + C.T)


def paper_rhs(u: np.ndarray, g: float = G_DEFAULT, length: float = L_DEFAULT) -> np.ndarray:
    """The paper's vectorized model (34)-(39) as printed (u = theta_1..3, theta'_1..3)."""
    u1, u2, u3, u4, u5, u6 = u
    a = g / length
    du4 = (-2 / 3 * u5 - 1 / 3 * u6 + 1 / 3 * u5 * (u1 - u2) ** 2 + 2 / 6 * u6 * (u1 - u3) ** 2
           - 2 / 3 * u4 * u5 * (u1 - u2) - 1 / 3 * u4 * u6 * (u1 - u3) - a * u1)  # (37)
    du5 = (-u4 - 0.5 * u6 + 0.25 * u4 * (u1 - u2) ** 2 + 0.25 * u6 * (u2 - u3) ** 2 - u4 * u4 * (u1 - u2)
           - 0.5 * u5 * u6 * (u2 - u3) - a * u2)  # (38)
    du6 = (-u4 - u5 + 0.5 * u4 * (u1 - u3) ** 2 + 0.5 * u6 * (u2 - u3) ** 2 - u4 * u6 * (u1 - u3)
           - u5 * u6 * (u2 - u3) - a * u3)  # (39)
    return np.array([u4, u5, u6, du4, du5, du6])


def paper_simulate(u0: Sequence[float] = (0.01, 0, 0, 0, 0, 0), t_eval: np.ndarray | None = None,
                   stop_time: float = 10.0, g: float = G_DEFAULT, length: float = L_DEFAULT):
    """The paper's model (34)-(39) integrated from u0 (its section 2: theta_1 = 0.01 rad, 10 s).
    Returns (t, u (6, samples))."""
    from scipy.integrate import solve_ivp

    if t_eval is None:
        t_eval = np.linspace(0.0, stop_time, 1001)
    sol = solve_ivp(lambda _t, u: paper_rhs(u, g, length), (float(t_eval[0]), float(t_eval[-1])),
                    np.asarray(u0, float), method="DOP853", t_eval=t_eval, rtol=1e-11, atol=1e-14)
    return sol.t, sol.y


#: Rows of the paper's Table 1 (t = 0.01 and 0.1 s): u1..u6.
PAPER_TABLE_1 = {0.01: (9.995e-3, 1.631e-8, 1.637e-8, -9.799e-4, 4.891e-6, 4.915e-6),
                 0.1: (9.514e-3, 1.597e-5, 1.658e-5, -9.657e-3, 4.741e-4, 4.983e-4)}
