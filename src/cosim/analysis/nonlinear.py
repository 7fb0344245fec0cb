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
delay lines) of one trajectory are saved and those of the other restored. The steps run in the compiled
loop (:mod:`cosim.run.fastloop`) where the scenario qualifies.

* Equal forcing phase (Benettin): the separation d is the norm of the difference of the recorded outputs
  at the stroboscopic instants t0 + k T only, each output divided by its standard deviation over the last
  transient period. Inside a period d is never compared.
* Renormalization: an FMU state cannot be scaled, so the copy is renormalized by restarting it from the
  reference (FMU state copy) with a fresh kick: for one macro step every coupling link delivers its value
  times (1 + kick_i) (the only generic way to displace the state of FMI 2.0 CS units, whose states cannot
  be set). A window ends at a whole number of periods: when d leaves the linear range [d_min, d_max], or
  after periods / ``windows`` periods. The first ``align_time`` seconds of a window are not counted (the
  kick's direction turns into the most unstable one in a few times 1 / (lambda_1 - lambda_2)). The two
  trajectories take turns every few periods (at most 8, a quarter of the longest window), sampled at
  every period end; a new window starts at such a turn.
* Independent samples: every kick has its own random direction (kick_i ~ N(0, 1) times its size) and its
  own random step within the first period (its forcing phase), and every window starts from the
  reference at its own time. On a periodic response, where every window would otherwise be a copy of
  the others, this puts each window at its own phase of the oscillation of ln d (a complex Floquet pair);
  on a chaotic attractor each window samples its own stretch of it. The size of the next kick is scaled
  (the response is linear in it) so that counting starts where the range lasts longest.
* Estimate per window: the least-squares slope of ln d against t over its counted samples, which does not
  depend on where the oscillation of ln d stands at the window's ends (bias O(a / (omega L^2)) for an
  oscillation of amplitude a and frequency omega over a window of L seconds; the end-point ratio has
  O(a / L), and a window that ends when d first drops below d_min ends in a trough).
* Exponent: the mean of the window slopes weighted by their counted durations (on a chaotic attractor the
  variance of a window falls like 1 / duration; the weighting also removes the first-passage bias of
  windows that end at d_max). Uncertainty: the standard error of that weighted mean over the windows
  (:func:`combine_windows`), which are independent samples; ``uncertainty_method`` says so in the JSON.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..describe.scenario import load
from ..describe.system import System
from ..errors import SimulationError, TerminateRequested, UserError
from ..io.observers import Observer
from ..run.coupling.wiring import evaluate, split
from ..run.execution import Execution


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
class _Tail(Observer):
    """Keeps the rows the compiled loop delivers while ``keep`` is True (the Stepper's samples)."""

    def __init__(self) -> None:
        super().__init__()
        self.keep = False
        self.rows: list[np.ndarray] = []

    def record_block(self, rows: np.ndarray) -> None:
        if self.keep:
            self.rows.append(rows[:, 1:].copy())

    def record(self, t: float, values: np.ndarray) -> None:
        if self.keep:
            self.rows.append(values[None, :].copy())


class Stepper:
    """Steps an initialized :class:`~cosim.run.execution.Execution` on the grid t0 + k H by hand, and saves /
    restores the whole co-simulation state (FMU states of every unit plus the master's coupling state).

    Steps run in the compiled loop (:mod:`cosim.run.fastloop`, bit-identical to the Python loop) whenever the
    run qualifies; the steps it cannot take (the extrapolation start-up, a kicked step) run in Python.
    Nothing is recorded: the separation only needs the outputs at the stroboscopic instants."""

    def __init__(self, system: System, parameters: dict | None, step: float, outputs: list[str] | None,
                 runtime: str = "auto", method: str | None = None, compiled: bool = True) -> None:
        self.ex = Execution(system, stop_time=system.experiment.start_time + 1e9, step=step, parameters=parameters,
                            outputs=outputs, runtime=runtime, method=method, discard="fail",
                            progress=False)  # the stop time is no end: no bar
        self._tail = _Tail()
        self.ex.observers = [self._tail]  # no Recorder: millions of steps, none of them kept (nor stored)
        self.h = step
        self.k = 0
        self.t0 = self.ex.start_time
        self.ex.initialize()
        for name, unit in self.ex.units.items():
            if not unit.can_rollback:
                raise UserError(f"unit '{name}' cannot save and restore its FMU state; the Lyapunov exponent needs it")
        self.names = [f"{u}.{v}" for u, v in self.ex.record]
        self.idx = np.array([self.ex.wiring.slots[r] for r in self.ex.record], dtype=int)
        from ..run.fastloop import runner

        self.fast = runner(self.ex, int(1e9 / step)) if compiled else None  # compiled=False: Python steps only
        self.compiled = self.fast is not None

    @property
    def time(self) -> float:
        return self.t0 + self.k * self.h

    def values(self) -> np.ndarray:
        return self.ex.wiring.values[self.idx].copy()

    def advance(self, steps: int, kick: np.ndarray | None = None, kick_at: int = 0, sample: bool = False,
                every: int = 0) -> np.ndarray:
        """``steps`` macro steps; returns the outputs at the end (all steps' outputs if ``sample``; with
        ``every`` > 0 the outputs after every ``every``-th step, one row each). ``kick``: relative
        perturbation of every delivered coupling value (:meth:`_kick`) in step ``kick_at`` (counted from
        the first of these steps)."""
        if every:
            rows = self.advance(steps, kick, kick_at, sample=True)
            return rows[every - 1::every]
        tail = self._tail
        tail.keep, tail.rows = sample, []
        end = self.k + steps
        try:
            if kick is not None and 0 <= kick_at < steps:
                self._run(self.k + kick_at)
                restore = self._kick(kick)
                try:
                    self._python_step()
                finally:
                    for arr, saved in restore:
                        arr[:] = saved
                self._sampled()
            self._run(end)
        finally:
            tail.keep = False
        v = self.values()
        if not np.all(np.isfinite(v)):
            raise SimulationError(f"non-finite output at t={self.time:.9g} s")
        return np.concatenate(tail.rows)[:, :len(self.idx)] if sample else v

    def _run(self, end: int) -> None:
        """Steps up to step index ``end``: compiled where it can, else Python."""
        while self.k < end:
            if self.fast is not None:
                k = self.fast.advance(self.k, end)
                if k > self.k:
                    self.k = k
                    continue
            self._python_step()  # a step the compiled loop leaves to Python (it raises the unit's error)
            self._sampled()

    def _sampled(self) -> None:
        if self._tail.keep:
            self._tail.rows.append(self.values()[None, :])

    def _python_step(self) -> None:
        t = self.time
        try:
            self.ex.algorithm.step(t, self.h)
        except TerminateRequested as exc:
            raise SimulationError(f"a unit asked to terminate at t={t:.9g} s: {exc}") from exc
        self.k += 1
        self.ex.time = self.time
        if not np.all(np.isfinite(self.ex.wiring.values[self.idx])):
            raise SimulationError(f"non-finite output at t={self.time:.9g} s")

    def kick_size(self) -> int:
        """Number of delivered coupling values a kick perturbs (the length of the ``kick`` vector)."""
        return sum(len(e.offsets) for e in self._offsets())

    def _offsets(self) -> list[np.ndarray]:
        wiring = self.ex.wiring
        ext = getattr(self.ex.algorithm, "extrapolation", None)
        entries = [op for op in wiring.plan.ops if op.kind == "set"] + list(getattr(ext, "entries", []))
        out, seen = [], set()
        for e in entries:
            if id(e.offsets) not in seen:
                seen.add(id(e.offsets))
                out.append(e)
        return out

    def _kick(self, rel: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Scale every link's delivered value by (1 + rel_i) for the next step: offsets += rel * value
        (the set operations of the exchange plan and the rate inputs of the signal coupling)."""
        values = self.ex.wiring.values
        changed: list[tuple[np.ndarray, np.ndarray]] = []
        i = 0
        for e in self._offsets():
            off = e.offsets
            m = len(off)
            changed.append((off, off.copy()))
            off += rel[i:i + m] * (e.gains * values[e.slots] + off)
            i += m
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
UNCERTAINTY_METHOD = (
    "standard error of the duration-weighted mean of the window estimates: each window is an independent "
    "sample (its own random kick direction and forcing phase, started from the reference at its own time); "
    "per window the "
    "least-squares slope of ln d over its counted stroboscopic samples (equal forcing phase)")


@dataclass
class LyapunovResult:
    exponent_per_s: float            # largest Lyapunov exponent, 1/s
    uncertainty_per_s: float         # standard error over independent windows, 1/s (UNCERTAINTY_METHOD)
    per_forcing_period: float        # exponent * T (dimensionless, per period)
    history: list[float]             # running Benettin average (1/s) after each counted period
    forcing_period: float            # T, s
    step: float                      # macro step used, s (T / steps_per_period)
    steps_per_period: int
    counted_periods: int
    restarts: int
    growth: list[float] = field(default_factory=list)  # ln(d_k / d_{k-1}) of the counted periods
    window_exponents: list[float] = field(default_factory=list)   # 1/s, one per window
    window_periods: list[int] = field(default_factory=list)       # counted periods of each window
    window_ends: list[str] = field(default_factory=list)  # "length" | "above d_max" | "below d_min" | "end of run"
    uncertainty_method: str = UNCERTAINTY_METHOD
    compiled: bool = False           # the steps ran in the compiled loop

    @property
    def windows(self) -> int:
        return len(self.window_exponents)

    def to_json(self) -> dict:
        return {"exponent_per_s": self.exponent_per_s, "uncertainty_per_s": self.uncertainty_per_s,
                "uncertainty_method": self.uncertainty_method, "windows": self.windows,
                "window_exponents_per_s": self.window_exponents, "window_periods": self.window_periods,
                "window_ends": self.window_ends,
                "per_forcing_period": self.per_forcing_period, "history": self.history,
                "forcing_period_s": self.forcing_period, "step_s": self.step,
                "steps_per_period": self.steps_per_period, "counted_periods": self.counted_periods,
                "restarts": self.restarts, "compiled_loop": self.compiled}


def window_slope(times: np.ndarray, log_d: np.ndarray) -> float:
    """Least-squares slope (1/s) of ln d against t: insensitive to where in the oscillation of ln d (a
    complex Floquet pair) a window starts or ends (error O(a / (omega L^2)) against O(a / L) for the
    end-point ratio)."""
    t = times - times.mean()
    return float(np.dot(t, log_d - log_d.mean()) / np.dot(t, t))


def combine_windows(estimates: list[float], weights: list[float]) -> tuple[float, float]:
    """(weighted mean, its standard error) of independent window estimates; weights = counted durations
    (the variance of a window's estimate falls like 1 / duration for a chaotic attractor).
    se^2 = n / (n - 1) * sum w_i^2 (x_i - mean)^2 / (sum w_i)^2 (the unweighted s / sqrt(n) for equal w)."""
    x, w = np.asarray(estimates, float), np.asarray(weights, float)
    n = len(x)
    mean = float(np.dot(w, x) / w.sum())
    se = math.sqrt(n / (n - 1) * float(np.dot(w * w, (x - mean) ** 2)) / float(w.sum()) ** 2) if n > 1 else math.inf
    return mean, se


def lyapunov(scenario: str | System, parameters: dict | None = None, periods: int | None = None,
             transient_periods: int = 50, step: float | None = None, variables: list[str] | None = None,
             kick: float = 1e-6, d_min: float = 1e-11, d_max: float = 1e-3, align_time: float = 1.5,
             windows: int = 8, duration: float = 300.0, seed: int = 0, runtime: str = "auto",
             method: str | None = None, compiled: bool = True) -> LyapunovResult:
    """Largest Lyapunov exponent of the co-simulated scenario (see the module docstring for the method).

    ``periods``: forcing periods of the two trajectories after ``transient_periods`` (default: enough for
    ``duration`` seconds, at least 300 periods); ``kick``: size of the relative perturbation of the
    coupling values for one step (direction random per window, ``seed``); ``d_min``/``d_max``: the
    separation range (scaled outputs) a window stays in; ``align_time`` (s): not counted after each
    restart; ``windows``: at least this many windows (a window lasts at most periods / windows periods);
    ``compiled=False``: every step in the Python loop (same result bit for bit, slower).
    """
    system = _system(scenario)
    period = forcing_period(system, parameters, runtime)
    h, n = stroboscopic_step(period, float(step if step is not None else system.experiment.step))
    if periods is None:
        periods = max(300, math.ceil(duration / period - 1e-9))
    if windows < 3:
        raise UserError(f"windows = {windows}: the uncertainty needs at least 3 independent windows")
    st = Stepper(system, parameters, h, variables, runtime, method, compiled)
    align = max(1, math.ceil(align_time / period - 1e-9))
    longest = max(align + 3, math.ceil(periods / windows))
    rng = np.random.default_rng(seed)
    ref = copy_ = None
    try:
        size = st.kick_size()
        if size == 0:
            raise UserError(f"{system.source}: no coupling link to kick (a single unit?); the perturbed copy is "
                            "displaced through the values the links deliver, so the Lyapunov exponent needs at "
                            "least one connection")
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
        estimates: list[float] = []
        counted: list[int] = []
        ends: list[str] = []
        restarts = 0
        age = 0
        samples: list[tuple[float, float]] = []              # (t, ln d) of the counted samples of a window
        size_now = kick

        def close_window(why: str) -> None:
            nonlocal size_now
            if len(samples) >= 3:
                t, y = np.array(samples).T
                estimates.append(window_slope(t, y))
                counted.append(len(samples) - 1)
                ends.append(why)
            if samples:  # the next kick puts d at the start of the counting where the range lasts longest
                slope = combine_windows(estimates, counted)[0] if estimates else 0.0
                target = d_max / 100 if slope < 0 else d_min * 100
                size_now = float(np.clip(size_now * target / math.exp(samples[0][1]), 1e-12, 1e-1))
            elif why == "above d_max":                       # nothing counted: the kick was too large or small
                size_now = max(size_now / 100, 1e-12)
            elif why == "below d_min":
                size_now = min(size_now * 100, 1e-1)
            samples.clear()

        # the two trajectories take turns every `block` periods (fewer state swaps), sampled at every period
        block = max(1, min(8, longest // 4))
        done = 0
        while done < periods:
            m = min(block, periods - done)
            k0 = ref["k"]
            st.restore(ref)
            y_ref = st.advance(m * n, every=n)
            new_ref = st.snapshot()
            if copy_ is None:                                # (re)start the copy from the reference
                st.restore(ref)
                y_cp = st.advance(m * n, kick=size_now * rng.standard_normal(size), kick_at=int(rng.integers(n)),
                                  every=n)
                restarts += 1
                age = 0
            else:
                st.restore(copy_)
                y_cp = st.advance(m * n, every=n)
            st.free(ref)
            ref = new_ref
            st.free(copy_)
            copy_ = st.snapshot()
            done += m
            for j in range(m):
                d = distance(y_cp[j], y_ref[j])
                age += 1
                if d_min < d < d_max and age >= align:
                    if samples:
                        growth.append(math.log(d) - samples[-1][1])
                        history.append(float(np.sum(growth)) / (len(growth) * period))
                    samples.append((st.t0 + (k0 + (j + 1) * n) * h, math.log(d)))
                why = ("above d_max" if d >= d_max else "below d_min" if d <= d_min else
                       "length" if age >= longest else "")
                if why:                                      # the rest of the copy's block is not used
                    close_window(why)
                    st.free(copy_)
                    copy_ = None
                    break
        if len(samples) - 1 >= (longest - align) // 2:  # the end of the run cut the last window: kept if long
            close_window("end of run")
        if len(estimates) < 3:
            raise UserError(f"only {len(estimates)} window(s) of at least 3 counted periods for the Lyapunov "
                            f"exponent; give more --periods (alignment {align} periods after each of {restarts} "
                            f"restarts; windows of at most {longest} periods)")
        lam, unc = combine_windows(estimates, counted)
        return LyapunovResult(lam, unc, lam * period, history, period, h, n, len(growth), restarts, list(growth),
                              estimates, counted, ends, compiled=st.compiled)
    finally:
        st.free(ref)
        st.free(copy_)
        st.close()


# ---------------------------------------------------------------------------------------------- bifurcation
def parse_range(text: str, notes: list[str] | None = None) -> tuple[str, np.ndarray]:
    """'NAME=START:STOP:N' (N values) or 'NAME=START:STOP/STEP' (cosim.describe.spans) -> (NAME, values).

    The form this command took before, ``START:STOP:STEP`` with a step that is not a whole number
    (``2:12:0.5``), cannot be a count and is still read as a step; a whole third number is a count, as in
    every command. Either way, where the old reading would give other values, a line saying which reading
    was taken is appended to ``notes``."""
    from ..describe.spans import by_step, span

    name, sep, rng = text.partition("=")
    if not sep or "." not in name or ":" not in rng:
        raise UserError(f"--vary {text!r}: expected COMPONENT.NAME=START:STOP:N or COMPONENT.NAME=START:STOP/STEP")
    where = f"--vary {text}"
    parts = rng.split(":")
    if "/" not in rng and len(parts) == 3:
        try:
            third = float(parts[2])
        except ValueError:
            third = None
        if third is not None and not third.is_integer():  # the old spelling of a step
            values = by_step(float(parts[0]), float(parts[1]), third, where)
            if notes is not None:
                notes.append(f"--vary {text}: read as a step, {parts[0]}:{parts[1]}/{parts[2]} ({len(values)} values); "
                             "START:STOP:N is a count of values")
            return name, np.array(values)
        values = span(rng, where)
        if third is not None and notes is not None:
            try:
                old = by_step(float(parts[0]), float(parts[1]), third, where)
            except UserError:
                old = None
            if old != values:
                notes.append(f"--vary {text}: {len(values)} values (START:STOP:N is a count); a step of "
                             f"{parts[2]} is written {parts[0]}:{parts[1]}/{parts[2]}")
        return name, np.array(values)
    return name, np.array(span(rng, where))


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
