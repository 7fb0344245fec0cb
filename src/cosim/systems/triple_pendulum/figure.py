"""Figure of docs/models/triple-pendulum.md: ``python -m cosim.systems.triple_pendulum.figure [OUT.png]``.

(a) link angles from 1 rad, co-simulated (native FMUs, default step) over the monolithic reference;
(b) co-simulation error relative to the amplitude, from 0.01 rad and from 1 rad; (c) the paper's model
(34)-(39) against the correct chain from the paper's initial condition theta_1 = 0.01 rad; (d) the three
linear mode shapes (correct model) with the co-simulated ones.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import THETA, initial
from . import reference as ref


def make_figure(out: Path, runtime: str = "native") -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import cosim

    from .modes import cosim_modes

    fig, axs = plt.subplots(2, 2, figsize=(12, 8))
    numbers = {}
    errors = {}
    for theta1 in (0.01, 1.0):
        df = cosim.simulate("triple-pendulum", parameters=initial((theta1, 0, 0)), runtime=runtime)
        t = df.index.to_numpy(float)
        _, q, _ = ref.simulate((theta1, 0, 0), t_eval=t)
        co = df[list(THETA)].to_numpy(float).T
        amp = np.max(np.abs(q))
        errors[theta1] = (t, np.max(np.abs(co - q), axis=0) / amp)
        numbers[theta1] = float(np.max(errors[theta1][1]))
        if theta1 == 1.0:
            for i in range(3):
                axs[0, 0].plot(t, q[i], color=f"C{i}", lw=2.5, alpha=0.35)
                axs[0, 0].plot(t, co[i], color=f"C{i}", lw=0.9, ls="--", label=f"theta{i + 1} co-simulated")
    axs[0, 0].set(title="from theta1 = 1 rad: co-simulation (dashed) over the reference", xlabel="t (s)",
                  ylabel="angle (rad)")
    axs[0, 0].legend(fontsize=8)
    for theta1, (t, e) in errors.items():
        axs[0, 1].semilogy(t[1:], np.maximum(e[1:], 1e-16), label=f"theta1(0) = {theta1} rad")
    axs[0, 1].axhline(1e-4, color="k", ls=":", label="1e-4 requirement")
    axs[0, 1].set(title="co-simulation error / amplitude (H = 5 ms)", xlabel="t (s)", ylabel="max_i |error|")
    axs[0, 1].legend(fontsize=8)
    tt = np.linspace(0, 10, 2001)
    _, u = ref.paper_simulate(t_eval=tt)
    _, q, _ = ref.simulate((0.01, 0, 0), t_eval=tt)
    axs[1, 0].plot(tt, u[0], color="C3", lw=0.9, label="paper (34)-(39): theta1")
    axs[1, 0].plot(tt, q[0], color="C0", lw=1.2, label="correct chain: theta1")
    axs[1, 0].set(title="from theta1 = 0.01 rad: the paper's model grows, the pendulum does not",
                  xlabel="t (s)", ylabel="theta1 (rad)")
    axs[1, 0].legend(fontsize=8)
    lm = ref.modes()
    cm = cosim_modes(runtime=runtime)
    for j, (a, b) in enumerate(zip(lm, cm)):
        th = np.array(a["shape"]) * 0.25
        x = np.r_[0, np.cumsum(np.sin(th))] + 2.5 * j
        y = np.r_[0, -np.cumsum(np.cos(th))]
        axs[1, 1].plot(x, y, "o-", color=f"C{j}", lw=2, label=f"{a['frequency_hz']:.6f} Hz (co-sim "
                       f"{b['frequency_hz']:.6f})")
        thb = np.array(b["shape"]) * 0.25
        axs[1, 1].plot(np.r_[0, np.cumsum(np.sin(thb))] + 2.5 * j, np.r_[0, -np.cumsum(np.cos(thb))], "k+",
                       ms=12)
        axs[1, 1].plot([2.5 * j] * 2, [0, -3.2], color="0.7", lw=0.5)
    axs[1, 1].set(title="linear mode shapes (+: identified from the co-simulation)", aspect="equal",
                  xticks=[], ylabel="z (m)")
    axs[1, 1].legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return numbers


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else Path("docs/models/triple-pendulum.png")
    print(out, make_figure(out))


if __name__ == "__main__":
    main()
