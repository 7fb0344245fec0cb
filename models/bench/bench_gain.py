"""Benchmark unit: trivial gain y = k * u (direct feedthrough, derived), used to measure master overhead."""

from cosim_units.form import FormUnit


class BenchGain(FormUnit):
    """Static gain with direct feedthrough; unitless. No states: a step only advances the time."""

    def declare(self, d) -> None:
        d.parameter("k", 1.0, "1", "gain")
        d.input("u", 0.0, "1", "input")
        d.output("y", "1", "output y = k * u")

    def outputs(self, v, m):
        return {"y": v.k * v.u}
