"""Reports of the tractor-semitrailer scenario: ``cosim modes`` and ``cosim bode`` (Potts report, Ch. IV).

Every report starts with a parameter preface (the report's first output page). ``modes_report``: undamped
natural frequencies and mode shapes, damped eigenvalues (decay rate, damped frequency, damping ratio)
and eigenvectors of the monolithic model (II-13), and the eigenvalues identified from the co-simulated
scenario (free responses of the real FMUs through the real master, :mod:`cosim.analysis.linearize`)
side by side with their relative difference. ``bode_report``: magnification of every coordinate against
road frequency per speed, their relative maxima, optional steady-state co-simulation checks, the Fourier
series of the periodic parabola road (first five terms) and the Fourier frequencies within 5 rad/s of a
Bode maximum. SI units throughout.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ...analysis import fourier, frequency, modal
from . import reference as ref

#: Independent states of the co-simulated vehicle, in the order of ref.COORDINATES, then their rates.
COSIM_POSITIONS = ("tractor.z", "front_axle.z", "rear_axle.z", "trailer_axle.z", "tractor.pitch", "trailer.pitch")
COSIM_RATES = ("tractor.vz", "front_axle.v", "rear_axle.v", "trailer_axle.v", "tractor.pitch_rate",
               "trailer.pitch_rate")


def _roads():
    """The road module of the road unit (cosim_units.roads, loaded by path: the master never imports it)."""
    return ref.roads_module()


def preface(p: ref.TractorParams, speeds: Sequence[float] = (), title: str = "") -> str:
    """The parameter page: masses, inertias, springs, dampers, geometry, delays per speed (SI)."""
    lines = [f"TRACTOR-SEMITRAILER {title}".rstrip(), "=" * 72, "parameters (SI units):"]
    groups = [
        ("masses [kg]", ("M1", "M2", "M3", "M4", "M5")),
        ("pitch inertias [kg m^2]", ("J1", "J2")),
        ("springs [N/m]", ("K1", "K2", "K3", "K4", "K5", "K6")),
        ("dampers [N s/m]", ("C1", "C2", "C3", "C4", "C5", "C6")),
        ("geometry [m]", ("L", "N", "R", "P", "Q", "S", "T")),
    ]
    for label, names in groups:
        lines.append(f"  {label:26s}" + "  ".join(f"{n}={getattr(p, n):.6g}" for n in names))
    lines.append(f"  {'fore-aft masses [kg]':26s}M6={p.M6:.6g}  M7={p.M7:.6g}")
    for v in speeds:
        tau = ref.axle_delays(p, v)
        lines.append(f"  speed {v:g} m/s: tau1 = (L+N)/V = {tau[1]:.6g} s, tau2 = (L+R+P+Q)/V = {tau[2]:.6g} s")
    lines.append("")
    return "\n".join(lines)


def _perturbations(p: ref.TractorParams, d: float) -> list[dict[str, float]]:
    """Initial conditions consistent with the kingpin (linear kinematics), one per independent state.

    PlanarBody pitch theta = -pitch. A tractor pitch theta moves its kingpin by theta (-S, -R); the trailer
    follows with its CG displaced so that its kingpin (P ahead, T below: displacement theta2 (T, P)) matches.
    """
    out: list[dict[str, float]] = []
    for z, x, th in (("z0", "x0", "theta0"), ("vz0", "vx0", "omega0")):
        out.append({f"tractor.{z}": d, f"trailer.{z}": d})
        for axle in ("front_axle", "rear_axle", "trailer_axle"):
            out.append({f"{axle}.{'z0' if z == 'z0' else 'v0'}": d})
        out.append({f"tractor.{th}": d, f"trailer.{x}": -p.S * d, f"trailer.{z}": -p.R * d})
        out.append({f"trailer.{th}": d, f"trailer.{x}": -p.T * d, f"trailer.{z}": -p.P * d})
    return out


@dataclasses.dataclass
class CosimModes:
    eigenvalues: np.ndarray
    shapes: np.ndarray
    residual: float
    step: float


def cosim_modes(p: ref.TractorParams | None = None, step: float = 1e-3, duration: float = 0.5,
                amplitude: float = 1e-4, method=None, parameters: dict | None = None,
                runtime: str = "auto", system=None) -> CosimModes:
    """Damped eigenvalues of the co-simulated scenario identified from 12 free responses (``parameters``:
    the settings ``p`` was made of, :func:`params_from_settings`, applied to every run)."""
    m = _identify(p or ref.TractorParams.from_json(), step, duration, amplitude, method, parameters, runtime,
                  system=system)
    return CosimModes(m.eigenvalues, m.shapes, m.residual, step)


def _identify(p: ref.TractorParams, step: float, duration: float, amplitude: float, method,
              parameters: dict | None, runtime: str = "auto", required: dict | None = None, system=None):
    """The 12 free responses on a flat road (the user's ``parameters`` applied, then ``required`` and the
    road at rest: cosim.analysis.settings.run_parameters) fitted by analysis.linearize."""
    from ...analysis.linearize import identify
    from ...analysis.settings import run_parameters
    from ...describe.scenario import load

    par = run_parameters(parameters, required={**(required or {}), "road.amplitude": 0.0, "road.kind": "sine"})
    system = system if system is not None else load("tractor-semitrailer")
    return identify(system, list(COSIM_POSITIONS + COSIM_RATES), _perturbations(p, amplitude),
                    step=step, duration=duration, method=method, parameters=par, runtime=runtime)


#: Paper names of the six dampers (scenario [aliases]); zero for the undamped co-simulated modes.
DAMPER_ALIASES = ("front_tire.C1", "front_suspension.C2", "rear_tire.C3", "rear_suspension.C4",
                  "trailer_tire.C5", "trailer_suspension.C6")


@dataclasses.dataclass
class CosimUndamped:
    """Undamped modes of the co-simulated scenario (dampers C1..C6 = 0), sorted by frequency: omega = |beta|
    (rad/s), decay = -Re beta (1/s; ideally 0, the co-simulation's numerical damping), real mode shapes
    (6 positions in ref.COORDINATES order x modes, largest component 1), fit residual, macro step (s)."""

    omega: np.ndarray
    decay: np.ndarray
    shapes: np.ndarray
    residual: float
    step: float


def cosim_undamped_modes(p: ref.TractorParams | None = None, step: float = 1e-3, duration: float = 0.5,
                         amplitude: float = 1e-4, method=None, parameters: dict | None = None,
                         runtime: str = "auto", system=None) -> CosimUndamped:
    """Undamped natural frequencies and mode shapes of the co-simulated scenario: the 12 free responses of
    :func:`cosim_modes` with every damper set to zero through its paper name (front_tire.C1 ...)."""
    m = _identify(p or ref.TractorParams.from_json(), step, duration, amplitude, method, parameters, runtime,
                  required={c: 0.0 for c in DAMPER_ALIASES}, system=system)
    osc = np.flatnonzero(m.eigenvalues.imag > 0)
    beta, vec = m.eigenvalues[osc], m.shapes[: len(COSIM_POSITIONS), osc]
    order = np.argsort(np.abs(beta))
    beta, vec = beta[order], vec[:, order]
    # an undamped mode shape is real up to a common phase: remove it (largest component is already 1)
    shapes = np.real(vec)
    shapes = shapes / shapes[np.argmax(np.abs(shapes), axis=0), np.arange(shapes.shape[1])]
    return CosimUndamped(np.abs(beta), -beta.real, shapes, m.residual, step)


def mac(M: np.ndarray, phi: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Mass-weighted modal assurance criterion |phi^T M psi|^2 / ((phi^T M phi)(psi^T M psi)) per column pair."""
    cross = np.einsum("ij,ij->j", phi, M @ psi) ** 2
    return cross / (np.einsum("ij,ij->j", phi, M @ phi) * np.einsum("ij,ij->j", psi, M @ psi))


def modes_report(p: ref.TractorParams | None = None, cosim: bool = True, step: float = 1e-3,
                 parameters: dict | None = None, runtime: str = "auto", system=None) -> str:
    """Text of ``cosim modes tractor-semitrailer --detail`` (``parameters``: the settings ``p`` was made of,
    applied to the co-simulated runs)."""
    p = p or ref.TractorParams.from_json()
    M, C, K, names = ref.matrices(p)
    und = modal.undamped_modes(M, K)
    dam = modal.damped_modes(M, C, K)
    out = [preface(p, title="MODES")]
    out.append("undamped natural frequencies and mode shapes (K phi = omega^2 M phi, phi^T M phi = 1):")
    out.append(f"{'mode':>4} {'omega [rad/s]':>14} {'f [Hz]':>9}  " + " ".join(f"{n:>15}" for n in names))
    for i in range(len(und.omega)):
        shape = und.shapes[:, i] / und.shapes[np.argmax(np.abs(und.shapes[:, i])), i]
        out.append(f"{i + 1:>4} {und.omega[i]:14.6f} {und.hz[i]:9.5f}  " + " ".join(f"{v:15.6f}" for v in shape))
    out.append("")
    out.append("damped eigenvalues beta = -decay + i omega_d of |beta^2 M + beta C + K| = 0 (monolithic):")
    out.append(f"{'mode':>4} {'decay [1/s]':>12} {'omega_d [rad/s]':>16} {'f_d [Hz]':>9} {'zeta':>8}")
    for i in range(len(dam.eigenvalues)):
        out.append(f"{i + 1:>4} {dam.decay[i]:12.6f} {dam.omega_d[i]:16.6f} {dam.hz[i]:9.5f} "
                   f"{dam.damping_ratio[i]:8.5f}")
    out.append("damped eigenvectors (amplitude ratio | phase in deg; largest component 1):")
    out.append(f"{'mode':>4}  " + " ".join(f"{n:>22}" for n in names))
    for i in range(len(dam.eigenvalues)):
        q = dam.shapes[:, i]
        out.append(f"{i + 1:>4}  " + " ".join(f"{abs(v):11.5f}|{np.degrees(np.angle(v)):9.2f}" for v in q))
    out.append("")
    if cosim:
        cm = cosim_modes(p, step=step, parameters=parameters, runtime=runtime, system=system)
        out.append(f"co-simulated eigenvalues (identified from 12 free responses of the FMUs, step {step:g} s, "
                   f"fit residual {cm.residual:.2e}):")
        out.append(f"{'mode':>4} {'monolithic':>28} {'co-simulation':>28} {'rel. diff':>10}")
        worst = 0.0
        for i, b in enumerate(dam.eigenvalues):
            j = int(np.argmin(np.abs(cm.eigenvalues - b)))
            c = cm.eigenvalues[j]
            rel = abs(c - b) / abs(b)
            worst = max(worst, rel)
            out.append(f"{i + 1:>4} {b.real:13.6f}{b.imag:+13.6f}i {c.real:13.6f}{c.imag:+13.6f}i {rel:10.2e}")
        out.append(f"largest relative difference {worst:.2e} (acceptance: 1e-3)")
        out.append("")
        cu = cosim_undamped_modes(p, step=step, parameters=parameters, runtime=runtime, system=system)
        out.append("co-simulated undamped modes (dampers C1..C6 = 0 through their parameters, 12 free responses, "
                   f"step {step:g} s, fit residual {cu.residual:.2e}); MAC = mass-weighted modal assurance "
                   "criterion with the monolithic shape:")
        out.append(f"{'mode':>4} {'omega mono':>12} {'omega cosim':>12} {'rel. diff':>10} {'decay cosim':>12} "
                   f"{'MAC':>12}  " + " ".join(f"{n:>15}" for n in names))
        worst_w, worst_mac = 0.0, 1.0
        for i in range(len(und.omega)):
            j = int(np.argmin(np.abs(cu.omega - und.omega[i])))
            rel = abs(cu.omega[j] - und.omega[i]) / und.omega[i]
            m_ = float(mac(M, und.shapes[:, [i]], cu.shapes[:, [j]])[0])
            worst_w, worst_mac = max(worst_w, rel), min(worst_mac, m_)
            out.append(f"{i + 1:>4} {und.omega[i]:12.6f} {cu.omega[j]:12.6f} {rel:10.2e} {cu.decay[j]:12.2e} "
                       f"{m_:12.9f}  " + " ".join(f"{v:15.6f}" for v in cu.shapes[:, j]))
        out.append(f"largest relative frequency difference {worst_w:.2e} (acceptance: 1e-3), smallest MAC "
                   f"{worst_mac:.9f} (acceptance: 0.999)")
    return "\n".join(out)


def steady_state_check(p: ref.TractorParams, speed: float, omega: float, step: float = 1e-3,
                       periods: float = 3.0, settle: float = 1.5, amplitude: float = 0.01,
                       window: float = 2.0, parameters: dict | None = None, runtime: str = "auto",
                       system=None) -> pd.Series:
    """Co-simulated steady-state complex amplitude per coordinate on a sine road of circular frequency
    omega (rad/s), per unit road amplitude and relative to the front-axle road phasor (the convention of
    :func:`cosim.analysis.frequency.magnification`: road G(t) = Re exp(i omega t) at the front axle).

    The vehicle starts at rest on the sine road, so its response is the steady state plus the free
    transient. The run lasts ``settle`` s plus max(``periods`` periods, ``window`` s); over the part after
    ``settle`` (where the fast modes have died out) every coordinate is fitted by least squares with
    a + b cos(omega t) + c sin(omega t) plus exp(-decay t) cos / sin(omega_d t) of the lightly damped modes
    (the monolithic damped eigenvalues with decay < 5 / settle, still present after ``settle``); the
    harmonic part b - i c is the steady-state amplitude. Fitting the transient instead of waiting for it
    to decay (slowest decay 0.86 1/s: 11 s for 1e-4) keeps the run a few seconds long. ``parameters``:
    the settings ``p`` was made of (:func:`params_from_settings`), applied to the run under the sine road.
    """
    from ...analysis.settings import run_parameters
    from ...describe.scenario import load
    from ...run.execution import Execution

    M, C, K, _ = ref.matrices(p)
    dam = modal.damped_modes(M, C, K)
    slow = [b for b in dam.eigenvalues if -b.real < 5.0 / settle]
    wavelength = 2 * np.pi * speed / omega
    T = 2 * np.pi / omega
    stop = settle + max(periods * T, window)
    names = list(ref.RESULT_NAMES[:9])
    road = {"road.kind": "sine", "road.amplitude": amplitude, "road.wavelength": wavelength, "road.speed": speed,
            "road.fade_in": 0.0}
    system = system if system is not None else load("tractor-semitrailer")
    ex = Execution(system, stop_time=stop, step=step, outputs=names + ["road.front_z"],
                   parameters=run_parameters({k: v for k, v in (parameters or {}).items() if k != "vehicle.speed"},
                                             required=road), runtime=runtime)
    with ex:
        ex.initialize()
        ex.run()
        df = ex.result()
    t = df.index.to_numpy(float)
    sel = t >= settle - 1e-12
    ts = t[sel]
    cols = [np.ones(ts.size), np.cos(omega * ts), np.sin(omega * ts)]
    for b in slow:
        env = np.exp(b.real * (ts - settle))
        cols += [env * np.cos(b.imag * ts), env * np.sin(b.imag * ts)] if b.imag > 0 else [env]
    basis = np.column_stack(cols)

    def phasor(name: str) -> complex:
        coef, *_ = np.linalg.lstsq(basis, df[name].to_numpy(float)[sel], rcond=None)
        return complex(coef[1], -coef[2])

    road = phasor("road.front_z")
    return pd.Series({c: phasor(c) / road for c in names})


def steady_state_checks(p: ref.TractorParams, speed: float, omegas: Sequence[float], step: float = 1e-3,
                        parameters: dict | None = None, runtime: str = "auto", system=None) -> pd.DataFrame:
    """Co-simulated against monolithic complex amplitudes at ``omegas`` (rad/s): one row per frequency and
    coordinate with |X| of both and the relative difference |X_cosim - X_mono| / |X_mono|."""
    M, C, K, _ = ref.matrices(p)
    B0, B1 = ref.road_input_matrices(p)
    outs9 = tuple(x[:9] for x in ref.output_matrices(p))
    rows = []
    for w in omegas:
        sim = steady_state_check(p, speed, float(w), step=step, parameters=parameters, runtime=runtime,
                                 system=system)
        mono = frequency.magnification(M, C, K, B0, B1, ref.axle_distances(p) / speed, [w], outs9)[0]
        for name, x, y in zip(sim.index, sim.to_numpy(complex), mono):
            rows.append({"speed": float(speed), "omega": float(w), "output": name, "cosim": abs(x),
                         "monolithic": abs(y), "rel_diff": abs(x - y) / abs(y)})
    return pd.DataFrame(rows)


def bode_report(speeds: Sequence[float], p: ref.TractorParams | None = None, checks: int = 0,
                plot: str | Path | None = None, step: float = 1e-3, period: float = 6.096,
                parameters: dict | None = None, runtime: str = "auto", system=None) -> str:
    """Text of ``cosim bode tractor-semitrailer --speed V...`` (and a PNG with ``plot``); ``parameters``: the
    settings ``p`` was made of, applied to the steady-state co-simulation checks."""
    p = p or ref.TractorParams.from_json()
    M, C, K, _ = ref.matrices(p)
    B0, B1 = ref.road_input_matrices(p)
    outputs = ref.output_matrices(p)
    names = list(ref.RESULT_NAMES[:9])
    outs9 = tuple(x[:9] for x in outputs)
    curves = frequency.bode_curves(M, C, K, B0, B1, ref.axle_distances(p), speeds, names=names, outputs=outs9)
    maxima = frequency.bode_maxima(curves)
    out = [preface(p, speeds, title="BODE")]
    wmax = curves.index[-1]
    out.append(f"magnification |X(omega)| / |X(0)| (static-normalized; pitch and fore-aft per unit road amplitude "
               f"in rad/m, m/m), omega = 0 .. {wmax:.3f} rad/s (10 + highest damped natural frequency)")
    grid = np.linspace(0.0, wmax, 11)
    for v in speeds:
        out.append(f"speed {v:g} m/s:")
        out.append(f"{'omega':>9} " + " ".join(f"{n:>15}" for n in names))
        blk = curves[float(v)]
        for w in grid:
            row = [np.interp(w, curves.index.to_numpy(float), blk[n].to_numpy(float)) for n in names]
            out.append(f"{w:9.3f} " + " ".join(f"{x:15.6g}" for x in row))
    out.append("")
    out.append("relative maxima of the Bode curves:")
    out.append(maxima.to_string(index=False, float_format=lambda x: f"{x:.5g}"))
    if checks:
        out.append("")
        out.append(f"steady-state co-simulation checks (sine road, step {step:g} s; amplitude per unit road "
                   "amplitude, unnormalized):")
        worst = 0.0
        for v in speeds:
            w_all = np.linspace(0.0, wmax, checks + 2)[1:-1]
            tab = steady_state_checks(p, v, w_all, step=step, parameters=parameters, runtime=runtime, system=system)
            for w, blk in tab.groupby("omega", sort=True):
                out.append(f"  V={v:g} m/s omega={w:.3f} rad/s:")
                out.append("    " + f"{'output':>15} {'|X| cosim':>13} {'|X| monolithic':>15} {'rel. diff':>10}")
                for r in blk.itertuples():
                    out.append(f"    {r.output:>15} {r.cosim:13.6g} {r.monolithic:15.6g} {r.rel_diff:10.2e}")
            worst = max(worst, float(tab["rel_diff"].max()))
        out.append(f"  largest relative difference of the complex amplitudes {worst:.2e} (acceptance: 1e-3)")
    road = _roads().Parabola(period=period, amplitude=0.01)
    series = fourier.fourier_series(road.height, period, 50)
    out.append("")
    out.append(f"periodic road: parabolic slabs, period {period:g} m, mid-slab height 0.01 m; Fourier series, "
               "first five terms:")
    for v in speeds:
        out.append(f"speed {v:g} m/s:")
        out.append(series.table(v, 5).to_string(index=False, float_format=lambda x: f"{x:.6g}"))
    near = fourier.fourier_near_maxima(maxima, series, n_terms=50, tolerance=5.0)
    out.append("Fourier frequencies (first 50 terms) within 5 rad/s of a Bode relative maximum:")
    out.append(near.to_string(index=False, float_format=lambda x: f"{x:.5g}") if len(near) else "  none")
    if plot:
        _plot_bode(curves, Path(plot))
        out.append(f"wrote {plot}")
    return "\n".join(out)


def _plot_bode(curves: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(curves.columns.get_level_values("output")))
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.0 * len(names)), sharex=True, squeeze=False)
    for ax, n in zip(axes[:, 0], names):
        for v in dict.fromkeys(curves.columns.get_level_values("speed")):
            ax.plot(curves.index, curves[(v, n)], lw=0.9, label=f"{v:g} m/s")
        ax.set_ylabel(n, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("road frequency omega [rad/s]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------------------
# Pavement loads and ride (``cosim report tractor-semitrailer``)

G_STATIC = 9.81  # m/s2, for the static tyre loads (the co-simulation itself is about the static equilibrium)


def params_from_settings(settings: dict | None = None, system=None) -> tuple[ref.TractorParams, float]:
    """TractorParams and speed (m/s) of scenario settings: the report's names (``tractor.M1``,
    ``vehicle.speed``, the scenario's [aliases]) or their unit parameters (``tractor.m``, ``road.speed``).
    The scenario's own component parameters (``system``: as loaded, default the built-in file) come first,
    the ``settings`` over them."""
    from ...describe.scenario import load

    system = system if system is not None else load("tractor-semitrailer")
    from_file = {f"{c}.{k}": v for c, comp in system.components.items() for k, v in comp.parameters.items()}
    settings = {**from_file, **(settings or {})}
    p = ref.TractorParams.from_json()
    fields = {f.name for f in dataclasses.fields(p)}
    target_of = {}
    for alias, targets in system.aliases.items():
        name = alias.split(".", 1)[1]
        for t in ([alias] + list(targets)):
            if name in fields:
                target_of[t] = name
    speed = float(system.components["road"].parameters.get("speed", 20.0))
    changes = {}
    for key, value in (settings or {}).items():
        if key in ("vehicle.speed", "road.speed"):
            speed = float(value)
        elif key in target_of:
            changes[target_of[key]] = float(value)
    return p.replace(**changes), speed


def static_tyre_loads(p: ref.TractorParams, g: float = G_STATIC) -> np.ndarray:
    """Static tyre loads (N) of the front, rear and trailer axle sets under gravity g (m/s2).

    The trailer's weight M2 g rests on the kingpin (share Q / (P + Q)) and its axle; the tractor carries
    its weight and the kingpin load F_A (R behind its CG): moments about the tractor CG give the front and
    rear axle loads; each tyre load adds its axle set's weight.
    """
    fa = p.M2 * g * p.Q / (p.P + p.Q)
    front = (p.M1 * g * p.N + fa * (p.N - p.R)) / (p.L + p.N)
    rear = (p.M1 * g * p.L + fa * (p.L + p.R)) / (p.L + p.N)
    trailer = p.M2 * g * p.P / (p.P + p.Q)
    return np.array([front + p.M3 * g, rear + p.M4 * g, trailer + p.M5 * g])


@dataclasses.dataclass
class LoadsRide:
    """Results of :func:`loads_and_ride` (SI): tyre forces (DataFrame, N), static loads (N), DLC (1),
    cab accelerations (DataFrame, m/s2), their RMS unweighted and ISO 2631-1 weighted (m/s2)."""

    result: pd.DataFrame
    forces: pd.DataFrame
    static: np.ndarray
    dlc: np.ndarray
    accelerations: pd.DataFrame
    rms: dict[str, float]
    weighted_rms: dict[str, float]
    params: ref.TractorParams
    speed: float
    settle: float


AXLE_FORCES = ("front_tire.force", "rear_tire.force", "trailer_tire.force")


def loads_and_ride(settings: dict | None = None, stop_time: float = 10.0, step: float | None = None,
                   cab: tuple[float, float] = (0.0, 0.0), settle: float = 1.0) -> LoadsRide:
    """Co-simulate the scenario with ``settings`` and evaluate pavement loads and ride after ``settle`` s.

    Cab point (m) ``cab`` = (ahead of, above) the tractor CG; its vertical acceleration is
    z'' - cab_x pitch'' and fore-aft x'' + cab_z pitch'' (linear kinematics, pitch positive lifts the rear),
    from central differences of the recorded velocities. Road fades in over 10 m unless road.fade_in is set.
    """
    from ...describe.scenario import load
    from ...run.execution import Execution

    settings = dict(settings or {})
    settings.setdefault("road.fade_in", 10.0)
    ex = Execution(load("tractor-semitrailer"), stop_time=stop_time, step=step, parameters=settings)
    with ex:
        ex.initialize()
        ex.run()
        df = ex.result()
    return loads_from_result(df, settings, cab, settle)


_STATIC: dict[tuple, tuple] = {}  # (scenario file, its mtime, the settings but the speed) -> static tyre loads
_FILE: list = []  # the built-in scenario file's path, found once (builtin_path: 40 us)


def static_tyre_loads_of(settings: dict | None = None) -> tuple[float, ...]:
    """:func:`static_tyre_loads` (N) of the vehicle of scenario ``settings`` (:func:`params_from_settings`), kept per
    scenario file and per settings other than the speed (a sweep over speeds computes them once): what every
    result's ``tire_tension`` check and the ``dlc.*`` metrics need, without loading the scenario each time."""
    from ...describe.scenario import builtin_path, load

    if not _FILE:
        _FILE.append(builtin_path("tractor-semitrailer"))
    path = _FILE[0]
    kept = tuple(sorted((k, v) for k, v in (settings or {}).items() if k not in ("road.speed", "vehicle.speed")))
    key = (str(path), path.stat().st_mtime_ns, kept)
    loads = _STATIC.get(key)
    if loads is None:
        if len(_STATIC) > 64:
            _STATIC.clear()
        p, _ = params_from_settings(dict(kept), load("tractor-semitrailer"))
        loads = _STATIC[key] = tuple(float(x) for x in static_tyre_loads(p))
    return loads


def dlc_from_result(df: pd.DataFrame, settings: dict | None = None, settle: float = 1.0) -> np.ndarray:
    """The dynamic load coefficients (front, rear, trailer; eq. (1) of cosim.analysis.loads) of a co-simulated result
    ``df`` (run with ``settings``) after ``settle`` s: :func:`loads_from_result`'s ``dlc`` (the same values, bit for
    bit), without the ride (its filters are nine tenths of that evaluation: the sweep metrics ``dlc.*``)."""
    return _dlc(df, _settled(df.index.to_numpy(float), settle), static_tyre_loads_of(settings))


def _settled(t: np.ndarray, settle: float) -> np.ndarray:
    """The communication points ``t`` (s) at or after ``settle`` s; at least 16 of them, else a UserError."""
    sel = t >= settle - 1e-12
    if sel.sum() < 16:
        from ...errors import UserError

        raise UserError(f"stop time {t[-1] if t.size else 0.0:g} s leaves too few samples after the settling "
                        f"time {settle} s: give a longer --stop-time or a shorter --settle")
    return sel


def _dlc(df: pd.DataFrame, sel: np.ndarray, static: np.ndarray) -> np.ndarray:
    """DLC per axle of the tyre forces ``AXLE_FORCES`` (N) at the points ``sel``, over the static loads (N)."""
    from ...analysis import loads

    return np.array([loads.dynamic_load_coefficient(df[c].to_numpy(float)[sel], s)
                     for c, s in zip(AXLE_FORCES, static)])


def loads_from_result(df: pd.DataFrame, settings: dict | None = None, cab: tuple[float, float] = (0.0, 0.0),
                      settle: float = 1.0) -> LoadsRide:
    """Pavement loads and ride of a co-simulated result ``df`` (run with ``settings``) after ``settle`` s:
    what :func:`loads_and_ride` evaluates (also the sweep metrics ``dlc.*`` and ``iso2631.*``)."""
    from ...analysis import loads

    p, speed = params_from_settings(settings)
    t = df.index.to_numpy(float)
    sel = _settled(t, settle)
    forces = df.loc[sel, list(AXLE_FORCES)]
    static = static_tyre_loads(p)
    dlc = _dlc(df, sel, static)
    d = lambda c: np.gradient(df[c].to_numpy(float), t)  # noqa: E731
    pitch_acc = d("tractor.pitch_rate")
    acc = pd.DataFrame({"vertical": d("tractor.vz") - cab[0] * pitch_acc,
                        "fore-aft": d("tractor.vx") + cab[1] * pitch_acc}, index=df.index)[sel]
    dt = float(np.mean(np.diff(t)))
    kinds = {"vertical": "Wk", "fore-aft": "Wd"}
    rms = {k: loads.rms(acc[k].to_numpy() - acc[k].mean()) for k in kinds}
    wrms = {k: loads.weighted_rms(acc[k].to_numpy(), dt, w) for k, w in kinds.items()}
    return LoadsRide(df, forces, static, dlc, acc, rms, wrms, p, speed, settle)


def loads_report(settings: dict | None = None, stop_time: float = 10.0, step: float | None = None,
                 plot_dir: str | Path | None = None, cab: tuple[float, float] = (0.0, 0.0),
                 settle: float = 1.0) -> str:
    """Text of ``cosim report tractor-semitrailer``: parameter preface, road, pavement loads per axle
    (dynamic tyre force, DLC), ride (cab accelerations RMS, ISO 2631-1 weighted); PNGs into ``plot_dir``.
    When a setting switches on a nonlinearity (:func:`.compare.nonlinear_keys`) the drive is also run without
    it and the linear and nonlinear answers are compared (:mod:`.compare`: maximum deviation, RMS error, plot
    linear_vs_nonlinear.png); elements set to lift off get their static load as preload unless it is given."""
    from . import compare

    settings = dict(settings or {})
    keys = compare.nonlinear_keys(settings)
    settings, notes = compare.with_preloads(settings, params_from_settings(settings)[0])
    r = loads_and_ride(settings, stop_time, step, cab, settle)
    used = r.result.attrs.get("parameters", {})
    road = {k.split(".", 1)[1]: v for k, v in used.items() if k.startswith("road.")}
    lines = [preface(r.params, [r.speed], title="PAVEMENT LOADS AND RIDE")]
    lines.append("road: " + ", ".join(f"{k}={v}" for k, v in sorted(road.items())))
    lines.append(f"co-simulation: {stop_time:g} s, step {r.result.attrs.get('step')} s, method "
                 f"{r.result.attrs.get('method')}; statistics over t >= {settle:g} s")
    if settings:
        lines.append("settings: " + ", ".join(f"{k}={v}" for k, v in settings.items()))
    lines += ["", "PAVEMENT LOADS (tyre forces, N; DLC = std(dynamic force) / static load)",
              f"  {'axle':10s} {'static load':>12s} {'max |F_dyn|':>12s} {'std F_dyn':>12s} {'DLC':>8s}"]
    for c, s, dlc in zip(AXLE_FORCES, r.static, r.dlc):
        f = r.forces[c].to_numpy()
        lines.append(f"  {c.split('_')[0]:10s} {s:12.6g} {np.max(np.abs(f)):12.6g} {np.std(f):12.6g} {dlc:8.4f}")
    lines += ["", f"RIDE (cab point {cab[0]:g} m ahead of, {cab[1]:g} m above the tractor CG; m/s2)",
              f"  {'direction':10s} {'RMS':>10s} {'weighting':>10s} {'weighted RMS a_w':>17s}"]
    for k, w in (("vertical", "Wk"), ("fore-aft", "Wd")):
        lines.append(f"  {k:10s} {r.rms[k]:10.4g} {w:>10s} {r.weighted_rms[k]:17.4g}")
    cmp = None
    if keys:
        lin = loads_and_ride(compare.linear_settings(settings), stop_time, step, cab, settle)
        cmp = compare.compare(lin.result, r.result)
        h = float(r.result.attrs.get("step"))
        half = loads_and_ride(settings, stop_time, h / 2, cab, settle)
        lines += compare.lines(cmp, keys, notes, compare.step_change(half.result, r.result), h)
    if plot_dir is not None:
        paths = _plot_loads(r, Path(plot_dir))
        if cmp is not None:
            paths.append(compare.plot(cmp, Path(plot_dir) / "linear_vs_nonlinear.png",
                                      f"linear vs nonlinear ({', '.join(keys)}), {r.speed:g} m/s",
                                      floor=-settings["front_tire.preload"] if "front_tire.preload" in settings
                                      else None))
        lines += ["", "plots: " + ", ".join(str(q) for q in paths)]
    return "\n".join(lines) + "\n"


def _plot_loads(r: LoadsRide, folder: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ...analysis import loads

    folder.mkdir(parents=True, exist_ok=True)
    out = []
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax, c in zip(axes, AXLE_FORCES):
        ax.plot(r.forces.index, r.forces[c] / 1e3)
        ax.set_ylabel(f"{c.split('_')[0]} [kN]")
        ax.grid(True)
    axes[0].set_title(f"dynamic tyre force per axle, {r.speed:g} m/s")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    out.append(folder / "tyre_forces.png")
    fig.savefig(out[-1], dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.bar([c.split("_")[0] for c in AXLE_FORCES], r.dlc)
    ax.set_ylabel("dynamic load coefficient [-]")
    ax.set_title("DLC = std(F_dyn) / static load")
    ax.grid(True, axis="y")
    fig.tight_layout()
    out.append(folder / "dlc.png")
    fig.savefig(out[-1], dpi=100)
    plt.close(fig)
    dt = float(np.mean(np.diff(r.accelerations.index.to_numpy(float))))
    fig, axes = plt.subplots(2, 1, figsize=(9, 7))
    for ax, (k, w) in zip(axes, (("vertical", "Wk"), ("fore-aft", "Wd"))):
        a = r.accelerations[k].to_numpy()
        f, amp = loads.spectrum(a, dt)
        _, wamp = loads.spectrum(a, dt, w)
        sel = (f > 0) & (f <= 40.0)
        ax.semilogx(f[sel], amp[sel], label="unweighted")
        ax.semilogx(f[sel], wamp[sel], label=f"ISO 2631-1 {w}")
        ax.set_ylabel(f"cab {k} [m/s2]")
        ax.legend()
        ax.grid(True, which="both")
    axes[-1].set_xlabel("frequency [Hz]")
    axes[0].set_title("cab acceleration amplitude spectra")
    fig.tight_layout()
    out.append(folder / "ride_spectra.png")
    fig.savefig(out[-1], dpi=100)
    plt.close(fig)
    return out
