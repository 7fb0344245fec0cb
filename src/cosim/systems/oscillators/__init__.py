"""Signal-coupled oscillators: scenario ``oscillator-chain`` (this folder), units ``models/oscillators/``.

A small system of its own rather than a generic scenario: it has a monolithic linear model (below) and is
the SSP/libcosim interoperability case. Registers its monolithic modes with :mod:`cosim.describe.registry`.
"""

from ...describe.registry import register

SCENARIO = "oscillator-chain"


def matrix(parameters: dict | None = None, system=None):
    """State matrix of (x1, v1, x2, v2, s), s = x2 - x1 the coupling spring's extension (integrated by mass2):

    m1 x1'' = -k1 x1 - c1 x1' + kc s,  m2 x2'' = -k2 x2 - c2 x2' - kc s,  s' = x2' - x1'.
    s - (x2 - x1) is conserved: one zero eigenvalue (reported as rigid-body/drift)."""
    import numpy as np

    from ...analysis.modes import parameter_values
    from ...describe.scenario import load

    v = parameter_values(system if system is not None else load(SCENARIO), parameters)
    m1, k1, c1 = v["mass1.m"], v["mass1.k"], v["mass1.c"]
    m2, k2, c2, kc = v["mass2.m"], v["mass2.k"], v["mass2.c"], v["mass2.kc"]
    return np.array([[0, 1, 0, 0, 0],
                     [-k1 / m1, -c1 / m1, 0, 0, kc / m1],
                     [0, 0, 0, 1, 0],
                     [0, 0, -k2 / m2, -c2 / m2, -kc / m2],
                     [0, -1, 0, 1, 0]], float)


def linear_modes(parameters: dict | None = None, system=None, **_: object) -> list[dict]:
    """Modes of the monolithic linear model (eigenvalues of :func:`matrix`; ``system``: the scenario as loaded)."""
    import numpy as np

    from ...analysis.modes import modes_from_eigenvalues

    return modes_from_eigenvalues(np.linalg.eigvals(matrix(parameters, system)))


register(SCENARIO, modes=linear_modes)
