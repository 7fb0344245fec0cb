"""Coupling methods for systems with hinges (rigid joints between bodies in different FMUs).

Every method is a Jacobi master for the signal connections (rate-input extrapolation as in
:class:`~cosim.run.algorithms.fixed_step.Jacobi`) plus a treatment of each hinge, chosen per hinge:

``constraint`` (predictor/corrector constraint-force coupling, 4th order). Per macro step [t, t+H]:
  save the states of the joined units; predict with the force continued from the last step (linear in
  time); from the position and velocity violations at t+H solve for the force value and slope with
  J = G (x) [[H^2/2, H^3/6], [H, H^2/2]] (G assembled from the units' interface inverse masses W; all
  hinges together); restore and correct. With ``tol`` (m) further corrections follow while the position
  violation (or H times the velocity violation) exceeds ``tol``, at most ``iterations`` corrections.
``baumgarte`` (no rollback needed): at t the force solves the acceleration-level constraint with
  Baumgarte stabilization g'' + 2 alpha g' + alpha^2 g = 0, alpha = ``alpha_h`` / H (default 1 / H); it is
  held over the step (``baumgarte_order`` 0; order 1 extrapolates the slope from the history, more
  accurate but stable only with alpha_h <= about 0.5).
``penalty`` (no rollback, no W): a bushing lambda = -k g - c g' with the hinge's ``stiffness`` and
  ``damping``, evaluated at t and extrapolated like any spring force; implies a hinge deflection of about
  |lambda| / k, reported as a warning.

Method ``constraint`` (the default for hinge scenarios) picks per hinge from the units' capabilities:
rollback + W (declared or estimated from acceleration feedthrough) + rate inputs -> constraint;
W but no rollback -> baumgarte; neither -> penalty (needs ``stiffness``). The choice and its reason
are logged (logger ``cosim.hinge``), warned about if it is a fallback, and stored in
``df.attrs["hinges"]``. Result columns per hinge: ``hinge.NAME.f<axis>`` (N, force on side a at the
communication point), ``hinge.NAME.gap`` (m, |p_a - p_b|), ``hinge.NAME.gap_rate`` (m/s),
``hinge.NAME.power_a`` / ``power_b`` (W, constraint force times hinge-point velocity on each side) and
``hinge.NAME.work`` (J, net work done by the hinge since the start: zero for an ideal joint).
"""

from __future__ import annotations

import copy
import logging
import math
import warnings
import weakref
from dataclasses import dataclass

import numpy as np

from ...errors import SimulationError, UserError
from ..coupling import dense
from ..coupling.extrapolation import fit, moment_matched
from ..coupling.hinge import HingeSet, step_matrix
from ..state import State
from .context import Algorithm, Capabilities, Context, steps_like

log = logging.getLogger("cosim.hinge")


def extrapolate(times: list[float], values: list[np.ndarray], t: float, h: float, order: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """Value and slope over [t, t+h] of the polynomial through the history (moment-matched, like
    :class:`~cosim.run.coupling.extrapolation.RateExtrapolator`)."""
    return moment_matched(fit(times, values, t, order), h)


@dataclass
class HingeOptions:
    """``iterations``: most corrections per step; ``tol`` (m): position violation (and H times the velocity
    violation) to reach, None for exactly one correction; ``alpha_h``: Baumgarte gain times H;
    ``baumgarte_order``: 0 holds the Baumgarte force over the step, 1 extrapolates its slope;
    ``jacobian``: "probe" (finite differences once per step size, then secant updates; measured again in
    the current configuration when the corrector stops contracting), "broyden" (W-based with secant
    updates) or "w" (W-based only); ``on_residual``: what a macro step does that ends above ``tol``:
    "refine" (retake it as 2, 4, ... 2^``refine_depth`` sub-steps, then fail), "warn" (keep it, count it,
    warn once per hinge) or "fail" (stop the run) (docs/hinge-coupling.md)."""

    iterations: int = 4
    tol: float | None = 1e-12
    alpha_h: float = 1.0
    baumgarte_order: int = 0
    jacobian: str = "probe"
    on_residual: str = "refine"
    refine_depth: int = 4


ON_RESIDUAL = ("refine", "warn", "fail")
# finite-difference probe: each force unknown moves by what changes the W-predicted residual by PROBE_GAP
# (m); a column W does not see moves by PROBE_STEP times the largest force (N). The hinge points of light
# hanging bodies are thousands of times more mobile sideways than along the cable, so the along-cable
# part of J needs the sideways part to ~1e-5 relative: the former step of 1e-3 times the force left that
# much nonlinearity in J (the balloon's corrector contracted by only 0.2-0.5 per correction after a fresh
# probe); PROBE_GAP 1e-6 and 1e-8 m give the same corrector there, 1e-10 m reaches the rounding of the
# positions (docs/hinge-coupling.md)
PROBE_STEP = 1e-6
PROBE_GAP = 1e-7
STALL_RATIO = 0.25  # a correction that leaves more than this fraction of the residual: re-probe (probe only)


class HingeResidualError(SimulationError):
    """A macro step of the constraint corrector ended above its tolerance (policy ``on_residual``)."""


class HingeCoupling(Algorithm):
    """Jacobi for signals + per-hinge constraint / Baumgarte / penalty coupling (see module docstring).

    ``force`` = None chooses per hinge automatically; 'constraint', 'baumgarte' or 'penalty' forces one
    treatment on every hinge (a hinge's own ``mode`` in the scenario wins over 'auto' only).

    The signal side is the shared :class:`~cosim.run.coupling.signals.SignalCoupling`, as for Jacobi: the
    same extrapolation with its start-up corrector (the first ``order`` steps are taken twice when every
    unit can roll back, the second time with the rate inputs interpolated through the first pass's values
    at t+H), the same power-monitor hooks, and sub-steps for every unit, hinge-joined ones included (their
    hinge forces are evaluated along the step like rate inputs). Without hinges the method is Jacobi.
    """

    name = "constraint"
    Options = HingeOptions
    force: str | None = None

    def configure(self) -> None:
        if self.jacobian not in ("w", "broyden", "probe"):
            raise UserError(f"jacobian must be 'w', 'broyden' or 'probe', got {self.jacobian!r}")
        self._jac: np.ndarray | None = None
        self._jac_h = math.nan
        if self.on_residual not in ON_RESIDUAL:
            raise UserError(f"on_residual must be one of {', '.join(ON_RESIDUAL)}, got {self.on_residual!r}")
        depth = self.refine_depth
        if (isinstance(depth, bool) or not isinstance(depth, (int, float)) or depth != int(depth)
                or not 1 <= depth <= 10):
            raise UserError(f"refine_depth must be a whole number from 1 to 10, got {depth!r}")
        self.refine_depth = int(depth)
        self.iterations = max(1, int(self.iterations))
        self.alpha_h = float(self.alpha_h)
        self.baumgarte_order = int(self.baumgarte_order)

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(hinges=True, compiled=self.force in (None, "constraint"))

    # ------------------------------------------------------------------ compiled loop interface
    stall_ratio = STALL_RATIO
    probe_step, probe_gap = PROBE_STEP, PROBE_GAP

    def engine_step(self) -> str | None:
        return "hinge" if steps_like(self, HingeCoupling, ("step", "_pass", "_trial")) else None

    def compiled_reason(self) -> str | None:
        """None if the compiled loop can take this run's steps once they are steady, else why not."""
        if self.force not in (None, "constraint"):
            return f"method {self.name}"
        if len(self.b_dofs) or len(self.p_dofs):
            return "baumgarte or penalty hinges"
        if self.estimated_w_any:
            return "hinge W estimated from accelerations"
        return None

    def compiled_ready(self, h: float, window: bool = False) -> bool:
        """Prepare steps of size ``h`` (s) for the compiled loop, as :meth:`_pass` does at a step's start (a new step
        size forgets the learned correction); False while the history is short of the extrapolation's samples
        outside the steps of a start-up ``window`` (no window: the steps' corrector passes run in Python). The
        compiled loop measures the Jacobian where :attr:`fresh`, and its force predictor is :meth:`quadratic`'s
        (:meth:`steps_of`)."""
        if not self.keeps_jacobian(h):
            self._jac_h, self._jac = h, None
        return window or not self.extrapolation.short

    def keeps_jacobian(self, h: float) -> bool:
        """True when steps of size ``h`` (s) keep the learned correction (those it was learned for, within 1e-9 h):
        :meth:`compiled_ready` forgets it otherwise."""
        return abs(self._jac_h - h) <= 1e-9 * h

    @property
    def fresh(self) -> bool:
        """True when the next step measures its Jacobian (no learned correction for the step size)."""
        return self._jac is None

    def steps_of(self, h: float) -> int:
        """How many of the last (at most three) steps were of size ``h`` (s, within 1e-12 h)."""
        n = 0
        for e in reversed(self._coeffs):
            if not abs(e[0] - h) <= 1e-12 * h:
                break
            n += 1
        return n

    def quadratic(self, h: float) -> bool:
        """True when the force predictor of a step of size ``h`` (s) is quadratic in the step index: the last three
        steps were of size h (within 1e-12 h); otherwise it continues the last step's linear force."""
        return self.steps_of(h) == 3

    def start_up(self, t: float, h: float, compiled=None) -> bool:
        """The signal coupling's start-up window at the first step [t, t+h] (s) with this method's steps
        (:meth:`_pass` as a window step), their first ones by ``compiled`` where given
        (:meth:`SignalCoupling.start_up <cosim.run.coupling.signals.SignalCoupling.start_up>`); True if it ran."""
        return self.signals.start_up(t, h, self.units, lambda t_, h_: self._pass(t_, h_, saved=False, final=True,
                                                                                 window=True), self, compiled)

    def export_state(self) -> dict[str, np.ndarray]:
        """The solver state as contiguous arrays the compiled loop updates in place (see import_state)."""
        n = self.hs.n
        learned = self._jac if self._jac is not None else np.zeros((2 * n, 2 * n))
        coeffs = np.zeros((3, 2, n))  # the steps known first, then room (C appends as _pass does)
        for k, e in enumerate(self._coeffs):
            coeffs[k, 0], coeffs[k, 1] = e[1], e[2]
        return {"lam0": self.lam0, "lam1": self.lam1, "lam_end": self.lam_end,
                "coeffs": coeffs, "n_coeffs": np.array([len(self._coeffs)], dtype=np.int64),
                "learned": np.ascontiguousarray(learned, dtype=float),
                "pos": np.ascontiguousarray(self.pos, dtype=float), "vel": np.ascontiguousarray(self.vel, dtype=float),
                "work": self.work, "max_violation": np.array([self.max_violation]),
                "corrections": np.zeros(1, dtype=np.int64), "probes": np.zeros(1, dtype=np.int64),
                "max_residual": np.array([self.stats[h.name]["max_residual"] for h in self.hs.hinges])}

    def import_state(self, state: dict[str, np.ndarray], h: float, steps: int, last: float | None = None) -> None:
        """Take back what the compiled loop computed over ``steps`` steps of size ``h`` (the last of them ``last``
        long if given: a run's shortened last step)."""
        co, m = state["coeffs"], int(state["n_coeffs"][0])
        sizes = ([e[0] for e in self._coeffs] + [h] * (steps - 1) + [h if last is None else last])[-m:]
        self._coeffs = [(sizes[k], co[k, 0].copy(), co[k, 1].copy()) for k in range(m)]
        self._jac = state["learned"].copy()
        self.pos, self.vel = state["pos"].copy(), state["vel"].copy()
        self._trial_pv = (self.pos, self.vel)
        self.max_violation = float(state["max_violation"][0])
        for h, v in zip(self.hs.hinges, state["max_residual"]):
            self.stats[h.name]["max_residual"] = float(v)
        self.cost["corrections"] += int(state["corrections"][0])
        if state["probes"][0]:
            self.cost["probes"] = self.cost.get("probes", 0) + int(state["probes"][0])
        self.cost["macro_steps"] += steps

    # ------------------------------------------------------------------ setup
    def setup(self, ctx: Context) -> None:
        super().setup(ctx)
        self.hs = hs = HingeSet.reused(ctx.hinges, ctx.units, ctx.kept)  # a pool's runs: the last one's
        driven = {ln.dst for ln in ctx.plan.links}
        for comp, parts in hs.force_parts.items():
            for name, *_ in parts:
                if (comp, name) in driven:
                    raise UserError(f"{comp}.{name} is a hinge force input and also the target of a connection")
        self.signals = ctx.signals()
        self.extrapolation = self.signals.extrapolation
        self.order = ctx.extrapolation
        self.units = list(ctx.units.values())
        self.modes, self.reasons = self._choose()
        self.report = {}
        for i, h in enumerate(hs.hinges):
            self.report[h.name] = {"mode": self.modes[i], "reason": self.reasons[i], "axes": list(h.axes),
                                   "stiffness": h.stiffness, "damping": h.damping}
            msg = f"hinge {h.name}: {self.modes[i]} coupling ({self.reasons[i]})"
            log.info(msg)
            if self.modes[i] != "constraint" and self.force is None:
                warnings.warn(msg, stacklevel=2)
        for m in hs.missing_cross:
            warnings.warn(f"hinge cross terms of W missing on {m}; taken as zero (slower corrector convergence)",
                          stacklevel=2)
        ids = lambda mode: [i for i, m in enumerate(self.modes) if m == mode]  # noqa: E731
        self.c_ids, self.b_ids, self.p_ids = ids("constraint"), ids("baumgarte"), ids("penalty")
        self.c_dofs, self.b_dofs, self.p_dofs = (hs.dof_index(x) for x in (self.c_ids, self.b_ids, self.p_ids))
        self.estimated_w = [not hs.has_w[i] for i in range(len(hs.hinges))]
        self.estimated_w_any = any(self.estimated_w[i] for i in self.c_ids)
        self.c_units = [ctx.units[c] for c in hs.units_of(self.c_ids)]
        c_names = {u.name for u in self.c_units}
        self.other_units = [u for n, u in ctx.units.items() if n not in c_names]
        n = hs.n
        self.lam0, self.lam1 = np.zeros(n), np.zeros(n)
        self._coeffs: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.hist_t: list[float] = []
        self.hist_lam: list[np.ndarray] = []
        self.work = np.zeros(len(hs.hinges))
        self.cost = {"corrections": 0, "macro_steps": 0}
        self.max_violation = 0.0
        self.stats = {hs.hinges[i].name: {"max_residual": 0.0, "refined_steps": 0, "steps_above_tol": 0,
                                          "tol": self.tol, "on_residual": self.on_residual}
                      for i in self.c_ids}
        self._warned: set[str] = set()
        self._sub: tuple[float, float, list[int]] | None = None
        self._sub_jac: dict[int, np.ndarray | None] = {}
        self.pos, self.vel = hs.read_pv()
        self._trial_pv: tuple[np.ndarray, np.ndarray] | None = None
        self._initial_force(ctx.clock.time)
        self.lam_end = self.lam0.copy()
        self._record_history(ctx.clock.time, self.lam0)
        self._linear = _HingeForces(self)
        self.restore_exchange = self._restore_exchanges()
        self._compiled_trial = None  # built at the first trial (fastloop.compiled_trial; False: in Python)

    def _trial(self, t: float, h: float, c: np.ndarray, again: bool = False) -> np.ndarray:
        """Step the joined units with the forces set; scaled residual [g; h g'] at t+h. ``again``: first
        :meth:`_restore` them to t and set the forces lam0 / lam1 (a correction or probe of the step).

        The same calls in C (:class:`~cosim.run.fastloop.CompiledTrial`) where the compiled loop could make
        them (its units and blocks) and the restore is the states alone; with ``COSIM_FASTLOOP=0`` in Python."""
        fast = self.trial_engine()
        if (fast and self._sub is None and not self.restore_exchange and not self.signals.resuming
                and self.lam0.flags.c_contiguous and self.lam1.flags.c_contiguous):
            pv = fast(t, h, self.lam0, self.lam1, again, again)
            pos, vel = pv[:2], pv[2:]
        else:
            if again:
                self._restore(t, h)
                self.hs.set_forces(self.lam0, self.lam1)
            term = self.signals.step(self.c_units, t, h, self._linear)
            if term is not None:
                raise term
            pos, vel = self.hs.read_pv()
        self._trial_pv = (pos, vel)
        return np.concatenate([(pos[0] - pos[1])[c], h * (vel[0] - vel[1])[c]])

    def trial_engine(self):
        """The :class:`~cosim.run.fastloop.CompiledTrial` of this run (built at the first use), or False when its
        trials stay in Python."""
        fast = self._compiled_trial
        if fast is None:
            from ..fastloop import compiled_trial

            fast = self._compiled_trial = compiled_trial(self, self.ctx.kept) or False
        return fast

    def _restore_exchanges(self) -> bool:
        """Whether a restore of the joined units to t is followed by the exchange at t and the rate inputs
        (:meth:`_restore`). Not needed when it would set the inputs the restored states hold already: the joined
        units' states hold their inputs (:attr:`~cosim.fmi.unit.ModelInfo.state_holds_inputs`), the other units
        were neither stepped nor set since t, and the exchange is plain gets and sets (no delay line, input
        table, typed value or algebraic loop, whose replay at t could move a value): the same values, bit for
        bit, with one exchange fewer per correction (the compiled loop reads :attr:`restore_exchange`)."""
        plan = self.ctx.plan
        if not plan.ops:
            return False
        plain = (not plan.loops and not plan.delays and all(op.kind in ("get", "set") for op in plan.ops))
        return not (plain and all(u.info.state_holds_inputs for u in self.c_units))

    def _restore(self, t: float, h: float) -> None:
        for unit in self.c_units:
            unit.restore_state()
        if self._sub is not None:  # a sub-step of a refined step: only the joined units' rate inputs
            ts, hj, entries = self._sub
            if entries:
                self.extrapolation.apply(ts, hj, entries)
            return
        if self.restore_exchange:
            self.signals.exchange(t, record=False)
            self.signals.apply(t, h)

    def _probe(self, t: float, h: float, c: np.ndarray, r0: np.ndarray, jac_w: np.ndarray) -> np.ndarray:
        """d[g; h g'](t+h) / d[lambda0; h lambda1] by one perturbed step per unknown (units restored).

        Each unknown moves by the force that changes the residual by about PROBE_GAP (m) according to
        the W-based ``jac_w`` (small enough for the step's nonlinearity, far above the rounding of the
        positions); a column W does not see takes PROBE_STEP times the largest force (N)."""
        nc = len(c)
        jac = np.empty((2 * nc, 2 * nc))
        base0, base1 = self.lam0.copy(), self.lam1.copy()
        fallback = PROBE_STEP * (1.0 + float(np.max(np.abs(base0[c]))))
        for j in range(2 * nc):
            col = float(np.max(np.abs(jac_w[:, j])))
            delta = PROBE_GAP / col if col > 0.0 and math.isfinite(col) else fallback
            self.lam0[:], self.lam1[:] = base0, base1
            if j < nc:
                self.lam0[c[j]] += delta
            else:
                self.lam1[c[j - nc]] += delta / h
            jac[:, j] = (self._trial(t, h, c, again=True) - r0) / delta
        self.lam0[:], self.lam1[:] = base0, base1
        self.cost["probes"] = self.cost.get("probes", 0) + 2 * nc
        return jac

    def _broyden(self, jac: np.ndarray, du: np.ndarray, dr: np.ndarray) -> np.ndarray:
        """Rank-one secant update of the step Jacobian from one correction (skipped at the rounding floor).

        W ignores the units' internal stiffness and damping within the step (an O((omega H)^2) error of
        the Jacobian); the secant information of the corrections removes it, so that after a few steps
        one correction meets the tolerance. In C (the compiled loop's update, the same operations) where the
        trials are (:meth:`_trial`)."""
        if self._compiled_trial:
            return self._compiled_trial.broyden(jac, du, dr)
        if dense.norm(dr) <= 1e-13 or dense.norm(du) == 0.0:
            return jac
        new = jac + np.outer(dr - dense.matvec(jac, du), du) / dense.dot(du, du)
        if not np.all(np.isfinite(new)) or dense.cond1(new) > 1e12:
            return jac
        return new

    def _choose(self) -> tuple[list[str], list[str]]:
        hs = self.hs
        modes, reasons = [], []
        for i, h in enumerate(hs.hinges):
            want = h.mode if h.mode != "auto" else (self.force or "auto")
            roll = hs.rollback_ok(i)
            w_ok = hs.has_w[i] or hs.has_acc[i]
            w_src = "W declared" if hs.has_w[i] else ("W estimated from acceleration feedthrough" if w_ok else "no W")
            rate = hs.has_rate[i]
            caps = f"rollback {'yes' if roll else 'no'}, {w_src}, force-rate inputs {'yes' if rate else 'no'}"
            if want == "auto":
                if roll and w_ok and rate:
                    want = "constraint"
                elif w_ok:
                    want = "baumgarte"
                else:
                    want = "penalty"
            if want == "constraint" and not (roll and w_ok and rate):
                raise UserError(f"hinge {h.name}: constraint coupling needs rollback, W and force-rate inputs "
                                f"on both bodies ({caps})")
            if want == "baumgarte" and not w_ok:
                raise UserError(f"hinge {h.name}: Baumgarte coupling needs W or acceleration outputs ({caps})")
            if want == "penalty":
                if not h.stiffness:
                    raise UserError(f"hinge {h.name}: the units give neither rollback nor W ({caps}); "
                                    "a penalty bushing needs 'stiffness' (N/m) and 'damping' (N.s/m) in [[hinges]]")
                caps += (f"; penalty bushing k = {h.stiffness:g} N/m, c = {h.damping or 0.0:g} N.s/m: the hinge "
                         f"deflects by |force| / k (e.g. 1e-4 m per {h.stiffness * 1e-4:g} N) and the bushing "
                         "adds its own mode; results are not those of a rigid joint")
            modes.append(want)
            reasons.append(caps)
        return modes, reasons

    def _g_matrix(self, dofs: np.ndarray) -> np.ndarray:
        """G at the current time for ``dofs`` (declared W, finite differences where missing)."""
        hs = self.hs
        g = hs.read_w()
        if any(self.estimated_w):
            wanted = set(dofs.tolist())
            if any(d in wanted for i, dd in enumerate(hs.dofs) if self.estimated_w[i] for d in dd):
                g = hs.estimate_w(self.lam0, self.lam1, np.array(dofs))
        return g[dofs][:, dofs]

    def _initial_force(self, t: float) -> None:
        """Consistent initial force of the constraint and Baumgarte hinges (acceleration level)."""
        dofs = np.concatenate([self.c_dofs, self.b_dofs]).astype(int)
        if len(dofs):
            self._acceleration_solve(dofs, alpha=0.0)
        if len(self.p_dofs):
            self._penalty(t)

    def _acceleration_solve(self, dofs: np.ndarray, alpha: float) -> None:
        hs = self.hs
        hs.set_forces(self.lam0, self.lam1)
        ga = hs.read_acc()[dofs]
        g = (self.pos[0] - self.pos[1])[dofs]
        gd = (self.vel[0] - self.vel[1])[dofs]
        gm = self._g_matrix(dofs)
        self.lam0[dofs] -= np.linalg.solve(gm, ga + 2.0 * alpha * gd + alpha * alpha * g)

    def _penalty(self, t: float) -> None:
        hs = self.hs
        g = self.pos[0] - self.pos[1]
        gd = self.vel[0] - self.vel[1]
        for i in self.p_ids:
            d = hs.dofs[i]
            h = hs.hinges[i]
            self.lam0[d] = -h.stiffness * g[d] - (h.damping or 0.0) * gd[d]

    def _record_history(self, t: float, lam: np.ndarray) -> None:
        if self.hist_t and t <= self.hist_t[-1]:
            while self.hist_t and self.hist_t[-1] >= t:
                self.hist_t.pop()
                self.hist_lam.pop()
        self.hist_t.append(t)
        self.hist_lam.append(lam.copy())
        if len(self.hist_t) > max(self.order, self.baumgarte_order) + 1:
            del self.hist_t[0]
            del self.hist_lam[0]

    # ------------------------------------------------------------------ stepping
    def step(self, t: float, h: float) -> float:
        """One macro step: the start-up window or passes of the signal coupling (if any), then the final pass."""
        self.start_up(t, h)
        passes = self.signals.passes(0, self.units)
        if passes:
            for unit in self.units:
                unit.save_state()
        for _ in range(passes):
            self._pass(t, h, saved=True, final=False)
            for unit in self.units:
                unit.restore_state()
            self.signals.exchange(t, record=False)
        self._pass(t, h, saved=bool(passes), final=True)
        return h

    def _pass(self, t: float, h: float, saved: bool, final: bool, window: bool = False) -> None:
        """Every unit over [t, t+h] with the hinge forces solved; the exchange at t+h. ``saved``: the joined
        units' states at t are saved already; ``final``: commit the step (force history, bonds, work);
        ``window``: a step of the start-up window, whose residual, work and gap records
        :meth:`restore_start_up` discards (not computed: the forces, coefficients and hinge points are)."""
        hs, sig = self.hs, self.signals
        if final:
            self.cost["macro_steps"] += 1
        self._trial_pv = None
        sig.apply(t, h)
        # force history at t (Baumgarte and penalty are explicit: value at t, slope extrapolated)
        if len(self.p_dofs) or len(self.b_dofs):
            if len(self.p_dofs):
                self._penalty(t)
            if len(self.b_dofs):
                self._acceleration_solve(self.b_dofs, alpha=self.alpha_h / h)
            explicit = np.concatenate([self.p_dofs, self.b_dofs]).astype(int)
            self._record_history(t, np.where(np.isin(np.arange(hs.n), explicit), self.lam0, self.lam_end))
            v0, v1 = extrapolate(self.hist_t, self.hist_lam, t, h, self.order)
            self.lam0[self.p_dofs], self.lam1[self.p_dofs] = v0[self.p_dofs], v1[self.p_dofs]
            v0, v1 = extrapolate(self.hist_t, self.hist_lam, t, h, self.baumgarte_order)
            self.lam0[self.b_dofs], self.lam1[self.b_dofs] = v0[self.b_dofs], v1[self.b_dofs]
        c = self.c_dofs
        if len(c):
            # predictor: extrapolate the sequence of the steps' force coefficients (quadratic in the step
            # index once three equal steps are known; else continue the last step's linear force)
            co = self._coeffs
            if self.quadratic(h):
                self.lam0[c] = 3.0 * co[2][1][c] - 3.0 * co[1][1][c] + co[0][1][c]
                self.lam1[c] = 3.0 * co[2][2][c] - 3.0 * co[1][2][c] + co[0][2][c]
            else:
                self.lam0[c] = self.lam_end[c]
            if not self.keeps_jacobian(h):  # a new step size: forget the learned correction
                self._jac_h, self._jac = h, None
            first = self.lam0.copy(), self.lam1.copy()
            self._jac, r, corrections = self._solve(t, h, c, self._jac, save=not saved)
            self.cost["corrections"] += corrections
            segments = None
            if self.tol is not None and not np.max(np.abs(r)) <= self.tol:
                segments = self._unconverged(t, h, c, r, first)
            if final and not window:
                self._account(r if segments is None else None, segments)
                if segments is None:
                    self._coeffs.append((h, self.lam0.copy(), self.lam1.copy()))
                    del self._coeffs[:-3]
                else:  # the force is piecewise linear over the sub-steps: the predictor starts again
                    self._coeffs.clear()
        else:
            hs.set_forces(self.lam0, self.lam1)
            segments = None
        fast = self.trial_engine()
        if fast and fast.others and not sig.resuming:  # the same doSteps in C (CompiledTrial.steps)
            term = fast.steps(t, h)
        else:
            term = sig.step(self.other_units, t, h, self._linear)
        sig.exchange(t + h)
        if final:
            self._bonds(h, segments, window)
        if term is not None:
            raise term

    # ------------------------------------------------------------------ the corrector
    def _solve(self, t: float, h: float, c: np.ndarray, learned: np.ndarray | None, save: bool
               ) -> tuple[np.ndarray | None, np.ndarray, int]:
        """Predictor trial and corrections of one step [t, t+h] of the joined units (states at t saved
        first if ``save``, the predicted forces in lam0 / lam1); returns (learned Jacobian correction,
        final residual, corrections).

        The step Jacobian is W-based plus the ``learned`` correction (none: a finite-difference probe), with
        secant updates. ``probe``: when a correction leaves more than STALL_RATIO of the residual, or the
        corrections run out above ``tol``, the Jacobian is measured again once in the current configuration
        (finite differences about the current iterate) and ``iterations`` more corrections are allowed."""
        fast = self.trial_engine()
        if (fast and fast.solves and self._sub is None and not self.restore_exchange and not self.signals.resuming
                and len(c) == self.hs.n and self.lam0.flags.c_contiguous and self.lam1.flags.c_contiguous):
            return self._solve_in_c(fast, t, h, learned, save)
        hs, nc = self.hs, len(c)
        scale = np.concatenate([np.ones(nc), np.full(nc, h)])  # rows [g; h g'] (m), unknowns [l0; h l1] (N)
        probe = self.jacobian == "probe" and learned is None
        g_start = self._g_matrix(c)
        hs.set_forces(self.lam0, self.lam1)
        if save:
            for unit in self.c_units:
                unit.save_state()
        corrections, budget = 0, self.iterations
        r_old = du = None
        rmax_old = math.nan
        r = self._trial(t, h, c)
        # W-based Jacobian with W averaged over the step (the predictor's end state tracks the geometry)
        g_end = g_start if self.estimated_w_any else self._g_matrix(c)
        jac_w = step_matrix(0.5 * (g_start + g_end), h) * scale[:, None] / scale[None, :]
        if probe:  # finite-difference step Jacobian, once per step size (then secant updates)
            jac = self._probe(t, h, c, r, jac_w)
        elif self.jacobian != "w" and learned is not None:
            jac = jac_w + learned  # learned correction: the units' internal stiffness within the step
        else:
            jac = jac_w
        perturbed = refreshed = probe  # after probing the units hold a perturbed trial
        tol = self.tol
        while True:
            if du is not None and self.jacobian != "w":
                jac = self._broyden(jac, du, r - r_old)
            rmax = float(np.max(np.abs(r)))
            # the corrector stopped contracting (or ran out above tol) with a Jacobian learned elsewhere:
            # measure it again here (the compiled loop hands such a step to Python, fastloop.HINGE_RETRY)
            if (tol is not None and self.jacobian == "probe" and not refreshed and not rmax <= tol
                    and ((du is not None and rmax > STALL_RATIO * rmax_old) or corrections >= budget)):
                jac = self._probe(t, h, c, r, jac_w)
                self.cost["reprobes"] = self.cost.get("reprobes", 0) + 1
                refreshed = perturbed = True
                du = None
                budget = corrections + self.iterations
            done = tol is not None and rmax <= tol and not perturbed
            if done or (corrections >= 1 and (tol is None or corrections >= budget)):
                break
            du = dense.solve(jac, -r)
            r_old, rmax_old = r, rmax
            self.lam0[c] += du[:nc]
            self.lam1[c] += du[nc:] / h
            corrections += 1
            perturbed = False
            r = self._trial(t, h, c, again=True)
        return (None if self.jacobian == "w" else jac - jac_w), r, corrections

    def _solve_in_c(self, fast, t: float, h: float, learned: np.ndarray | None, save: bool
                    ) -> tuple[np.ndarray | None, np.ndarray, int]:
        """:meth:`_solve` in C (``cosim_solve``, the same calls and arithmetic): every dof a constraint one, W
        declared, the joined units' trials in C, no refined sub-step, no exchange after a restore."""
        learned, r, pv, corrections, probes, reprobes = fast.solve(t, h, self.lam0, self.lam1, learned, save)
        if probes:
            self.cost["probes"] = self.cost.get("probes", 0) + probes
        if reprobes:
            self.cost["reprobes"] = self.cost.get("reprobes", 0) + reprobes
        self._trial_pv = (pv[:2], pv[2:])
        return (None if self.jacobian == "w" else learned), r, corrections

    def _worst(self, c: np.ndarray, r: np.ndarray) -> tuple[str, float]:
        """The hinge with the largest |residual| in ``r`` (rows [g; h g'] of the dofs ``c``) and that value (m)."""
        nc = len(c)
        k = int(np.nanargmax(np.abs(r))) if np.any(np.isfinite(r)) else 0
        dof = int(c[k % nc])
        name = next(h.name for h, d in zip(self.hs.hinges, self.hs.dofs) if dof in d)
        return name, float(np.max(np.abs(r)))

    def _residuals(self, c: np.ndarray, r: np.ndarray) -> dict[str, float]:
        """Largest |residual| per constraint hinge (m; position and h times velocity rows)."""
        nc = len(c)
        out = {}
        for i in self.c_ids:
            rows = [k for k in range(nc) if int(c[k]) in set(self.hs.dofs[i].tolist())]
            rows += [nc + k for k in rows]
            out[self.hs.hinges[i].name] = float(np.max(np.abs(r[rows])))
        return out

    def _unconverged(self, t: float, h: float, c: np.ndarray, r: np.ndarray,
                     first: tuple[np.ndarray, np.ndarray]) -> list | None:
        """The step ended above ``tol``: apply ``on_residual``. Returns the sub-steps taken ('refine'), or
        None (the step is kept: 'warn')."""
        name, value = self._worst(c, r)
        above = [n for n, v in self._residuals(c, r).items() if not v <= self.tol]
        where = f"hinge {name}: residual {value:.3g} m above tol {self.tol:g} m at t={t:.9g} s (step {h:g} s)"
        if self.on_residual == "fail":
            raise HingeResidualError(f"{where}; on_residual='fail'")
        if self.on_residual == "warn":
            for n in above:
                self.stats[n]["steps_above_tol"] += 1
                if n not in self._warned:
                    self._warned.add(n)
                    warnings.warn(f"{where}; kept (on_residual='warn', further steps counted in "
                                  "df.attrs['hinge'])", stacklevel=2)
            return None
        segments = self._refine(t, h, c, first)
        if segments is None:
            raise HingeResidualError(f"{where}; still above it in {2 ** self.refine_depth} sub-steps "
                                     f"(on_residual='refine', refine_depth={self.refine_depth})")
        for n in above:
            self.stats[n]["refined_steps"] += 1
        self.cost["refined_steps"] = self.cost.get("refined_steps", 0) + 1
        return segments

    def _refine(self, t: float, h: float, c: np.ndarray, first: tuple[np.ndarray, np.ndarray]) -> list | None:
        """Retake the joined units' step [t, t+h] as m = 2, 4, ... 2^refine_depth equal sub-steps, each
        solved to ``tol`` by the same corrector (its own learned Jacobian per sub-step size, probed when
        new), until every sub-step meets ``tol``. Signals into the joined units: held inputs as set at t,
        rate inputs following the step's polynomial over each sub-step. Returns the sub-steps
        [(lam0, lam1, length, residual, pos, vel)], or None (the units are left at t+h of the last try)."""
        for unit in self.c_units:
            unit.restore_state()
        states = [u.get_state() for u in self.c_units]
        entries = [k for u in self.c_units for k in self.signals.entries_of(u.name)]
        try:
            for depth in range(1, self.refine_depth + 1):
                if depth > 1:
                    for u, st in zip(self.c_units, states):
                        u.set_state(st, t)
                m = 2 ** depth
                d = h / m
                lam0, lam1 = first[0].copy(), first[1].copy()
                segments = []
                for j in range(m):
                    s = j * d
                    ts, hj = t + s, (d if j < m - 1 else h - s)
                    self.lam0[c], self.lam1[c] = lam0[c] + lam1[c] * s, lam1[c]
                    self._sub = (ts, hj, entries)
                    if entries:
                        self.extrapolation.apply(ts, hj, entries)
                    learned, r, corrections = self._solve(ts, hj, c, self._sub_jac.get(m), save=True)
                    self._sub = None
                    self._sub_jac[m] = learned
                    self.cost["corrections"] += corrections
                    if not np.max(np.abs(r)) <= self.tol:
                        break
                    lam0[c], lam1[c] = self.lam0[c] - self.lam1[c] * s, self.lam1[c]
                    segments.append((self.lam0.copy(), self.lam1.copy(), hj, r, *self._trial_pv))
                else:
                    return segments
            return None
        finally:
            self._sub = None
            for u, st in zip(self.c_units, states):
                u.free_state(st)

    def _account(self, r: np.ndarray | None, segments: list | None) -> None:
        """Largest residual per hinge over the committed step (its final trial, or every sub-step)."""
        c = self.c_dofs
        for res in ([r] if segments is None else [seg[3] for seg in segments]):
            for n, v in self._residuals(c, res).items():
                st = self.stats[n]
                if not v <= st["max_residual"]:
                    st["max_residual"] = v

    _STATE = ("lam0", "lam1", "lam_end", "_coeffs", "_jac", "_jac_h", "hist_t", "hist_lam", "work", "cost",
              "max_violation", "pos", "vel", "_trial_pv", "stats", "_sub_jac")

    def save_start_up(self) -> dict:
        """The method's state before the signal coupling's start-up window (restored after it)."""
        return _copied({k: getattr(self, k) for k in self._STATE}, {})

    def restore_start_up(self, memo: dict, last: bool = False) -> None:
        """The state :meth:`save_start_up` saved, as copies (``last``: the memo's last use, its own values)."""
        for k, v in (memo if last else _copied(memo, {})).items():
            if k == "stats":  # in place: df.attrs["hinge"] refers to these records
                for name, st in v.items():
                    self.stats[name].update(st)
            else:
                setattr(self, k, v)

    def get_state(self) -> State:
        """The signal coupling's state and the hinge solver's (``_STATE``: forces (N, N/s), force history,
        step coefficients, learned Jacobian, hinge points (m, m/s), work (J), counters)."""
        return {"signals": self.signals.get_state(),
                "hinges": copy.deepcopy({k: getattr(self, k) for k in self._STATE})}

    def set_state(self, state: State) -> None:
        self.signals.set_state(state["signals"])
        saved = state["hinges"]
        for k in self._STATE:
            old, new = getattr(self, k), saved[k]
            if isinstance(old, np.ndarray) and isinstance(new, np.ndarray) and old.shape == new.shape:
                old[...] = new  # in place: the compiled loop may hold these arrays
            elif k == "_coeffs":
                setattr(self, k, [tuple(e) for e in new])
            elif k == "stats":  # in place: df.attrs["hinge"] refers to these records
                for name, st in new.items():
                    self.stats[name].update(st)
            else:
                setattr(self, k, tuple(new) if k == "_trial_pv" and new is not None else new)

    @staticmethod
    def _work(h: float, lam0: np.ndarray, lam1: np.ndarray, p0: np.ndarray, v0: np.ndarray, p1: np.ndarray,
              v1: np.ndarray) -> np.ndarray:
        """Work per dof (J) of the force lam0 + lam1 s over a step of length h (Simpson's rule with the
        cubic Hermite hinge-point velocity at mid-step)."""
        lam_mid, lam_end = lam0 + 0.5 * h * lam1, lam0 + h * lam1
        vmid = 1.5 * (p1 - p0) / h - 0.25 * (v0 + v1)  # cubic Hermite velocity at mid-step
        power = lambda lam, v: lam * (v[0] - v[1])  # noqa: E731 - net power into both bodies per dof
        return h / 6.0 * (power(lam0, v0) + 4.0 * power(lam_mid, vmid) + power(lam_end, v1))

    def _bonds(self, h: float, segments: list | None = None, window: bool = False) -> None:
        """Power bonds and work of every hinge over the step just taken (over each sub-step of a refined
        one); history of the force. ``window`` (a start-up window's step, not refined): the hinge points and
        the force at the step's end only, the work and gap being discarded after the window."""
        hs = self.hs
        p0, v0 = self.pos, self.vel
        # the last trial read every hinge point after its final step unless other hinge modes stepped later
        final = self._trial_pv is not None and not len(self.p_dofs) and not len(self.b_dofs)
        p1, v1 = self._trial_pv if final else hs.read_pv()
        lam0, lam1 = self.lam0, self.lam1
        if window and segments is None:
            self.pos, self.vel = p1, v1
            self.lam_end = lam0 + h * lam1
            return
        dw = self._work(h, lam0, lam1, p0, v0, p1, v1)
        gap_max = 0.0
        if segments is not None:  # constraint dofs: sub-step by sub-step (the others over the whole step)
            c = self.c_dofs
            pa, va = p0, v0
            sub = np.zeros_like(dw)
            for s0, s1, hj, _r, pb, vb in segments:
                sub = sub + self._work(hj, s0, s1, pa, va, pb, vb)
                gap_max = max(gap_max, float(np.max(np.abs(pb[0] - pb[1])[c])))
                pa, va = pb, vb
            dw[c] = sub[c]
        for i, d in enumerate(hs.dofs):
            self.work[i] += dense.total(dw[d])
        self.pos, self.vel = p1, v1
        self.lam_end = lam0 + h * lam1
        if segments is not None:
            c = self.c_dofs
            self.lam_end[c] = lam0[c] + segments[-1][2] * lam1[c]
        gap = np.abs(p1[0] - p1[1])
        if len(self.c_dofs):
            self.max_violation = max(self.max_violation, gap_max, float(np.max(gap[self.c_dofs])))

    def rollback(self, t: float) -> None:
        """The execution restored every unit to t (discard retry): re-read the hinge points."""
        self.signals.rollback(t)
        self._coeffs.clear()
        self.pos, self.vel = self.hs.read_pv()

    # ------------------------------------------------------------------ results
    def extra_columns(self) -> dict[str, str]:
        """Result columns this method adds (name -> SI unit)."""
        cols: dict[str, str] = {}
        for h in self.hs.hinges:
            for a in h.axes:
                cols[f"hinge.{h.name}.f{a}"] = "N"
            cols.update({f"hinge.{h.name}.gap": "m", f"hinge.{h.name}.gap_rate": "m/s",
                         f"hinge.{h.name}.power_a": "W", f"hinge.{h.name}.power_b": "W",
                         f"hinge.{h.name}.work": "J"})
        return cols

    def extra_values(self) -> np.ndarray:
        """Values of :meth:`extra_columns` at the current communication point."""
        out = []
        p, v, lam = self.pos, self.vel, self.lam_end
        for i, d in enumerate(self.hs.dofs):
            out.extend(lam[d])
            out.append(dense.norm(p[0, d] - p[1, d]))
            out.append(dense.norm(v[0, d] - v[1, d]))
            out.append(dense.dot(lam[d], v[0, d]))
            out.append(dense.dot(-lam[d], v[1, d]))
            out.append(self.work[i])
        return np.array(out)

    def extra_meta(self) -> dict:
        """Entries for ``df.attrs``: the per-hinge coupling choice (``hinges``) and, per constraint hinge,
        the corrector's record (``hinge``): ``max_residual`` (m, largest final max(|g|, H |g'|) of a
        committed step or sub-step), ``refined_steps`` (macro steps retaken as sub-steps),
        ``steps_above_tol`` (steps kept above ``tol``, on_residual='warn'), with ``tol`` (m)."""
        return {"hinges": self.report, "hinge": self.stats}  # live: the record is filled while running

    def describe(self) -> str:
        modes = ", ".join(f"{h.name}: {m}" for h, m in zip(self.hs.hinges, self.modes)) if hasattr(self, "hs") else ""
        tol = f", tol {self.tol:g} m, up to {self.iterations} corrections" if self.tol is not None else ""
        return f"{self.name} hinge coupling ({modes}){tol}; signals jacobi, extrapolation order {self.order}"


class BaumgarteCoupling(HingeCoupling):
    """Every hinge by Baumgarte stabilization (no rollback)."""

    name = "baumgarte"
    force = "baumgarte"


class PenaltyCoupling(HingeCoupling):
    """Every hinge as a penalty bushing (what a signal-only master can do)."""

    name = "penalty"
    force = "penalty"


def _copied(v: object, seen: dict[int, np.ndarray]) -> object:
    """``copy.deepcopy`` of the solver state's plain values (arrays, lists, tuples, dicts, numbers, strings,
    None), in a fraction of its time: each array copied once, so arrays shared in ``v`` stay shared."""
    if isinstance(v, np.ndarray):
        out = seen.get(id(v))
        if out is None:
            out = seen[id(v)] = v.copy()
        return out
    if isinstance(v, dict):
        return {k: _copied(x, seen) for k, x in v.items()}
    if isinstance(v, list):
        return [_copied(x, seen) for x in v]
    if isinstance(v, tuple):
        return tuple(_copied(x, seen) for x in v)
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return copy.deepcopy(v)


class _HingeForces:
    """The hinge forces of one unit for a sub-step starting at offset s: value lambda0 + lambda1 s."""

    def __init__(self, method: HingeCoupling) -> None:
        # the method holds this object: a weak reference back, so no cycle keeps a finished run's method, its
        # context and units (about 600 objects a tractor call) for the cyclic garbage collector to find
        self.method = weakref.proxy(method)

    def set_at(self, unit: str, s: float) -> None:
        m = self.method
        m.hs.set_forces(m.lam0 + m.lam1 * s, m.lam1, unit)


HINGE_METHODS: dict[str, type[Algorithm]] = {"constraint": HingeCoupling, "baumgarte": BaumgarteCoupling,
                                             "penalty": PenaltyCoupling}
