"""Figures of docs/models/ship.md: ``python -m cosim.systems.ship.figures docs/models`` (the report's
``ship-cubic.png``, ``ship-orbit.png`` and ``ship-six-dof.png`` come from ``cosim report ship --plot-dir
DIR``)."""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import cosim  # noqa: E402
from cosim.systems.ship import modulation as sm  # noqa: E402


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


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/models"))
