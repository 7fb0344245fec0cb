"""Hinge constraints between bodies in different FMUs: declarations, resolution, assembly, block solve.

A hinge ties a point of body ``a`` to a point of body ``b`` along its axes (1-D, planar 2-D, spherical
3-D): g = p_a - p_b = 0; or an angle of ``a`` to an angle of ``b`` (a rotation lock, position unit rad: its
"force" is a torque in N.m). The hinge force lambda acts on a, -lambda on b. All hinges of a system are
stacked into one vector of ``n`` degrees of freedom; per side the master reads positions, velocities and
accelerations of the hinge points and writes the force value and slope (one batched call per unit).

The interface inverse masses W of all bodies are assembled into the n x n matrix
G_ij = sum over bodies b of s_bi s_bj W_b(point of hinge i, point of hinge j), s = +1 on side a, -1 on
side b, so that d(a_a - a_b)/d lambda = G. A chain (balloon - load bar - package - gondola) gives a
block-tridiagonal G; bodies holding two hinges contribute the off-diagonal cross blocks. G is solved
densely (n is small: 2 or 3 per hinge).

W comes from declared outputs (``W.P.Q.ab`` by convention, or explicit names) or, when a unit declares
none, is estimated by finite differences of the hinge-point accelerations (direct feedthrough from the
force inputs); without either, only the penalty bushing is possible.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...describe.system import Hinge, HingeSide
from ...errors import UserError, article, close_matches, did_you_mean
from ...fmi.unit import ModelInfo, Unit

MODES = ("auto", "constraint", "baumgarte", "penalty")
#: units of position, velocity, acceleration, force, force rate: a hinge on points, or on angles (a rotation
#: lock such as the balloon's spin lock: angle, rate, angular acceleration, torque), chosen by the position's unit
LINEAR_UNITS = ("m", "m/s", "m/s2", "N", "N/s")
ANGULAR_UNITS = ("rad", "rad/s", "rad/s2", "N.m", "N.m/s")
_SIDE_LISTS = ("position", "velocity", "acceleration", "force", "force_rate")


# ---------------------------------------------------------------------------------------------- parsing
def _side(raw: Any, where: str, path: Path, d: int) -> HingeSide:
    if isinstance(raw, str):
        comp, dot, point = raw.partition(".")
        if not dot or not comp or not point:
            raise UserError(f"{path}: {where}: expected 'component.point', got {raw!r}")
        return HingeSide(comp, point)
    if not isinstance(raw, dict):
        raise UserError(f"{path}: {where}: expected 'component.point' or a table, got {raw!r}")
    known = {"component", "point", "cross", "inverse_mass", *_SIDE_LISTS}
    for key in raw:
        if key not in known:
            raise UserError(f"{path}: {where}: unknown field {key!r}{did_you_mean(close_matches(key, known))} "
                            f"(expected one of {', '.join(sorted(known))})")
    comp = raw.get("component")
    if not isinstance(comp, str) or not comp:
        raise UserError(f"{path}: {where}: missing field 'component'")
    side = HingeSide(comp, raw.get("point"))
    for key in _SIDE_LISTS:
        if key in raw:
            names = raw[key]
            if not isinstance(names, list) or len(names) != d or not all(isinstance(x, str) for x in names):
                raise UserError(f"{path}: {where}.{key}: expected {d} variable name(s), one per axis, got {names!r}")
            setattr(side, key, list(names))
    if "inverse_mass" in raw:
        w = raw["inverse_mass"]
        if not (isinstance(w, list) and len(w) == d and all(isinstance(r, list) and len(r) == d for r in w)):
            raise UserError(f"{path}: {where}.inverse_mass: expected a {d} x {d} list of output names, got {w!r}")
        side.inverse_mass = [list(r) for r in w]
    cross = raw.get("cross", {})
    if not isinstance(cross, dict):
        raise UserError(f"{path}: {where}.cross: expected a table {{other hinge = [[names]]}}")
    side.cross = {k: [list(r) for r in v] for k, v in cross.items()}
    return side


def parse_hinges(raw: Any, path: Path) -> list[Hinge]:
    """The ``[[hinges]]`` tables of a scenario file (errors name file and field)."""
    if not isinstance(raw, list):
        raise UserError(f"{path}: hinges: expected an array of tables [[hinges]]")
    out: list[Hinge] = []
    names: set[str] = set()
    for i, h in enumerate(raw):
        where = f"hinges[{i}]"
        if not isinstance(h, dict):
            raise UserError(f"{path}: {where}: expected a table")
        known = {"name", "a", "b", "axes", "stiffness", "damping", "mode"}
        for key in h:
            if key not in known:
                raise UserError(f"{path}: {where}: unknown field {key!r}{did_you_mean(close_matches(key, known))} "
                                f"(expected one of {', '.join(sorted(known))})")
        name = h.get("name", f"h{i}")
        if not isinstance(name, str) or not name or "." in name:
            raise UserError(f"{path}: {where}.name: expected a name without dots, got {name!r}")
        if name in names:
            raise UserError(f"{path}: {where}.name: hinge {name!r} declared twice")
        names.add(name)
        axes = h.get("axes", ["x"])
        if not (isinstance(axes, list) and 1 <= len(axes) <= 3 and all(isinstance(a, str) and a for a in axes)
                and len(set(axes)) == len(axes)):
            raise UserError(f"{path}: {where}.axes: expected 1 to 3 distinct axis names such as [\"x\", \"z\"], "
                            f"got {axes!r}")
        for key in ("a", "b"):
            if key not in h:
                raise UserError(f"{path}: {where}: missing field '{key}'")
        values = {}
        for key in ("stiffness", "damping"):
            v = h.get(key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0):
                raise UserError(f"{path}: {where}.{key}: expected a number >= 0, got {v!r}")
            values[key] = None if v is None else float(v)
        mode = h.get("mode", "auto")
        if mode not in MODES:
            raise UserError(f"{path}: {where}.mode: expected one of {', '.join(MODES)}, got {mode!r}")
        d = len(axes)
        out.append(Hinge(name, _side(h["a"], f"{where}.a", path, d), _side(h["b"], f"{where}.b", path, d),
                         list(axes), values["stiffness"], values["damping"], mode))
    return out


# ---------------------------------------------------------------------------------------------- resolution
@dataclass
class SideNames:
    """Fully resolved variable names of one hinge side (one entry per axis)."""

    component: str
    position: list[str]
    velocity: list[str]
    acceleration: list[str] | None
    force: list[str]
    force_rate: list[str] | None
    inverse_mass: list[list[str]] | None
    cross: dict[str, list[list[str]]] = field(default_factory=dict)


def _names(side: HingeSide, key: str, pattern: str, axes: list[str]) -> list[str] | None:
    given = getattr(side, key)
    if given is not None:
        return given
    if side.point is None:
        return None
    return [pattern.format(p=side.point, a=a) for a in axes]


def resolve_hinges(hinges: list[Hinge], infos: dict[str, ModelInfo]) -> tuple[list[SideNames], list[str]]:
    """Resolve names by convention, check them against the model descriptions; returns (sides, problems).

    ``sides`` holds 2 entries per hinge (a, b). Missing W or acceleration names are not problems (they
    select a fallback); missing positions, velocities or forces are.
    """
    problems: list[str] = []
    sides: list[SideNames] = []
    points: dict[tuple[str, str], str] = {}
    for h in hinges:
        for tag, side in (("a", h.a), ("b", h.b)):
            where = f"hinge {h.name}.{tag}"
            info = infos.get(side.component)
            if info is None:
                problems.append(f"{where}: no component '{side.component}' (have {', '.join(infos)})")
                sides.append(SideNames(side.component, [], [], None, [], None, None))
                continue
            ax = h.axes
            res = SideNames(
                side.component,
                _names(side, "position", "{p}.{a}", ax) or [],
                _names(side, "velocity", "{p}.v{a}", ax) or [],
                _names(side, "acceleration", "{p}.a{a}", ax),
                _names(side, "force", "{p}.f{a}", ax) or [],
                _names(side, "force_rate", "{p}.f{a}_rate", ax),
                side.inverse_mass,
                dict(side.cross),
            )
            if res.inverse_mass is None and side.point is not None:
                res.inverse_mass = [[f"W.{side.point}.{side.point}.{a}{b}" for b in ax] for a in ax]
            first = info.variables.get(res.position[0]) if res.position else None
            units = ANGULAR_UNITS if first is not None and first.unit == "rad" else LINEAR_UNITS
            for (key, causality, required), unit in zip((("position", "output", True),
                                                         ("velocity", "output", True),
                                                         ("acceleration", "output", False),
                                                         ("force", "input", True),
                                                         ("force_rate", "input", False)), units):
                names = getattr(res, key)
                if not names:
                    if required:
                        problems.append(f"{where}: no {key} names (give 'point' or '{key}')")
                    continue
                missing = [n for n in names if n not in info.variables]
                if missing:
                    if required:
                        problems.append(f"{where}.{key}: {side.component} ({info.path.name}) has no variable "
                                        f"{', '.join(repr(m) for m in missing)}")
                    setattr(res, key, None)
                    continue
                for n in names:
                    v = info.variables[n]
                    if v.causality != causality:
                        problems.append(f"{where}.{key}: {side.component}.{n} is {article(v.causality)}, "
                                        f"expected {article(causality)}")
                    elif v.unit and v.unit != unit:
                        problems.append(f"{where}.{key}: {side.component}.{n} has unit {v.unit}, expected {unit}")
            if res.inverse_mass is not None:
                flat = [n for row in res.inverse_mass for n in row]
                if not all(n in info.variables and info.variables[n].causality == "output" for n in flat):
                    res.inverse_mass = None
            for f in res.force or []:
                key = (side.component, f)
                if key in points:
                    problems.append(f"{where}: force input {side.component}.{f} is already driven by hinge "
                                    f"{points[key]}; join several bodies at one point through separate points")
                points[key] = h.name
            sides.append(res)
    return sides, problems


def cross_names(hinges: list[Hinge], sides: list[SideNames], infos: dict[str, ModelInfo], i: int, si: int,
                j: int, sj: int) -> list[list[str]] | None:
    """Names of the cross block W(point of hinge i, point of hinge j) on the body shared by side si of
    hinge i and side sj of hinge j (explicit ``cross`` first, then the naming convention)."""
    side_i = sides[2 * i + si]
    hi, hj = hinges[i], hinges[j]
    if hj.name in side_i.cross:
        return side_i.cross[hj.name]
    pi = (hi.a, hi.b)[si].point
    pj = (hj.a, hj.b)[sj].point
    if pi is None or pj is None:
        return None
    names = [[f"W.{pi}.{pj}.{a}{b}" for b in hj.axes] for a in hi.axes]
    info = infos[side_i.component]
    if all(n in info.variables for row in names for n in row):
        return names
    return None


# ---------------------------------------------------------------------------------------------- runtime
class _Gather:
    """Batched reads of (unit, name) -> (side, dof) entries: one RealBlock per unit."""

    def __init__(self, units: dict[str, Unit], entries: list[tuple[str, str, int, int]], n: int) -> None:
        per: dict[str, list[tuple[str, int, int]]] = {}
        for comp, name, side, dof in entries:
            per.setdefault(comp, []).append((name, side, dof))
        self.n = n
        self.parts = [(units[c].block([e[0] for e in es]), np.array([e[1] for e in es]),
                       np.array([e[2] for e in es])) for c, es in per.items()]

    def read(self, rows: int = 2) -> np.ndarray:
        """rows x n array (row = side, or 2 + side for the velocities of a joint read)."""
        out = np.zeros((rows, self.n))
        for block, side, dof in self.parts:
            out[side, dof] = block.get()
        return out


class HingeSet:
    """All hinges of an execution, resolved to units; stacked degrees of freedom ``n``.

    Sign convention: lambda (N) is the force on side a, -lambda on side b; g = p_a - p_b (m).
    """

    def __init__(self, hinges: list[Hinge], units: dict[str, Unit]) -> None:
        infos = {k: u.info for k, u in units.items()}
        sides, problems = resolve_hinges(hinges, infos)
        if problems:
            raise UserError("hinges: " + "\n  ".join([f"{len(problems)} problem(s):", *problems]))
        self.hinges, self.sides, self.units = hinges, sides, units
        self.dofs: list[np.ndarray] = []
        k = 0
        for h in hinges:
            self.dofs.append(np.arange(k, k + len(h.axes)))
            k += len(h.axes)
        self.n = k
        pos, acc = [], []
        self.force_parts: dict[str, list[tuple[str, int, int, bool]]] = {}
        for i, _h in enumerate(hinges):
            for s in (0, 1):
                sd = sides[2 * i + s]
                for ax, dof in enumerate(self.dofs[i]):
                    pos.append((sd.component, sd.position[ax], s, dof))
                    pos.append((sd.component, sd.velocity[ax], 2 + s, dof))
                    if sd.acceleration:
                        acc.append((sd.component, sd.acceleration[ax], s, dof))
                    self.force_parts.setdefault(sd.component, []).append((sd.force[ax], s, dof, False))
                    if sd.force_rate:
                        self.force_parts[sd.component].append((sd.force_rate[ax], s, dof, True))
        self._pv = _Gather(units, pos, self.n)
        self.has_acc = [bool(sides[2 * i].acceleration and sides[2 * i + 1].acceleration) for i in range(len(hinges))]
        self._acc = _Gather(units, acc, self.n)
        self._force_blocks = []
        for comp, es in self.force_parts.items():
            block = units[comp].block([e[0] for e in es])
            sign = np.array([1.0 if e[1] == 0 else -1.0 for e in es])
            self._force_blocks.append((block, sign, np.array([e[2] for e in es]), np.array([e[3] for e in es])))
        self._force_picks = [dof + self.n * is_rate.astype(int) for _, _, dof, is_rate in self._force_blocks]
        self.has_rate = [bool(sides[2 * i].force_rate and sides[2 * i + 1].force_rate) for i in range(len(hinges))]
        self._w_setup(infos)

    @classmethod
    def reused(cls, hinges: list[Hinge], units: dict[str, Unit], kept: dict | None) -> HingeSet:
        """A HingeSet of ``hinges`` over ``units``: with ``kept`` (a pool's plans, :class:`Context`), the one kept
        there when it joins the very same unit objects (a pool's units, reset, not re-instantiated) by equal
        hinges, else a new one, kept. A HingeSet holds no run state: names, indices and the units' blocks."""
        if kept is None:
            return cls(hinges, units)
        old = kept.get(("hinge set",))
        if (old is not None and old["names"] == list(units) and len(old["units"]) == len(units)
                and all(a is b for a, b in zip(old["units"], units.values())) and old["hinges"] == hinges):
            old["set"].units = units  # this run's dict (the last run's is emptied when it closes)
            return old["set"]
        new = cls(hinges, units)
        kept["hinge set",] = {"set": new, "names": list(units), "units": list(units.values()),
                              "hinges": copy.deepcopy(hinges)}
        return new

    # ------------------------------------------------------------------ W assembly
    def _w_setup(self, infos: dict[str, ModelInfo]) -> None:
        """Per unit: W output names and where each lands in G (row, col, sign)."""
        hinges, sides = self.hinges, self.sides
        self.has_w = [sides[2 * i].inverse_mass is not None and sides[2 * i + 1].inverse_mass is not None
                      for i in range(len(hinges))]
        self.missing_cross: list[str] = []
        entries: dict[str, list[tuple[str, int, int, float]]] = {}
        for i in range(len(hinges)):
            for si in (0, 1):
                body = sides[2 * i + si].component
                for j in range(len(hinges)):
                    for sj in (0, 1):
                        if sides[2 * j + sj].component != body:
                            continue
                        if i == j and si != sj:
                            continue  # a hinge from a body to itself has no meaning; rejected below
                        names = sides[2 * i + si].inverse_mass if (i == j) else cross_names(
                            hinges, sides, infos, i, si, j, sj)
                        if names is None:
                            if i != j:
                                self.missing_cross.append(f"{body}: {hinges[i].name} x {hinges[j].name}")
                            continue
                        sign = (1.0 if si == 0 else -1.0) * (1.0 if sj == 0 else -1.0)
                        for r, row in enumerate(names):
                            for c, name in enumerate(row):
                                entries.setdefault(body, []).append(
                                    (name, self.dofs[i][r], self.dofs[j][c], sign))
        for i, h in enumerate(hinges):
            if sides[2 * i].component == sides[2 * i + 1].component:
                raise UserError(f"hinge {h.name}: both sides are on component {sides[2 * i].component}")
        self._w_parts = []
        for body, es in entries.items():
            block = self.units[body].block([e[0] for e in es])
            self._w_parts.append((block, np.array([e[1] for e in es]), np.array([e[2] for e in es]),
                                  np.array([e[3] for e in es])))
        self._w_unique = [len(set(zip(rows.tolist(), cols.tolist()))) == len(rows)
                          for _, rows, cols, _ in self._w_parts]

    def read_w(self) -> np.ndarray:
        """G = d(a_a - a_b)/d lambda from the declared W outputs (n x n)."""
        g = np.zeros((self.n, self.n))
        for (block, rows, cols, sign), unique in zip(self._w_parts, self._w_unique):
            if unique:  # each entry once: += adds element by element as np.add.at does
                g[rows, cols] += sign * block.get()
            else:
                np.add.at(g, (rows, cols), sign * block.get())
        return g

    def estimate_w(self, lam0: np.ndarray, lam1: np.ndarray, dofs: np.ndarray) -> np.ndarray:
        """G restricted to ``dofs`` by finite differences of the acceleration outputs (feedthrough)."""
        g = np.zeros((self.n, self.n))
        self.set_forces(lam0, lam1)
        base = self.read_acc()
        for j in dofs:
            delta = 1e-3 * (1.0 + abs(lam0[j]))
            lp = lam0.copy()
            lp[j] += delta
            self.set_forces(lp, lam1)
            g[:, j] = (self.read_acc() - base) / delta
        self.set_forces(lam0, lam1)
        return g

    # ------------------------------------------------------------------ transfers
    def read_pv(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities, each 2 x n (row 0 side a, row 1 side b)."""
        pv = self._pv.read(4)
        return pv[:2], pv[2:]

    def read_acc(self) -> np.ndarray:
        """a_a - a_b (n) with the force values currently set."""
        a = self._acc.read()
        return a[0] - a[1]

    def set_forces(self, lam0: np.ndarray, lam1: np.ndarray, unit: str | None = None) -> None:
        """Force value and slope: +lambda on side a, -lambda on side b (one call per unit; only the
        unit named ``unit`` if given)."""
        both = np.concatenate((lam0, lam1))  # picked by dof + n is_rate: the values np.where would pick
        for (block, sign, _dof, _is_rate), pick in zip(self._force_blocks, self._force_picks):
            if unit is None or block.unit.name == unit:
                block.set(sign * both[pick])

    def transfers(self) -> dict[str, list[tuple]]:
        """The batched transfers, for the compiled loop: ``w`` (block, rows, cols, signs) adding
        sign * value into G[row, col]; ``pv`` (block, rows, dofs) with rows 0/1 the positions of side a/b
        and 2/3 their velocities; ``force`` (block, signs, dofs, is_rate) setting sign * (lambda1 if
        is_rate else lambda0)[dof]."""
        return {"w": list(self._w_parts), "pv": list(self._pv.parts), "force": list(self._force_blocks)}

    def units_of(self, hinge_ids: list[int]) -> list[str]:
        """Components joined by the given hinges (sorted, unique)."""
        return sorted({self.sides[2 * i + s].component for i in hinge_ids for s in (0, 1)})

    def rollback_ok(self, i: int) -> bool:
        return all(self.units[self.sides[2 * i + s].component].can_rollback for s in (0, 1))

    def dof_index(self, hinge_ids: list[int]) -> np.ndarray:
        return np.concatenate([self.dofs[i] for i in hinge_ids]) if hinge_ids else np.zeros(0, int)


def step_matrix(g: np.ndarray, h: float) -> np.ndarray:
    """J of the position+velocity residual at t+h w.r.t. (lambda0, lambda1): G (x) [[h^2/2, h^3/6], [h, h^2/2]].

    Unknowns ordered [lambda0 (n); lambda1 (n)], residuals [g (n); gdot (n)].
    """
    n = len(g)
    out = np.empty((2 * n, 2 * n))
    out[:n, :n] = g * (h * h / 2.0)
    out[:n, n:] = g * (h ** 3 / 6.0)
    out[n:, :n] = g * h
    out[n:, n:] = g * (h * h / 2.0)
    return out
