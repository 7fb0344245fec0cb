"""Tractor-semitrailer road unit: road heights and rates under the three axles (Potts report, Ch. IV).

The front axle is at distance s0 + V t along the road, the rear axle L + N behind it and the trailer axle
L + R + P + Q behind it, so the rear axles see the front profile later by tau1 = (L + N) / V and
tau2 = (L + R + P + Q) / V. The delays are exact: each axle's height is evaluated analytically at its own
road position, G(t - tau) = h(s0 + V t - d), no delay line and no interpolation.

Profiles (``kind``, see cosim_units.roads): ``sine`` (amplitude, wavelength, phase), ``parabola`` (period,
amplitude, strip_width, concave), ``polynomial`` (coefficients, length, basis), ``table`` (table_file:
CSV distance, height in m; interpolation; periodic), ``iso8608`` (road_class A-H, seed, length,
n_waves) and ``bump`` (amplitude, bump_start, bump_length). ``fade_in`` > 0 (m) makes any profile start
flat at s = 0 and fade in smoothly (cosim_units.roads.FadeIn).
Defaults of the geometry: src/cosim/data/tractor-semitrailer.json.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from cosim_units.base import Unit
from cosim_units.roads import FadeIn, height_and_slope, make_road
from pythonfmu import Fmi2Causality, Fmi2Variability, String

AXLES = ("front", "rear", "trailer")


class TsRoad(Unit):
    """Road displacement G and rate dG/dt (m, m/s) at the front, rear and trailer axles; SI units."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.string_parameter("kind", "sine", "road profile",
                              ("sine", "parabola", "polynomial", "table", "iso8608", "bump"))
        self.parameter("speed", 20.0, "m/s", "vehicle speed V")
        self.parameter("s0", 0.0, "m", "road position of the front axle at t = 0")
        for name, value, text in (("L", 1.0, "front axle to tractor CG"), ("N", 3.5, "tractor CG to rear axle"),
                                  ("R", 4.0, "tractor CG to kingpin"), ("P", 5.0, "kingpin to trailer CG"),
                                  ("Q", 2.2, "trailer CG to trailer axle")):
            self.parameter(name, value, "m", f"{text} (horizontal)")
        self.parameter("amplitude", 0.01, "m", "sine amplitude / parabola mid-slab height")
        self.parameter("wavelength", 10.0, "m", "sine wavelength")
        self.parameter("phase", 0.0, "rad", "sine phase")
        self.parameter("period", 6.096, "m", "parabola period (tar strip to tar strip, report: 15-50 ft)")
        self.parameter("strip_width", 0.0, "m", "parabola: width of the flat tar strip")
        self.string_parameter("concave", "down", "parabola: 'down' raises the slab, 'up' sinks it", ("down", "up"))
        self._free_string("coefficients", "0", "polynomial coefficients c0, c1, ... (m), comma separated, "
                          "degree <= 49")
        self.parameter("length", 1000.0, "m", "period of the polynomial and ISO 8608 roads")
        self.string_parameter("basis", "power", "polynomial basis", ("power", "chebyshev"))
        self._free_string("table_file", "", "CSV file with columns distance (m), height (m)")
        self.string_parameter("interpolation", "linear", "table interpolation", ("linear", "pchip"))
        self.parameter("periodic", 0.0, "1", "table: 1 repeats the table, 0 holds the end heights")
        self.string_parameter("road_class", "C", "ISO 8608 road class", tuple("ABCDEFGH"))
        self.parameter("seed", 1.0, "1", "ISO 8608 random phase seed")
        self.parameter("n_waves", 0.0, "1", "ISO 8608 number of sinusoids (0: every harmonic of 1/length)")
        self.parameter("bump_start", 20.0, "m", "bump: road position where the bump starts")
        self.parameter("bump_length", 2.0, "m", "bump: length of the raised-cosine bump (height: amplitude)")
        self.parameter("fade_in", 0.0, "m", "length over which the profile fades in from flat at s = 0 (smooth "
                       "step; 0: none), so the vehicle starts at rest in its static position without a jolt")
        self.parameter("static", 0.0, "1", "1: rates output 0 (for a static equilibrium solve)", tunable=True)
        self._road = None
        self._cache_t = None
        self._g = np.zeros(3)
        self._gd = np.zeros(3)
        for k, axle in enumerate(AXLES):
            self.output(f"{axle}_z", "m", f"road height under the {axle} axle, positive up",
                        getter=lambda k=k: self._values()[0][k])
            self.output(f"{axle}_v", "m/s", f"rate of the road height under the {axle} axle",
                        getter=lambda k=k: self._values()[1][k])
            self.port(axle, "body", x=f"{axle}_z", v=f"{axle}_v")
        self.output("tau1", "s", "delay of the rear axle, (L + N) / V", getter=lambda: (self.L + self.N) / self.speed)
        self.output("tau2", "s", "delay of the trailer axle, (L + R + P + Q) / V",
                    getter=lambda: (self.L + self.R + self.P + self.Q) / self.speed)

    def _free_string(self, name: str, start: str, description: str) -> None:
        setattr(self, name, start)

        def setter(value: str) -> None:
            setattr(self, name, str(value))

        self.register_variable(String(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                      description=description, getter=lambda: getattr(self, name), setter=setter),
                               nested=False)

    def distances(self) -> np.ndarray:
        """Axle positions behind the front axle (m): 0, L + N, L + R + P + Q."""
        return np.array([0.0, self.L + self.N, self.L + self.R + self.P + self.Q])

    def make(self):
        """The road profile object of the current parameters (faded in over ``fade_in`` m from s = 0)."""
        road = self._make()
        return FadeIn(road, self.fade_in) if self.fade_in > 0.0 else road

    def _make(self):
        kind = self.kind
        if kind == "bump":
            return make_road("bump", amplitude=self.amplitude, length=self.bump_length, start=self.bump_start)
        if kind == "sine":
            return make_road("sine", amplitude=self.amplitude, wavelength=self.wavelength, phase=self.phase)
        if kind == "parabola":
            return make_road("parabola", period=self.period, amplitude=self.amplitude,
                             strip_width=self.strip_width, concave=self.concave)
        if kind == "polynomial":
            coef = [float(c) for c in self.coefficients.replace(";", ",").split(",") if c.strip()]
            return make_road("polynomial", coefficients=coef, length=self.length, basis=self.basis)
        if kind == "table":
            if not self.table_file:
                raise ValueError("road kind 'table' needs the table_file parameter (CSV: distance, height in m)")
            return make_road("table", path=self.table_file, interpolation=self.interpolation,
                             periodic=bool(self.periodic))
        n = int(round(self.n_waves))
        return make_road("iso8608", road_class=self.road_class, seed=int(round(self.seed)), length=self.length,
                         n_waves=n if n > 0 else None)

    def _values(self) -> tuple[np.ndarray, np.ndarray]:
        if self._road is None:
            self._road = self.make()
            self._cache_t = None
        if self._cache_t != self.time:
            s = self.s0 + self.speed * self.time - self.distances()
            g, slope = height_and_slope(self._road, s)
            self._g = np.asarray(g, float)
            self._gd = self.speed * np.asarray(slope, float)
            self._cache_t = self.time
        return self._g, (0.0 * self._gd if self.static else self._gd)

    def initialize(self) -> None:
        if not self.speed > 0.0:
            raise ValueError(f"speed must be > 0 m/s, got {self.speed}")
        self._road = self.make()
        self._cache_t = None

    def step(self, t: float, h: float) -> None:
        """Nothing to integrate: the profile is evaluated at the unit's time."""
