"""Tractor-semitrailer road unit: road heights and rates under the three axles (Potts report, Ch. IV).

The front axle is at distance s0 + V t along the road, the rear axle L + N behind it and the trailer axle
L + R + P + Q behind it, so the rear axles see the front profile later by tau1 = (L + N) / V and
tau2 = (L + R + P + Q) / V (nomenclature, corrected). The delays are exact: each axle's height is evaluated
analytically at its own road position, G(t - tau) = h(s0 + V t - d), no delay line and no interpolation.

Profiles (``kind``, the road functions of cosim_units.roads): ``sine`` (amplitude, wavelength, phase),
``parabola`` (period, amplitude, strip_width, concave), ``polynomial`` (coefficients, length, basis),
``table`` (table_file: CSV distance, height in m, read at initialization, relative paths from the FMU's
resources; interpolation; periodic), ``iso8608`` (road_class A-H, seed, length, n_waves; SplitMix64
phases; tabulated at initialization by inverse FFT on a periodic grid of 16 nodes per shortest wave, 1.5 cm
for length 1000 m, and interpolated by quintic Hermite) and ``bump`` (amplitude, bump_start, bump_length).
``fade_in`` > 0 (m) makes any profile start flat at s = 0 and fade in smoothly.

Tyre enveloping (the "smoothing of the bumps due to the finite tire dimensions" of Ch. IV; assumption 6
applies the road at the centre of the contact patch): ``contact_length`` l > 0 (m) replaces the point
follower by the moving average of the profile over the contact patch, (1/l) int_{s-l/2}^{s+l/2} h(u) du.
The height is that average by the trapezoidal rule on ENVELOPE_POINTS = 5 points with the Euler-Maclaurin end
correction -(l/4)^2/12 (h'(s+l/2) - h'(s-l/2)) (the slopes come with the heights at no cost): fourth order in
l/4. The rate is the exact time derivative of the average, V (h(s+l/2) - h(s-l/2)) / l. On a sine of
wavenumber k the average is the factor sin(k l/2) / (k l/2) times the sine. Cost: the choice of profile, the
fade-in and the point contact (l = 0, the default) are static conditions, so both runtimes compute only the
chosen profile, at the centre point only for a point contact (cosim_units.pycode: specialisation).
Defaults of the geometry and amplitude: cosim_units/data/tractor-semitrailer.json.
"""

from __future__ import annotations

from cosim_units import roads
from cosim_units.datafiles import tractor_semitrailer as data
from cosim_units.form import FormUnit, NoStates

AXLES = ("front", "rear", "trailer")
KINDS = ("sine", "parabola", "polynomial", "table", "iso8608", "bump")
ENVELOPE_POINTS = 5  # odd: the middle point is the point follower of contact_length = 0


class TsRoad(FormUnit):
    """Road displacement G and rate dG/dt (m, m/s) at the front, rear and trailer axles; SI units."""

    def declare(self, d) -> None:
        d.choice("kind", "sine", KINDS, "road profile")
        d.parameter("speed", 20.0, "m/s", "vehicle speed V", positive=True)
        d.parameter("s0", 0.0, "m", "road position of the front axle at t = 0")
        for name, text in (("L", "front axle to tractor CG"), ("N", "tractor CG to rear axle"),
                           ("R", "tractor CG to kingpin"), ("P", "kingpin to trailer CG"),
                           ("Q", "trailer CG to trailer axle")):
            d.parameter(name, data(name), "m", f"{text} (horizontal)", min=0.0)
        d.parameter("amplitude", data("road_amplitude"), "m", "sine amplitude / parabola mid-slab height / bump height")
        d.parameter("wavelength", 10.0, "m", "sine wavelength", positive=True)
        d.parameter("phase", 0.0, "rad", "sine phase")
        d.parameter("period", 6.096, "m", "parabola period (tar strip to tar strip, report: 15-50 ft)", positive=True)
        d.parameter("strip_width", 0.0, "m", "parabola: width of the flat tar strip, in [0, period)", min=0.0)
        d.choice("concave", "down", ("down", "up"), "parabola: 'down' raises the slab, 'up' sinks it")
        d.string("coefficients", "0", "polynomial coefficients c0, c1, ... (m), comma separated, degree <= 49")
        d.parameter("length", 1000.0, "m", "period of the polynomial and ISO 8608 roads", positive=True)
        d.choice("basis", "power", ("power", "chebyshev"), "polynomial basis")
        d.string("table_file", "", "CSV file with columns distance (m), height (m)")
        d.choice("interpolation", "linear", ("linear", "pchip"), "table interpolation")
        d.parameter("periodic", 0.0, "1", "table: 1 repeats the table, 0 holds the end heights",
                    min=0.0, max=1.0)
        d.choice("road_class", "C", tuple("ABCDEFGH"), "ISO 8608 road class")
        d.parameter("seed", 1.0, "1", "ISO 8608 random phase seed (SplitMix64, rounded to a whole number)",
                    min=0.0, max=2.0 ** 53)
        d.parameter("n_waves", 0.0, "1", "ISO 8608 number of sinusoids (0: every harmonic of 1/length)", min=0.0)
        d.parameter("bump_start", 20.0, "m", "bump: road position where the bump starts")
        d.parameter("bump_length", 2.0, "m", "bump: length of the raised-cosine bump (height: amplitude)",
                    positive=True)
        d.parameter("fade_in", 0.0, "m", "length over which the profile fades in from flat at s = 0 (smooth "
                    "step; 0: none), so the vehicle starts at rest in its static position without a jolt", min=0.0)
        d.parameter("contact_length", 0.0, "m", "tyre contact length of the enveloping filter: moving average "
                    "of the profile over it (0: point contact at the patch centre)", min=0.0)
        d.parameter("static", 0.0, "1", "1: rates output 0 (for a static equilibrium solve)", tunable=True,
                    min=0.0, max=1.0)
        d.table("poly", "road_polynomial", "kind", "coefficients", "basis")
        d.table("heights", "road_table", "kind", "table_file", "interpolation")
        d.table("iso_grid", "road_iso8608_grid", "kind", "road_class", "seed", "length", "n_waves")
        for axle in AXLES:
            d.output(f"{axle}_z", "m", f"road height under the {axle} axle, positive up")
            d.output(f"{axle}_v", "m/s", f"rate of the road height under the {axle} axle")
            d.port(axle, "body", x=f"{axle}_z", v=f"{axle}_v")
        d.output("tau1", "s", "delay of the rear axle, (L + N) / V")
        d.output("tau2", "s", "delay of the trailer axle, (L + R + P + Q) / V")
        d.integrator = NoStates()

    @staticmethod
    def profile(v, m, s):
        """Height (m) and slope dh/ds of the chosen profile at road position s (m), faded in if asked."""
        sign = m.where(v.concave == "down", 1.0, -1.0)
        # a strip as wide as the period (only possible while another kind is chosen) must not divide by 0
        period = m.where(v.period - v.strip_width > 0.0, v.period, v.strip_width + 1.0)
        shapes = {
            "sine": roads.sine(m, s, v.amplitude, v.wavelength, v.phase),
            "parabola": roads.parabola(m, s, period, v.amplitude, v.strip_width, sign),
            "polynomial": roads.polynomial(m, v.poly, s, v.length, v.basis == "chebyshev"),
            "table": roads.table(m, v.heights, s, v.interpolation == "pchip", v.periodic != 0.0),
            "iso8608": roads.iso8608_grid(m, v.iso_grid, s),
            "bump": roads.bump(m, s, v.amplitude, v.bump_length, v.bump_start),
        }
        h, dh = shapes["bump"]
        for kind in reversed(KINDS[:-1]):
            hk, dhk = shapes[kind]
            h, dh = m.where(v.kind == kind, hk, h), m.where(v.kind == kind, dhk, dh)
        faded = v.fade_in > 0.0
        fh, fdh = roads.fade_in(m, s, h, dh, m.where(faded, v.fade_in, 1.0))
        return m.where(faded, fh, h), m.where(faded, fdh, dh)

    def enveloped(self, v, m, s):
        """Height (m) and slope under a tyre whose patch centre is at s (m): the profile at s for a point
        contact, the moving average over the contact length otherwise (module docstring)."""
        n = ENVELOPE_POINTS - 1  # intervals of width l / n
        points = [self.profile(v, m, s + v.contact_length * (j / n - 0.5)) for j in range(n + 1)]
        centre = points[n // 2]
        inner = points[1][0]
        for h, _dh in points[2:n]:
            inner = inner + h
        width = v.contact_length / n
        mean_h = (0.5 * (points[0][0] + points[n][0]) + inner) / n - width * width / 12.0 * (
            points[n][1] - points[0][1]) / m.where(v.contact_length > 0.0, v.contact_length, 1.0)
        mean_dh = (points[n][0] - points[0][0]) / m.where(v.contact_length > 0.0, v.contact_length, 1.0)
        point = v.contact_length <= 0.0
        return m.where(point, centre[0], mean_h), m.where(point, centre[1], mean_dh)

    def outputs(self, v, m):
        out = {}
        for axle, dist in zip(AXLES, (0.0, v.L + v.N, v.L + v.R + v.P + v.Q)):
            h, dh = self.enveloped(v, m, v.s0 + v.speed * v.time - dist)
            out[f"{axle}_z"] = h
            out[f"{axle}_v"] = m.where(v.static != 0.0, 0.0, v.speed * dh)
        out["tau1"] = (v.L + v.N) / v.speed
        out["tau2"] = (v.L + v.R + v.P + v.Q) / v.speed
        return out
