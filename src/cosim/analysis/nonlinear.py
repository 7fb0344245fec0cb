"""Nonlinear dynamics of co-simulated, periodically forced systems: Poincare maps, the largest Lyapunov
exponent, bifurcation diagrams. Works on any scenario through the public API (``cosim.simulate``,
``cosim.Execution`` and its units); nothing here knows a particular system.

The scenario declares its forcing period in ``[experiment] forcing_period`` (seconds, or an expression of
``[constants]`` and numeric parameters such as ``"1 / road.frequency"``; :func:`forcing_period`). Every
tool samples exactly once per period: the macro step is adjusted to H = T / n with n = ceil(T / H_asked)
(:func:`stroboscopic_step`), so that t = t0 + k n H hits k T up to rounding.

Largest Lyapunov exponent (:func:`lyapunov`): two trajectories, the reference and a perturbed copy, run by
*the same FMU instances*: before each forcing period the units' FMU states (``Unit.get_state`` /
``set_state``) and the master's coupling state (exchanged values, rate-input extrapolation history,
delay lines) of one trajectory are saved and those of the other restored. The copy starts from the
reference's state with a kick: for one macro step every coupling link delivers its value times
(1 + ``kick``) (the only generic way to displace the state of FMI 2.0 CS units, whose states cannot be
set). The separation d is the norm of the difference of the recorded outputs at the stroboscopic
instants, each output divided by its standard deviation over the last transient period. Each period
gives ln(d_k / d_{k-1}); the copy keeps running while d stays in the linear range [d_min, d_max] (this is
the renormalization interval), then it is restarted from the reference (FMU state copy) with a fresh
kick, and the first ``align_time`` seconds after a restart are not counted (the kick's direction has to
turn into the most unstable direction; for a dissipative system this takes a few times
1 / (lambda_1 - lambda_2)). Exponent = mean of the counted growths / T; uncertainty = standard error of
the means of ``batches`` contiguous batches, / T.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..coupling.wiring import evaluate, split
from ..errors import SimulationError, TerminateRequested, UserError
from ..execution import Execution
from ..scenario import load
from ..system import System


# ---------------------------------------------------------------------------------------------- period
def _system(scenario: str | System) -> System:
    return scenario if isinstance(scenario, System) else load(scenario)


def forcing_period(system: System, parameters: dict | None = None, runtime: str = "auto") -> float:
    """The scenario's forcing period (s), evaluated with the scenario's constants, the units' parameter
    start values and the scenario/user parameters (``parameters`` override)."""
    expr = system.experiment.forcing_period
    if expr is None:
        raise UserError(f"{system.source}: the scenario declares no forcing period "
                        "(add [experiment] forcing_period = seconds or an expression like \"1 / road.frequency\")")
    ex = Execution(system, parameters=parameters, runtime=runtime)  # checks only, no FMU loaded
    names: dict[str, float] = dict(system.constants)
    for comp, info in ex.infos.items():
        for name, var in info.variables.items():
            if var.type == "Real" and var.causality == "parameter":
                try:
                    names[f"{comp}.{name}"] = float(var.start)
                except (TypeError, ValueError):
                    pass
    names.update({k: float(v) for k, v in ex.parameters.items() if isinstance(v, (int, float))})
    period = evaluate(expr, names, f"{system.source}: experiment.forcing_period")
    if not math.isfinite(period) or period <= 0:
        raise UserError(f"{system.source}: experiment.forcing_period = {expr!r} gives {period} s; expected > 0")
    return period


def stroboscopic_step(period: float, step: float) -> tuple[float, int]:
    """(H, n): the largest macro step H <= ``step`` that divides ``period`` exactly, n = period / H."""
    n = max(1, math.ceil(period / step * (1.0 - 1e-12)))
    return period / n, n


def _default_variables(system: System, ex: Execution) -> list[str]:
    return [f"{u}.{v}" for u, v in ex.record]


# ---------------------------------------------------------------------------------------------- Poincare
def poincare(scenario: str | System, parameters: dict | None = None, points: int = 200,
             transient_periods: int = 100, step: float | None = None, variables: list[str] | None = None,
             runtime: str = "auto", method: str | None = None) -> pd.DataFrame:
    """Stroboscopic Poincare map: the recorded outputs at t = t0 + k T, k = K .. K + points - 1
    (K = ``transient_periods``). Index ``period`` (k); column ``time`` (s), then one per variable.
    ``df.attrs``: ``forcing_period`` (s), ``step`` (s, the adjusted macro step), ``step_asked``,
    ``steps_per_period``, ``units``, ``parameters``."""
    system = _system(scenario)
    period = forcing_period(system, parameters, runtime)
    asked = float(step if step is not None else system.experiment.step)
    h, n = stroboscopic_step(period, asked)
    from ..api import simulate

    t0 = system.experiment.start_time
    total = transient_periods + points - 1
    df = simulate(system, stop_time=t0 + total * period, step=h, parameters=parameters, outputs=variables,
                  every=n, progress=False, runtime=runtime, method=method)
    df = df.iloc[transient_periods:transient_periods + points]
    out = df.reset_index()
    out.index = pd.Index(range(transient_periods, transient_periods + len(out)), name="period")
    out.attrs.update(df.attrs)
    out.attrs.update({"forcing_period": period, "step": h, "step_asked": asked, "steps_per_period": n,
                      "plot": [c for c in system.plot if c in out.columns]})
    return out


def plot_poincare(df: pd.DataFrame, path, x: str | None = None, y: str | None = None, title: str = "") -> None:
    """Scatter of the Poincare points (default: the first variable and its companion velocity ``.v``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = [c for c in df.columns if c != "time"]
    x = x or (df.attrs.get("plot") or cols)[0]
    if y is None:
        comp, var = split(x)
        y = f"{comp}.v" if var == "x" and f"{comp}.v" in cols else (cols[1] if len(cols) > 1 else cols[0])
    units = df.attrs.get("units", {})
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(df[x].values, df[y].values, ".", ms=2)
    ax.set_xlabel(f"{x} [{units.get(x, '')}]")
    ax.set_ylabel(f"{y} [{units.get(y, '')}]")
    ax.set_title(title or f"Poincare map, {len(df)} points, T = {df.attrs.get('forcing_period', 0):.6g} s")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------- stepping
class Stepper:
    """Steps an initialized :class:`~cosim.execution.Execution` on the grid t0 + k H by hand, and saves /
    restores the whole co-simulation state (FMU states of every unit plus the master's coupling state)."""

    def __init__(self, system: System, parameters: dict | None, step: float, outputs: list[str] | None,
                 runtime: str = "auto", method: str | None = None) -> None:
        self.ex = Execution(system, stop_time=system.experiment.start_time + 1e9, step=step, parameters=parameters,
                            outputs=outputs, runtime=runtime, method=method, discard="fail")
        self.h = step
        self.k = 0
        self.t0 = self.ex.start_time
        self.ex.initialize()
        for name, unit in self.ex.units.items():
            if not unit.can_rollback:
                raise UserError(f"unit '{name}' cannot save and restore its FMU state; the Lyapunov exponent needs it")
        self.names = [f"{u}.{v}" for u, v in self.ex.record]
        self.idx = np.array([self.ex.wiring.slots[r] for r in self.ex.record], dtype=int)

    @property
    def time(self) -> float:
        return self.t0 + self.k * self.h

    def values(self) -> np.ndarray:
        return self.ex.wiring.values[self.idx].copy()

    def advance(self, steps: int, kick: float = 0.0, sample: bool = False) -> np.ndarray:
        """``steps`` macro steps; returns the outputs at the end (all steps' outputs if ``sample``)."""
        rows = []
        for i in range(steps):
            restore = self._kick(kick) if (kick and i == 0) else None
            t = self.time
            try:
                self.ex.algorithm.step(t, self.h)
            except TerminateRequested as exc:
                raise SimulationError(f"a unit asked to terminate at t={t:.9g} s: {exc}") from exc
            finally:
                if restore is not None:
                    for arr, saved in restore:
                        arr[:] = saved
            self.k += 1
            self.ex.time = self.time
            v = self.values()
            if not np.all(np.isfinite(v)):
                raise SimulationError(f"non-finite output at t={self.time:.9g} s")
            if sample:
                rows.append(v)
        return np.array(rows) if sample else self.values()

    def _kick(self, rel: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """Scale every link's delivered value by (1 + rel) for the next step: offsets += rel * value
        (the set operations of the exchange plan and the rate inputs of the signal coupling)."""
        wiring = self.ex.wiring
        values = wiring.values
        changed: list[tuple[np.ndarray, np.ndarray]] = []
        seen: set[int] = set()
        ext = getattr(self.ex.algorithm, "extrapolation", None)
        entries = [op for op in wiring.plan.ops if op.kind == "set"] + list(getattr(ext, "entries", []))
        for e in entries:
            off = e.offsets
            if id(off) in seen:
                continue
            seen.add(id(off))
            changed.append((off, off.copy()))
            off += rel * (e.gains * values[e.slots] + off)
        return changed

    def snapshot(self) -> dict:
        ex = self.ex
        snap = {"k": self.k, "values": ex.wiring.values.copy(),
                "states": {name: unit.get_state() for name, unit in ex.units.items()}}
        if ex.wiring.delays:
            import copy

            snap["delays"] = copy.deepcopy(ex.wiring.delays)
        ext = getattr(ex.algorithm, "extrapolation", None)
        if ext is not None:
            snap["ext"] = (list(ext.times), [list(h) for h in ext.history])
        return snap

    def restore(self, snap: dict) -> None:
        ex = self.ex
        self.k = snap["k"]
        t = self.time
        for name, unit in ex.units.items():
            unit.set_state(snap["states"][name], t)
        ex.wiring.values[:] = snap["values"]
        if "delays" in snap:  # in place: the exchange plan holds the same delay lines
            import copy

            for k, line in snap["delays"].items():
                ex.wiring.delays[k].__dict__.update(copy.deepcopy(line.__dict__))
        if "ext" in snap:
            ext = ex.algorithm.extrapolation
            ext.times[:] = snap["ext"][0]
            ext.history[:] = [list(h) for h in snap["ext"][1]]
        ex.time = t

    def free(self, snap: dict | None) -> None:
        if snap is None:
            return
        for name, unit in self.ex.units.items():
            unit.free_state(snap["states"][name])

    def close(self) -> None:
        self.ex.close()


# ---------------------------------------------------------------------------------------------- Lyapunov
@dataclass
class LyapunovResult:
    exponent_per_s: float            # largest Lyapunov exponent, 1/s
    uncertainty_per_s: float         # standard error (batch means), 1/s
    per_forcing_period: float        # exponent * T (dimensionless, per period)
    history: list[float]             # running estimate (1/s) after each counted period
    forcing_period: float            # T, s
    step: float                      # macro step used, s (T / steps_per_period)
    steps_per_period: int
    counted_periods: int
    restarts: int
    growth: list[float] = field(default_factory=list)  # ln(d_k / d_{k-1}) of the counted periods

    def to_json(self) -> dict:
        return {"exponent_per_s": self.exponent_per_s, "uncertainty_per_s": self.uncertainty_per_s,
                "per_forcing_period": self.per_forcing_period, "history": self.history,
                "forcing_period_s": self.forcing_period, "step_s": self.step,
                "steps_per_period": self.steps_per_period, "counted_periods": self.counted_periods,
                "restarts": self.restarts}


def lyapunov(scenario: str | System, parameters: dict | None = None, periods: int = 300,
             transient_periods: int = 50, step: float | None = None, variables: list[str] | None = None,
             kick: float = 1e-6, d_min: float = 1e-11, d_max: float = 1e-3, align_time: float = 1.5,
             batches: int = 10, runtime: str = "auto", method: str | None = None) -> LyapunovResult:
    """Largest Lyapunov exponent of the co-simulated scenario (see the module docstring for the method).

    ``periods``: forcing periods of the two trajectories after ``transient_periods``; ``kick``: relative
    perturbation of the coupling values for one step; ``d_min``/``d_max``: the separation range (scaled
    outputs) kept before a restart; ``align_time`` (s): not counted after each restart.
    """
    system = _system(scenario)
    period = forcing_period(system, parameters, runtime)
    h, n = stroboscopic_step(period, float(step if step is not None else system.experiment.step))
    st = Stepper(system, parameters, h, variables, runtime, method)
    align = max(1, math.ceil(align_time / period - 1e-9))
    ref = copy_ = None
    try:
        if transient_periods > 1:
            st.advance((transient_periods - 1) * n)
        last = st.advance(n, sample=True)                    # last transient period: output scales
        scale = last.std(axis=0)
        scale = np.where(scale > 1e-9 * max(scale.max(), 1e-300), scale, np.inf)  # constant outputs ignored

        def distance(a: np.ndarray, b: np.ndarray) -> float:
            return float(np.linalg.norm((a - b) / scale))

        ref = st.snapshot()
        growth: list[float] = []
        history: list[float] = []
        restarts = 0
        age = 0
        d_prev = None
        copy_ = None
        for _ in range(periods):
            st.restore(ref)
            y_ref = st.advance(n)
            new_ref = st.snapshot()
            if copy_ is None:                                # (re)start the copy from the reference
                st.restore(ref)
                y_cp = st.advance(n, kick=kick)
                restarts += 1
                age, d_prev = 0, None
            else:
                st.restore(copy_)
                y_cp = st.advance(n)
            st.free(ref)
            ref = new_ref
            st.free(copy_)
            copy_ = st.snapshot()
            d = distance(y_cp, y_ref)
            age += 1
            if d_prev is not None and d > 0 and d_prev > 0 and age > align:
                growth.append(math.log(d / d_prev))
                history.append(float(np.mean(growth)) / period)
            d_prev = d
            if not (d_min < d < d_max):
                st.free(copy_)
                copy_ = None
        if len(growth) < 2 * batches:
            raise UserError(f"only {len(growth)} periods counted for the Lyapunov exponent; give more --periods "
                            f"(alignment {align} periods after each of {restarts} restarts)")
        g = np.array(growth)
        lam = float(g.mean()) / period
        nb = len(g) // batches
        means = g[: nb * batches].reshape(batches, nb).mean(axis=1)
        unc = float(means.std(ddof=1) / math.sqrt(batches)) / period
        return LyapunovResult(lam, unc, lam * period, history, period, h, n, len(g), restarts, list(growth))
    finally:
        st.free(ref)
        st.free(copy_)
        st.close()


# ---------------------------------------------------------------------------------------------- bifurcation
def parse_range(text: str) -> tuple[str, np.ndarray]:
    """'NAME=START:STOP:STEP' -> (NAME, values START, START+STEP, ..., <= STOP)."""
    name, sep, rng = text.partition("=")
    parts = rng.split(":")
    if not sep or "." not in name or len(parts) != 3:
        raise UserError(f"--vary {text!r}: expected COMPONENT.NAME=START:STOP:STEP")
    try:
        a, b, s = (float(p) for p in parts)
    except ValueError as exc:
        raise UserError(f"--vary {text!r}: START, STOP and STEP must be numbers") from exc
    if s == 0 or (b - a) / s < 0:
        raise UserError(f"--vary {text!r}: STEP must be non-zero and lead from START to STOP")
    count = int(math.floor((b - a) / s + 1e-9)) + 1
    return name, a + s * np.arange(count)


def _bifurcation_job(args: tuple) -> pd.DataFrame:
    scenario, params, points, transient, step, variables, runtime = args
    return poincare(scenario, params, points=points, transient_periods=transient, step=step,
                    variables=variables, runtime=runtime)


def bifurcation(scenario: str, vary: dict[str, np.ndarray], parameters: dict | None = None, points: int = 50,
                transient_periods: int = 100, step: float | None = None, variables: list[str] | None = None,
                runtime: str = "auto", processes: int | None = None) -> pd.DataFrame:
    """Poincare points against one or more varied parameters (the Cartesian grid of ``vary``), one
    process per grid point (a process pool: no sweep engine exists yet). Columns: the varied parameters,
    ``period``, ``time``, the variables. ``scenario`` is a built-in name or file path (picklable)."""
    import itertools

    names = list(vary)
    grid = list(itertools.product(*(list(map(float, vary[k])) for k in names)))
    jobs = [(scenario, {**(parameters or {}), **dict(zip(names, combo))}, points, transient_periods, step,
             variables, runtime) for combo in grid]
    with ProcessPoolExecutor(max_workers=processes) as pool:
        frames = list(pool.map(_bifurcation_job, jobs))
    out = []
    for combo, df in zip(grid, frames):
        df = df.reset_index()
        for k, v in zip(names, combo):
            df.insert(0, k, v)
        out.append(df)
    res = pd.concat(out, ignore_index=True)
    res.attrs["units"] = frames[0].attrs.get("units", {}) if frames else {}
    res.attrs["plot"] = frames[0].attrs.get("plot", []) if frames else []
    res.attrs["vary"] = names
    return res


def plot_bifurcation(df: pd.DataFrame, path, variable: str | None = None, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = df.attrs.get("vary") or [df.columns[0]]
    skip = set(names) | {"period", "time"}
    variable = variable or next(iter(df.attrs.get("plot") or []), None) or next(c for c in df.columns if c not in skip)
    units = df.attrs.get("units", {})
    fig, ax = plt.subplots(figsize=(8, 5))
    ax.plot(df[names[0]].values, df[variable].values, ",k", alpha=0.6)
    ax.plot(df[names[0]].values, df[variable].values, ".k", ms=1)
    ax.set_xlabel(names[0])
    ax.set_ylabel(f"{variable} [{units.get(variable, '')}] at t = k T")
    ax.set_title(title or "bifurcation diagram (stroboscopic samples)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
