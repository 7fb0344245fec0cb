"""An execution ties a System, its loaded units, a coupling method and observers together.

Order of calls: ``Execution(system, ...)`` (checks, nothing loaded) -> :meth:`Execution.initialize` (load,
instantiate, set parameters, equilibrium solve, initial exchange, observers start) -> :meth:`Execution.run`
(steps until stop time; observers told after each step; always finished, also on failure) ->
:meth:`Execution.close` (terminate and free the units).
"""

from __future__ import annotations

import difflib
import math

import numpy as np

from .algorithms.fixed_step import Algorithm, make_method
from .build import find_fmu
from .coupling.wiring import Wiring, resolve_links, split
from .errors import CosimError, SimulationError, TerminateRequested, UserError
from .observers import Observer, Recorder
from .system import System
from .unit import ModelInfo, Unit


class Execution:
    """One run of a System. Times in seconds."""

    def __init__(
        self,
        system: System,
        *,
        stop_time: float | None = None,
        step: float | None = None,
        start_time: float | None = None,
        method: str | Algorithm | type[Algorithm] | None = None,
        extrapolation: int | None = None,
        parameters: dict[str, float | int | bool | str] | None = None,
        outputs: list[str] | None = None,
        observers: list[Observer] = (),
    ) -> None:
        exp = system.experiment
        self.system = system
        self.start_time = float(exp.start_time if start_time is None else start_time)
        self.stop_time = float(exp.stop_time if stop_time is None else stop_time)
        self.step_size = float(exp.step if step is None else step)
        self.extrapolation = int(exp.extrapolation if extrapolation is None else extrapolation)
        if not math.isfinite(self.step_size) or self.step_size <= 0:
            raise UserError(f"step must be a positive number of seconds, got {self.step_size}")
        if not math.isfinite(self.stop_time) or self.stop_time <= self.start_time:
            raise UserError(f"stop time {self.stop_time} s must be after start time {self.start_time} s")
        self.algorithm = make_method(method or exp.method)
        self.recorder = Recorder()
        self.observers = [self.recorder, *observers]
        search = [system.base_dir] if system.base_dir else []
        self.infos = {c.name: ModelInfo.read(find_fmu(c.fmu, search)) for c in system.components.values()}
        self.parameters = self._merge_parameters(parameters or {})
        names = {**system.constants, **{k: v for k, v in self.parameters.items() if isinstance(v, (int, float))}}
        self.links, problems = resolve_links(system, self.infos, names)
        self.record = self._record_list(outputs if outputs is not None else system.outputs, problems)
        if problems:
            raise UserError(f"{system.source}: " + "\n  ".join([f"{len(problems)} problem(s):", *problems]))
        self.units: dict[str, Unit] = {}
        self.time = self.start_time
        self.equilibrium: dict[str, float] = {}

    # -------------------------------------------------------------- checks
    def _merge_parameters(self, overrides: dict) -> dict:
        merged = {f"{c.name}.{k}": v for c in self.system.components.values() for k, v in c.parameters.items()}
        for name, value in overrides.items():
            comp, var = split(name)
            if comp not in self.infos:
                close = difflib.get_close_matches(comp, list(self.infos), n=3)
                hint = f"; did you mean {', '.join(close)}?" if close else ""
                raise UserError(f"unknown component in parameter {name!r}{hint}")
            info = self.infos[comp]
            settable = [n for n, v in info.variables.items() if v.causality in ("parameter", "input")]
            if var not in settable:
                close = difflib.get_close_matches(var, settable, n=3)
                hint = f"; did you mean {', '.join(f'{comp}.{c}' for c in close)}?" if close else ""
                raise UserError(f"{comp} ({info.path.name}) has no parameter {var!r}{hint}")
            merged[name] = value
        for name, value in merged.items():
            comp, var = split(name)
            v = self.infos[comp].variables.get(var)
            if v is None:
                raise UserError(f"{self.system.source}: components.{comp}.parameters: {comp} has no variable {var!r}")
            if v.type == "Real":
                try:
                    merged[name] = float(value)
                except (TypeError, ValueError):
                    raise UserError(f"parameter {name}: expected a number, got {value!r}") from None
        return merged

    def _record_list(self, outputs: list[str], problems: list[str]) -> list[tuple[str, str]]:
        if not outputs:
            return [(c, o) for c, info in self.infos.items() for o in info.outputs()
                    if info.variables[o].type == "Real"]
        out = []
        for name in outputs:
            comp, var = split(name)
            info = self.infos.get(comp)
            if info is None or var not in info.variables:
                problems.append(f"output {name!r}: no such variable")
            elif info.variables[var].causality != "output":
                problems.append(f"output {name!r}: is a {info.variables[var].causality}, only outputs are recorded")
            else:
                out.append((comp, var))
        return out

    # -------------------------------------------------------------- initialization
    def initialize(self) -> None:
        """Load and initialize every unit, solve the static equilibrium, exchange initial values."""
        for name, info in self.infos.items():
            unit = Unit(info.path, name, info)
            self.units[name] = unit
            unit.setup(self.start_time, self.stop_time)
        for name, value in self.parameters.items():
            comp, var = split(name)
            self.units[comp].set_value(var, value)
        for unit in self.units.values():
            unit.enter_initialization()
        self.wiring = Wiring(self.units, self.links, self.record)
        self.wiring.exchange(self.start_time)
        if self.system.equilibrium is not None:
            self._solve_equilibrium()
        for unit in self.units.values():
            unit.exit_initialization()
        self.wiring.exchange(self.start_time)
        self.algorithm.setup(self)
        columns = [f"{u}.{v}" for u, v in self.record]
        units = {f"{u}.{v}": self.infos[u].variables[v].unit for u, v in self.record}
        self._record_idx = np.array([self.wiring.slots[r] for r in self.record], dtype=int)
        meta = {"scenario": self.system.name, "method": self.algorithm.describe(), "step": self.step_size,
                "equilibrium": self.equilibrium, "parameters": dict(self.parameters)}
        for obs in self.observers:
            obs.start(columns, units, meta)
        self._observe(self.start_time)

    def _solve_equilibrium(self) -> None:
        """Newton's method (finite-difference Jacobian) on the equilibrium unknowns, in initialization mode."""
        eq = self.system.equilibrium
        unknowns = [split(u) for u in eq.unknowns]
        residuals = [split(r) for r in eq.residuals]
        for comp, var in unknowns + residuals:
            if comp not in self.units or var not in self.infos[comp].variables:
                raise UserError(f"{self.system.source}: equilibrium: no variable {comp}.{var}")
        for name, value in eq.hold.items():
            comp, var = split(name)
            self.units[comp].set_value(var, value)
        x = np.array(eq.guess if eq.guess is not None else [self.units[c].get_value(v) for c, v in unknowns], float)

        def residual(x: np.ndarray) -> np.ndarray:
            for (c, v), xi in zip(unknowns, x):
                self.units[c].set_value(v, float(xi))
            self.wiring.exchange(self.start_time)
            return np.array([self.units[c].get_value(v) for c, v in residuals])

        r = residual(x)
        for _ in range(60):
            jac = np.empty((len(r), len(x)))
            for j in range(len(x)):
                dx = 1e-7 * max(1e-3, abs(x[j]))
                xp = x.copy()
                xp[j] += dx
                jac[:, j] = (residual(xp) - r) / dx
            step = np.linalg.solve(jac, -r)
            x = x + step
            r = residual(x)
            if np.all(np.abs(step) <= 1e-15 * (1.0 + np.abs(x))) or np.max(np.abs(r)) <= eq.tolerance:
                break
        else:
            raise SimulationError(f"equilibrium solve did not converge: residuals {dict(zip(eq.residuals, r))}")
        self.equilibrium = {name: float(v) for name, v in zip(eq.unknowns, x)}
        for name in eq.hold:
            comp, var = split(name)
            if name in self.parameters:
                self.units[comp].set_value(var, self.parameters[name])
            else:
                v = self.infos[comp].variables[var]
                self.units[comp].set_value(var, v.start if v.type == "String" else float(v.start))

    # -------------------------------------------------------------- stepping
    def _observe(self, t: float) -> None:
        values = self.wiring.values
        if not np.all(np.isfinite(values)):
            bad = [f"{u}.{v}" for (u, v), i in self.wiring.slots.items() if not math.isfinite(values[i])]
            raise SimulationError(f"non-finite value at t={t:.9g} s in {', '.join(bad[:5])}; "
                                  "the unit producing it is named first")
        rec = values[self._record_idx]
        for obs in self.observers:
            obs.observe(t, rec)

    def run(self) -> None:
        """Step to the stop time; on any failure observers are finished and partial rows are kept."""
        h = self.step_size
        n = int(round((self.stop_time - self.start_time) / h))
        if abs(self.start_time + n * h - self.stop_time) > 1e-9 * h:
            n = int(math.ceil((self.stop_time - self.start_time) / h))
        try:
            for k in range(n):
                t = self.start_time + k * h
                hk = min(h, self.stop_time - t)
                self.algorithm.step(t, hk)
                self.time = self.start_time + (k + 1) * h if k + 1 < n else self.stop_time
                self._observe(self.time)
        except TerminateRequested as exc:
            self.terminated_by = str(exc)
        except CosimError as exc:
            raise SimulationError(str(exc), partial=self.result()) from exc
        except Exception as exc:  # noqa: BLE001 - anything else still keeps the rows
            raise SimulationError(f"run failed at t={self.time:.9g} s: {type(exc).__name__}: {exc}",
                                  partial=self.result()) from exc
        finally:
            for obs in self.observers:
                obs.finish()

    def result(self):
        """The recorded DataFrame so far."""
        return self.recorder.frame()

    def close(self) -> None:
        for unit in self.units.values():
            try:
                unit.terminate()
                unit.free()
            except Exception:  # noqa: BLE001 - closing must not mask the run's own error
                pass
        self.units.clear()

    def __enter__(self) -> Execution:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

