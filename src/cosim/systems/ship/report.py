"""``cosim report ship``: (1) free decay and the 2:1 energy exchange, the co-simulated energy model (30a, b)
beside the modulation equations (16); (2) the third-order model (34a, b) of the box barge, co-simulated beside
solve_ivp of the derived and of the printed equations; (3) the Taylor model's self-sustained orbit
(c2 violating (25c)) beside the energy model from the same start; (4) the six-DOF model (36a-f) of the
barge, co-simulated beside solve_ivp of the derived and of the printed equations. Plots (``plot_dir``):
``ship-free-decay.png``, ``ship-cubic.png``, ``ship-orbit.png``, ``ship-six-dof.png``.

Settings (``--set``) are the coefficients of scenario ``ship`` ((29a-c)) and ``ship.roll0``, ``ship.pitch0``:
they reach the co-simulations, the modulation equations and the Taylor coefficients (31a-e) alike. Part (2)
runs scenario ``ship-cubic``, part (4) ``ship-six-dof``, at their defaults (the barge of :mod:`.hull`).
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np

from . import cubic, six_dof
from . import modulation as sm

FIELDS = {f.name for f in fields(sm.Energy)}


def _settings(parameters: dict | None) -> tuple[sm.Energy, float, float]:
    from ...errors import UserError

    energy, start = {}, {"roll0": 0.01, "pitch0": 0.1}
    for name, value in (parameters or {}).items():
        key = name.split(".", 1)[1] if name.startswith("ship.") else name
        if key in FIELDS:
            energy[key] = float(value)
        elif key in start:
            start[key] = float(value)
        else:
            raise UserError(f"report ship: setting {name!r} is not used by the report; it takes the coefficients of "
                            f"(29a-c) ({', '.join(sorted(FIELDS))}) and ship.roll0, ship.pitch0")
    return sm.Energy(**energy), start["roll0"], start["pitch0"]


def barge(stop_time: float = 200.0, step: float | None = None, runtime: str = "auto") -> dict:
    """Scenario ``ship-cubic`` against the derived and the printed (34) (monolithic): max error / amplitude."""
    import cosim

    df = cosim.simulate("ship-cubic", stop_time=stop_time, step=step, progress=False, runtime=runtime)
    t = df.index.values
    c = cubic.unit_defaults()
    y0 = (float(df["ship.roll"].iloc[0]), float(df["ship.pitch"].iloc[0]), 0.0, 0.0)
    out: dict = {"df": df}
    for label, printed in (("derived", False), ("printed", True)):
        ref = cubic.reference(c, t, y0, printed=printed)
        out[label] = ref
        for k in ("roll", "pitch"):
            out[f"{k}_error_vs_{label}"] = float(np.max(np.abs(df[f"ship.{k}"].values - ref[k]))
                                                 / np.max(np.abs(ref[k])))
    for k in ("roll", "pitch"):
        out[f"{k}_printed_vs_derived"] = float(np.max(np.abs(out["printed"][k] - out["derived"][k]))
                                               / np.max(np.abs(out["derived"][k])))
    e = df["ship.energy"].values
    out["energy_start"], out["energy_end"] = float(e[0]), float(e[-1])
    out["energy_increase_max"] = float(np.max(np.diff(e)))
    return out


def six_dof_barge(step: float | None = None, runtime: str = "auto") -> dict:
    """Scenario ``ship-six-dof`` against the derived and the printed (36) (monolithic): the largest error over
    the twelve states, each over its amplitude, and the printed equations' heave and roll differences."""
    import cosim

    df = cosim.simulate("ship-six-dof", step=step, progress=False, runtime=runtime)
    t = df.index.values
    y0 = [float(df[f"ship.{k}"].iloc[0]) for k in six_dof.STATES]
    out: dict = {"df": df}
    for label, printed in (("derived", False), ("printed", True)):
        out[label] = six_dof.reference(six_dof.unit_defaults(), t, y0, printed=printed)
    rel = lambda a, b: float(np.max(np.abs(a - b)) / np.max(np.abs(b)))  # noqa: E731
    out["max_error_vs_derived"] = max(rel(df[f"ship.{k}"].values, out["derived"][k]) for k in six_dof.STATES)
    for k in ("z", "roll"):
        out[f"{k}_printed_vs_derived"] = rel(out["printed"][k], out["derived"][k])
    out["energy_increase_max"] = float(np.max(np.diff(df["ship.energy"].values)))
    return out


def _plots(decay: dict, tc: sm.Taylor, bar: dict, orbit: dict | None, six: dict, plot_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    df, mod = decay["df"], decay["mod"]
    t = df.index.values
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ax[0].plot(t, df["ship.roll"], lw=0.5, label="roll, co-simulation (30a)")
    ax[0].plot(mod["time"], mod["a1"], "r", label="a1, modulation (16)")
    ax[1].plot(t, df["ship.pitch"], lw=0.5, label="pitch, co-simulation (30b)")
    ax[1].plot(mod["time"], mod["a2"], "r", label="a2, modulation (16)")
    ax[2].plot(t, df["ship.energy"], label="E = T + V (29a, b)")
    for a, lab in zip(ax, ("roll [rad]", "pitch [rad]", "energy [J]")):
        a.set_ylabel(lab)
        a.legend(loc="upper right", fontsize=8)
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("time [s]")
    fig.suptitle("free decay: the 2:1 exchange from pitch to roll (scenario ship)")
    fig.tight_layout()
    paths.append(plot_dir / "ship-free-decay.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    bdf = bar["df"]
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for a, k in zip(ax, ("roll", "pitch")):
        a.plot(bar["derived"]["time"], bar["derived"][k], lw=2.5, alpha=0.35, label=f"{k}, solve_ivp of derived (34)")
        a.plot(bar["printed"]["time"], bar["printed"][k], ":", lw=1, label=f"{k}, solve_ivp of printed (34)")
        a.plot(bdf.index.values, bdf[f"ship.{k}"], "--", lw=0.8, label=f"{k}, co-simulation")
        a.set_ylabel(f"{k} [rad]")
        a.legend(loc="upper right", fontsize=8)
        a.grid(alpha=0.3)
    ax[2].plot(bdf.index.values, bdf["ship.energy"], label="E = T + V (33a, b)")
    ax[2].set_ylabel("energy [J]")
    ax[2].set_yscale("log")
    ax[2].legend(fontsize=8)
    ax[-1].set_xlabel("time [s]")
    fig.suptitle("third-order model (34), box barge (scenario ship-cubic): free decay")
    fig.tight_layout()
    paths.append(plot_dir / "ship-cubic.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    if orbit is not None:
        fig, ax = plt.subplots(figsize=(9, 4.5))
        styles = {"taylor_on": ("k", "Taylor (9), c2 = 0.5: on the orbit"),
                  "taylor_above": ("r", "Taylor (9): 5 % above"), "taylor_below": ("b", "Taylor (9): 5 % below"),
                  "energy_above": ("g", "energy model (30): 5 % above")}
        for key, (col, lab) in styles.items():
            tt, env = orbit["runs"][key]
            ax.plot(tt, env, col, lw=1, label=lab)
        ax.axhline(orbit["a1_modulation"], color="0.5", ls=":", label="a1 of the steady state of (19)")
        ax.set(xlabel="time [s]", ylabel="roll amplitude [rad]", yscale="log", ylim=(1e-4, 1.0),
               title="self-sustained orbit of the Taylor model in calm water; the energy model decays")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        paths.append(plot_dir / "ship-orbit.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)

    sdf = six["df"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for ax, (k, lab) in zip(axes.flat, (("z", "heave z [m]"), ("roll", "roll [rad]"), ("pitch", "pitch [rad]"),
                                        ("yaw", "yaw [rad]"))):
        ax.plot(six["derived"]["time"], six["derived"][k], lw=2.5, alpha=0.35, label="solve_ivp of derived (36)")
        ax.plot(six["printed"]["time"], six["printed"][k], ":", lw=1, label="solve_ivp of printed (36)")
        ax.plot(sdf.index.values, sdf[f"ship.{k}"], "--", lw=0.8, label="co-simulation")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("six degrees of freedom to second order (36a-f), box barge (scenario ship-six-dof)")
    fig.tight_layout()
    paths.append(plot_dir / "ship-six-dof.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def report(parameters: dict | None = None, stop_time: float | None = None, step: float | None = None,
           plot_dir: Path | None = None, runtime: str = "auto", as_json: bool = False, orbit: bool = True,
           orbit_iterations: int = 20) -> str:
    """The three parts; ``stop_time`` (s) is the free decay's (default 400), ``step`` (s) every co-simulation's."""
    energy, roll0, pitch0 = _settings(parameters)
    tc = sm.taylor_from_energy(energy)
    st = 400.0 if stop_time is None else float(stop_time)
    dt = 0.05 if step is None else float(step)
    decay = sm.free_decay(stop_time=st, step=dt, roll0=roll0, pitch0=pitch0, runtime=runtime, energy=energy,
                          with_result=True)
    bar = barge(step=step, runtime=runtime)
    six = six_dof_barge(step=step, runtime=runtime)
    orb = None
    if orbit:
        tay = tc.with_(c2=0.5)
        found = sm.find_periodic_orbit(tay, iterations=orbit_iterations)
        orb = sm.self_sustained(orbit=found, step=dt, runtime=runtime, energy=energy, with_results=True)
    paths = _plots(decay, tc, bar, orb, six, Path(plot_dir)) if plot_dir is not None else []
    scalars = lambda d: {k: v for k, v in d.items() if isinstance(v, (int, float, bool))}  # noqa: E731
    doc = {"scenario": "ship", "runtime": runtime, "stop_time": st, "step": dt, "settings": dict(parameters or {}),
           "free_decay": scalars(decay), "barge": scalars(bar), "orbit": scalars(orb) if orb else None,
           "six_dof": scalars(six),
           "plots": [str(p) for p in paths]}
    if as_json:
        return json.dumps(doc) + "\n"
    d, b = doc["free_decay"], doc["barge"]
    lines = [f"ship report (runtime {runtime}, step {dt:g} s)",
             f"1. free decay, scenario ship, {st:g} s from pitch {pitch0:g} rad, roll {roll0:g} rad:",
             f"   peak roll amplitude  co-simulation {d['peak_roll_direct']:.5f} rad at {d['peak_time_direct']:.2f} s,"
             f"  modulation (16) {d['peak_roll_modulation']:.5f} rad at {d['peak_time_modulation']:.2f} s",
             f"   energy {d['energy_start']:.6g} J -> {d['energy_end']:.6g} J, largest step increase "
             f"{d['energy_increase_max']:.3g} J",
             "2. third-order model (34), box barge (scenario ship-cubic, 200 s), max error / amplitude:",
             f"   co-simulation vs solve_ivp of derived (34): roll {b['roll_error_vs_derived']:.2e}, "
             f"pitch {b['pitch_error_vs_derived']:.2e}",
             f"   co-simulation vs solve_ivp of printed (34): roll {b['roll_error_vs_printed']:.2e}, "
             f"pitch {b['pitch_error_vs_printed']:.2e}",
             f"   printed vs derived (34) (the print's typos; I9 = 0 for the barge): roll "
             f"{b['roll_printed_vs_derived']:.2e}, pitch {b['pitch_printed_vs_derived']:.2e}",
             f"   energy {b['energy_start']:.6g} J -> {b['energy_end']:.6g} J, largest step increase "
             f"{b['energy_increase_max']:.3g} J"]
    if orb:
        o = doc["orbit"]
        lines += ["3. Taylor model (9) with c2 = 0.5 1/s (violating (25c)) against the energy model:",
                  f"   steady state of (19): a1 {o['a1_modulation']:.6f} rad, a2 {o['a2_modulation']:.6f} rad; "
                  f"orbit of (9) (monolithic, bisection): roll {o['roll']:.6f}, pitch {o['pitch']:.6f} rad",
                  f"   co-simulated Taylor model on the orbit: roll {o['taylor_on_roll_start']:.5f} -> "
                  f"{o['taylor_on_roll_at_1000s']:.5f} rad at 1000 s (self-sustained in calm water)",
                  f"   5 % above: max {o['taylor_above_roll_max']:.3g} rad (grows); 5 % below: "
                  f"{o['taylor_below_roll_end']:.2e} rad at the end (decays)",
                  f"   energy model from 5 % above: roll {o['energy_above_roll_end']:.2e} rad at the end, largest "
                  f"energy step increase {o['energy_above_max_increase']:.3g} J"]
    x = doc["six_dof"]
    lines += ["4. six-DOF model (36), box barge (scenario ship-six-dof, 100 s):",
              f"   co-simulation vs solve_ivp of derived (36): largest error / amplitude over the 12 states "
              f"{x['max_error_vs_derived']:.2e}; energy's largest step increase {x['energy_increase_max']:.3g} J",
              f"   printed vs derived (36) (the print's typos): heave {x['z_printed_vs_derived']:.2e}, roll "
              f"{x['roll_printed_vs_derived']:.2e} of the amplitude"]
    lines += [f"plots: {', '.join(doc['plots'])}" if paths else "plots: none"]
    return "\n".join(lines) + "\n"
