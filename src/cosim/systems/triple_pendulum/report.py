"""``cosim report triple-pendulum``: co-simulated against monolithic nonlinear trajectories from 0.01 rad and
from 1 rad (max error over the amplitude), the energy drift over the run, the linear modes identified from
the co-simulation beside the correct linear model, and the paper's printed roots (44) beside the correct
ones. Plots (``plot_dir``): ``triple-pendulum-chain.png`` (angles and the chain's motion from 1 rad, error
against time), ``triple-pendulum-modes.png`` (linear mode shapes, + the co-simulated ones)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import ENERGY, THETA, initial
from . import reference as ref

AMPLITUDES = (0.01, 1.0)


def _chain(parameters: dict | None) -> ref.Chain:
    p = parameters or {}
    return ref.Chain(m=float(p.get("pendulum.m", ref.M_DEFAULT)), length=float(p.get("pendulum.l", ref.L_DEFAULT)),
                     g=float(p.get("pendulum.g", ref.G_DEFAULT)))


def trajectories(parameters: dict | None = None, stop_time: float = 10.0, step: float | None = None,
                 runtime: str = "auto") -> dict:
    """Per initial theta_1: the co-simulation, the reference, error / amplitude, energy drift."""
    import cosim

    chain = _chain(parameters)
    out = {}
    for theta1 in AMPLITUDES:
        par = {**(parameters or {}), **initial((theta1, 0.0, 0.0))}
        df = cosim.simulate("triple-pendulum", stop_time=stop_time, step=step, parameters=par, runtime=runtime,
                            progress=False)
        t = df.index.to_numpy(float)
        _, q, _ = ref.simulate((theta1, 0.0, 0.0), t_eval=t, chain=chain)
        co = df[list(THETA)].to_numpy(float).T
        amp = float(np.max(np.abs(q)))
        err = np.max(np.abs(co - q), axis=0) / amp
        energy = df[list(ENERGY)].sum(axis=1).to_numpy(float)
        drift = float(np.max(np.abs(energy - energy[0])))
        excitation = float(energy[0] + 6.0 * chain.m * chain.g * chain.length)  # above the hanging rest
        gaps = [c for c in df.columns if c.endswith(".gap")]
        out[theta1] = {"df": df, "t": t, "reference": q, "error": err, "amplitude_rad": amp,
                       "max_error_over_amplitude": float(err.max()), "energy_drift_J": drift,
                       "energy_drift_relative": drift / excitation if excitation > 0 else float("nan"),
                       "max_hinge_gap_m": float(df[gaps].abs().max().max()) if gaps else 0.0}
    return out


def roots(parameters: dict | None = None) -> dict:
    chain = _chain(parameters)
    paper = ref.paper_roots(chain.g, chain.length)
    correct = ref.correct_roots(chain)
    pair = lambda r: [[float(z.real), float(z.imag)] for z in r]  # noqa: E731
    return {"paper_44": pair(paper), "correct": pair(correct)}


def plots(traj: dict, linear: list[dict], cosim_modes: list[dict], plot_dir: Path, length: float) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    big = traj[max(traj)]
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.5))
    co = big["df"][list(THETA)].to_numpy(float).T
    for i in range(3):
        axs[0].plot(big["t"], big["reference"][i], color=f"C{i}", lw=2.5, alpha=0.35)
        axs[0].plot(big["t"], co[i], color=f"C{i}", lw=0.9, ls="--", label=f"theta{i + 1} co-simulated")
    axs[0].set(title=f"from theta1 = {max(traj):g} rad: co-simulation (dashed) over the reference",
               xlabel="t (s)", ylabel="angle (rad)")
    axs[0].legend(fontsize=7)
    df = big["df"]
    for k, t in enumerate(np.linspace(0.0, min(2.0, df.index[-1]), 9)):
        row = df.iloc[int(np.clip(np.searchsorted(df.index, t), 0, len(df) - 1))]
        xs = [0.0, row["link1.bottom.x"], row["link2.bottom.x"], row["link3.bottom.x"]]
        zs = [0.0, row["link1.bottom.z"], row["link2.bottom.z"], row["link3.bottom.z"]]
        axs[1].plot(xs, zs, "o-", color=plt.cm.viridis(k / 8), ms=3, label=f"t = {t:.2f} s")
    x3, z3 = df["link3.bottom.x"], df["link3.bottom.z"]
    axs[1].plot(x3, z3, color="0.6", lw=0.5, label="bob 3 path (10 s)")
    axs[1].set(title="chain motion (co-simulated)", xlabel="x (m)", ylabel="z (m)", aspect="equal")
    axs[1].legend(fontsize=6)
    for theta1, r in traj.items():
        axs[2].semilogy(r["t"][1:], np.maximum(r["error"][1:], 1e-16), label=f"theta1(0) = {theta1:g} rad")
    axs[2].axhline(1e-4, color="k", ls=":", label="1e-4 requirement")
    axs[2].set(title="co-simulation error / amplitude", xlabel="t (s)", ylabel="max_i |error|")
    axs[2].legend(fontsize=7)
    fig.tight_layout()
    paths.append(plot_dir / "triple-pendulum-chain.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for j, a in enumerate(linear):
        th = np.array(a["shape"]) * 0.25
        ax.plot(np.r_[0, np.cumsum(np.sin(th))] * length + 2.5 * j, np.r_[0, -np.cumsum(np.cos(th))] * length, "o-",
                color=f"C{j}", lw=2, label=f"{a['frequency_hz']:.6f} Hz")
        if j < len(cosim_modes):
            thb = np.array(cosim_modes[j]["shape"]) * 0.25
            ax.plot(np.r_[0, np.cumsum(np.sin(thb))] * length + 2.5 * j, np.r_[0, -np.cumsum(np.cos(thb))] * length,
                    "k+", ms=12)
    ax.set(title="linear mode shapes of the correct model (+: identified from the co-simulation)", aspect="equal",
           xticks=[], ylabel="z (m)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(plot_dir / "triple-pendulum-modes.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    return paths


def report(parameters: dict | None = None, stop_time: float | None = None, step: float | None = None,
           plot_dir: Path | None = None, runtime: str = "auto", as_json: bool = False) -> str:
    from .modes import cosim_modes as identify

    chain = _chain(parameters)
    stop = 10.0 if stop_time is None else float(stop_time)
    traj = trajectories(parameters, stop_time=stop, step=step, runtime=runtime)
    linear = ref.modes(chain)
    cosim = identify(step=step, runtime=runtime, parameters=parameters)
    rts = roots(parameters)
    paths = plots(traj, linear, cosim, Path(plot_dir), chain.length) if plot_dir is not None else []
    keys = ("amplitude_rad", "max_error_over_amplitude", "energy_drift_J", "energy_drift_relative", "max_hinge_gap_m")
    summary = {str(k): {key: v[key] for key in keys} for k, v in traj.items()}
    pairs = [{"label": a["label"], "linear_hz": a["frequency_hz"], "cosim_hz": b["frequency_hz"],
              "relative_difference": b["frequency_hz"] / a["frequency_hz"] - 1.0,
              "cosim_damping_ratio": b["damping_ratio"]} for a, b in zip(linear, cosim)]
    runtime = next(iter(traj.values()))["df"].attrs.get("runtime", runtime)  # what ran ("auto" resolved)
    if as_json:
        return json.dumps({"scenario": "triple-pendulum", "runtime": runtime, "stop_time": stop,
                           "trajectories": summary, "modes": pairs, "roots": rts,
                           "plots": [str(p) for p in paths]}, allow_nan=False) + "\n"
    lines = [f"Triple pendulum: co-simulation ({runtime} FMUs) against the monolithic nonlinear reference "
             f"(sympy Lagrangian, DOP853 rtol 1e-11), {stop:g} s", "",
             f"{'theta1(0) [rad]':<16} {'amplitude':>10} {'max err/amp':>12} {'energy drift [J]':>17} "
             f"{'drift/excit.':>12} {'max gap [m]':>12}"]
    for k, v in summary.items():
        lines.append(f"{k:<16} {v['amplitude_rad']:>10.4f} {v['max_error_over_amplitude']:>12.3e} "
                     f"{v['energy_drift_J']:>17.3e} {v['energy_drift_relative']:>12.3e} {v['max_hinge_gap_m']:>12.1e}")
    lines += ["", "Linear modes: correct linear model vs identified from the co-simulation",
              f"{'mode':<40} {'linear [Hz]':>14} {'co-sim [Hz]':>14} {'rel. diff':>11} {'damping':>10}"]
    for p in pairs:
        lines.append(f"{p['label']:<40} {p['linear_hz']:>14.9f} {p['cosim_hz']:>14.9f} "
                     f"{p['relative_difference']:>11.2e} {p['cosim_damping_ratio']:>10.1e}")
    lines += ["", "Characteristic roots: the paper's (44), from its (41)/(43), vs the correct linearization",
              f"{'paper (44)':>28}   {'correct':>28}"]
    for a, b in zip(rts["paper_44"], rts["correct"]):
        lines.append(f"{a[0]:>+12.5f} {a[1]:>+12.5f} i   {b[0]:>+12.2e} {b[1]:>+12.5f} i")
    lines.append("(the paper's positive real parts come from its missing d/dt of the coupling terms: the chain is "
                 "conservative, its roots are +-i omega)")
    if paths:
        lines += ["", *(f"wrote {p}" for p in paths)]
    return "\n".join(lines) + "\n"
