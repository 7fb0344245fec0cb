"""``cosim report triple-pendulum``: co-simulated against monolithic nonlinear trajectories from 0.01 rad and
from 1 rad (max error over the amplitude), the energy drift over the run, the linear modes identified from
the co-simulation beside the correct linear model, and the paper's printed roots (44) beside the correct
ones. Plots (``plot_dir``): ``triple-pendulum-chain.png`` (angles and the chain's motion from 1 rad, error
against time), ``triple-pendulum-fig2-3.png`` (the paper's Fig. 2(d)-(g) and Fig. 3 from 0.01 rad:
:func:`paper_figures`), ``triple-pendulum-modes.png`` (linear mode shapes, + the co-simulated ones)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import ENERGY, OMEGA, THETA, initial
from . import reference as ref

AMPLITUDES = (0.01, 1.0)


def _chain(parameters: dict | None) -> ref.Chain:
    """The monolithic chain of the links as set (every setting: the system's :func:`chain`)."""
    from . import chain

    return chain(parameters)


def _rest_energy(c: ref.Chain) -> float:
    """Energy (J) of the chain hanging at rest (V = 0 at the pivot): -g sum_k m_k depth_k."""
    ms, ls = ref._full(c.m, c.n), ref._full(c.length, c.n)
    return -c.g * float(np.dot(ms, np.cumsum(ls)))


def _length(c: ref.Chain) -> float:
    """One link length (m) for the paper's equal chain and the plots: the first link's."""
    return ref._full(c.length, c.n)[0]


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
        _, q, w = ref.simulate((theta1, 0.0, 0.0), t_eval=t, chain=chain)
        co = df[list(THETA)].to_numpy(float).T
        amp = float(np.max(np.abs(q)))
        err = np.max(np.abs(co - q), axis=0) / amp
        co_w = df[list(OMEGA)].to_numpy(float).T
        w_err = np.max(np.abs(co_w - w), axis=1) / np.max(np.abs(w), axis=1)  # per link, over the run
        energy = df[list(ENERGY)].sum(axis=1).to_numpy(float)
        drift = float(np.max(np.abs(energy - energy[0])))
        excitation = float(energy[0] - _rest_energy(chain))  # above the hanging rest
        gaps = [c for c in df.columns if c.endswith(".gap")]
        out[theta1] = {"df": df, "t": t, "reference": q, "reference_omega": w, "error": err, "amplitude_rad": amp,
                       "omega_error_over_amplitude": [float(e) for e in w_err],
                       "max_error_over_amplitude": float(err.max()), "energy_drift_J": drift,
                       "energy_drift_relative": drift / excitation if excitation > 0 else float("nan"),
                       "max_hinge_gap_m": float(df[gaps].abs().max().max()) if gaps else 0.0}
    return out


def roots(parameters: dict | None = None) -> dict:
    chain = _chain(parameters)
    paper = ref.paper_roots(chain.g, _length(chain))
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

    paths.append(paper_figures(traj[min(traj)], plot_dir / "triple-pendulum-fig2-3.png"))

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


def paper_figures(r: dict, path: Path) -> Path:
    """The paper's Fig. 2(d)-(f) (angular velocities u4, u5, u6 against time), 2(g) (the three angles together)
    and Fig. 3(a)-(c) (phase portraits u4-u1, u5-u2, u6-u3) from the paper's start theta1 = 0.01 rad: the
    co-simulation (dashed) over the monolithic reference, and the paper's own model (34)-(39) (grey), whose
    "spiral source" the correct, conservative chain does not show."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    df, t = r["df"], r["t"]
    co_q, co_w = df[list(THETA)].to_numpy(float).T, df[list(OMEGA)].to_numpy(float).T
    q, w = r["reference"], r["reference_omega"]
    _, u = ref.paper_simulate(t_eval=t)
    fig, axs = plt.subplots(2, 4, figsize=(17, 7.5))
    for i in range(3):
        ax = axs[0, i]
        ax.plot(t, u[3 + i], color="0.75", lw=0.8, label="paper's model (34)-(39)")
        ax.plot(t, w[i], color=f"C{i}", lw=2.2, alpha=0.4, label="monolithic reference")
        ax.plot(t, co_w[i], color="k", lw=0.8, ls="--", label="co-simulation")
        ax.set(title=f"Fig. 2({'def'[i]}): u{4 + i} = dtheta{i + 1}/dt", xlabel="t (s)", ylabel="rad/s")
        ax.set_ylim(1.3 * np.min(w[i]), 1.3 * np.max(w[i]))
        ax = axs[1, i]
        ax.plot(u[i], u[3 + i], color="0.75", lw=0.8, label="paper's model (34)-(39)")
        ax.plot(q[i], w[i], color=f"C{i}", lw=2.2, alpha=0.4, label="monolithic reference")
        ax.plot(co_q[i], co_w[i], color="k", lw=0.6, ls="--", label="co-simulation")
        ax.set(title=f"Fig. 3({'abc'[i]}): u{4 + i} against u{1 + i}", xlabel=f"theta{i + 1} (rad)",
               ylabel=f"dtheta{i + 1}/dt (rad/s)")
        ax.set_xlim(1.3 * np.min(q[i]), 1.3 * np.max(q[i]))
        ax.set_ylim(1.3 * np.min(w[i]), 1.3 * np.max(w[i]))
    axs[0, 0].legend(fontsize=7)
    axs[1, 0].legend(fontsize=7)
    for i in range(3):
        axs[0, 3].plot(t, q[i], color=f"C{i}", lw=2.2, alpha=0.4, label=f"theta{i + 1} reference")
        axs[0, 3].plot(t, co_q[i], color="k", lw=0.6, ls="--")
    axs[0, 3].set(title="Fig. 2(g): theta1..3 (dashed: co-sim.)", xlabel="t (s)",
                  ylabel="rad")
    axs[0, 3].legend(fontsize=7)
    axs[1, 3].axis("off")
    errs = r["omega_error_over_amplitude"]
    axs[1, 3].text(0.0, 0.6, "co-simulation against the reference,\nmax |error| / amplitude:\n"
                   + "\n".join(f"  u{4 + i}: {e:.2e}" for i, e in enumerate(errs))
                   + f"\n  angles: {r['max_error_over_amplitude']:.2e}", fontsize=10, va="top")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def report(parameters: dict | None = None, stop_time: float | None = None, step: float | None = None,
           plot_dir: Path | None = None, runtime: str = "auto", as_json: bool = False) -> str:
    from .modes import cosim_modes as identify

    chain = _chain(parameters)
    stop = 10.0 if stop_time is None else float(stop_time)
    traj = trajectories(parameters, stop_time=stop, step=step, runtime=runtime)
    linear = ref.modes(chain)
    cosim = identify(step=step, runtime=runtime, parameters=parameters)
    rts = roots(parameters)
    paths = plots(traj, linear, cosim, Path(plot_dir), _length(chain)) if plot_dir is not None else []
    keys = ("amplitude_rad", "max_error_over_amplitude", "omega_error_over_amplitude", "energy_drift_J",
            "energy_drift_relative", "max_hinge_gap_m")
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
    lines += ["", "Angular velocities (the paper's u4, u5, u6; Fig. 2(d)-(f), Fig. 3): max |co-sim - reference| / "
              "amplitude per link"]
    for k, v in summary.items():
        errs = v["omega_error_over_amplitude"]
        lines.append(f"{k:<16} " + " ".join(f"u{4 + i}: {e:.3e}" for i, e in enumerate(errs)))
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
