"""``cosim validate``: fmpy's static validation plus cosim's dynamic checks of an FMU.

Findings are of two kinds. **Errors** are violations of the standard (FMI 2.0 or 3.0: fmpy's schema and
rule checks) and FMUs that do not work: an archive or model description cosim cannot read (the
hostile-input checks of :func:`cosim.fmi.unit.ModelInfo.read` and :mod:`cosim.fmi.archive` included), a binary
that cannot be loaded (with the missing dependency named), a pythonfmu model script that raises on
import, an FMI call that fails, and dynamic checks that fail. **Advice** is what the standard allows but
a user would want to know: a Real variable without a unit, a variable without a description.

Dynamic checks (only when there is no error so far): instantiate, initialize, one step, Real outputs
finite, and (when the FMU declares canGetAndSetFMUstate) a state save/restore round trip whose
continuation must be bit-identical. They run for every interface the FMU has: Co-Simulation, and Model
Exchange as a :mod:`cosim.fmi.me` unit (CVODE between communication points; its errors say "model exchange:").
``isolate=True`` runs them in a worker process (:class:`cosim.fmi.isolation.IsolatedUnit`): an FMU that crashes,
hangs or exhausts memory is then one error and the checks go on with the next FMU.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import CosimError
from .unit import ModelInfo, Unit


@dataclass
class Report:
    """What :func:`validate` found in one FMU: ``errors`` make it fail, ``advice`` does not."""

    path: Path
    errors: list[str] = field(default_factory=list)
    advice: list[str] = field(default_factory=list)
    interfaces: list[str] = field(default_factory=list)  # checked dynamically: "cs", "me"

    @property
    def ok(self) -> bool:
        return not self.errors

    def lines(self) -> list[str]:
        """Each finding on its own line naming the FMU; an FMU without errors ends with ``PATH: ok``."""
        out = [f"{self.path}: advice: {a}" for a in self.advice] + [f"{self.path}: error: {e}" for e in self.errors]
        if self.ok:
            out.append(f"{self.path}: ok" + (f" ({len(self.advice)} advice)" if self.advice else ""))
        return out


def _without_path(message: str, path: Path) -> str:
    """A cosim error message without its leading ``PATH: `` (the report names the FMU once)."""
    for prefix in (f"{path}: ", f"{path.name}: "):
        if message.startswith(prefix):
            return message[len(prefix):]
    return message


def _advice(info: ModelInfo) -> list[str]:
    no_unit = [v.name for v in info.variables.values() if v.type == "Real" and not v.unit]
    no_text = [v.name for v in info.variables.values() if not v.description]
    out = []
    if no_unit:
        out.append(f"no unit declared for {len(no_unit)} Real variable(s): {', '.join(no_unit)}")
    if no_text:
        out.append(f"no description for {len(no_text)} variable(s): {', '.join(no_text)}")
    return out


def _static(path: Path) -> list[str]:
    from fmpy.validation import validate_fmu

    try:
        return [" ".join(str(p).split()) for p in validate_fmu(str(path))]
    except Exception as exc:  # noqa: BLE001 - fmpy raises many kinds for archives it cannot read
        return [f"fmpy cannot validate it: {type(exc).__name__}: {exc}"]


def _dynamic(path: Path, info: ModelInfo | CosimError, step: float, isolate: bool) -> list[str]:
    if isinstance(info, CosimError):  # the interface cannot be read (e.g. its binary is missing)
        return [_without_path(" ".join(str(info).split()), path)]
    problems: list[str] = []
    outputs = [n for n in info.outputs() if info.variables[n].type == "Real"]
    unit = None
    try:
        if isolate:
            from .isolation import IsolatedUnit

            unit = IsolatedUnit(path, "validate", info)
        else:
            unit = Unit(path, "validate", info)
        unit.setup(0.0)
        unit.enter_initialization()
        unit.exit_initialization()
        block = unit.block(outputs)
        if not np.all(np.isfinite(block.get())):
            bad = [n for n, v in zip(outputs, block.values) if not np.isfinite(v)]
            problems.append(f"non-finite initial outputs: {', '.join(bad)}")
        if info.can_get_set_state:
            state = unit.get_state()
            unit.do_step(0.0, step)
            unit.do_step(step, step)
            first = block.get().copy()
            unit.set_state(state, 0.0)
            unit.do_step(0.0, step)
            unit.do_step(step, step)
            second = block.get().copy()
            unit.free_state(state)
            diff = [n for n, a, b in zip(outputs, first, second) if not (a == b or (np.isnan(a) and np.isnan(b)))]
            if diff:
                problems.append(f"state restore is not bit-identical for {', '.join(diff)}")
        else:
            unit.do_step(0.0, step)
        if not np.all(np.isfinite(block.get())):
            bad = [n for n, v in zip(outputs, block.values) if not np.isfinite(v)]
            problems.append(f"non-finite outputs after one step: {', '.join(bad)}")
    except CosimError as exc:
        problems.append(_without_path(" ".join(str(exc).split()), path))
    finally:
        for call in ((unit.terminate, unit.free) if unit is not None else ()):
            try:
                call()
            except Exception as exc:  # noqa: BLE001 - a failing FMU must not stop the other checks
                if not problems:  # after a failure (a dead worker) the first cause is the one reported
                    problems.append(f"{call.__name__} failed: {type(exc).__name__}: {exc}")
    return problems


def validate(path: str | Path, step: float = 1e-3, isolate: bool = False) -> Report:
    """Check the FMU at ``path`` (communication step ``step`` in s; ``isolate``: dynamic checks in a worker
    process); never raises for a broken FMU.

    An FMU that cannot be read or loaded gives exactly one error; the dynamic checks run only on an FMU
    without static errors."""
    path = Path(path)
    report = Report(path)
    try:
        info = ModelInfo.read(path)  # cosim's own reading first: its checks of hostile archives come first
    except CosimError as exc:
        report.errors.append(_without_path(" ".join(str(exc).split()), path))
        return report
    report.errors += _static(path)
    report.advice += _advice(info)
    if not report.errors:
        for label, each in _interfaces(path, info):
            report.interfaces.append("me" if label else "cs")
            report.errors += [f"{label}{e}" for e in _dynamic(path, each, step, isolate)]
    return report


def _interfaces(path: Path, info: ModelInfo) -> list[tuple[str, ModelInfo]]:
    """Every interface of the FMU to check dynamically, with the label its errors get: Co-Simulation
    (unlabelled, as before), Model Exchange ("model exchange: ", run as a cosim.fmi.me unit)."""
    if info.interface == "me":
        return [("model exchange: ", info)]
    from fmpy import read_model_description

    out = [("", info)]
    try:
        has_me = read_model_description(str(path), validate=False).modelExchange is not None
    except Exception:  # noqa: BLE001 - read once already by ModelInfo.read; fmpy's own errors are static ones
        has_me = False
    if has_me:
        try:
            out.append(("model exchange: ", ModelInfo.read(path, "me")))
        except CosimError as exc:
            out.append(("model exchange: ", exc))
    return out
