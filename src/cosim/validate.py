"""``cosim validate``: fmpy's static validation plus cosim's dynamic checks of an FMU.

Dynamic checks: instantiate, initialize, one step, outputs finite, and (when the FMU declares
canGetAndSetFMUstate) a state save/restore round trip whose continuation must be bit-identical.
Every problem names the FMU and, where it applies, the variable.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy.validation import validate_fmu

from .errors import CosimError
from .unit import ModelInfo, Unit


def validate(path: str | Path, step: float = 1e-3) -> list[str]:
    """All problems found in the FMU at ``path`` (an empty list means it passed)."""
    path = Path(path)
    name = path.name
    try:
        static = validate_fmu(str(path))
    except Exception as exc:  # noqa: BLE001 - fmpy raises for unreadable archives
        return [f"{name}: cannot be read: {exc}"]
    problems = [f"{name}: {p}" for p in static]
    try:
        info = ModelInfo.read(path)
    except CosimError as exc:
        return [*problems, str(exc)]
    for v in info.variables.values():
        if v.type == "Real" and not v.unit:
            problems.append(f"{name}: variable {v.name}: no unit declared")
    if problems:
        return problems
    outputs = [n for n in info.outputs() if info.variables[n].type == "Real"]
    unit = None
    try:
        unit = Unit(path, "validate", info)
        unit.setup(0.0)
        unit.enter_initialization()
        unit.exit_initialization()
        block = unit.block(outputs)
        if not np.all(np.isfinite(block.get())):
            bad = [n for n, v in zip(outputs, block.values) if not np.isfinite(v)]
            problems.append(f"{name}: non-finite initial outputs: {', '.join(bad)}")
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
                problems.append(f"{name}: state restore is not bit-identical for {', '.join(diff)}")
        else:
            unit.do_step(0.0, step)
        if not np.all(np.isfinite(block.get())):
            bad = [n for n, v in zip(outputs, block.values) if not np.isfinite(v)]
            problems.append(f"{name}: non-finite outputs after one step: {', '.join(bad)}")
    except CosimError as exc:
        problems.append(f"{name}: {exc}")
    finally:
        if unit is not None:
            unit.terminate()
            unit.free()
    return problems
