"""Wind profile for the balloon system: velocity and acceleration of the air (m/s, m/s2), SI units.

``kind``: ``constant`` (vx, vy, vz); ``gust``: the constant wind plus a one-minus-cosine (sinusoidal) gust
of peak ``gust_{x,y,z}`` (m/s) from ``gust_start`` (s) lasting ``gust_duration`` (s); ``table``: the
constant wind plus a CSV table (time s, wind along ``table_axis`` m/s; linear or pchip interpolation, ends
held) read at initialization through the unit form's table builder. The acceleration is the exact
derivative of the profile.
"""

from cosim_units.form import FormUnit, NoStates

AXES = ("x", "y", "z")


class BalloonWind(FormUnit):
    """Wind velocity and acceleration: constant, sinusoidal gust or CSV table."""

    def declare(self, d) -> None:
        d.choice("kind", "gust", ("constant", "gust", "table"), "wind profile")
        for a in AXES:
            d.parameter(f"mean_{a}", 0.0, "m/s", f"constant (mean) wind along {a}")
            d.parameter(f"gust_{a}", 1.0 if a == "x" else 0.0, "m/s", f"peak of the gust along {a}")
        d.parameter("gust_start", 10.0, "s", "start of the gust", min=0.0)
        d.parameter("gust_duration", 20.0, "s", "duration of the one-minus-cosine gust", positive=True)
        d.string("table_file", "", "CSV file: time (s), wind (m/s)")
        d.choice("interpolation", "linear", ("linear", "pchip"), "table interpolation")
        d.choice("table_axis", "x", AXES, "axis of the table wind")
        d.table("profile", "road_table", "kind", "table_file", "interpolation")
        for a in AXES:
            d.output(f"v{a}", "m/s", f"wind velocity along {a}")
            d.output(f"a{a}", "m/s2", f"wind acceleration along {a}")
        d.integrator = NoStates()

    def outputs(self, v, m):
        t = v.time
        tau = (t - v.gust_start) / v.gust_duration
        inside = m.logical_and(tau >= 0.0, tau <= 1.0)
        shape = m.where(inside, 0.5 * (1.0 - m.cos(2.0 * m.pi * tau)), 0.0)
        slope = m.where(inside, m.pi * m.sin(2.0 * m.pi * tau) / v.gust_duration, 0.0)
        gust = m.where(v.kind == "gust", 1.0, 0.0)
        table = m.where(v.kind == "table", 1.0, 0.0)
        lin = v.interpolation == "linear"
        tab_v = m.where(lin, m.linear(v.profile, t), m.hermite(v.profile, t))
        tab_a = m.where(lin, m.linear_slope(v.profile, t), m.hermite_slope(v.profile, t))
        out = {}
        for a in AXES:
            on_axis = m.where(v.table_axis == a, 1.0, 0.0)
            out[f"v{a}"] = v[f"mean_{a}"] + gust * v[f"gust_{a}"] * shape + table * on_axis * tab_v
            out[f"a{a}"] = gust * v[f"gust_{a}"] * slope + table * on_axis * tab_a
        return out
