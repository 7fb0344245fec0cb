"""Figures of docs/models/quarter-car.md: ``python -m cosim.systems.quarter_car.figures docs/models``."""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cosim  # noqa: E402
from cosim.analysis import nonlinear as nl  # noqa: E402
from cosim.systems.quarter_car import averaging  # noqa: E402
from cosim.systems.quarter_car.reference import QuarterCarParams  # noqa: E402


def main(folder: Path, runtime: str = "native") -> None:
    folder.mkdir(parents=True, exist_ok=True)
    # Fig. 2 of the paper: averaged (u cos + v sin) against the co-simulation at 2 Hz
    res = averaging.analyse(QuarterCarParams(f=2.0))
    df = cosim.simulate("quarter-car", stop_time=22.0, step=1e-3, progress=False, runtime=runtime,
                        outputs=["sprung.x", "unsprung.x"])
    t = df.index.values
    sel = t >= 20.0
    tau = 2 * np.pi * 2.0 * t[sel]
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for ax, name, (u, v) in zip(axes, ("sprung.x", "unsprung.x"), (("u1", "v1"), ("u2", "v2"))):
        ss = res.steady_state
        ax.plot(t[sel], df[name].values[sel], label="co-simulation")
        ax.plot(t[sel], 0.01 * (ss[u] * np.cos(tau) + ss[v] * np.sin(tau)), "--", label="averaged (24), (48)")
        ax.set_ylabel(f"{name} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("quarter car at 2 Hz, A = 0.01 m (paper Fig. 2)")
    fig.tight_layout()
    fig.savefig(folder / "quarter-car-fig2.png", dpi=110)
    plt.close(fig)
    # Poincare map at 11 Hz (paper Fig. 3)
    p = nl.poincare("quarter-car", {"road.frequency": 11.0}, points=2000, transient_periods=50, step=5e-4,
                    runtime=runtime)
    nl.plot_poincare(p, folder / "quarter-car-poincare-11hz.png",
                     title="quarter car, 11 Hz: Poincare map, 2000 points (co-simulation)")
    lyapunov_figure(folder, runtime)


def lyapunov_figure(folder: Path, runtime: str = "native") -> None:
    """The window estimates of the largest Lyapunov exponent (independent samples) and their weighted
    mean, at the defaults, 2 and 11 Hz."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for f in (2.0, 11.0):
        r = nl.lyapunov("quarter-car", {"road.frequency": f}, runtime=runtime)
        ax.plot(np.arange(1, r.windows + 1), r.window_exponents, "o",
                label=f"{f:g} Hz: {r.exponent_per_s:+.3f} +- {r.uncertainty_per_s:.3f} 1/s ({r.windows} windows)")
        ax.axhline(r.exponent_per_s, color=ax.lines[-1].get_color(), lw=0.8)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("window (own kick direction and phase)")
    ax.set_ylabel("least-squares slope of ln d [1/s]")
    ax.set_title("largest Lyapunov exponent of the co-simulation: window estimates and weighted mean")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(folder / "quarter-car-lyapunov.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/models"))
