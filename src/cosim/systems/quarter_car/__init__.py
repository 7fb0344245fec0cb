"""The quarter car of Zhu & Liang: scenario ``quarter-car`` (this folder), units ``models/quarter_car/``,
monolithic reference (:mod:`.reference`), linear modes (:mod:`.modes`), first-order averaging
(:mod:`.averaging`). Registers its monolithic modes and the averaging analysis with :mod:`cosim.describe.registry`."""

from ...describe.registry import register

SCENARIO = "quarter-car"


def _modes(parameters: dict | None = None, system=None, **_: object) -> list[dict]:
    from .modes import linear_modes

    return linear_modes(parameters, system)


def _averaging():
    """The averaging module (report(), format_report()); imported on use (sympy)."""
    from . import averaging

    return averaging


def _tension_fraction(df, parameters: dict | None = None, **_: object) -> float:
    """Fraction of the recorded samples in which the polynomial tyre is in tension (tire.force > 0 N)."""
    import numpy as np  # the same count as averaging.tension_fraction, without importing sympy per worker

    return float(np.mean(df["tire.force"].to_numpy() > 0.0))


_tension_fraction.outputs = ["tire.force"]

register(SCENARIO, modes=_modes, averaging=_averaging, metrics={"tire_tension_fraction": _tension_fraction})


def _tire_tension(values: dict, parameters: dict | None = None, **_: object) -> list:
    """Modelling limit checked with every result: the polynomial tyre pulls the wheel to the road (tire.force
    > 0 N) at some communication points; a real wheel would lift off (``tire.liftoff = 1`` models that)."""
    import numpy as np

    from ...run.invariants import Check

    force = values["tire.force"]
    fraction = float(np.mean(force > 0.0)) if len(force) else 0.0
    return [Check("tire_tension", "tire", fraction, 0.0, "",
                  f"fraction of {len(force)} communication points with the polynomial tyre in tension "
                  "(tire.force > 0 N); a real wheel lifts off there (tire.liftoff = 1 models that)")]


_tire_tension.outputs = ["tire.force"]

register(SCENARIO, limits={"tire_tension": _tire_tension})
