"""Figures of docs/models/balloon.md: gondola attitude and gyro rates after a wind gust with the report's
first and second approximations side by side (section 4.4), and the chain's motion (``python -m
cosim.systems.balloon.figures OUT_DIR``)."""

from __future__ import annotations

import sys
from pathlib import Path


def gust_case() -> dict[str, float]:
    from . import chain_start

    return {**chain_start(roll=(0.0, 0.0, 0.002)), "load_bar.r0": 0.01, "package.r0": 0.01, "gondola.r0": 0.01,
            "wind.kind": "gust", "wind.gust_x": 1.0, "wind.gust_y": 0.5}


def run(out_dir: Path, stop_time: float = 120.0, runtime: str = "native") -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import cosim

    out_dir.mkdir(parents=True, exist_ok=True)
    runs = {name: cosim.simulate("balloon", stop_time=stop_time, parameters={**gust_case(), "aero.reactions": r},
                                 runtime=runtime, progress=False)
            for name, r in (("first approximation (reactions off)", 0.0), ("second approximation (on)", 1.0))}
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for k, (att, rate) in enumerate((("roll", "p"), ("pitch", "q"), ("yaw", "r"))):
        for name, df in runs.items():
            axes[k, 0].plot(df.index, df[f"gondola.{att}"], label=name)
            axes[k, 1].plot(df.index, df[f"gondola.{rate}"], label=name)
        axes[k, 0].set_ylabel(f"gondola.{att} [rad]")
        axes[k, 1].set_ylabel(f"gondola.{rate} [rad/s]")
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Gondola attitude and gyro rates after a 1-cos gust (1 m/s x, 0.5 m/s y, 10-30 s)")
    fig.tight_layout()
    fig.savefig(out_dir / "balloon-gondola.png", dpi=90)
    plt.close(fig)
    df = runs["second approximation (on)"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for name, col in (("balloon", "balloon.centre"), ("load bar", "load_bar.bottom"), ("package", "package.bottom"),
                      ("gondola", "gondola")):
        xs = df[f"{col}.x"] if col != "gondola" else df["gondola.x"]
        ys = df[f"{col}.y"] if col != "gondola" else df["gondola.y"]
        axes[0].plot(df.index, xs, label=name)
        axes[1].plot(xs, ys, label=name)
    axes[0].set_xlabel("time [s]")
    axes[0].set_ylabel("x from the float point [m]")
    axes[1].set_xlabel("x [m]")
    axes[1].set_ylabel("y [m]")
    axes[0].legend(fontsize=8)
    fig.suptitle("Chain motion, second approximation (balloon, load bar, package, gondola)")
    fig.tight_layout()
    fig.savefig(out_dir / "balloon-chain.png", dpi=90)
    plt.close(fig)
    return runs


if __name__ == "__main__":
    runs = run(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results"))
    for name, df in runs.items():
        cols = ["gondola.roll", "gondola.pitch", "gondola.yaw", "gondola.p", "gondola.q", "gondola.r", "balloon.x",
                "balloon.z", "load_bar.spin_rate"]
        print(name)
        print(df[cols].abs().max().to_string())
        print("final spin rate", df["load_bar.spin_rate"].iloc[-1], "max gap",
              df[[c for c in df.columns if c.endswith(".gap")]].abs().max().max())
