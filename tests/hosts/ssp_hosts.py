"""Run an SSP archive in another master, libcosim (libcosimpy) or Ecos (ecospy), each in its own process.

Used by the tests (``from hosts.ssp_hosts import run_libcosim, run_ecos``) and runnable on its own::

    python tests/hosts/ssp_hosts.py libcosim|ecos ARCHIVE STEP N [--parameter-set NAME] NAME[:TYPE]...

prints one JSON list of rows ``[time (s), value...]``: for libcosim the values after each of the N steps,
for Ecos the values after initialization (time 0) and after each step. A child process is used because
pythonfmu 0.7 cannot instantiate an FMU again in a process after its last instance was freed, and so that a
crash of the other master fails the test instead of the test session. Ecos needs ``libtbb.so.12`` (pip
package ``tbb``, installed into ``<prefix>/lib``): the child gets that folder in ``LD_LIBRARY_PATH``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np


def _libcosim(path: str, step: float, n: int, names: list[str], parameter_set: str | None) -> list[list[float]]:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    if parameter_set is not None:
        raise SystemExit("libcosimpy 0.0.6 applies the default parameter set only (no name can be given)")
    ex = CosimExecution.from_ssp_file(path, step_size=int(round(step * 1e9)))  # libcosim counts nanoseconds
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    read = {"Real": obs.last_real_values, "Integer": obs.last_integer_values, "Enumeration": obs.last_integer_values,
            "Boolean": obs.last_boolean_values, "String": obs.last_string_values}
    refs = []
    for name in names:
        (comp, var), kind = _split(name)
        idx = ex.slave_index_from_instance_name(comp)
        refs.append((idx, next(v.reference for v in ex.slave_variables(idx) if v.name.decode() == var), read[kind]))

    def value(idx: int, vr: int, get) -> float | int | bool | str:
        v = get(idx, [vr])[0]
        return v.decode() if isinstance(v, bytes) else v

    rows = []
    for k in range(n):
        if not ex.step():
            raise SystemExit(f"libcosim step {k} failed")
        rows.append([ex.status().current_time * 1e-9] + [value(*ref) for ref in refs])
    return rows


def _ecos(path: str, step: float, n: int, names: list[str], parameter_set: str | None) -> list[list[float]]:
    from ecospy import EcosSimulation

    sim = EcosSimulation(ssp_path=path, step_size=step)
    try:
        sim.init(parameter_set=parameter_set)
        read = {"Real": sim.get_real, "Integer": sim.get_integer, "Enumeration": sim.get_integer,
                "Boolean": sim.get_bool, "String": sim.get_string}
        ids = [(f"{comp}::{var}", read[kind]) for (comp, var), kind in map(_split, names)]  # instance::variable
        rows = [[sim.get_time()] + [get(i) for i, get in ids]]
        for _ in range(n):
            t = sim.step()
            rows.append([t] + [get(i) for i, get in ids])
        sim.terminate()
    finally:
        sim.free()
    return rows


def _split(name: str) -> tuple[tuple[str, str], str]:
    """'component.variable[:Type]' -> ((component, variable), Type); Type defaults to Real."""
    name, _, kind = name.partition(":")
    comp, _, var = name.partition(".")
    return (comp, var), kind or "Real"


def _tbb_folder() -> str | None:
    """The folder holding libtbb.so.12 (pip package ``tbb``) for this interpreter, if any."""
    for folder in (Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib"):
        if (folder / "libtbb.so.12").exists():
            return str(folder)
    return None


def _run(host: str, ssp: Path, step: float, n: int, names: list[str], parameter_set: str | None,
         timeout: float) -> np.ndarray:
    env = dict(os.environ)
    if host == "ecos" and (tbb := _tbb_folder()) is not None:
        env["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (tbb, env.get("LD_LIBRARY_PATH", "")) if p)
    args = [sys.executable, __file__, host, str(ssp), repr(step), str(n), *names]
    if parameter_set is not None:
        args[6:6] = ["--parameter-set", parameter_set]
    res = subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=env, cwd=Path(ssp).parent)
    if res.returncode != 0:
        raise AssertionError(f"{host} failed on {ssp} (exit {res.returncode}): {res.stderr[-3000:]}")
    rows = json.loads(res.stdout.strip().splitlines()[-1])
    return np.array(rows, dtype=object if any(":" in n for n in names) else float)


def run_libcosim(ssp: Path, step: float, n: int, names: list[str], timeout: float = 300) -> np.ndarray:
    """libcosim's fixed-step run of ``ssp`` (default parameter set): rows (time, names...) after each step.
    A name ``component.variable:Type`` (Integer, Enumeration, Boolean, String) reads that type: the rows are
    then an object array of Python values; otherwise float."""
    return _run("libcosim", ssp, step, n, names, None, timeout)


def run_ecos(ssp: Path, step: float, n: int, names: list[str], parameter_set: str | None = None,
             timeout: float = 300) -> np.ndarray:
    """Ecos' fixed-step run of ``ssp`` initialized with ``parameter_set`` (None: Ecos applies no set): rows
    (time, names...) after initialization and after each step."""
    return _run("ecos", ssp, step, n, names, parameter_set, timeout)


def bound_parameters(ssp: Path) -> dict[str, dict[str, float | int | bool | str]]:
    """The values an importer reads from the component-level parameter bindings of ``ssp`` (inline sets and
    ``.ssv`` files, first set of each component, as libcosim's default set): {component: {name: value}}."""
    import zipfile

    from lxml import etree

    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    convert = {"Real": float, "Integer": int, "Boolean": lambda v: v in ("true", "1"), "String": str}
    out: dict[str, dict[str, float | int | bool | str]] = {}
    with zipfile.ZipFile(ssp) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
        for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", ns):
            binding = comp.find("ssd:ParameterBindings/ssd:ParameterBinding", ns)
            if binding is None:
                continue
            pset = (etree.fromstring(z.read(binding.get("source"))) if binding.get("source")
                    else binding.find("ssd:ParameterValues/ssv:ParameterSet", ns))
            values = out.setdefault(comp.get("name"), {})
            for p in pset.iterfind("ssv:Parameters/ssv:Parameter", ns):
                v = p[0]
                values[p.get("name")] = convert[etree.QName(v).localname](v.get("value"))
    return out


def main(argv: list[str]) -> None:
    host, path, step, n, *rest = argv
    parameter_set = None
    if rest[:1] == ["--parameter-set"]:
        parameter_set, rest = rest[1], rest[2:]
    run = {"libcosim": _libcosim, "ecos": _ecos}[host]
    print(json.dumps(run(path, float(step), int(n), rest, parameter_set)), flush=True)
    if host == "ecos":
        # Ecos with pythonfmu FMUs segfaults at interpreter exit in about 1 of 100 runs under load (measured
        # 2026-12-24: 3 of 400 at load 4, 0 of 200 with the same SSP's native FMUs): after terminate and free
        # and after the rows are out, code of an unloaded library is called (pythonfmu's, since native FMUs
        # never do it). docs/interop.md names it; the host ends here, so the test checks the results.
        sys.stderr.flush()
        os._exit(0)


if __name__ == "__main__":
    main(sys.argv[1:])
