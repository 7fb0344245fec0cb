"""``cosim report balloon``: gondola attitude and gyro rates after a wind gust with the report's first and
second approximations side by side (aero reactions off / on; the gust is cosim's own example: the report
has no gust case), the attitude and rates of the balloon (= the load-bar cable, omega0 = omega1 (3-1)), the
package and the gondola, the gondola's attitude in the two Euler-angle sets of section 2.3 (:mod:`.euler_sets`),
the chain's motion, a table of the peaks, and the mode shapes of the monolithic linear model (Lagrangian,
:mod:`.reference`).

Plots (``plot_dir``): ``balloon-gondola.png`` (attitude and rates, both approximations), ``balloon-bodies.png``
(attitude and rates of the balloon, package, gondola, second approximation), ``balloon-euler-sets.png``
(gondola attitude, ZYX and the report's set), ``balloon-chain.png`` (the chain's motion),
``balloon-modes.png`` (mode shapes of the bounce and x-z pendulation modes).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .euler_sets import report_angles

ATTITUDE = ("gondola.roll", "gondola.pitch", "gondola.yaw")
RATES = ("gondola.p", "gondola.q", "gondola.r")
APPROXIMATIONS = (("first", 0.0), ("second", 1.0))  # aero.reactions off / on
#: macro step of the gust runs (s), the scenario's: the issue 19 model runs the gust case at 10 ms too (gaps
#: <= 1.1e-12 m over 120 s), 4e-5 rad of 0.049 rad from the 5 ms gondola pitch (the signal-coupled aerodynamics).
STEP = 0.005
#: the bodies whose attitude is plotted: the balloon turns with the load-bar cable, omega0 = omega1 (3-1)
BODY_LABELS = (("load_bar", "balloon and load-bar cable (one body, (3-1))"), ("package", "package"),
               ("gondola", "gondola"))
POINTS = (("balloon", "balloon.centre"), ("load bar", "load_bar.bottom"), ("package", "package.bottom"),
          ("gondola", "gondola"))


def gust_case(altitude: float | None = None, p=None) -> dict[str, float]:
    """The report's gust case: gondola rolled 2 mrad, balloon and gondola spinning at 0.01 rad/s, 1-cos gust
    1 m/s along x and 0.5 m/s along y from 10 s to 30 s (the scenario's gust timing); ``p``: the chain's
    cable lengths of these parameters (balloon.params) instead of the data file's at ``altitude``."""
    from . import chain_start

    return {**chain_start(roll=(0.0, 0.0, 0.002), altitude=altitude, p=p), "load_bar.r0": 0.01, "package.r0": 0.01,
            "gondola.r0": 0.01, "wind.kind": "gust", "wind.gust_x": 1.0, "wind.gust_y": 0.5}


def _xy(df, col):
    return (df["gondola.x"], df["gondola.y"]) if col == "gondola" else (df[f"{col}.x"], df[f"{col}.y"])


def run(parameters: dict | None = None, stop_time: float = 120.0, step: float | None = None,
        runtime: str = "auto") -> dict:
    """The two gust runs ({"first": df, "second": df}); ``parameters`` override the gust case."""
    import cosim

    from . import params

    base = {**gust_case(p=params(parameters)), **(parameters or {})}
    return {name: cosim.simulate("balloon", stop_time=stop_time, step=step or STEP, runtime=runtime, progress=False,
                                 parameters={**base, "aero.reactions": r})
            for name, r in APPROXIMATIONS}


def peaks(runs: dict) -> dict:
    """Per approximation: max |.| of the attitudes and rates, balloon and gondola horizontal excursions,
    largest hinge gap, final balloon spin rate."""
    out = {}
    for name, df in runs.items():
        gaps = [c for c in df.columns if c.endswith(".gap")]
        row = {c: float(df[c].abs().max()) for c in (*ATTITUDE, *RATES)}
        for body in ("load_bar", "package"):
            for c in ("roll", "pitch", "p", "q"):
                row[f"{body}.{c}"] = float(df[f"{body}.{c}"].abs().max())
        theta, psi, _phi = report_angles(df["gondola.roll"], df["gondola.pitch"], df["gondola.yaw"])
        row["gondola theta (report set, 2-9)"] = float(np.abs(theta).max())
        row["gondola psi (report set, 2-9)"] = float(np.abs(psi).max())
        for label, col in POINTS:
            x, y = _xy(df, col)
            row[f"{label} horizontal excursion [m]"] = float(np.hypot(x - x.iloc[0], y - y.iloc[0]).max())
        row["max hinge gap [m]"] = float(df[gaps].abs().max().max()) if gaps else 0.0
        row["balloon spin rate final [rad/s] (load_bar.spin_rate, (3-1))"] = float(df["load_bar.spin_rate"].iloc[-1])
        out[name] = row
    return out


def mode_shapes(parameters: dict | None = None) -> list[dict]:
    """Mode shapes of the monolithic linear model (first approximation): bounce and the x-z pendulation
    modes with the balloon free (the y-z plane is the same by symmetry). Each: label, frequency_hz, and the
    horizontal displacements of the balloon centre and the three mass centres (normalized to the largest)."""
    from . import params
    from .reference import BLOCKS, COORDS, matrices

    p = params(parameters)
    mass, _damp, stiff = matrices(p)
    out = []
    names = BLOCKS["pendulation x-z"]
    idx = [COORDS.index(n) for n in names]
    mb, kb = mass[np.ix_(idx, idx)], stiff[np.ix_(idx, idx)]
    w2, vec = np.linalg.eig(np.linalg.solve(mb, kb))
    order = np.argsort(w2.real)
    k = 0
    for j in order:
        if w2[j].real < 1e-12:
            continue  # free horizontal translation
        k += 1
        q = vec[:, j].real
        x = [q[0]]
        for i in range(3):  # c_i = c_{i-1} - R_i (0, 0, r_i): x_i = x_{i-1} - r_i sin(pitch_i) ~ - r_i pitch_i
            x.append(x[-1] - p.cables[i] * q[1 + i])
        x = np.array(x) / max(abs(v) for v in x)
        x *= np.sign(x[-1]) or 1.0
        out.append({"label": f"pendulation x-z {k}", "frequency_hz": math.sqrt(w2[j].real) / (2 * math.pi),
                    "x": [float(v) for v in x]})
    bounce = math.sqrt(stiff[2, 2] / mass[2, 2]) / (2 * math.pi)
    out.insert(0, {"label": "bounce (vertical, chain rigid)", "frequency_hz": bounce, "x": [0.0, 0.0, 0.0, 0.0]})
    depth = [0.0]
    for c in p.cables:
        depth.append(depth[-1] - c)
    for m in out:
        m["depth_m"] = depth
    return out


def body_plots(df, plot_dir: Path, plt) -> list[Path]:
    """``balloon-bodies.png``: attitude (ZYX roll, pitch, yaw) and gyro rates of the balloon (= load-bar cable),
    package and gondola; ``balloon-euler-sets.png``: the gondola's attitude in ZYX and in the report's set."""
    t = df.index
    fig, axes = plt.subplots(3, 2, figsize=(12, 8.5), sharex=True)
    for k, (body, label) in enumerate(BODY_LABELS):
        for c in ("roll", "pitch"):
            axes[k, 0].plot(t, df[f"{body}.{c}"], label=f"{body}.{c}")
        spin = axes[k, 0].twinx()
        spin.plot(t, df[f"{body}.yaw"] - df[f"{body}.yaw"].iloc[0], "k:", label=f"{body}.yaw - yaw(0) (right)")
        spin.set_ylabel("spin [rad]", fontsize=8)
        spin.legend(fontsize=7, loc="lower right")
        for c in ("p", "q", "r"):
            axes[k, 1].plot(t, df[f"{body}.{c}"], label=f"{body}.{c}")
        axes[k, 0].set_ylabel(f"{label}\n[rad]", fontsize=8)
        axes[k, 1].set_ylabel("[rad/s]")
        axes[k, 0].legend(fontsize=7, loc="upper left")
        axes[k, 1].legend(fontsize=7, loc="upper left")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Attitude (ZYX) and gyro rates of the balloon, package and gondola (gust, second approximation)")
    fig.tight_layout()
    out = [plot_dir / "balloon-bodies.png"]
    fig.savefig(out[-1], dpi=90)
    plt.close(fig)

    theta, psi, phi = report_angles(df["gondola.roll"], df["gondola.pitch"], df["gondola.yaw"])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    axes[0].plot(t, df["gondola.roll"], label="roll (ZYX)")
    axes[0].plot(t, df["gondola.pitch"], label="pitch (ZYX)")
    axes[0].set_title("ZYX: Rz(yaw) Ry(pitch) Rx(roll)", fontsize=9)
    axes[1].plot(t, theta, label="theta (about X1)")
    axes[1].plot(t, psi, label="psi (about x2')")
    axes[1].set_title("report's set (2-8, 2-9): Rx(theta) Ry(psi) Rz(phi)", fontsize=9)
    axes[2].plot(t, df["gondola.yaw"] - df["gondola.yaw"].iloc[0], label="yaw - yaw(0) (ZYX)")
    axes[2].plot(t, phi - phi[0], "--", label="phi - phi(0) (report)")
    axes[2].set_title("spin", fontsize=9)
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.set_ylabel("[rad]")
        ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("Gondola attitude in two Euler-angle sets (section 2.3): the report's tilts do not turn with the spin")
    fig.tight_layout()
    out.append(plot_dir / "balloon-euler-sets.png")
    fig.savefig(out[-1], dpi=90)
    plt.close(fig)
    return out


def plots(runs: dict, shapes: list[dict], plot_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for k, (att, rate) in enumerate(zip(ATTITUDE, RATES)):
        for name, df in runs.items():
            label = f"{name} approximation (aero.reactions={'1' if name == 'second' else '0'})"
            axes[k, 0].plot(df.index, df[att], label=label)
            axes[k, 1].plot(df.index, df[rate], label=label)
        axes[k, 0].set_ylabel(f"{att} [rad]")
        axes[k, 1].set_ylabel(f"{rate} [rad/s]")
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Gondola attitude and gyro rates after a wind gust: first vs second approximation")
    fig.tight_layout()
    paths.append(plot_dir / "balloon-gondola.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    paths += body_plots(runs["second"], plot_dir, plt)

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.5))
    for name, df in runs.items():
        style = "--" if name == "first" else "-"
        for label, col in POINTS:
            x, y = _xy(df, col)
            axes[0].plot(df.index, x, style, label=f"{label} ({name})")
            axes[1].plot(x, y, style, label=f"{label} ({name})")
    df = runs["second"]
    for t in np.linspace(df.index[0], df.index[-1], 9):
        row = df.iloc[int(np.searchsorted(df.index, t, side="left").clip(0, len(df) - 1))]
        xs = [row["balloon.centre.x"], row["load_bar.bottom.x"], row["package.bottom.x"], row["gondola.x"]]
        zs = [row["balloon.centre.z"], row["load_bar.bottom.z"], row["package.bottom.z"], row["gondola.z"]]
        axes[2].plot(xs, zs, "o-", ms=3, label=f"t = {t:.0f} s")
    axes[0].set_xlabel("time [s]")
    axes[0].set_ylabel("x from the float point [m]")
    axes[1].set_xlabel("x [m]")
    axes[1].set_ylabel("y [m]")
    axes[2].set_xlabel("x [m]")
    axes[2].set_ylabel("z from the float point [m]")
    axes[2].set_title("chain, second approximation", fontsize=9)
    axes[0].legend(fontsize=6)
    axes[2].legend(fontsize=6)
    fig.suptitle("Chain motion (balloon centre, load bar, package, gondola); dashed: first approximation")
    fig.tight_layout()
    paths.append(plot_dir / "balloon-chain.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(shapes), figsize=(3.2 * len(shapes), 5), sharey=True)
    for ax, m in zip(np.atleast_1d(axes), shapes):
        ax.axvline(0.0, color="0.8")
        if m["label"].startswith("bounce"):
            ax.annotate("", xy=(0, 20), xytext=(0, -20), arrowprops={"arrowstyle": "<->"})
            ax.plot(m["x"], m["depth_m"], "o-")
        else:
            ax.plot(m["x"], m["depth_m"], "o-")
        ax.set_xlim(-1.2, 1.2)
        ax.set_title(f"{m['label']}\n{m['frequency_hz']:.5g} Hz", fontsize=9)
        ax.set_xlabel("horizontal displacement (normalized)")
    np.atleast_1d(axes)[0].set_ylabel("depth below the balloon centre [m]")
    fig.suptitle("Mode shapes of the monolithic linear model (first approximation, balloon free)")
    fig.tight_layout()
    paths.append(plot_dir / "balloon-modes.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    return paths


def report(parameters: dict | None = None, stop_time: float | None = None, step: float | None = None,
           plot_dir: Path | None = None, runtime: str = "auto", as_json: bool = False) -> str:
    """The report's text (or JSON) and plots; see the module docstring."""
    runs = run(parameters, stop_time=120.0 if stop_time is None else stop_time, step=step, runtime=runtime)
    pk = peaks(runs)
    shapes = mode_shapes(parameters)
    paths = plots(runs, shapes, Path(plot_dir)) if plot_dir is not None else []
    runtime = runs["first"].attrs.get("runtime", runtime)  # what ran ("auto" resolved)
    if as_json:
        return json.dumps({"scenario": "balloon", "runtime": runtime, "stop_time": runs["first"].index[-1],
                           "peaks": pk, "mode_shapes": shapes, "plots": [str(p) for p in paths]},
                          allow_nan=False) + "\n"
    lines = ["Balloon gust response (1-cos gust 1 m/s x, 0.5 m/s y, 10-30 s; gondola rolled 2 mrad, spin 0.01 "
             f"rad/s), {runs['first'].index[-1]:g} s, step {step or STEP:g} s, runtime {runtime}",
             "first approximation: aero.reactions=0 (lift, added mass); second: aero.reactions=1 (all of ch. II)",
             "", f"{'peak':<40} {'first':>12} {'second':>12}"]
    for key in pk["first"]:
        lines.append(f"{key:<40} {pk['first'][key]:>12.4e} {pk['second'][key]:>12.4e}")
    lines += ["", "Mode shapes of the monolithic linear model (horizontal displacement of balloon, load bar, "
              "package, gondola):"]
    for m in shapes:
        lines.append(f"  {m['label']:<32} {m['frequency_hz']:.6g} Hz   " + "  ".join(f"{v:+.3f}" for v in m["x"]))
    if paths:
        lines += ["", *(f"wrote {p}" for p in paths)]
    return "\n".join(lines) + "\n"
