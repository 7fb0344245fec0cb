"""Nonlinear tyre and suspension elements: the nonlinearities the tractor-semitrailer report lists as the
goals of a stepwise integration (Potts, Ch. IV), each an option of the linear element, off by default.

Compression d = x_bottom - x_top + delta (m, from the static equilibrium), its rate d' (m/s); the force
pushes the top body up (N, compression positive, dynamic part: the static load ``preload`` is not included).

    force = spring(d) + damper(d') + bump(d) + friction(d'),   then the lift-off clip

* ``spring``: ``linear`` k d (assumption 3), ``polynomial`` k d + sum_j c_j d^j (``spring_coefficients``
  c0, c1, ... in N, N/m, N/m2 ...: a progressive spring), ``table`` f(d) from a CSV file (compression m,
  force N; ``table_interpolation`` linear or pchip; the end force is held beyond the table, so give a table
  that covers the stroke: the output ``beyond_table`` is 1 while the compression or its rate lies beyond
  its table, and the tractor-semitrailer's plausibility check ``beyond_table`` warns of every such run).
* bump stop: ``bump_stiffness`` max(d - ``bump_gap``, 0) (N/m, m: engages once the compression from the
  static position exceeds the gap; 0 N/m: no bump stop).
* ``damper``: ``linear`` c d', ``digressive`` c d' up to the knee |d'| = ``knee_velocity``, the slope
  ``high_damping`` beyond (bilinear: sign(d') (c v_k + c_h (|d'| - v_k))), ``table`` f(d') from a CSV file
  (rate m/s, force N).
* Coulomb friction (assumption 4 of the report drops it): ``friction`` tanh(d' / ``friction_velocity``)
  (N, m/s). Smooth, not event-exact: the element is stateless, so a sticking phase (a state of its own)
  cannot be represented, and a fixed-step master cannot locate the sign change of d' within a macro step
  anyway. The regularization is a viscous slope friction / v_eps at d' = 0, which the fixed-step coupling
  handles like a stiff damper (measured stable up to friction / v_eps * H = 48 times the attached mass,
  docs/models/tractor-semitrailer.md); the answer differs from dry friction by O(v_eps / velocity amplitude).
* wheel hop (assumption 8 of the report excludes it): ``liftoff`` = 1 makes the element tension-free:
  the total force preload + force is clipped at 0 N (the tyre leaves the road; the axle then feels -preload,
  its weight, in equilibrium coordinates). ``preload`` is the static force the element carries (N); the
  tractor-semitrailer units default it to the static load of the data file's vehicle.

With every option at its default the force is k d + c d' computed in the same order as
:class:`cosim_units.mechanics.LinearSpringDamper`, plus exact zeros: the linear results stay bit-identical.
"""

from __future__ import annotations

from .mechanics import LinearSpringDamper
from .roads import _tcall

_N = (1, 1, -2, 0, 0, 0, 0)  # dimension of a force (kg m s-2) for the traced table calls
_ONE = (0, 0, 0, 0, 0, 0, 0)  # dimensionless (the beyond-the-table flag)


def _table(m, tab, x, pchip):
    """Force table (rows x, force, node slope of primitives.build_road_table) at x: linear or pchip."""
    return m.where(pchip, _tcall(m, "hermite", tab, x, dim=_N), _tcall(m, "linear", tab, x, dim=_N))


class NonlinearSpringDamper(LinearSpringDamper):
    """Tyre or suspension element: linear by default, with the nonlinear options of the module docstring.

    Outputs ``force`` (N, on the top body, up; dynamic), ``f_bottom`` (N), ``total_force`` (N, preload +
    force: the whole load the element carries) and ``contact`` (1: touching, 0: lifted off).
    ``preload_default``: the start value of ``preload`` (N).
    """

    preload_default = 0.0

    def declare(self, d) -> None:
        super().declare(d)
        d.choice("spring", "linear", ("linear", "polynomial", "table"), "spring characteristic (Potts Ch. IV)")
        d.string("spring_coefficients", "0", "polynomial spring: c0, c1, ... (N, N/m, N/m2, ...) added to k d, "
                 "d the compression from the static position in m")
        d.string("spring_table", "", "table spring: CSV file, compression (m), spring force (N)")
        d.parameter("bump_gap", 0.05, "m", "compression from the static position at which the bump stop engages",
                    min=0.0)
        d.parameter("bump_stiffness", 0.0, "N/m", "bump stop stiffness (0: no bump stop)", min=0.0)
        d.choice("damper", "linear", ("linear", "digressive", "table"), "damper characteristic (Potts Ch. IV)")
        d.parameter("knee_velocity", 0.1, "m/s", "digressive damper: knee of the bilinear curve", positive=True)
        d.parameter("high_damping", 0.0, "N.s/m", "digressive damper: damping beyond the knee", min=0.0)
        d.string("damper_table", "", "table damper: CSV file, compression rate (m/s), damper force (N)")
        d.choice("table_interpolation", "linear", ("linear", "pchip"), "interpolation of the spring and damper "
                 "tables")
        d.parameter("friction", 0.0, "N", "Coulomb friction force (report assumption 4; 0: none)", min=0.0)
        d.parameter("friction_velocity", 0.01, "m/s", "velocity scale v_eps of the tanh friction regularization",
                    positive=True)
        d.parameter("liftoff", 0.0, "1", "1: tension-free (total force clipped at 0 N: wheel hop, report "
                    "assumption 8); 0: linear in tension too", min=0.0, max=1.0)
        d.parameter("preload", self.preload_default, "N", "static force carried at the equilibrium, compression "
                    "positive (the lift-off threshold)", min=0.0)
        d.output("total_force", "N", "preload + force: the whole force of the element, compression positive")
        d.output("contact", "1", "1 while the element carries load, 0 when it has lifted off")
        d.output("beyond_table", "1", "1 while the compression (m, spring table) or its rate (m/s, damper "
                 "table) lies beyond its table's range, where the end force is held; 0 otherwise")
        # the table builders of the road unit, reused: a table is built only while the choice is "table";
        # road_polynomial's third argument is the basis, power unless it is "chebyshev" (never a spring choice)
        d.table("spring_poly", "road_polynomial", "spring", "spring_coefficients", "spring")
        d.table("spring_tab", "road_table", "spring", "spring_table", "table_interpolation")
        d.table("damper_tab", "road_table", "damper", "damper_table", "table_interpolation")

    def outputs(self, v, m):
        d = v.x_bottom - v.x_top + v.delta
        rate = v.v_bottom - v.v_top
        pchip = v.table_interpolation == "pchip"
        poly = _tcall(m, "horner", v.spring_poly, d, dim=_N)
        spring = m.where(v.spring == "linear", v.k * d,
                         m.where(v.spring == "polynomial", v.k * d + poly, _table(m, v.spring_tab, d, pchip)))
        speed = m.abs(rate)
        sign = m.where(rate < 0.0, -1.0, 1.0)
        above = sign * (v.c * v.knee_velocity + v.high_damping * (speed - v.knee_velocity))
        digressive = m.where(speed <= v.knee_velocity, v.c * rate, above)
        damper = m.where(v.damper == "linear", v.c * rate,
                         m.where(v.damper == "digressive", digressive, _table(m, v.damper_tab, rate, pchip)))
        f = spring + damper  # = k d + c d' of the linear element, the same operations
        # each term only when its option is on (a static condition: the unused term is not computed, see
        # cosim_units.pycode); off, f stays k d + c d' exactly, as in the linear element
        f = m.where(v.bump_stiffness != 0.0, f + v.bump_stiffness * m.max(d - v.bump_gap, 0.0), f)
        f = m.where(v.friction != 0.0, f + v.friction * m.tanh(rate / v.friction_velocity), f)
        total = v.preload + f
        lifted = m.logical_and(v.liftoff > 0.5, total < 0.0)
        f = m.where(lifted, -v.preload, f)
        beyond = m.max(m.where(v.spring == "table", _tcall(m, "outside", v.spring_tab, d, dim=_ONE), 0.0),
                       m.where(v.damper == "table", _tcall(m, "outside", v.damper_tab, rate, dim=_ONE), 0.0))
        return {"force": f, "f_bottom": -f, "total_force": m.where(lifted, 0.0, total),
                "contact": m.where(lifted, 0.0, 1.0), "beyond_table": beyond}
