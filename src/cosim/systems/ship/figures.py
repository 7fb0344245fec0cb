"""Figures of docs/models/ship.md: ``python -m cosim.systems.ship.figures docs/models`` (the report's
``ship-cubic.png`` and ``ship-orbit.png`` come from ``cosim report ship --plot-dir docs/models``)."""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import cosim  # noqa: E402
from cosim.systems.ship import modulation as sm  # noqa: E402


def six_dof_figure(folder: Path, runtime: str = "native") -> Path:
    """ship-six-dof.png: the co-simulated (36a-f) beside solve_ivp of the derived equations."""
    from cosim.systems.ship import six_dof

    df = cosim.simulate("ship-six-dof", progress=False, runtime=runtime)
    t = df.index.values
    ref = six_dof.reference(six_dof.unit_defaults(), t, [float(df[f"ship.{k}"].iloc[0]) for k in six_dof.STATES])
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for ax, (k, lab) in zip(axes.flat, (("z", "heave z [m]"), ("roll", "roll [rad]"), ("pitch", "pitch [rad]"),
                                        ("yaw", "yaw [rad]"))):
        ax.plot(t, ref[k], lw=2.5, alpha=0.35, label="solve_ivp of derived (36)")
        ax.plot(t, df[f"ship.{k}"], "--", lw=0.8, label="co-simulation")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("six degrees of freedom to second order (36a-f), box barge: free motion in calm water")
    fig.tight_layout()
    path = folder / "ship-six-dof.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(folder: Path, runtime: str = "native") -> None:
    folder.mkdir(parents=True, exist_ok=True)
    tc = sm.taylor_from_energy()
    df = cosim.simulate("ship", stop_time=400.0, progress=False, runtime=runtime)
    t = df.index.values
    mod = sm.modulation(tc, t, sm.complex_amplitudes(0.01, 0.0, 0.1, 0.0, tc))
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    axes[0].plot(t, df["ship.roll"], lw=0.5, label="roll, co-simulation")
    axes[0].plot(t, mod["a1"], "r", label="a1, modulation (16)")
    axes[1].plot(t, df["ship.pitch"], lw=0.5, label="pitch, co-simulation")
    axes[1].plot(t, mod["a2"], "r", label="a2, modulation (16)")
    axes[2].plot(t, df["ship.energy"], label="E = T + V (29a, b)")
    for ax, lab in zip(axes, ("roll [rad]", "pitch [rad]", "energy [J]")):
        ax.set_ylabel(lab)
        ax.legend(loc="upper right")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("free decay: energy passes from pitch to roll (energy formulation)")
    fig.tight_layout()
    fig.savefig(folder / "ship-free-decay.png", dpi=110)
    plt.close(fig)
    rows = sm.forced_pitch([1e-4, 2e-4, 5e-4, 1e-3, 2e-3], runtime=runtime)
    m0 = [r["M0"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(m0, [r["pitch_direct"] for r in rows], "o-", label="pitch, co-simulation")
    ax.plot(m0, [r["roll_direct"] for r in rows], "s-", label="roll, co-simulation")
    ax.plot(m0, [r["pitch_modulation"] for r in rows], "x--", label="pitch, modulation")
    ax.plot(m0, [r["roll_modulation"] for r in rows], "+--", label="roll, modulation")
    ax.plot(m0, [r["pitch_linear"] for r in rows], ":", label="pitch without roll coupling")
    ax.set_ylim(0, 0.1)
    ax.set_xlabel("pitch moment amplitude M0 [N.m]")
    ax.set_ylabel("steady amplitude [rad]")
    ax.set_title("forced pitch at Omega = omega_pitch: saturation")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(folder / "ship-forced-pitch.png", dpi=110)
    plt.close(fig)
    six_dof_figure(folder, runtime)


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/models"))
