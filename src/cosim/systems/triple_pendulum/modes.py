"""Linear modes of the *co-simulated* triple pendulum, identified through the FMUs.

Six free responses from the hanging equilibrium, each with one initial angle or rate perturbed (the
scenario aliases ``pendulum.theta<i>`` / ``pendulum.omega<i>``, so the hinge points start consistent),
run by the real master with the scenario's FMUs; the link angles and rates are sampled at every
communication point and the discrete transition matrix over one macro step is fitted by least squares
(dynamic mode decomposition, :func:`cosim.analysis.linearize.fit_transition`). The continuous eigenvalues
are log(mu) / H. For a linear system this is exact up to the co-simulation's own error; the amplitude
(1e-4 rad by default) keeps the nonlinear frequency shift (about theta^2 / 16, relative) below 1e-9.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...analysis.linearize import IdentifiedModes, fit_transition, modes_from_transition
from ...describe.scenario import load
from ...run.execution import Execution
from . import ANGLES, OMEGA, RATES, SCENARIO, THETA, initial
from .reference import MODE_LABELS


def free_responses(step: float | None = None, duration: float = 2.0, amplitude: float = 1e-4,
                   runtime: str = "auto", parameters: dict | None = None, system=None):
    """One co-simulated free response per perturbed initial angle / rate; returns (runs, states)."""
    system = system if system is not None else load(SCENARIO)
    states = [*THETA, *OMEGA]
    runs = []
    for name in (*ANGLES, *RATES):
        par = {**initial(), **(parameters or {})}
        par[name] = par.get(name, 0.0) + amplitude * (1.0 if name in ANGLES else 3.0)
        with Execution(system, stop_time=duration, step=step, parameters=par, outputs=states,
                       runtime=runtime) as ex:
            ex.initialize()
            ex.run()
            runs.append(ex.result())
    return runs, states


def identify(step: float | None = None, duration: float = 2.0, amplitude: float = 1e-4, runtime: str = "auto",
             parameters: dict | None = None, system=None) -> IdentifiedModes:
    """Modes of the co-simulated chain (see the module docstring)."""
    runs, states = free_responses(step, duration, amplitude, runtime, parameters, system)
    A, interval, res = fit_transition(runs, states)
    modes = modes_from_transition(A, interval, states, positions=[0, 1, 2])
    return dataclasses.replace(modes, residual=res)


def cosim_modes(step: float | None = None, runtime: str = "auto", **kwargs) -> list[dict]:
    """Identified modes as dicts ``{"frequency_hz", "period_s", "damping_ratio", "label"}`` (sorted by
    frequency; ``shape``: the angle components, largest 1, theta_1 > 0)."""
    ident = identify(step=step, runtime=runtime, **kwargs)
    out = []
    for j, beta in enumerate(ident.eigenvalues):
        shape = np.real_if_close(ident.shapes[:3, j], tol=1e6)
        shape = np.real(shape) * (1.0 if np.real(shape[0]) >= 0 else -1.0)
        label = MODE_LABELS[j] if j < len(MODE_LABELS) else f"mode {j + 1}"
        out.append({"frequency_hz": float(beta.imag / (2 * np.pi)), "period_s": float(2 * np.pi / beta.imag),
                    "damping_ratio": float(ident.damping_ratio[j]), "label": label,
                    "omega_rad_s": float(beta.imag), "shape": [float(s) for s in shape]})
    return out
