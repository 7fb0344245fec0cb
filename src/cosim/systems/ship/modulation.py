"""Multiple-scales modulation equations of the ship's roll-pitch 2:1 internal resonance (Nayfeh, Mook &
Marshall), the energy-to-Taylor coefficient map, a monolithic reference, and the comparisons of
docs/models/ship.md.

Normalized equations (9a, b) (coefficients b1..b6, c1..c8; units in ``models/ship/ship_taylor.py``).
With phi = A1(T1) exp(i omega1 t) + cc, theta = A2(T1) exp(i omega2 t) + cc (14a, b), omega2 = 2 omega1 +
sigma (13), the solvability conditions (16a, b) are, in physical time (epsilon absorbed: mu = mu_hat,
sigma = sigma_hat) and with the pitch moment F0 cos(Omega t), Omega = omega2 + sigma2, added to (9b):

    2 i omega1 (A1' + mu1/2 A1) = Z1 conj(A1) A2 exp(i sigma t)                                   (16a)
    2 i omega2 (A2' + mu2/2 A2) = Z2 A1^2 exp(-i sigma t) + F0/2 exp(i sigma2 t)                   (16b)

    Z1 = b1 - omega2^2 b3 - omega1^2 b5 + omega1 omega2 b6 + i (omega2 b2 - omega1 b4)            (15)
    Z2 = c1 - (c3 + c7) omega1^2 + i omega1 c2                                                   (15)

(re-derived from (12a, b): the printed expressions are right). With A_n = a_n/2 exp(i beta_n),
gamma = beta2 - 2 beta1 + sigma t, Z1 = k1 exp(i delta1), Z2 = k2 exp(-i delta2) they are the polar
equations (19a-c) (:func:`polar_rhs`); the complex form (16) is integrated because it has no singularity
at a_n = 0. Free steady states with a1 a2 != 0 need (21) sin(gamma + delta1) sin(gamma + delta2) < 0 and
gamma from (22) 2 sigma + 2 mu1 cot(gamma + delta1) + mu2 cot(gamma + delta2) = 0: impossible when
delta1 = delta2, which conditions (25)-(27) ensure and the energy formulation gives by construction
(Z1 (Ixx + I1) = 2 Z2 (Iyy + I3) at omega2 = 2 omega1, both real).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq


@dataclass(frozen=True)
class Energy:
    """Coefficients of eqs. (29a-c) (SI; per rad where an angle multiplies), the defaults of scenario ``ship``."""

    Ixx: float = 0.8
    I1: float = 0.2
    Iyy: float = 0.7
    I3: float = 0.3
    Ixz: float = 0.02
    I2: float = 0.1
    I4: float = 0.1
    I7: float = 0.05
    I8: float = 0.02
    V1: float = 1.0
    V2: float = -1.0
    V3: float = 4.0401
    V4: float = 0.3
    D1: float = 0.002
    D2: float = 0.004


@dataclass(frozen=True)
class Taylor:
    """Coefficients of eqs. (9a, b) (normalized by the inertias)."""

    omega1: float
    omega2: float
    mu1: float
    mu2: float
    b1: float = 0.0
    b2: float = 0.0
    b3: float = 0.0
    b4: float = 0.0
    b5: float = 0.0
    b6: float = 0.0
    c1: float = 0.0
    c2: float = 0.0
    c3: float = 0.0
    c4: float = 0.0
    c5: float = 0.0
    c6: float = 0.0
    c7: float = 0.0
    c8: float = 0.0

    def with_(self, **kw: float) -> Taylor:
        return replace(self, **kw)

    def parameters(self) -> dict[str, float]:
        """As parameters of the ShipPitchRollTaylor unit (component ``ship``)."""
        return {f"ship.{k}": float(v) for k, v in asdict(self).items()}


def taylor_from_energy(e: Energy = Energy()) -> Taylor:
    """(30a, b) divided by J1 = Ixx + I1 and J2 = Iyy + I3 -> (9a, b); the correspondence (31a-e)."""
    j1, j2 = e.Ixx + e.I1, e.Iyy + e.I3
    g = e.Ixz + e.I8
    return Taylor(omega1=math.sqrt(e.V1 / j1), omega2=math.sqrt(e.V3 / j2), mu1=e.D1 / j1, mu2=e.D2 / j2,
                  b1=-e.V2 / j1, b3=-e.I7 / j1, b5=-e.I2 / j1, b6=(g - e.I2) / j1,
                  c1=-0.5 * e.V2 / j2, c3=-e.I7 / j2, c4=-1.5 * e.V4 / j2, c6=-e.I4 / j2,
                  c7=(0.5 * e.I2 - e.I7 - g) / j2, c8=-0.5 * e.I4 / j2)


def z_coefficients(t: Taylor) -> tuple[complex, complex]:
    """Z1, Z2 of (15)."""
    z1 = complex(t.b1 - t.omega2 ** 2 * t.b3 - t.omega1 ** 2 * t.b5 + t.omega1 * t.omega2 * t.b6,
                 t.omega2 * t.b2 - t.omega1 * t.b4)
    z2 = complex(t.c1 - (t.c3 + t.c7) * t.omega1 ** 2, t.omega1 * t.c2)
    return z1, z2


def k_delta(t: Taylor) -> tuple[float, float, float, float]:
    """k1, delta1, k2, delta2 of (16c): Z1 = k1 exp(i delta1), Z2 = k2 exp(-i delta2)."""
    z1, z2 = z_coefficients(t)
    return abs(z1), cmath.phase(z1), abs(z2), -cmath.phase(z2)


# ---------------------------------------------------------------------------------------------- modulation
def polar_rhs(t: Taylor, a1: float, a2: float, gamma: float) -> tuple[float, float, float]:
    """(a1', a2', gamma') of the free modulation equations (19a-c)."""
    k1, d1, k2, d2 = k_delta(t)
    w1, w2 = t.omega1, t.omega2
    sigma = w2 - 2 * w1
    da1 = -0.5 * t.mu1 * a1 + k1 / (4 * w1) * a1 * a2 * math.sin(gamma + d1)                       # (19a)
    da2 = -0.5 * t.mu2 * a2 - k2 / (4 * w2) * a1 * a1 * math.sin(gamma + d2)                       # (19b)
    dg = (sigma - k2 / (4 * w2) * a1 ** 2 / a2 * math.cos(gamma + d2)
          + k1 / (2 * w1) * a2 * math.cos(gamma + d1))                                              # (19c) / (a1 a2)
    return da1, da2, dg


def complex_amplitudes(phi: float, dphi: float, theta: float, dtheta: float, t: Taylor) -> tuple[complex, complex]:
    """A1, A2 at t = 0 from the initial state: x = A + cc, x' = i omega A + cc -> A = (x - i x'/omega) / 2."""
    return 0.5 * complex(phi, -dphi / t.omega1), 0.5 * complex(theta, -dtheta / t.omega2)


def modulation(t: Taylor, times: np.ndarray, A0: tuple[complex, complex], F0: float = 0.0,
               Omega: float | None = None) -> dict[str, np.ndarray]:
    """Integrate (16a, b) (with the pitch moment F0 cos(Omega t)); returns a1 = 2|A1|, a2 = 2|A2| (rad)
    and gamma (rad) at ``times``."""
    z1, z2 = z_coefficients(t)
    w1, w2 = t.omega1, t.omega2
    sigma = w2 - 2 * w1
    sigma2 = (Omega if Omega is not None else w2) - w2

    def rhs(s: float, y: np.ndarray) -> list[float]:
        A1, A2 = complex(y[0], y[1]), complex(y[2], y[3])
        d1 = -0.5 * t.mu1 * A1 + z1 * A1.conjugate() * A2 * cmath.exp(1j * sigma * s) / (2j * w1)            # (16a)
        d2 = (-0.5 * t.mu2 * A2 + (z2 * A1 * A1 * cmath.exp(-1j * sigma * s)
                                   + 0.5 * F0 * cmath.exp(1j * sigma2 * s)) / (2j * w2))                   # (16b)
        return [d1.real, d1.imag, d2.real, d2.imag]

    y0 = [A0[0].real, A0[0].imag, A0[1].real, A0[1].imag]
    sol = solve_ivp(rhs, (float(times[0]), float(times[-1])), y0, t_eval=times, rtol=1e-10, atol=1e-14,
                    method="DOP853")
    A1 = sol.y[0] + 1j * sol.y[1]
    A2 = sol.y[2] + 1j * sol.y[3]
    gamma = np.angle(A2) - 2 * np.angle(A1) + sigma * sol.t
    return {"time": sol.t, "a1": 2 * np.abs(A1), "a2": 2 * np.abs(A2), "gamma": np.mod(gamma, 2 * math.pi)}


def free_steady_state(t: Taylor) -> dict[str, float] | None:
    """Nontrivial steady state of (19) (self-sustained oscillation): gamma from (22) with (21), then
    a2 from (19a) and a1 from (19b). None when there is none (delta1 = delta2, e.g. the energy model)."""
    k1, d1, k2, d2 = k_delta(t)
    w1, w2 = t.omega1, t.omega2
    sigma = w2 - 2 * w1

    def g22(g: float) -> float:
        return 2 * sigma + 2 * t.mu1 / math.tan(g + d1) + t.mu2 / math.tan(g + d2)                    # (22)

    grid = np.linspace(0.0, 2 * math.pi, 20001)
    for lo, hi in zip(grid[:-1], grid[1:]):
        s1, s2 = math.sin(0.5 * (lo + hi) + d1), math.sin(0.5 * (lo + hi) + d2)
        if not (s1 > 0 and s2 < 0):                              # (21), with a2 > 0 from (19a)
            continue
        try:
            flo, fhi = g22(lo), g22(hi)
        except ZeroDivisionError:
            continue
        if np.sign(flo) != np.sign(fhi) and abs(flo) < 1e6 and abs(fhi) < 1e6:
            g = brentq(g22, lo, hi, xtol=1e-15)
            a2 = 2 * t.mu1 * w1 / (k1 * math.sin(g + d1))                                           # (19a) = 0
            a1sq = -2 * t.mu2 * w2 * a2 / (k2 * math.sin(g + d2))                                   # (19b) = 0
            if a1sq > 0:
                return {"a1": math.sqrt(a1sq), "a2": a2, "gamma": g}
    return None


# ---------------------------------------------------------------------------------------------- reference
def reference(t: Taylor, times: np.ndarray, y0: tuple[float, float, float, float], F0: float = 0.0,
              Omega: float | None = None) -> dict[str, np.ndarray]:
    """Monolithic solution of (9a, b) (DOP853, rtol 1e-11): y = (roll, roll_rate, pitch, pitch_rate)."""
    W = t.omega2 if Omega is None else Omega

    def rhs(s: float, y: np.ndarray) -> list[float]:
        phi, dphi, th, dth = y
        a11, a12, a21, a22 = 1 - t.b5 * th, -t.b3 * phi, -t.c3 * phi, 1 - t.c6 * th
        r1 = (-t.omega1 ** 2 * phi - t.mu1 * dphi + t.b1 * phi * th + t.b2 * phi * dth + t.b4 * th * dphi
              + t.b6 * dth * dphi)
        r2 = (-t.omega2 ** 2 * th - t.mu2 * dth + t.c1 * phi ** 2 + t.c2 * phi * dphi + t.c4 * th ** 2
              + t.c5 * th * dth + t.c7 * dphi ** 2 + t.c8 * dth ** 2 + F0 * math.cos(W * s))
        det = a11 * a22 - a12 * a21
        return [dphi, (a22 * r1 - a12 * r2) / det, dth, (a11 * r2 - a21 * r1) / det]

    # the Taylor model's orbits can blow up (its non-physical branch): trial stages then overflow, the step is
    # rejected or the solution ends non-finite, which the caller reads; numpy's warnings would only repeat it
    with np.errstate(over="ignore", invalid="ignore"):
        sol = solve_ivp(rhs, (float(times[0]), float(times[-1])), list(y0), t_eval=times, rtol=1e-11, atol=1e-14,
                        method="DOP853")
    return {"time": sol.t, "roll": sol.y[0], "roll_rate": sol.y[1], "pitch": sol.y[2], "pitch_rate": sol.y[3]}


def envelope(time: np.ndarray, x: np.ndarray, x_rate: np.ndarray, omega: float) -> np.ndarray:
    """First-order amplitude sqrt(x^2 + (x'/omega)^2) (rad): equals a(t) of x = a cos(omega t + beta)."""
    return np.sqrt(x * x + (x_rate / omega) ** 2)


def peak(time: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    """(largest value, its time) of an amplitude history."""
    i = int(np.argmax(a))
    return float(a[i]), float(time[i])


# ---------------------------------------------------------------------------------------------- comparisons
def energy_parameters(e: Energy) -> dict[str, float]:
    """As parameters of the ShipPitchRollEnergy unit (component ``ship``)."""
    return {f"ship.{k}": float(v) for k, v in asdict(e).items()}


def free_decay(stop_time: float = 400.0, step: float = 0.05, roll0: float = 0.01, pitch0: float = 0.1,
               runtime: str = "auto", energy: Energy = Energy(), with_result: bool = False) -> dict:
    """Energy passing from pitch to roll: peak roll amplitude (rad) and its time (s), modulation (16)
    against the co-simulated scenario ``ship`` (envelope sqrt(phi^2 + (phi'/omega1)^2) and plain max |phi|),
    with the coefficients ``energy``. ``with_result``: also the run (``df``) and the modulation (``mod``)."""
    import cosim

    tc = taylor_from_energy(energy)
    df = cosim.simulate("ship", stop_time=stop_time, step=step, progress=False, runtime=runtime,
                        parameters={**energy_parameters(energy), "ship.roll0": roll0, "ship.pitch0": pitch0})
    time = df.index.values
    env = envelope(time, df["ship.roll"].values, df["ship.roll_rate"].values, tc.omega1)
    mod = modulation(tc, time, complex_amplitudes(roll0, 0.0, pitch0, 0.0, tc))
    a_mod, t_mod = peak(time, mod["a1"])
    a_dir, t_dir = peak(time, env)
    out = {"peak_roll_modulation": a_mod, "peak_time_modulation": t_mod,
           "peak_roll_direct": a_dir, "peak_time_direct": t_dir,
           "max_abs_roll_direct": float(np.abs(df["ship.roll"].values).max()),
           "energy_start": float(df["ship.energy"].iloc[0]), "energy_end": float(df["ship.energy"].iloc[-1]),
           "energy_increase_max": float(np.max(np.diff(df["ship.energy"].values)))}
    if with_result:
        out.update(df=df, mod=mod)
    return out


def forced_pitch(moments: list[float], stop_time: float = 3000.0, step: float = 0.05, runtime: str = "auto",
                 window: float = 300.0) -> list[dict[str, float]]:
    """Pitch moment M0 cos(omega2 t) (N.m; J_pitch = 1 kg.m2 so F0 = M0): steady pitch and roll amplitudes
    (rad) of the modulation equations (last value) and of the co-simulation (max |.| over the last
    ``window`` s), and the linear pitch amplitude M0 / (J2 omega2 mu2) without roll."""
    import cosim

    tc = taylor_from_energy()
    out = []
    for m0 in moments:
        df = cosim.simulate("ship", stop_time=stop_time, step=step, progress=False, runtime=runtime,
                            parameters={"ship.M0": m0, "ship.Omega": tc.omega2, "ship.roll0": 0.01,
                                        "ship.pitch0": 0.0})
        tail = df.index.values >= stop_time - window
        time = np.linspace(0.0, stop_time, 2001)
        mod = modulation(tc, time, complex_amplitudes(0.01, 0.0, 0.0, 0.0, tc), F0=m0, Omega=tc.omega2)
        out.append({"M0": m0, "pitch_direct": float(np.abs(df["ship.pitch"].values[tail]).max()),
                    "roll_direct": float(np.abs(df["ship.roll"].values[tail]).max()),
                    "pitch_modulation": float(mod["a2"][-1]), "roll_modulation": float(mod["a1"][-1]),
                    "pitch_linear": m0 / (tc.omega2 * tc.mu2)})
    return out


def saturation_amplitude(t: Taylor | None = None) -> float:
    """Pitch amplitude (rad) at which the forced pitch saturates, from (16a) steady with a1 != 0 and
    perfect tuning (Omega = omega2): (k1 a2 / (4 omega1))^2 = (mu1/2)^2 + (sigma/2)^2 ... solved exactly
    for the rotating-frame eigenvalue: a2* = (4 omega1 / k1) sqrt(mu1^2/4 + sigma^2/4)."""
    t = t or taylor_from_energy()
    k1, _d1, _k2, _d2 = k_delta(t)
    sigma = t.omega2 - 2 * t.omega1
    return 4 * t.omega1 / k1 * math.sqrt(0.25 * t.mu1 ** 2 + 0.25 * sigma ** 2)


def orbit_start(t: Taylor, ss: dict[str, float], scale: float) -> tuple[float, float, float, float]:
    """(roll, roll_rate, pitch, pitch_rate) at t = 0 on phi = s a1 cos(omega1 t), theta = s a2 cos(omega2 t + gamma)."""
    a1, a2, g = scale * ss["a1"], scale * ss["a2"], ss["gamma"]
    return a1, 0.0, a2 * math.cos(g), -a2 * t.omega2 * math.sin(g)


def find_periodic_orbit(t: Taylor, horizon: float = 3000.0, iterations: int = 28) -> dict[str, float]:
    """The self-sustained periodic orbit of (9) near the steady state of (19), which is a saddle: bisection
    on the amplitude scale s of :func:`orbit_start` between a start that decays (roll envelope below half
    the steady a1) and one that grows (above twice), on the monolithic reference. Returns the scale and
    the amplitudes (rad) of the orbit measured on the bisected trajectory (mean envelope over
    [horizon/4, horizon/2])."""
    ss = free_steady_state(t)
    if ss is None:
        raise ValueError("no nontrivial steady state of the modulation equations")

    def fate(scale: float) -> int:
        times = np.linspace(0.0, horizon, int(horizon / 0.5) + 1)
        r = reference(t, times, orbit_start(t, ss, scale))
        env = envelope(r["time"], r["roll"], r["roll_rate"], t.omega1)
        if len(env) < len(times):             # the integration blew up: growth
            return 1
        hi = np.argmax(env > 2 * ss["a1"]) if np.any(env > 2 * ss["a1"]) else None
        lo = np.argmax(env < 0.5 * ss["a1"]) if np.any(env < 0.5 * ss["a1"]) else None
        if hi is None and lo is None:
            return 0
        if lo is None or (hi is not None and hi < lo):
            return 1
        return -1

    lo, hi = 0.5, 1.5
    if fate(lo) != -1 or fate(hi) != 1:
        raise ValueError("the bisection interval does not bracket the orbit")
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        f = fate(mid)
        if f == 0:
            lo = hi = mid
            break
        lo, hi = (mid, hi) if f < 0 else (lo, mid)
    scale = 0.5 * (lo + hi)
    times = np.linspace(0.0, horizon / 2, int(horizon / 1.0) + 1)
    r = reference(t, times, orbit_start(t, ss, scale))
    sel = r["time"] >= horizon / 4
    return {"scale": scale, "roll": float(envelope(r["time"], r["roll"], r["roll_rate"], t.omega1)[sel].mean()),
            "pitch": float(envelope(r["time"], r["pitch"], r["pitch_rate"], t.omega2)[sel].mean()),
            "a1_modulation": ss["a1"], "a2_modulation": ss["a2"], "gamma": ss["gamma"]}


def self_sustained(c2: float = 0.5, stop_time: float = 2500.0, step: float = 0.05, runtime: str = "auto",
                   orbit: dict[str, float] | None = None, energy: Energy = Energy(),
                   with_results: bool = False) -> dict:
    """Taylor coefficients with c2 = M_phi.phi' != 0 (violating (25c)): the periodic orbit
    (:func:`find_periodic_orbit`), then the co-simulated Taylor model started on it, 5 % above it (grows:
    energy appears in calm water) and 5 % below (decays), and the energy model from the start 5 % above
    (decays, E never increases). Roll amplitudes (envelopes) in rad at the end of the run; coefficients from
    ``energy`` (the Taylor ones by (31a-e)). ``with_results``: also the runs, ``runs[label] = (time, roll
    envelope)`` for taylor_on/above/below and energy_above."""
    import cosim
    import cosim.errors

    base = taylor_from_energy(energy)
    tay = base.with_(c2=c2)
    orbit = orbit or find_periodic_orbit(tay)
    ss = {"a1": orbit["a1_modulation"], "a2": orbit["a2_modulation"], "gamma": orbit["gamma"]}
    res: dict = dict(orbit)
    runs = {}
    res["energy_model_has_steady_state"] = float(free_steady_state(base) is not None)
    names = ("ship.roll0", "ship.roll_rate0", "ship.pitch0", "ship.pitch_rate0")
    for label, f in (("on", 1.0), ("above", 1.05), ("below", 0.95)):
        init = dict(zip(names, orbit_start(tay, ss, orbit["scale"] * f)))
        try:
            df = cosim.simulate("ship-taylor", stop_time=stop_time, step=step, progress=False, runtime=runtime,
                                parameters={**tay.parameters(), **init})
        except cosim.errors.SimulationError as exc:       # grown without bound: the states overflowed
            df = exc.partial
            res[f"taylor_{label}_blowup_time"] = float(df.index.values[-1])
        env = envelope(df.index.values, df["ship.roll"].values, df["ship.roll_rate"].values, tay.omega1)
        ok = np.isfinite(env)
        runs[f"taylor_{label}"] = (df.index.values[ok], env[ok])
        res[f"taylor_{label}_roll_start"] = float(env[0])
        res[f"taylor_{label}_roll_end"] = float(env[ok][-200:].mean())
        res[f"taylor_{label}_roll_max"] = float(env[ok].max())
        res[f"taylor_{label}_roll_at_1000s"] = float(env[np.searchsorted(df.index.values, 1000.0)])
        if label == "above":
            en = cosim.simulate("ship", stop_time=stop_time, step=step, progress=False, runtime=runtime,
                                parameters={**energy_parameters(energy), **init})
            e_env = envelope(en.index.values, en["ship.roll"].values, en["ship.roll_rate"].values, base.omega1)
            runs["energy_above"] = (en.index.values, e_env)
            res["energy_above_roll_end"] = float(e_env[-200:].mean())
            res["energy_above_max_increase"] = float(np.max(np.diff(en["ship.energy"].values)))
    if with_results:
        res["runs"] = runs
    return res
