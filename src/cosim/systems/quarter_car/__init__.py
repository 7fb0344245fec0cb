"""The quarter car of Zhu & Liang: scenario ``quarter-car`` (this folder), units ``models/quarter_car/``,
monolithic reference (:mod:`.reference`), linear modes (:mod:`.modes`), first-order averaging
(:mod:`.averaging`). Registers its monolithic modes and the averaging analysis with :mod:`cosim.registry`."""

from ...registry import register

SCENARIO = "quarter-car"


def _modes(parameters: dict | None = None, **_: object) -> list[dict]:
    from .modes import linear_modes

    return linear_modes(parameters)


def _averaging():
    """The averaging module (report(), format_report()); imported on use (sympy)."""
    from . import averaging

    return averaging


register(SCENARIO, modes=_modes, averaging=_averaging)
