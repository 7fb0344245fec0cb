"""Monolithic linear modes of the quarter car, registered for ``cosim modes quarter-car``.

Linearized at the static equilibrium (hand derivation, as tests/test_quarter_car.py::hand_frequencies):
tangent stiffnesses k = k1 - 2 k2 delta + 3 k3 delta^2 at the static deflections delta_s, delta_u of
:mod:`.reference`, M = diag(Ms, Mu), K = [[ks, -ks], [-ks, ks + kt]], C likewise with cs, ct; damped
eigenvalues of beta^2 M + beta C + K (cosim.analysis.modal.damped_modes). The parameter values come from
the scenario and its FMUs (one source: the units' defaults, the scenario file, ``--set``).
"""

from __future__ import annotations

import numpy as np

from ...analysis import modal
from ...analysis.modes import modes_from_eigenvalues, parameter_values
from ...describe.scenario import load
from .reference import QuarterCarParams, deflections, linear_stiffness

SCENARIO = "quarter-car"
LABELS = ("bounce (sprung mass)", "wheel hop (unsprung mass)")


def params(parameters: dict | None = None, system=None) -> QuarterCarParams:
    """QuarterCarParams of the scenario (``system``: as loaded, e.g. the user's file of that name; default the
    built-in one) with ``parameters`` applied (values from the FMUs and the scenario)."""
    v = parameter_values(system if system is not None else load(SCENARIO), parameters)
    return QuarterCarParams(Ms=v["sprung.m"], Mu=v["unsprung.m"], ks1=v["suspension.k1"], ks2=v["suspension.k2"],
                            ks3=v["suspension.k3"], kt1=v["tire.k1"], kt2=v["tire.k2"], kt3=v["tire.k3"],
                            cs=v["suspension.c"], ct=v["tire.c"], A=v["road.amplitude"], f=v["road.frequency"],
                            g=v["sprung.g"])


def matrices(p: QuarterCarParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K of the model linearized at the static equilibrium (coordinates x_s, x_u)."""
    ds, du = deflections(p)
    ks = linear_stiffness(p.ks1, p.ks2, p.ks3, ds)
    kt = linear_stiffness(p.kt1, p.kt2, p.kt3, du)
    M = np.diag([p.Ms, p.Mu])
    K = np.array([[ks, -ks], [-ks, ks + kt]])
    C = np.array([[p.cs, -p.cs], [-p.cs, p.cs + p.ct]])
    return M, C, K


def linear_modes(parameters: dict | None = None, system=None) -> list[dict]:
    """Modes {frequency_hz, period_s, damping_ratio, label} of the linearized monolithic model."""
    M, C, K = matrices(params(parameters, system))
    dam = modal.damped_modes(M, C, K)
    order = np.argsort(np.abs(dam.eigenvalues))
    labels = [LABELS[i] if i < len(LABELS) else None for i in range(len(order))]
    return modes_from_eigenvalues(dam.eigenvalues[order], labels)
