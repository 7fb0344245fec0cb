"""Benchmark unit: trivial gain y = k * u (direct feedthrough), used to measure master overhead."""

from typing import Any

from cosim_units.base import Unit


class BenchGain(Unit):
    """Static gain with direct feedthrough; unitless. Does no work in ``step``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("k", 1.0, "1", "gain")
        self.input("u", 0.0, "1", "input")
        self.output("y", "1", "output y = k * u", getter=lambda: self.k * self.u, depends=["u"])

    def step(self, t: float, h: float) -> None:
        pass
