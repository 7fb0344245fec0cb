"""``cosim bench hinge``: accuracy, hinge violation, energy drift, convergence order and cost of hinge
coupling methods on the two-mass test case (built-in scenario ``hinge-two-mass``).

Test case: two unit masses in two FMUs (HingeMassA, HingeMassB) rigidly joined, each on its own spring and
damper to ground (k1 = 100, k2 = 400 N/m, c = 1 N s/m each), released from x0 = 0.1 m, 2 s. Each unit
integrates its own mass exactly (matrix exponential with linear-in-time forces), so every error is
coupling error. Reference: the monolithic solution of the joined mass (2 kg, 500 N/m, 2 N s/m), evaluated
in closed form by the matrix exponential (exact to rounding, well below the 1e-10 asked for).

Per method and macro step H: max |x_a - x_ref| over the 2 s (m), max hinge position violation |x_a - x_b|
at the communication points (m), energy drift max |E(t) - E(0)| / E(0) over a 10 s undamped run (the
penalty bushing's own elastic energy included), FMI calls per macro step (doStep per unit, state
save/restore per unit) and wall time. The convergence order is the least-squares slope of log(error)
over log(H) using the points with error above 1e-11 m (below that the rounding floor of ~1e-12 flattens
the curve).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ...describe.scenario import load
from ...errors import CosimError
from ...run.algorithms.constraint import BaumgarteCoupling, HingeCoupling, PenaltyCoupling
from ...run.execution import Execution

STEPS = (1e-2, 5e-3, 1e-3, 1e-4)
FLOOR = 1e-11


def reference_two_mass(t: np.ndarray, x0: float = 0.1, m: float = 2.0, k: float = 500.0, c: float = 2.0
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Monolithic solution (x, v) of the joined mass m x'' + c x' + k x = 0 at times t (closed form)."""
    from scipy.linalg import expm

    a = np.array([[0.0, 1.0], [-k / m, -c / m]])
    y = np.array([expm(a * ti) @ np.array([x0, 0.0]) for ti in np.asarray(t)])
    return y[:, 0], y[:, 1]


@dataclass
class Beam:
    """A planar beam of the pitch case (independent of cosim_units: the reference re-derives the physics)."""

    m: float
    J: float
    r_mount: tuple[float, float]
    r_pin: tuple[float, float]
    k: tuple[float, float]
    c: tuple[float, float]
    anchor: tuple[float, float]


PITCH_BEAMS = (Beam(2.0, 0.7, (-1.0, 0.0), (1.0, 0.0), (200.0, 200.0), (0.5, 0.5), (-1.0, 0.0)),
               Beam(1.5, 0.35, (0.8, 0.0), (-0.8, 0.0), (150.0, 150.0), (0.5, 0.5), (2.6, 0.0)))


def reference_pitch(t_eval: np.ndarray, y0: np.ndarray, beams: tuple[Beam, Beam] = PITCH_BEAMS, g: float = 9.81,
                    linear: bool = False, rtol: float = 1e-12) -> np.ndarray:
    """Monolithic solution of the pinned two-beam system: the DAE reduced to index 1 (the pin force solves
    the acceleration-level constraint at every evaluation), integrated with DOP853 at ``rtol``.

    State per beam (x, z, theta, vx, vz, omega); y0 has 12 entries (beam a then beam b). Returns the
    states at ``t_eval`` (len(t) x 12). ``linear`` uses the linearized kinematics (fixed lever arms).
    """
    from scipy.integrate import solve_ivp

    def rot(th: float, r: tuple[float, float]) -> np.ndarray:
        if linear:
            return np.array(r, float)
        c, s = np.cos(th), np.sin(th)
        return np.array([c * r[0] - s * r[1], s * r[0] + c * r[1]])

    def point(q: np.ndarray, r: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        arm = rot(q[2], r)
        perp = np.array([-arm[1], arm[0]])
        pos = q[:2] + (np.array(r) + q[2] * perp if linear else arm)
        return pos, q[3:5] + q[5] * perp, arm

    def free(q: np.ndarray, b: Beam) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Free accelerations (no pin force), pin acceleration without pin force, pin W."""
        pos, vel, arm = point(q, b.r_mount)
        f = -np.array(b.k) * (pos - np.array(b.anchor)) - np.array(b.c) * vel
        moment = arm[0] * f[1] - arm[1] * f[0]
        acc = np.array([f[0] / b.m, f[1] / b.m - g, moment / b.J])
        pin_arm = rot(q[2], b.r_pin)
        pp = np.array([-pin_arm[1], pin_arm[0]])
        a_pin = acc[:2] + acc[2] * pp - (0.0 if linear else q[5] ** 2) * pin_arm
        w = np.eye(2) / b.m + np.outer(pp, pp) / b.J
        return acc, a_pin, w, pin_arm

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        qa, qb = y[:6], y[6:]
        acc_a, pa, wa, arm_a = free(qa, beams[0])
        acc_b, pb, wb, arm_b = free(qb, beams[1])
        lam = np.linalg.solve(wa + wb, pb - pa)  # force on a at the pin; -lam on b
        out = np.empty(12)
        for q, acc, arm, sgn, b, k in ((qa, acc_a, arm_a, 1.0, beams[0], 0), (qb, acc_b, arm_b, -1.0, beams[1], 6)):
            f = sgn * lam
            out[k:k + 3] = q[3:]
            out[k + 3:k + 6] = acc + np.array([f[0] / b.m, f[1] / b.m, (arm[0] * f[1] - arm[1] * f[0]) / b.J])
        return out

    sol = solve_ivp(rhs, (float(t_eval[0]), float(t_eval[-1])), y0, method="DOP853", t_eval=t_eval,
                    rtol=rtol, atol=rtol * 1e-2)
    return sol.y.T


def pitch_initial(theta_a: float = 0.3, theta_b: float = -0.3, linear: bool = False) -> np.ndarray:
    """Consistent initial state (at rest) of the pitch case: beam a centred at the origin."""
    ya = np.array([0.0, 0.0, theta_a, 0.0, 0.0, 0.0])
    ra, rb = PITCH_BEAMS[0].r_pin, PITCH_BEAMS[1].r_pin
    if linear:
        pin = np.array([ra[0] - theta_a * ra[1], ra[1] + theta_a * ra[0]])
        off = np.array([rb[0] - theta_b * rb[1], rb[1] + theta_b * rb[0]])
    else:
        c, s = np.cos(theta_a), np.sin(theta_a)
        pin = np.array([c * ra[0] - s * ra[1], s * ra[0] + c * ra[1]])
        c, s = np.cos(theta_b), np.sin(theta_b)
        off = np.array([c * rb[0] - s * rb[1], s * rb[0] + c * rb[1]])
    yb = np.array([*(pin - off), theta_b, 0.0, 0.0, 0.0])
    return np.concatenate([ya, yb])


def simulate_pitch(method: str = "constraint", step: float = 1e-3, stop_time: float = 2.0,
                   kinematics: str = "nonlinear",
                   theta: tuple[float, float] = (0.3, -0.3), max_substep: float = 5e-4):
    """Run the pitch scenario; returns (DataFrame, reference states at its times (len x 12), calls)."""
    linear = kinematics == "linear"
    y0 = pitch_initial(*theta, linear=linear)
    params = {"a.kinematics": kinematics, "b.kinematics": kinematics, "a.theta0": y0[2], "b.theta0": y0[8],
              "b.x0": y0[6], "b.z0": y0[7], "a.max_substep": max_substep, "b.max_substep": max_substep}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ex = Execution(load("hinge-pitch"), step=step, stop_time=stop_time, method=make_method(method),
                       parameters=params)
        with ex:
            ex.initialize()
            ex.run()
            df = ex.result()
            n = max(1, ex.algorithm.cost["macro_steps"])
            calls = {k: float(np.mean([u.fmi_calls[k] / n for u in ex.units.values()]))
                     for k in ("doStep", "getState", "setState")}
    ref = reference_pitch(df.index.values, y0, linear=linear)
    return df, ref, calls


def pitch_errors(df, ref: np.ndarray) -> dict[str, float]:
    """Max errors of the pitch run against the reference: positions (m), angles (rad), pin gap (m)."""
    cols = {"a.x": 0, "a.z": 1, "a.theta": 2, "b.x": 6, "b.z": 7, "b.theta": 8}
    err = {c: float(np.max(np.abs(df[c].values - ref[:, i]))) for c, i in cols.items()}
    return {"position": max(err[c] for c in ("a.x", "a.z", "b.x", "b.z")),
            "angle": max(err["a.theta"], err["b.theta"]),
            "gap": float(df["hinge.pin.gap"].max()),
            "max_angle": float(np.max(np.abs(ref[:, [2, 8]])))}


@dataclass
class Run:
    """One run's measurements."""

    method: str
    step: float
    error: float = math.nan
    violation: float = math.nan
    drift: float = math.nan
    drift_time: float = math.nan
    do_steps: float = math.nan
    get_states: float = math.nan
    set_states: float = math.nan
    wall: float = math.nan
    wall_per_step: float = math.nan
    failed: str = ""
    extra: dict = field(default_factory=dict)


def make_method(name: str):
    """The three methods compared: cosim's constraint coupling, Baumgarte, and a penalty spring."""
    if name == "constraint":
        return HingeCoupling()
    if name == "baumgarte":
        return BaumgarteCoupling()
    if name == "penalty":
        return PenaltyCoupling()
    raise ValueError(name)


def simulate_two_mass(method: str, step: float, stop_time: float = 2.0, damping: float = 1.0,
                      scenario: str = "hinge-two-mass"):
    """Run the two-mass case; returns (DataFrame, FMI calls per macro step per unit, wall time s)."""
    system = load(scenario)
    params = {"a.c_x": damping, "b.c_x": damping}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ex = Execution(system, step=step, stop_time=stop_time, method=make_method(method), parameters=params)
        with ex:
            ex.initialize()
            calls0 = {n: dict(u.fmi_calls) for n, u in ex.units.items()}
            t0 = time.perf_counter()
            try:
                ex.run()
                failed = ""
            except CosimError as exc:
                failed = str(exc).splitlines()[0]
            wall = time.perf_counter() - t0
            n = max(1, ex.algorithm.cost["macro_steps"])
            calls = {k: float(np.mean([(u.fmi_calls[k] - calls0[nm][k]) / n for nm, u in ex.units.items()]))
                     for k in ("doStep", "getState", "setState")}
            df = ex.result()
    return df, calls, wall, failed


def _unstable(df, failed: str) -> bool:
    """A run that blew up: failed on a non-finite value, or grew beyond 10 x the initial amplitude."""
    if failed:
        return True
    x = df["a.hinge.x"].values
    return not np.all(np.isfinite(x)) or float(np.max(np.abs(x))) > 1.0


def measure(method: str, step: float, drift_time: float = 10.0) -> Run:
    """Accuracy, violation and cost (2 s damped run) and energy drift (undamped run) of one method at H."""
    run = Run(method, step)
    df, calls, wall, failed = simulate_two_mass(method, step)
    if _unstable(df, failed):
        run.failed = "unstable" if (not failed or "returned" in failed or "finite" in failed) else failed[:60]
        return run
    t = df.index.values
    xr, _ = reference_two_mass(t)
    run.error = float(np.max(np.abs(df["a.hinge.x"].values - xr)))
    run.violation = float(np.max(np.abs(df["a.hinge.x"].values - df["b.hinge.x"].values)))
    run.do_steps, run.get_states, run.set_states = calls["doStep"], calls["getState"], calls["setState"]
    run.wall = wall
    run.wall_per_step = wall / max(1, len(df) - 1)
    dfe, _, _, failed = simulate_two_mass(method, step, stop_time=drift_time, damping=0.0)
    run.drift_time = drift_time
    if _unstable(dfe, failed):
        run.drift = math.inf
        return run
    energy = dfe["a.energy"].values + dfe["b.energy"].values
    if method == "penalty":
        k = load("hinge-two-mass").hinges[0].stiffness
        energy = energy + 0.5 * k * (dfe["a.hinge.x"].values - dfe["b.hinge.x"].values) ** 2
    run.drift = float(np.max(np.abs(energy - energy[0])) / energy[0])
    return run


def _isolated(method: str, step: float, drift_time: float) -> Run:
    """:func:`measure` in a fresh process (one at a time: the machine may have 2 cores), so that one
    crashed or leaking FMU run cannot spoil the others."""
    import concurrent.futures as cf
    import multiprocessing as mp

    with cf.ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
        try:
            return pool.submit(measure, method, step, drift_time).result()
        except cf.process.BrokenProcessPool:
            return Run(method, step, failed="crashed")


def _pitch_measure(method: str, step: float) -> dict:
    try:
        df, ref, calls = simulate_pitch(method, step, max_substep=2.5e-4)
    except CosimError as exc:
        msg = str(exc).splitlines()[0]
        return {"failed": "unstable" if ("returned" in msg or "finite" in msg) else msg[:60]}
    if not np.all(np.isfinite(df.values)) or float(df["a.theta"].abs().max()) > 10.0:
        return {"failed": "unstable"}
    return {**pitch_errors(df, ref), **calls}


def run_pitch_bench(steps: tuple[float, ...] = (1e-2, 5e-3, 1e-3),
                    methods: tuple[str, ...] = ("constraint", "baumgarte", "penalty"), out=print) -> dict:
    """The planar pitch case (two pinned beams, 0.3 rad, nonlinear kinematics) against the monolithic DAE."""
    import concurrent.futures as cf
    import multiprocessing as mp

    res = {}
    out("")
    out("planar pitch case: two rigid beams pinned together, 0.3 rad initial pitch, nonlinear kinematics "
        "(RK4, 0.25 ms sub-steps), 2 s; reference: monolithic index-reduced DAE, DOP853 rtol 1e-12")
    head = (f"{'method':<11}{'H [s]':>8}{'pos err [m]':>13}{'angle err [rad]':>17}{'gap [m]':>11}"
            f"{'max |theta|':>13}{'doStep/unit':>12}")
    out(head)
    out("-" * len(head))
    for m in methods:
        for h in steps:
            with cf.ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
                try:
                    r = pool.submit(_pitch_measure, m, h).result()
                except cf.process.BrokenProcessPool:
                    r = {"failed": "crashed"}
            res[(m, h)] = r
            if "failed" in r:
                out(f"{m:<11}{h:>8.0e}{r['failed']:>13}")
            else:
                out(f"{m:<11}{h:>8.0e}{r['position']:>13.2e}{r['angle']:>17.2e}{r['gap']:>11.1e}"
                    f"{r['max_angle']:>13.2f}{r['doStep']:>12.2f}")
    return res


def fitted_order(runs: list[Run]) -> float:
    """Least-squares slope of log(error) vs log(H) over the runs with error above the floor."""
    pts = [(r.step, r.error) for r in runs if math.isfinite(r.error) and r.error > FLOOR]
    if len(pts) < 2:
        return math.nan
    h, e = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(h, e, 1)[0])


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "unstable" if x == math.inf else "-"
    return f"{x:.2e}"


def run_bench(steps: tuple[float, ...] = STEPS, methods: tuple[str, ...] = ("constraint", "baumgarte", "penalty"),
              drift_time: float = 10.0, long_drift_min_step: float = 1e-3, out=print) -> dict[str, list[Run]]:
    """Measure every method at every step and print the table; returns {method: runs}.

    Energy drift uses ``drift_time`` seconds for H >= ``long_drift_min_step`` and 2 s below (the 10 s
    undamped run at H = 1e-4 costs 100 000 macro steps per method).
    """
    results: dict[str, list[Run]] = {}
    for m in methods:
        results[m] = [_isolated(m, h, drift_time if h >= long_drift_min_step else 2.0) for h in steps]
    out("hinge coupling bench: two unit masses in two FMUs joined rigidly, springs 100 and 400 N/m, "
        "dampers 1 N s/m, x0 = 0.1 m, 2 s")
    out("reference: monolithic joined mass, closed form; drift: undamped, max |E - E0| / E0 over the stated time")
    head = (f"{'method':<11}{'H [s]':>8}{'max err [m]':>13}{'violation [m]':>15}{'drift [1]':>11}{'over [s]':>9}"
            f"{'doStep/unit':>12}{'get/set state':>15}{'wall [s]':>10}{'us/step':>9}")
    out(head)
    out("-" * len(head))
    for m, runs in results.items():
        for r in runs:
            if r.failed:
                out(f"{m:<11}{r.step:>8.0e}{r.failed:>13}")
                continue
            out(f"{m:<11}{r.step:>8.0e}{_fmt(r.error):>13}{_fmt(r.violation):>15}{_fmt(r.drift):>11}"
                f"{r.drift_time:>9.0f}{r.do_steps:>12.2f}{f'{r.get_states:.2f}/{r.set_states:.2f}':>15}"
                f"{r.wall:>10.2f}{1e6 * r.wall_per_step:>9.0f}")
        out(f"{m:<11}{'order':>8}{fitted_order(runs):>13.2f}")
    if "constraint" in results and "penalty" in results:
        ratios = []
        for rc, rp in zip(results["constraint"], results["penalty"]):
            if not rc.failed and not rp.failed:
                ratios.append(f"H={rc.step:.0e}: {rc.wall_per_step / rp.wall_per_step:.2f}")
        out("wall-time ratio constraint / penalty at equal H: " + (", ".join(ratios) or "penalty unstable at all H"))
    c = {r.step: r for r in results.get("constraint", [])}
    if c:
        checks = [f"order {fitted_order(results['constraint']):.2f} (target >= 3.5)",
                  f"max violation {max(r.violation for r in c.values() if not r.failed):.1e} m (target <= 1e-10)"]
        if 5e-3 in c:
            checks.append(f"drift at H = 5 ms over {c[5e-3].drift_time:.0f} s {c[5e-3].drift:.1e} (target <= 1e-6)")
        out("constraint coupling: " + "; ".join(checks))
    return results


def main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="cosim bench hinge")
    p.add_argument("--steps", type=float, nargs="+", default=list(STEPS), help="macro steps [s]")
    p.add_argument("--drift-time", type=float, default=10.0, help="undamped run for the energy drift [s]")
    p.add_argument("--full", action="store_true", help="10 s drift runs also below H = 1 ms (slow)")
    p.add_argument("--no-pitch", action="store_true", help="skip the planar pitch case")
    args = p.parse_args(argv)
    run_bench(tuple(args.steps), drift_time=args.drift_time, long_drift_min_step=0.0 if args.full else 1e-3)
    if not args.no_pitch:
        run_pitch_bench()
    return 0
