"""Modes of any scenario, identified from free responses of the co-simulation (``cosim modes SCENARIO``).

Method (generic: no knowledge of the units' equations, only their model descriptions):

1. The *candidates* are the initial-condition parameters ``q0`` of the state outputs ``q`` of every unit
   (:func:`cosim.analysis.linearize.state_pairs`: ``sprung.x0``, ``mass1.v0``, ...; when no unit names
   them so, every Real parameter ending in ``0`` with every Real output recorded). Forcing is switched off
   with the scenario's equilibrium ``hold`` values (e.g. ``road.amplitude = 0``), and the nominal run
   starts at rest (these initial conditions 0: the scenarios' coordinates are measured from equilibrium;
   ``at_rest=False`` linearizes about the scenario's own start instead).
2. One nominal run and two runs per candidate, perturbed by +-``amplitude`` (SI units), go through the
   real master with the scenario's FMUs, coupling method and macro step H. The central difference
   (y(+a) - y(-a)) / 2 is the free response of the co-simulation linearized about the nominal motion, with
   every even-order term cancelled (exact for a linear system; error O(a^2) otherwise). Outputs whose odd
   part is negligible beside their even part (y(+a) + y(-a)) / 2 - y0 (energies, squares) have no linear
   part and are left out. A run that fails (e.g. a hinge started inconsistent) is left out and named in
   the notes.
3. The recorded outputs ``q`` (each row scaled to its largest value) are stacked with ``delays`` delayed
   copies (a Hankel matrix: states the outputs do not show, such as a coupling spring's extension, become
   observable), and the one-step map over H is fitted by least squares in the leading singular subspace
   (dynamic mode decomposition / an eigensystem realization; singular values below ``rtol`` of the
   largest are noise and truncated).
4. The eigenvalues mu of the fitted map give the continuous ones, beta = log(mu) / H. Roots with
   |beta| H > 1 (not resolved by the macro step: the extrapolation's own memory, numerical parasites) are
   dropped. Roots that change the response by less than ``drift_tol`` over the record (|beta| T < drift_tol)
   are rigid-body modes or drift (conserved quantities): frequency 0, period None, label
   ``"rigid-body/drift"``.

A mode is ``{"frequency_hz", "period_s", "damping_ratio", "label"}``: damped frequency Im(beta) / 2 pi (Hz),
period 1 / frequency (s; None when not oscillatory), damping ratio -Re(beta) / |beta|; sorted by frequency.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from ..describe.system import System
from ..errors import CosimError, UserError
from ..run.execution import Execution
from .linearize import state_pairs

DRIFT = "rigid-body/drift"


def mode(beta: complex, label: str | None = None, zero_tol: float = 0.0) -> dict:
    """A mode dict of a continuous eigenvalue beta (1/s, Im >= 0); |beta| <= zero_tol is rigid-body/drift."""
    beta = complex(beta)
    mod = abs(beta)
    if mod <= zero_tol:
        return {"frequency_hz": 0.0, "period_s": None, "damping_ratio": None, "label": DRIFT}
    f = abs(beta.imag) / (2.0 * math.pi)
    osc = f > 1e-12 * mod
    return {"frequency_hz": f if osc else 0.0, "period_s": 1.0 / f if osc else None,
            "damping_ratio": -beta.real / mod,
            "label": label or ("oscillatory" if osc else f"non-oscillatory (decay {-beta.real:.6g} 1/s)")}


def modes_from_eigenvalues(eigenvalues: Sequence[complex], labels: Sequence[str] | None = None,
                           zero_tol: float | None = None) -> list[dict]:
    """Mode dicts of continuous eigenvalues (one per conjugate pair: Im < 0 dropped), sorted by frequency.

    ``zero_tol`` (1/s): |beta| below it is rigid-body/drift (default 1e-9 of the largest |beta|)."""
    betas = [complex(b) for b in eigenvalues]
    keep = [i for i, b in enumerate(betas) if b.imag >= -1e-12 * max(1.0, abs(b))]
    if zero_tol is None:
        zero_tol = 1e-9 * max((abs(b) for b in betas), default=1.0)
    out = [mode(betas[i], labels[i] if labels is not None else None, zero_tol) for i in keep]
    return sort_modes(out)


def sort_modes(modes: list[dict]) -> list[dict]:
    """Sorted by frequency (rigid-body/drift first, then non-oscillatory by decay, then oscillatory)."""
    def key(m: dict):
        return (m["label"] != DRIFT, m["frequency_hz"], m["damping_ratio"] or 0.0)

    return sorted(modes, key=key)


def normalize(modes: list[dict]) -> list[dict]:
    """Modes as ``cosim modes --json`` prints them (whatever a system's function returned): non-finite
    numbers null; a zero-frequency mode with no damping is labelled rigid-body/drift (its own label kept
    as ``description``); sorted by frequency."""
    out = []
    for m in modes:
        m = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in m.items()}
        if m.get("frequency_hz") in (0, 0.0) and not m.get("damping_ratio") and m.get("label") != DRIFT:
            m["description"], m["label"], m["period_s"], m["damping_ratio"] = m.get("label"), DRIFT, None, None
        out.append(m)
    return sort_modes(out)


def parameter_values(system: System, parameters: dict | None = None, runtime: str = "auto") -> dict:
    """Every parameter's value (scenario, ``parameters`` and aliases applied, FMU defaults otherwise), as
    'component.name' -> float or str: the one source of parameter defaults for monolithic models."""
    probe = Execution(system, stop_time=max(system.experiment.stop_time, 1.0), parameters=parameters,
                      runtime=runtime)
    out: dict = {}
    for comp, info in probe.infos.items():
        for name, v in info.variables.items():
            if v.causality == "parameter" and v.start is not None:
                out[f"{comp}.{name}"] = float(v.start) if v.type == "Real" else v.start
    out.update(probe.parameters)
    return out


@dataclasses.dataclass
class Identified:
    """Result of :func:`identify`: modes (dicts), eigenvalues beta (1/s), macro step, record length,
    fitted rank, relative fit residual, recorded states, perturbed parameters, notes (runs left out)."""

    modes: list[dict]
    eigenvalues: np.ndarray
    step: float
    duration: float
    rank: int
    residual: float
    states: list[str]
    perturbed: list[str]
    notes: list[str]


def _run(system: System, params: dict, duration: float, step: float, states: list[str], method, runtime: str):
    ex = Execution(system, stop_time=duration, step=step, parameters=params, outputs=states, method=method,
                   runtime=runtime)
    with ex:
        ex.initialize()
        ex.run()
        return ex.result()


def fit_hankel(responses: Sequence[np.ndarray], delays: int = 2, rtol: float = 1e-7, skip: int = 3
               ) -> tuple[np.ndarray, int, float]:
    """Eigenvalues mu of the one-step map fitted to ``responses`` (each samples x outputs) with ``delays``
    delayed copies stacked; returns (mu, rank, relative residual)."""
    xs, ys = [], []
    for r in responses:
        r = np.asarray(r, float)[skip:]
        n = len(r) - delays
        if n < 2:
            continue
        H = np.hstack([r[d:d + n] for d in range(delays)]).T  # (delays*outputs) x n
        xs.append(H[:, :-1])
        ys.append(H[:, 1:])
    if not xs:
        raise UserError("modes: the free responses are too short to identify a map (raise --duration)")
    X, Y = np.hstack(xs), np.hstack(ys)
    scale = np.max(np.abs(X), axis=1)
    rows = scale > 0
    X, Y = X[rows] / scale[rows, None], Y[rows] / scale[rows, None]
    U, s, Vt = np.linalg.svd(X, full_matrices=False)
    r = int(np.sum(s > rtol * s[0]))
    U, s, Vt = U[:, :r], s[:r], Vt[:r]
    Ar = U.T @ Y @ Vt.T / s
    res = float(np.linalg.norm(Y - U @ (Ar @ (U.T @ X))) / np.linalg.norm(Y))
    return np.linalg.eigvals(Ar), r, res


def identify(system: System, parameters: dict | None = None, *, step: float | None = None,
             duration: float | None = None, amplitude: float = 1e-6, delays: int = 2, rtol: float = 1e-7,
             drift_tol: float = 1e-3, method=None, runtime: str = "auto",
             perturbations: Sequence[dict[str, float]] | None = None,
             states: Sequence[str] | None = None, at_rest: bool = True) -> Identified:
    """Identify the modes of the co-simulated ``system`` from free responses (the module docstring)."""
    step = float(system.experiment.step if step is None else step)
    if duration is None:
        duration = min(float(system.experiment.stop_time), 1000 * step)
    hold = dict(system.equilibrium.hold) if system.equilibrium is not None else {}
    params = {**(parameters or {}), **hold}
    probe = Execution(system, stop_time=duration, step=step, parameters=params, method=method, runtime=runtime)
    values = parameter_values(system, params, runtime)
    pairs = state_pairs(probe.infos)
    if not pairs:  # initial conditions named otherwise (x0 of a body whose output is hinge.x): every q0, all outputs
        pairs = [(None, f"{c}.{n}") for c, info in probe.infos.items() for n, v in info.variables.items()
                 if n.endswith("0") and v.causality == "parameter" and v.type == "Real"]
        outputs = [f"{c}.{o}" for c, info in probe.infos.items() for o in info.outputs()
                   if info.variables[o].type == "Real"]
    else:
        outputs = [s for s, _ in pairs]
    if at_rest:  # linearize about rest: every perturbed initial condition 0 in the nominal run
        params.update({p: 0.0 for _, p in pairs})
        values.update({p: 0.0 for _, p in pairs})
    states = list(outputs if states is None else states)
    if perturbations is None:
        perturbations = [{p: amplitude} for _, p in pairs]
    if not states or not perturbations:
        return Identified([], np.zeros(0, complex), step, duration, 0, 0.0, states, [],
                          ["no unit has a state output q with an initial-condition parameter q0"])
    nominal = _run(system, params, duration, step, states, method, runtime)
    base = nominal[states].to_numpy(float)
    odd, even, perturbed, notes = [], [], [], []
    for pert in perturbations:
        pair_runs = []
        for sign in (1.0, -1.0):
            par = dict(params)
            for name, dv in pert.items():
                par[name] = float(values.get(name, 0.0)) + sign * float(dv)
            try:
                df = _run(system, par, duration, step, states, method, runtime)
            except CosimError as exc:
                notes.append(f"perturbation {pert} x {sign:+g}: run failed ({exc}); left out")
                break
            if len(df) != len(nominal):
                notes.append(f"perturbation {pert} x {sign:+g}: run ended early; left out")
                break
            pair_runs.append(df[states].to_numpy(float))
        if len(pair_runs) == 2:
            odd.append((pair_runs[0] - pair_runs[1]) / 2.0)
            even.append((pair_runs[0] + pair_runs[1]) / 2.0 - base)
            perturbed.append(", ".join(pert))
    responses = odd
    if odd:  # outputs with no linear part (energies, squares: odd part ~ 0 beside the even one) are left out
        o, e = (np.max(np.abs(np.vstack(x)), axis=0) for x in (odd, even))
        linear = o > 1e-3 * e
        dropped = [s for s, keep in zip(states, linear) if not keep]
        if dropped:
            notes.append(f"outputs without a linear part left out: {', '.join(dropped)}")
        responses = [r[:, linear] for r in odd]
        states = [s for s, keep in zip(states, linear) if keep]
    if not responses:
        return Identified([], np.zeros(0, complex), step, duration, 0, 0.0, states, perturbed, notes)
    mu, rank, res = fit_hankel(responses, delays=delays, rtol=rtol)
    mu = mu[np.abs(mu) > 0]
    beta = np.log(mu.astype(complex)) / step
    beta = beta[np.abs(beta) * step <= 1.0]  # resolved by the macro step
    zero_tol = drift_tol / duration
    modes = modes_from_eigenvalues(beta, zero_tol=zero_tol)
    return Identified(modes, beta, step, duration, rank, res, states, perturbed, notes)


def pair(monolithic: list[dict], cosim: list[dict]) -> list[tuple[dict, dict | None, float | None]]:
    """Each monolithic mode with the closest co-simulated one of the same kind; relative frequency difference."""
    out = []
    for m in monolithic:
        same = [c for c in cosim if (c["label"] == DRIFT) == (m["label"] == DRIFT)]
        if not same:
            out.append((m, None, None))
            continue
        c = min(same, key=lambda c: abs(c["frequency_hz"] - m["frequency_hz"]))
        rel = abs(c["frequency_hz"] - m["frequency_hz"]) / m["frequency_hz"] if m["frequency_hz"] > 0 else None
        out.append((m, c, rel))
    return out


def _fmt(x, spec: str) -> str:
    return "-".rjust(int(spec.split(".")[0])) if x is None else format(x, spec)


def format_modes(scenario: str, monolithic: list[dict] | None, cosim: list[dict], ident: Identified | None = None
                 ) -> str:
    """Text of ``cosim modes SCENARIO``."""
    lines = [f"modes of {scenario}"]
    head = f"  {'f [Hz]':>12} {'period [s]':>12} {'zeta':>10}  label"

    def table(modes: list[dict]) -> list[str]:
        return [f"  {_fmt(m['frequency_hz'], '12.6f')} {_fmt(m['period_s'], '12.6f')} "
                f"{_fmt(m['damping_ratio'], '10.5f')}  {m['label']}" for m in modes]

    if monolithic is None:
        lines += ["monolithic linear model: none registered for this scenario"]
    else:
        lines += ["monolithic linear model:", head, *table(monolithic)]
    if ident is not None:
        lines.append(f"co-simulation (free responses of the FMUs, macro step {ident.step:g} s, {ident.duration:g} s "
                     f"each, {len(ident.perturbed)} perturbations, rank {ident.rank}, fit residual "
                     f"{ident.residual:.1e}):")
    else:
        lines.append("co-simulation:")
    lines += [head, *table(cosim)]
    if monolithic:
        rows = [(m, c, r) for m, c, r in pair(monolithic, cosim) if r is not None]
        if rows:
            lines.append("monolithic vs co-simulated frequency: " + ", ".join(
                f"{m['frequency_hz']:.6g} Hz {r:.1e}" for m, c, r in rows))
    for note in ident.notes if ident is not None else []:
        lines.append(f"note: {note}")
    return "\n".join(lines)
