"""Modes of the co-simulated balloon system, identified from free responses of the FMUs.

Small initial conditions (1e-3 rad swings, 1 m bounce) are run through the co-simulation; the sampled
outputs x_k (angles and body rates, or altitude and vertical velocity) are fitted with a linear map
x_{k+1} = A x_k by least squares (a sum of damped sinusoids: dynamic mode decomposition); the eigenvalues
mu of A give the continuous eigenvalues log(mu) / dt. With zero total horizontal momentum the body angles
alone form a closed linear system, so the free balloon's horizontal zero mode does not enter.
"""

from __future__ import annotations

import numpy as np

from ...analysis.settings import run_parameters
from .reference import mode

PITCH = ("load_bar.pitch", "package.pitch", "gondola.pitch")
RATE_Q = ("load_bar.q", "package.q", "gondola.q")


def fit_eigenvalues(samples: np.ndarray, dt: float) -> np.ndarray:
    """Continuous eigenvalues (1/s) of x_{k+1} = A x_k fitted to ``samples`` (rows = time)."""
    x0, x1 = samples[:-1].T, samples[1:].T
    a = x1 @ np.linalg.pinv(x0)
    lam = np.log(np.linalg.eigvals(a).astype(complex)) / dt
    return lam[np.argsort(np.abs(lam))]


def _run(parameters, stop_time, step, runtime, every, method=None, system=None):
    import cosim

    return cosim.simulate("balloon" if system is None else system, stop_time=stop_time, step=step,
                          parameters=parameters, runtime=runtime, progress=False, every=every, method=method)


def pendulation(held: bool = False, runtime: str = "auto", stop_time: float = 60.0, step: float = 0.01,
                sample: float = 0.05, pitch=(1e-3, -2e-3, 3e-3), parameters: dict | None = None,
                method=None, system=None) -> tuple[list[dict], object]:
    """Pendulation modes (x-z plane) from a free swing; returns (modes, results). ``parameters``: the
    user's settings, applied to the run (cosim.analysis.settings; the swing starts hinge-consistent for
    the cable lengths they give); aero reactions off unless they set them."""
    from . import chain_start, params

    user = dict(parameters or {})
    par = run_parameters(user, defaults={"aero.reactions": 0.0},
                         required={**chain_start(pitch=pitch, p=params(user, system)), "wind.kind": "constant",
                                   "balloon.held": 1.0 if held else 0.0})
    every = max(1, round(sample / step))
    df = _run(par, stop_time, step, runtime, every, method, system)
    x = df[list(PITCH) + list(RATE_Q)].to_numpy()
    dt = float(np.median(np.diff(df.index.to_numpy())))
    lam = fit_eigenvalues(x, dt)
    lam = sorted((v for v in lam if v.imag > 0), key=abs)
    tag = " (balloon held)" if held else ""
    return [mode(complex(v), f"pendulation x-z {k}{tag}") for k, v in enumerate(lam, start=1)], df


def bounce(runtime: str = "auto", stop_time: float = 200.0, step: float = 0.02, z0: float = 1.0,
           reactions: float = 0.0, parameters: dict | None = None, method=None, system=None
           ) -> tuple[dict, object]:
    """Bounce mode from a free vertical oscillation started z0 (m) above the float altitude (``parameters``:
    the user's settings, applied; ``reactions`` unless they set aero.reactions)."""
    required = {"balloon.z0": z0, "wind.kind": "constant"}
    for body in ("load_bar", "package", "gondola"):
        required[f"{body}.top_z0"] = z0  # from the chain's rest position
    par = run_parameters(parameters, defaults={"aero.reactions": reactions}, required=required)
    df = _run(par, stop_time, step, runtime, max(1, round(1.0 / step)), method, system)
    x = np.column_stack([df["balloon.z"].to_numpy() - df["balloon.z"].iloc[0] + z0, df["balloon.vz"].to_numpy()])
    dt = float(np.median(np.diff(df.index.to_numpy())))
    lam = [v for v in fit_eigenvalues(x, dt) if v.imag > 0]
    return mode(complex(lam[0]), "bounce"), df


def spin_decay(runtime: str = "auto", stop_time: float = 100.0, step: float = 0.01,
               rate0: float = 1e-5, parameters: dict | None = None, method=None, system=None
               ) -> tuple[dict, object]:
    """Spin decay of the second approximation (aero reactions on) from a free spin-down at ``rate0``
    (rad/s, low rotation Reynolds number, the regime of the linear model: (2-21, 2-22, 2-24, 2-25)): the
    slope of log(spin rate) against time gives the decay eigenvalue. The balloon spins with cable 1 (3-1),
    so its rate is ``load_bar.spin_rate``; every body starts at ``rate0`` (consistent with the spin lock;
    a free spin keeps it). ``parameters``: the user's settings."""
    spin = {f"{b}.r0": rate0 for b in ("load_bar", "package", "gondola")}
    par = run_parameters(parameters, required={"aero.reactions": 1.0, "wind.kind": "constant", **spin})
    df = _run(par, stop_time, step, runtime, max(1, round(1.0 / step)), method, system)
    rate = df["load_bar.spin_rate"].to_numpy()
    slope = float(np.polyfit(df.index.to_numpy(), np.log(rate), 1)[0])
    return mode(complex(slope, 0.0), "spin: spin decay (aerodynamic torques)"), df
