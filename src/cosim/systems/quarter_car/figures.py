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
from cosim.systems.quarter_car.reference import QuarterCarParams, simulate_reference  # noqa: E402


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
    print(poincare_figure(folder / "quarter-car-poincare-11hz.png", runtime=runtime))
    lyapunov_figure(folder, runtime)


POINCARE = ("sprung.x", "sprung.v", "unsprung.x", "unsprung.v")


def poincare_points(points: int = 10_000, transient_periods: int = 50, step: float = 5e-4,
                    runtime: str = "native") -> tuple:
    """The paper's Fig. 3 data (A = 0.01 m, f = 11 Hz, 10 000 points per map): stroboscopic samples once per
    forcing period of the co-simulation (cosim.analysis.nonlinear.poincare, step adjusted to divide the
    period) and of the monolithic reference (eqs. (1)-(6), DOP853 rtol 1e-9, the same sampling times)."""
    co = nl.poincare("quarter-car", {"road.frequency": 11.0}, points=points, transient_periods=transient_periods,
                     step=step, runtime=runtime, variables=list(POINCARE))
    p = QuarterCarParams(f=11.0)
    t = np.r_[0.0, co["time"].to_numpy(float)]
    mono = simulate_reference(p, t, rtol=1e-9).iloc[1:]
    return co, mono


def poincare_figure(path: Path, points: int = 10_000, runtime: str = "native") -> dict:
    """The paper's Fig. 3 with its 10 000 points per map: sprung and unsprung mass (displacement, velocity),
    co-simulation beside the monolithic reference. On a strange attractor the two trajectories part within a
    few periods (largest Lyapunov exponent +1.2 1/s), so they are compared as point sets: returns the mean and
    standard deviation of each coordinate for both (m, m/s)."""
    co, mono = poincare_points(points, runtime=runtime)
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    for j, (x, v) in enumerate((("sprung.x", "sprung.v"), ("unsprung.x", "unsprung.v"))):
        for i, (df, label) in enumerate(((co, "co-simulation"), (mono, "monolithic reference"))):
            ax = axes[j, i]
            ax.plot(df[x].to_numpy(), df[v].to_numpy(), ",", color="C0" if i == 0 else "C1")
            ax.set(xlabel=f"{x} [m]", ylabel=f"{v} [m/s]", title=f"{label}: {x.split('.')[0]} mass, {len(df)} points")
            ax.grid(alpha=0.3)
        lims = [(min(co[c].min(), mono[c].min()), max(co[c].max(), mono[c].max())) for c in (x, v)]
        for ax in axes[j]:
            ax.set_xlim(*lims[0])
            ax.set_ylim(*lims[1])
    fig.suptitle("Poincare maps at A = 0.01 m, f = 11 Hz (paper Fig. 3: 10 000 sampling points each)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return {c: {"cosim": (float(co[c].mean()), float(co[c].std())), "monolithic": (float(mono[c].mean()),
                                                                                  float(mono[c].std()))}
            for c in POINCARE}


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
