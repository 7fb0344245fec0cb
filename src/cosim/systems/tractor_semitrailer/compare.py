"""Linear against nonlinear answers of the tractor-semitrailer: the report's stated aim (Potts, Ch. IV) "to
gauge the inaccuracies present in a linear analysis", by its two measures, the maximum deviation error and
the (root) mean square error, per output. Used by ``cosim report tractor-semitrailer --set ...``: when a
setting switches on a nonlinearity (an element option of cosim_units/suspension.py, the tyre enveloping
road.contact_length, the exact kinematics tractor/trailer.kinematics = nonlinear) the same drive is
co-simulated twice, with and without those settings. SI units.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from . import elements

#: Outputs compared (scenario outputs) and the ones plotted.
COMPARED = ("tractor.z", "tractor.pitch", "trailer.z", "trailer.pitch", "front_axle.z", "rear_axle.z",
            "trailer_axle.z", "front_tire.force", "rear_tire.force", "trailer_tire.force")
PLOTTED = ("tractor.z", "tractor.pitch", "front_axle.z", "front_tire.force")
UNITS = {c: "rad" if c.endswith("pitch") else "N" if c.endswith("force") else "m" for c in COMPARED}
_OFF = {"spring": "linear", "damper": "linear", "bump_stiffness": 0.0, "friction": 0.0, "liftoff": 0.0}


def nonlinear_keys(settings: dict) -> list[str]:
    """The settings that switch a nonlinearity on (value other than the linear default)."""
    keys = []
    for key, value in settings.items():
        comp, _, name = key.partition(".")
        if comp in elements.ELEMENTS and name in _OFF and str(value) not in (str(_OFF[name]), "0", "0.0"):
            keys.append(key)
        elif key == "road.contact_length" and float(value) > 0.0:
            keys.append(key)
        elif comp in ("tractor", "trailer") and name == "kinematics" and value == "nonlinear":
            keys.append(key)
    return keys


def with_preloads(settings: dict, p) -> tuple[dict, list[str]]:
    """Settings with ``<tyre or suspension>.preload`` = its static load for every element set to lift off
    without a preload of its own (elements.static_element_loads), and the lines saying so."""
    out, notes = dict(settings), []
    loads = elements.static_element_loads(p)
    for name in elements.ELEMENTS:
        if float(settings.get(f"{name}.liftoff", 0.0)) > 0.5 and f"{name}.preload" not in settings:
            out[f"{name}.preload"] = float(loads[name])
            notes.append(f"{name}.preload = {loads[name]:.6g} N (static load from the masses and geometry, g = 9.81)")
    return out, notes


def linear_settings(settings: dict) -> dict:
    """The settings without the nonlinear switches (and their now unused companions)."""
    drop = set(nonlinear_keys(settings))
    return {k: v for k, v in settings.items() if k not in drop}


@dataclasses.dataclass
class Comparison:
    """Per output: peak |nonlinear|, maximum deviation error, RMS error (absolute, units of the output)."""

    linear: pd.DataFrame
    nonlinear: pd.DataFrame
    table: pd.DataFrame


def compare(linear: pd.DataFrame, nonlinear: pd.DataFrame, settle: float = 0.0) -> Comparison:
    """Maximum deviation and RMS error of the linear answer against the nonlinear one over t >= settle."""
    t = nonlinear.index.to_numpy(float)
    sel = t >= settle - 1e-12
    rows = []
    for c in COMPARED:
        a, b = linear[c].to_numpy(float)[sel], nonlinear[c].to_numpy(float)[sel]
        peak = float(np.max(np.abs(b)))
        dev = float(np.max(np.abs(a - b)))
        rms = float(np.sqrt(np.mean((a - b) ** 2)))
        rows.append({"output": c, "unit": UNITS[c], "peak nonlinear": peak, "peak linear": float(np.max(np.abs(a))),
                     "max deviation": dev, "RMS error": rms, "max dev / peak": dev / peak if peak > 0 else 0.0})
    return Comparison(linear, nonlinear, pd.DataFrame(rows))


def step_change(fine: pd.DataFrame, coarse: pd.DataFrame) -> dict[str, float]:
    """Largest change of each output (relative to its peak) from the run at the step to the run at half of it,
    at the coarse run's times: the report's test of a stepwise solution (Ch. IV: halve the step until the
    curves stop changing)."""
    out = {}
    t = coarse.index.to_numpy(float)
    for c in COMPARED:
        a = coarse[c].to_numpy(float)
        b = np.interp(t, fine.index.to_numpy(float), fine[c].to_numpy(float))
        peak = float(np.max(np.abs(b)))
        out[c] = float(np.max(np.abs(a - b))) / peak if peak > 0 else 0.0
    return out


def lines(cmp: Comparison, keys: list[str], notes: list[str], steps: dict[str, float] | None = None,
          step: float | None = None) -> list[str]:
    """The report's section: settings, preloads filled in, the error table, the step-halving check."""
    out = ["", "LINEAR AGAINST NONLINEAR (Potts Ch. IV: the error of the linear analysis; same drive and step, "
           "whole run)", "  nonlinear settings: " + ", ".join(keys)]
    out += [f"  {n}" for n in notes]
    out.append(f"  {'output':18s} {'unit':>4s} {'peak nonlin.':>13s} {'peak linear':>13s} {'max deviation':>14s} "
               f"{'RMS error':>12s} {'dev/peak':>9s}")
    for r in cmp.table.itertuples(index=False):
        out.append(f"  {r[0]:18s} {r[1]:>4s} {r[2]:13.5g} {r[3]:13.5g} {r[4]:14.5g} {r[5]:12.5g} {r[6]:9.3f}")
    if steps is not None:
        worst = max(steps, key=steps.get)
        smallest = float(cmp.table["max dev / peak"].min())
        verdict = "below" if steps[worst] < smallest else "NOT below (refine the step before reading the table)"
        out.append(f"  step check: the nonlinear run at half the step ({step / 2:g} s) changes the outputs by at most "
                   f"{steps[worst]:.2e} of their peaks ({worst}), {verdict} the smallest linearization error of "
                   f"the table ({smallest:.2e})")
    return out


def plot(cmp: Comparison, path: Path, title: str, floor: float | None = None) -> Path:
    """Linear and nonlinear time histories of PLOTTED; ``floor`` (N): the front tyre's lift-off force."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(PLOTTED), 1, figsize=(8, 7.5), sharex=True)
    t = cmp.nonlinear.index.to_numpy(float)
    for ax, c in zip(axes, PLOTTED):
        scale = 1e-3 if c.endswith("force") else 1.0
        ax.plot(cmp.linear.index, cmp.linear[c] * scale, lw=1.0, label="linear")
        ax.plot(t, cmp.nonlinear[c] * scale, lw=1.0, ls="--", label="nonlinear")
        ax.set_ylabel(f"{c}\n[{'kN' if scale != 1.0 else UNITS[c]}]", fontsize=8)
        if c == "front_tire.force" and floor is not None:
            ax.axhline(floor * scale, color="k", lw=0.6, ls=":", label="lift-off (-static load)")
            ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title("\n".join(textwrap.wrap(title, 95)), fontsize=9)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
