"""Plausibility checks that run with every result: ``df.attrs["checks"]`` and ``df.attrs["warnings"]``.

Every run evaluates, over every communication point (before any ``every`` decimation):

* ``hinge_gap`` per hinge: the largest distance |p_a - p_b| (m) of its two hinge points (the
  ``hinge.NAME.gap`` values); threshold 1e-9 m for hinges coupled by constraint forces, 1e-3 m for Baumgarte
  and penalty hinges (which keep a deflection by design);
* ``power_bond`` per port connection: the net residual work the coupling created or destroyed (J, the
  ``bond.A--B.residual`` of :mod:`cosim.run.coupling.power` at the end) relative to the energy moved through the
  bond, integral |P| dt (J, trapezoidal over the communication points, summed in time order by the power monitor
  as the run goes: ``PowerMonitor.through``); threshold 1e-3. Evaluated whether or not ``power=True`` shows the
  bond columns (which the check does not read);
* ``energy_drift`` where the scenario's system registers an energy function (``cosim.describe.registry.register(...,
  energy=fn)``, :func:`energy_sum`): the largest change of the total energy from its start value, relative to
  the energy the components exchange (the sum over components of the range of their own energies); a
  ``conservative`` system counts both signs, a passive one (dampers, no forcing) only a gain. Threshold 1e-3;
* what a system registers as ``limits`` (modelling limits such as the quarter car's tyre in tension):
  functions of the recorded values returning :class:`Check` objects of the same form.

A check beyond its threshold adds one line to ``attrs["warnings"]`` (the CLI prints it). Checks read only the
values the master already exchanges; energy and limit outputs a scenario does not record are read as hidden
columns (not in the result).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..io.observers import Recorder

HINGE_GAP_TOL = {"constraint": 1e-9}  # m; other hinge modes: HINGE_GAP_LOOSE
HINGE_GAP_LOOSE = 1e-3  # m, Baumgarte and penalty hinges
BOND_TOL = 1e-3  # residual work / energy through the bond
ENERGY_TOL = 1e-3  # energy change / energy exchanged by the components


@dataclass
class Check:
    """One invariant of one subject: ``value`` against ``threshold`` (both in ``unit``), ``measure`` says what
    was measured and how."""

    name: str
    subject: str
    value: float
    threshold: float
    unit: str
    measure: str

    @property
    def ok(self) -> bool:
        return bool(math.isfinite(self.value) and self.value <= self.threshold)

    def as_dict(self) -> dict:
        return {"name": self.name, "subject": self.subject, "value": self.value, "threshold": self.threshold,
                "unit": self.unit, "measure": self.measure, "ok": self.ok}  # dataclasses.asdict deep-copies: 0.3 ms

    def warning(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return (f"check {self.name} {self.subject}: {self.value:.3g}{unit} exceeds {self.threshold:g}{unit} "
                f"({self.measure})")


class EnergySum:
    """The total energy as the sum of the components' energy outputs ``columns`` (J each); a picklable energy
    function for :func:`cosim.describe.registry.register` (``energy=``, checkpoints keep it)."""

    def __init__(self, columns: list[str], conservative: bool = True) -> None:
        self.outputs = list(columns)
        self.parts = list(columns)
        self.conservative = conservative

    def __call__(self, values: dict[str, np.ndarray]) -> np.ndarray:
        return sum(values[c] for c in self.parts)


def energy_sum(columns: list[str], conservative: bool = True) -> EnergySum:
    """An energy function for :func:`cosim.describe.registry.register` (``energy=``): the sum of the components' energy
    outputs ``columns`` (J each); ``conservative`` False for passive systems with dampers (only a gain is
    implausible)."""
    return EnergySum(columns, conservative)


class InvariantRecorder:
    """The columns the checks read, at every communication point (whatever ``every`` the result keeps): rows of
    the run's result storage (:meth:`bind`: a :class:`~cosim.io.observers.Recorder` with ``every`` 1 whose spare
    rows hold the columns the result does not show; :mod:`cosim.run.recording`), read where they were written,
    never copied."""

    def __init__(self, wanted: list[str]) -> None:
        self.wanted = list(dict.fromkeys(wanted))
        self.names: list[str] = []
        self._store: Recorder | None = None

    def bind(self, store: Recorder, rows: dict[str, int]) -> None:
        """Read the wanted columns from ``store``'s rows ``rows`` (column name -> row of its data array; the
        time is row 0)."""
        self.names = [c for c in self.wanted if c in rows]
        self._rows = np.array([0, *(rows[c] for c in self.names)], dtype=np.intp)
        self._store = store

    def __len__(self) -> int:
        return 0 if self._store is None else len(self._store)

    def rows_from(self, start: int) -> np.ndarray:
        """The checked rows ``[t, values...]`` from row ``start`` on (what a checkpoint journal appends); none
        when no check reads a column."""
        if not self.names:
            return np.empty((0, len(self.names) + 1))
        return np.ascontiguousarray(self._store.room(0)[self._rows, start:len(self._store)].T)

    def load_rows(self, rows: np.ndarray) -> None:
        """Take the checked rows of an earlier part of the run (a resumed checkpoint): written into the
        storage's first rows, which then hold at least as many rows."""
        m = len(rows)
        if not m or not self.names:
            return
        self._store.room(max(0, m - len(self._store)))[self._rows, :m] = rows.T
        if len(self._store) < m:
            self._store.wrote(m - len(self._store))

    def values(self) -> dict[str, np.ndarray]:
        """Column -> its values at every communication point so far; ``time`` (s) too. Read-only views of the
        storage (a check that writes into them fails instead of changing the result)."""
        if not self.names:
            return {}
        data = self._store.room(0)[:, : len(self._store)]
        data.flags.writeable = False
        return dict(zip(["time", *self.names], (data[r] for r in self._rows.tolist())))


def hinge_checks(values: dict[str, np.ndarray], hinges: dict) -> list[Check]:
    """``hinge_gap`` per hinge from its ``hinge.NAME.gap`` values; ``hinges`` is ``attrs["hinges"]``."""
    out = []
    for name, info in hinges.items():
        gap = values.get(f"hinge.{name}.gap")
        if gap is None or not len(gap):
            continue
        mode = info.get("mode", "constraint") if isinstance(info, dict) else "constraint"
        tol = HINGE_GAP_TOL.get(mode, HINGE_GAP_LOOSE)
        hi, lo = float(np.max(gap)), float(np.min(gap))  # max |gap| is |max| or |min|; NaN or inf: inf
        worst = max(abs(hi), abs(lo)) if math.isfinite(hi) and math.isfinite(lo) else float("inf")
        out.append(Check("hinge_gap", f"hinge {name}", worst, tol, "m",
                         f"largest |p_a - p_b| over {len(gap)} communication points, {mode} coupling"))
    return out


def bond_checks(bonds: dict[str, tuple[float, float]]) -> list[Check]:
    """``power_bond`` per port connection ``bonds`` (``bond.A--B`` -> (its residual work, the energy through it),
    both J, :class:`~cosim.run.coupling.power.PowerMonitor`'s ``residual`` and ``through`` at the last
    communication point): the residual work over the energy through the bond, integral |P| dt (trapezoidal over
    the communication points, accumulated by the monitor step by step as the run goes, where the values are)."""
    out = []
    for name, (res, scale) in bonds.items():
        rel = abs(res) / scale if scale > 0 else (0.0 if res == 0 else float("inf"))
        if not (math.isfinite(res) and math.isfinite(scale)):
            rel = float("inf")
        out.append(Check("power_bond", name[len("bond."):], rel, BOND_TOL, "",
                         f"|residual work| {abs(res):.3g} J over the energy through the bond {scale:.3g} J"))
    return out


def energy_checks(values: dict[str, np.ndarray], energy: Callable | None) -> list[Check]:
    """``energy_drift`` of a registered energy function (:func:`energy_sum`)."""
    if energy is None or any(c not in values for c in getattr(energy, "outputs", [])):
        return []
    e = np.asarray(energy(values), dtype=float)
    if len(e) < 2:
        return []
    parts = [values[c] for c in getattr(energy, "parts", []) if c in values]
    exchanged = sum(float(np.ptp(p)) for p in parts) if parts else float(np.ptp(e))
    change = e - e[0]
    conservative = getattr(energy, "conservative", True)
    worst = float(np.max(np.abs(change))) if conservative else float(max(0.0, np.max(change)))
    if not np.all(np.isfinite(e)):
        worst = float("inf")
    rel = worst / exchanged if exchanged > 0 else (0.0 if worst == 0 else float("inf"))
    kind = "|E - E0|" if conservative else "gain E - E0"
    return [Check("energy_drift", "total energy", rel, ENERGY_TOL, "",
                  f"largest {kind} {worst:.3g} J over the energy the components exchange {exchanged:.3g} J")]


def evaluate(values: dict[str, np.ndarray], hinges: dict, bonds: dict[str, tuple[float, float]],
             energy: Callable | None, limits: list[Callable], parameters: dict) -> list[Check]:
    """Every check of one run (``values``: column -> values at every communication point, ``time`` too;
    ``bonds``: :func:`bond_checks`'s)."""
    checks = hinge_checks(values, hinges) + bond_checks(bonds) + energy_checks(values, energy)
    for fn in limits:
        if all(c in values for c in getattr(fn, "outputs", [])):
            checks += list(fn(values, parameters=parameters))
    return checks


def attach(attrs: dict, checks: list[Check]) -> None:
    """``attrs["checks"]`` (every check as a dict) and ``attrs["warnings"]`` (one line per failed check, after
    any warnings already there)."""
    attrs["checks"] = [c.as_dict() for c in checks]
    attrs["warnings"] = [*attrs.get("warnings", []), *(c.warning() for c in checks if not c.ok)]
