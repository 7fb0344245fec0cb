"""Hinge coupling cases: scenarios ``hinge-two-mass``, ``hinge-pitch``, ``hinge-chain`` (this folder), units
``models/hinge/``, monolithic references and ``cosim bench hinge`` (:mod:`.bench`). Registers the
two-mass case's monolithic modes and the ``bench`` command with :mod:`cosim.describe.registry`."""

from ...describe.registry import register


def two_mass_modes(parameters: dict | None = None, system=None, **_: object) -> list[dict]:
    """The joined mass (m_a + m_b) x'' + (c_a + c_b) x' + (k_a + k_b) x = 0 (one mode)."""
    import numpy as np

    from ...analysis.modes import modes_from_eigenvalues, parameter_values
    from ...describe.scenario import load

    v = parameter_values(system if system is not None else load("hinge-two-mass"), parameters)
    m, c, k = (v[f"a.{n}"] + v[f"b.{n}"] for n in ("m", "c_x", "k_x"))
    return modes_from_eigenvalues(np.roots([m, c, k]), ["joined masses"] * 2)


def _bench(**options) -> int:
    from .bench import STEPS, run_bench, run_pitch_bench

    run_bench(tuple(options.get("steps") or STEPS), drift_time=options.get("drift_time", 10.0),
              long_drift_min_step=0.0 if options.get("full") else 1e-3)
    if not options.get("no_pitch"):
        run_pitch_bench()
    return 0


register("hinge-two-mass", modes=two_mass_modes)
register("hinge", bench=_bench)

from ...run.invariants import energy_sum  # noqa: E402

# passive (springs, dampers, gravity, no forcing): the total energy of the bodies may only decrease
register("hinge-chain", energy=energy_sum(["top.energy", "mid.energy", "end.energy"], conservative=False))
register("hinge-two-mass", energy=energy_sum(["a.energy", "b.energy"], conservative=False))
