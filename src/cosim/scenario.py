"""Scenario files (TOML) to :class:`~cosim.system.System`; built-in scenarios ship in ``cosim/scenarios``.

Schema (see docs/user-guide.md): ``name``, ``description``, ``plot``, ``[experiment]`` (start_time,
stop_time, step, method, extrapolation, forcing_period), ``[components.NAME]`` (fmu, parameters, substeps, isolate),
``[[ports]]`` (connect = ["a.port", "b.port"]), ``[[connections]]`` (from, to, gain, offset, delay),
``[equilibrium]`` (unknowns, residuals, guess), ``outputs`` (variables to record, any causality and type;
default all outputs), ``input`` (CSV table driving unconnected inputs, cosim.inputs), ``[constants]``
(numbers usable in delay expressions), ``[aliases]`` (a parameter name users may set, standing for one
or more component parameters, e.g. ``"vehicle.speed" = ["road.speed"]``), ``[[hinges]]`` (rigid joints
between bodies in different FMUs; see docs/hinge-coupling.md).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from .errors import UserError, close_matches, did_you_mean
from .system import Component, Connection, Equilibrium, Experiment, PortConnection, System


def _builtin_files() -> dict[str, Path]:
    """Built-in scenario files: ``cosim/scenarios/*.toml`` and each system's ``cosim/systems/<system>/*.toml``."""
    root = resources.files("cosim")
    found: dict[str, Path] = {}
    folders = [root / "scenarios"]
    systems = root / "systems"
    if systems.is_dir():
        folders += sorted((f for f in systems.iterdir() if f.is_dir()), key=lambda f: f.name)
    for folder in folders:
        if not folder.is_dir():
            continue
        for f in folder.iterdir():
            if f.name.endswith(".toml"):
                found[f.name[:-5]] = Path(str(f))
    return dict(sorted(found.items()))


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with cosim."""
    return list(_builtin_files())


def builtin_path(name: str) -> Path:
    return _builtin_files()[name]


def load(scenario: str | Path) -> System:
    """A built-in scenario name, a .toml file or an .ssp archive to a System."""
    text = str(scenario)
    if text.endswith(".ssp"):
        from .ssp import load_ssp

        return load_ssp(Path(text))
    path = Path(text)
    if not text.endswith(".toml"):
        if text not in builtin_names():
            hint = did_you_mean(close_matches(text, builtin_names()))
            raise UserError(f"unknown scenario {text!r}{hint} (built-in: {', '.join(builtin_names())})")
        path = builtin_path(text)
    if not path.exists():
        raise UserError(f"{path}: scenario file not found")
    return from_dict(_read_toml(path), path)


MAX_SCENARIO_BYTES = 16 * 1024 ** 2


def _read_toml(path: Path) -> dict[str, Any]:
    """The parsed TOML file; one :class:`UserError` naming the file for anything unreadable."""
    try:
        if not path.is_file():
            raise UserError(f"{path}: not a file")
        if path.stat().st_size > MAX_SCENARIO_BYTES:
            raise UserError(f"{path}: {path.stat().st_size} bytes, more than the {MAX_SCENARIO_BYTES} a scenario "
                            "file may have")
        raw = path.read_bytes()
    except OSError as exc:
        raise UserError(f"{path}: cannot read the scenario file ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UserError(f"{path}: not a UTF-8 text file (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                        "a scenario is TOML text") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:
        raise UserError(f"{path}: malformed TOML: nested too deeply") from None


def _require(data: dict, key: str, kind: type | tuple, where: str, path: Path) -> Any:
    if key not in data:
        raise UserError(f"{path}: {where}: missing field '{key}'")
    value = data[key]
    if not isinstance(value, kind):
        raise UserError(f"{path}: {where}.{key}: expected {getattr(kind, '__name__', kind)}, got {value!r}")
    return value


def from_dict(data: dict[str, Any], path: Path) -> System:
    """Build a System from parsed TOML, naming file and field in every error."""
    known = {"name", "description", "plot", "experiment", "components", "ports", "connections",
             "equilibrium", "outputs", "constants", "hinges", "aliases", "input"}
    for key in data:
        if key not in known:
            raise UserError(f"{path}: unknown top-level field '{key}' (expected one of {', '.join(sorted(known))})")
    comps_raw = _require(data, "components", dict, "scenario", path)
    components = {}
    for cname, c in comps_raw.items():
        if not isinstance(c, dict):
            raise UserError(f"{path}: components.{cname}: expected a table")
        fmu = _require(c, "fmu", str, f"components.{cname}", path)
        params = c.get("parameters", {})
        if not isinstance(params, dict):
            raise UserError(f"{path}: components.{cname}.parameters: expected a table")
        substeps = c.get("substeps", 1)
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise UserError(f"{path}: components.{cname}.substeps: expected a whole number >= 1, got {substeps!r}")
        isolate = c.get("isolate", False)
        if not isinstance(isolate, bool):
            raise UserError(f"{path}: components.{cname}.isolate: expected true or false, got {isolate!r}")
        components[cname] = Component(cname, fmu, dict(params), substeps, isolate)
    ports = []
    for i, p in enumerate(data.get("ports", [])):
        pair = _require(p, "connect", list, f"ports[{i}]", path)
        if len(pair) != 2 or not all(isinstance(x, str) and "." in x for x in pair):
            raise UserError(f"{path}: ports[{i}].connect: expected two 'component.port' names, got {pair!r}")
        ports.append(PortConnection(pair[0], pair[1]))
    connections = []
    for i, c in enumerate(data.get("connections", [])):
        where = f"connections[{i}]"
        delay = c.get("delay", 0.0)
        if not isinstance(delay, (int, float, str)):
            raise UserError(f"{path}: {where}.delay: expected seconds or an expression, got {delay!r}")
        connections.append(Connection(
            _require(c, "from", str, where, path), _require(c, "to", str, where, path),
            float(c.get("gain", 1.0)), float(c.get("offset", 0.0)), delay,
        ))
    eq = None
    if "equilibrium" in data:
        e = data["equilibrium"]
        unknowns = _require(e, "unknowns", list, "equilibrium", path)
        residuals = _require(e, "residuals", list, "equilibrium", path)
        if len(unknowns) != len(residuals):
            raise UserError(f"{path}: equilibrium: {len(unknowns)} unknowns but {len(residuals)} residuals")
        eq = Equilibrium(unknowns, residuals, e.get("guess"), float(e.get("tolerance", 1e-12)), dict(e.get("hold", {})))
    exp_raw = data.get("experiment", {})
    try:
        experiment = Experiment(**exp_raw)
    except TypeError as exc:
        raise UserError(f"{path}: experiment: {exc}") from exc
    fp = experiment.forcing_period
    if fp is not None and (isinstance(fp, bool) or not isinstance(fp, (int, float, str))):
        raise UserError(f"{path}: experiment.forcing_period: expected seconds or an expression, got {fp!r}")
    from .coupling.hinge import parse_hinges  # [[hinges]] schema: see docs/hinge-coupling.md

    hinges = parse_hinges(data.get("hinges", []), path)
    aliases: dict[str, list[str]] = {}
    for alias, targets in data.get("aliases", {}).items():
        targets = [targets] if isinstance(targets, str) else targets
        if not isinstance(targets, list) or not targets or not all(isinstance(t, str) and "." in t for t in targets):
            raise UserError(f"{path}: aliases.{alias}: expected 'component.parameter' or a list of them")
        aliases[alias] = list(targets)
    table = data.get("input")
    if table is not None and not isinstance(table, str):
        raise UserError(f"{path}: input: expected the path of a CSV table, got {table!r}")
    return System(
        name=data.get("name", path.stem),
        components=components,
        connections=connections,
        ports=ports,
        equilibrium=eq,
        experiment=experiment,
        outputs=list(data.get("outputs", [])),
        constants={k: float(v) for k, v in data.get("constants", {}).items()},
        hinges=hinges,
        aliases=aliases,
        description=data.get("description", ""),
        plot=list(data.get("plot", [])),
        input=table,
        base_dir=path.parent,
        source=str(path),
    )
