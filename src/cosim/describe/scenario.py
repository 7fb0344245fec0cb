"""Scenario files (TOML) to :class:`~cosim.describe.system.System`; built-in scenarios ship in ``cosim/scenarios``.

Schema (see docs/user-guide.md): ``name``, ``description``, ``plot``, ``[experiment]`` (start_time,
stop_time, step, method, extrapolation, forcing_period), ``[components.NAME]`` (fmu, parameters, substeps, isolate,
interface = "cs" | "me", tolerance),
``[[ports]]`` (connect = ["a.port", "b.port"]), ``[[connections]]`` (from, to, gain, offset, delay),
``[equilibrium]`` (unknowns, residuals, guess), ``outputs`` (variables to record, any causality and type;
default all outputs), ``input`` (CSV table driving unconnected inputs, cosim.io.inputs), ``[constants]``
(numbers usable in delay expressions), ``[aliases]`` (a parameter name users may set, standing for one
or more component parameters, e.g. ``"vehicle.speed" = ["road.speed"]``), ``[[hinges]]`` (rigid joints
between bodies in different FMUs; see docs/hinge-coupling.md).
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ..errors import UserError, close_matches, did_you_mean
from .system import Component, Connection, Equilibrium, Experiment, PortConnection, System

_BUILTIN: list[tuple[tuple, list[str], tuple, dict[str, Path]]] = []  # (top keys, system folders, their keys, found)
_ROOT: list[tuple] = []  # cosim/scenarios, cosim/systems as importlib.resources gives them and their names, found once


def _builtin_files() -> dict[str, Path]:
    """Built-in scenario files: ``cosim/scenarios/*.toml`` and each system's ``cosim/systems/<system>/*.toml``;
    kept per :func:`cosim.build.cache.signatures` of those folders (a file added or removed changes its folder's
    times, so an unchanged ``systems/`` has the same system folders; a folder changed less than 2 s ago is
    listed anew; one that does not exist, e.g. ``cosim/scenarios`` today, is a key too: it was listed every call).
    One stat per folder and no path object per call (two calls a run: 63 -> 25 us each)."""
    from ..build.cache import signatures

    if not _ROOT:  # the package's folder: where cosim was imported from, the same for the process's life
        root = resources.files("cosim")
        _ROOT.append((root / "scenarios", root / "systems", str(root / "scenarios"), str(root / "systems")))
    scenarios, systems, *top_names = _ROOT[0]
    top = signatures(top_names)
    if _BUILTIN and top is not None:
        seen, folders, keys, found = _BUILTIN[0]
        if seen == top and signatures(folders) == keys:
            return found
    folders = sorted((f for f in systems.iterdir() if f.is_dir()), key=lambda f: f.name) if systems.is_dir() else []
    names = [str(f) for f in folders]
    keys = signatures(names)
    found: dict[str, Path] = {}
    for folder in [scenarios, *folders]:
        if not folder.is_dir():
            continue
        for f in folder.iterdir():
            if f.name.endswith(".toml"):
                found[f.name[:-5]] = Path(str(f))
    found = dict(sorted(found.items()))
    _BUILTIN.clear()
    if top is not None and keys is not None:
        _BUILTIN.append((top, names, keys, found))
    return found


def builtin_files() -> dict[str, Path]:
    """Built-in scenario name -> its file (a copy: the listing is kept)."""
    return dict(_builtin_files())


def builtin_file(name: str) -> Path | None:
    """The file of the built-in scenario ``name`` (None: not a built-in one), read off the kept listing."""
    return _builtin_files().get(name)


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
        builtin = _builtin_files()
        if text not in builtin:
            hint = did_you_mean(close_matches(text, list(builtin)))
            raise UserError(f"unknown scenario {text!r}{hint} (built-in: {', '.join(builtin)})")
        path = builtin[text]
    if not path.exists():
        raise UserError(f"{path}: scenario file not found")
    return from_dict(_read_toml(path), path)


MAX_SCENARIO_BYTES = 16 * 1024 ** 2


_PARSED: dict[tuple, dict[str, Any]] = {}


def _read_toml(path: Path) -> dict[str, Any]:
    """The parsed TOML file (a copy of the one kept per :func:`cosim.build.cache.file_key`: parsing the
    tractor's scenario took 3-4 ms of every call); one :class:`UserError` naming the file for anything
    unreadable."""
    from ..build.cache import file_key

    key = file_key(path)
    if key is not None and key in _PARSED:
        return _toml_copy(_PARSED[key])
    data = _parse_toml(path)
    if key is not None:
        if len(_PARSED) > 32:
            _PARSED.clear()
        _PARSED[key] = _toml_copy(data)
    return data


def _toml_copy(v: Any) -> Any:
    """``copy.deepcopy`` of parsed TOML (tables and arrays copied; strings, numbers, booleans and dates are
    immutable; tomllib shares no object): the tractor's scenario 98 against 235 us."""
    if isinstance(v, dict):
        return {k: _toml_copy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_toml_copy(x) for x in v]
    return v


def _parse_toml(path: Path) -> dict[str, Any]:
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


COMPONENT_KEYS = {"fmu", "parameters", "substeps", "isolate", "interface", "tolerance"}
CONNECTION_KEYS = {"from", "to", "gain", "offset", "delay"}
PORT_KEYS = {"connect"}
EQUILIBRIUM_KEYS = {"unknowns", "residuals", "guess", "tolerance", "hold"}
METHOD_OPTION_KEYS = {"on_residual"}  # method options given in [experiment]


def refuse_unknown(table: dict, known: set[str], where: str, path: Path) -> None:
    """One-line UserError for the first key of ``table`` not in ``known``, with a "did you mean" over them."""
    for key in table:
        if key not in known:
            hint = did_you_mean(close_matches(str(key), known))
            what = f"unknown top-level field {key!r}" if where == "top level" else f"{where}: unknown field {key!r}"
            raise UserError(f"{path}: {what}{hint} (expected one of {', '.join(sorted(known))})")


def _require(data: dict, key: str, kind: type | tuple, where: str, path: Path) -> Any:
    if not isinstance(data, dict):
        raise UserError(f"{path}: {where}: expected a table, got {data!r}")
    if key not in data:
        raise UserError(f"{path}: {where}: missing field '{key}'")
    value = data[key]
    if not isinstance(value, kind):
        raise UserError(f"{path}: {where}.{key}: expected {getattr(kind, '__name__', kind)}, got {value!r}")
    return value


def _table(value: Any, where: str, path: Path) -> dict:
    if not isinstance(value, dict):
        raise UserError(f"{path}: {where}: expected a table, got {value!r}")
    return value


def _array(value: Any, where: str, path: Path) -> list:
    if not isinstance(value, list):
        raise UserError(f"{path}: {where}: expected an array, got {value!r}")
    return value


def _number(value: Any, where: str, path: Path) -> float:
    """A finite number (not a boolean)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UserError(f"{path}: {where}: expected a finite number, got {value!r}")
    return float(value)


def _names(value: Any, where: str, path: Path) -> list[str]:
    """An array of 'component.variable' names."""
    items = _array(value, where, path)
    for x in items:
        if not isinstance(x, str) or "." not in x:
            raise UserError(f"{path}: {where}: expected 'component.variable' names, got {x!r}")
    return list(items)


def _parameter_value(value: Any, where: str, path: Path) -> float | int | bool | str:
    if not isinstance(value, (int, float, bool, str)):
        raise UserError(f"{path}: {where}: expected a number, boolean or string, got {value!r}")
    return value


def _experiment(raw: Any, path: Path) -> Experiment:
    raw = _table(raw, "experiment", path)
    fields = {f.name for f in dataclasses.fields(Experiment)}
    refuse_unknown(raw, fields | METHOD_OPTION_KEYS, "experiment", path)
    out = {}
    for key, value in raw.items():
        where = f"experiment.{key}"
        if key not in fields:
            raise UserError(f"{path}: {where}: this cosim does not take method options in [experiment] yet")
        if key in ("start_time", "stop_time", "step"):
            out[key] = _number(value, where, path)
        elif key == "method":
            if not isinstance(value, str):
                raise UserError(f"{path}: {where}: expected a method name, got {value!r}")
            out[key] = value
        elif key == "extrapolation":
            if isinstance(value, bool) or value not in (0, 1, 2, 3):
                raise UserError(f"{path}: {where}: expected 0, 1, 2 or 3, got {value!r}")
            out[key] = int(value)
        elif key == "on_residual":
            if value not in ("refine", "warn", "fail"):
                raise UserError(f"{path}: {where}: expected \"refine\", \"warn\" or \"fail\", got {value!r}")
            out[key] = value
        elif key == "forcing_period":
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float, str))):
                raise UserError(f"{path}: {where}: expected seconds or an expression, got {value!r}")
            out[key] = value
        else:
            out[key] = value
    return Experiment(**out)


def from_dict(data: dict[str, Any], path: Path) -> System:
    """Build a System from parsed TOML, naming file and field in every error (a wrong type included)."""
    known = {"name", "description", "plot", "experiment", "components", "ports", "connections",
             "equilibrium", "outputs", "constants", "hinges", "aliases", "input"}
    data = _table(data, "scenario", path)
    refuse_unknown(data, known, "top level", path)
    comps_raw = _require(data, "components", dict, "scenario", path)
    components = {}
    for cname, c in comps_raw.items():
        if not isinstance(cname, str) or not cname or "." in cname:
            raise UserError(f"{path}: components.{cname}: a component name must be non-empty and contain no '.'")
        if not isinstance(c, dict):
            raise UserError(f"{path}: components.{cname}: expected a table")
        refuse_unknown(c, COMPONENT_KEYS, f"components.{cname}", path)
        fmu = _require(c, "fmu", str, f"components.{cname}", path)
        params = _table(c.get("parameters", {}), f"components.{cname}.parameters", path)
        for k, v in params.items():
            _parameter_value(v, f"components.{cname}.parameters.{k}", path)
        substeps = c.get("substeps", 1)
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise UserError(f"{path}: components.{cname}.substeps: expected a whole number >= 1, got {substeps!r}")
        isolate = c.get("isolate", False)
        if not isinstance(isolate, bool):
            raise UserError(f"{path}: components.{cname}.isolate: expected true or false, got {isolate!r}")
        interface = c.get("interface")
        if interface is not None and interface not in ("cs", "me"):
            raise UserError(f'{path}: components.{cname}.interface: expected "cs" (Co-Simulation) or "me" (Model '
                            f"Exchange), got {interface!r}")
        tolerance = c.get("tolerance")
        if tolerance is not None:
            tolerance = _number(tolerance, f"components.{cname}.tolerance", path)
            if not 0 < tolerance < 1:
                raise UserError(f"{path}: components.{cname}.tolerance: expected a relative tolerance between 0 "
                                f"and 1, got {tolerance!r}")
        components[cname] = Component(cname, fmu, dict(params), substeps, isolate, interface, tolerance)
    ports = []
    for i, p in enumerate(_array(data.get("ports", []), "ports", path)):
        pair = _require(p, "connect", list, f"ports[{i}]", path)
        refuse_unknown(p, PORT_KEYS, f"ports[{i}]", path)
        if len(pair) != 2 or not all(isinstance(x, str) and "." in x for x in pair):
            raise UserError(f"{path}: ports[{i}].connect: expected two 'component.port' names, got {pair!r}")
        ports.append(PortConnection(pair[0], pair[1]))
    connections = []
    for i, c in enumerate(_array(data.get("connections", []), "connections", path)):
        where = f"connections[{i}]"
        c = _table(c, where, path)
        refuse_unknown(c, CONNECTION_KEYS, where, path)
        delay = c.get("delay", 0.0)
        if isinstance(delay, bool) or not isinstance(delay, (int, float, str)):
            raise UserError(f"{path}: {where}.delay: expected seconds or an expression, got {delay!r}")
        connections.append(Connection(
            _require(c, "from", str, where, path), _require(c, "to", str, where, path),
            _number(c.get("gain", 1.0), f"{where}.gain", path), _number(c.get("offset", 0.0), f"{where}.offset", path),
            delay, converts="gain" in c,  # an explicit gain declares the unit conversion
        ))
    eq = None
    if "equilibrium" in data:
        e = _table(data["equilibrium"], "equilibrium", path)
        refuse_unknown(e, EQUILIBRIUM_KEYS, "equilibrium", path)
        unknowns = _names(_require(e, "unknowns", list, "equilibrium", path), "equilibrium.unknowns", path)
        residuals = _names(_require(e, "residuals", list, "equilibrium", path), "equilibrium.residuals", path)
        if len(unknowns) != len(residuals):
            raise UserError(f"{path}: equilibrium: {len(unknowns)} unknowns but {len(residuals)} residuals")
        guess = e.get("guess")
        if guess is not None:
            guess = [_number(g, "equilibrium.guess", path) for g in _array(guess, "equilibrium.guess", path)]
            if len(guess) != len(unknowns):
                raise UserError(f"{path}: equilibrium.guess: {len(guess)} values for {len(unknowns)} unknowns")
        tolerance = _number(e.get("tolerance", 1e-12), "equilibrium.tolerance", path)
        hold = {k: _number(v, f"equilibrium.hold.{k}", path)
                for k, v in _table(e.get("hold", {}), "equilibrium.hold", path).items()}
        eq = Equilibrium(unknowns, residuals, guess, tolerance, hold)
    experiment = _experiment(data.get("experiment", {}), path)
    from ..run.coupling.hinge import parse_hinges  # [[hinges]] schema: see docs/hinge-coupling.md

    hinges = parse_hinges(_array(data.get("hinges", []), "hinges", path), path)
    if hinges and "method" not in _table(data.get("experiment", {}), "experiment", path):
        experiment.method = "constraint"  # the default for hinge scenarios (jacobi cannot couple hinges)
    aliases: dict[str, list[str]] = {}
    for alias, targets in _table(data.get("aliases", {}), "aliases", path).items():
        targets = [targets] if isinstance(targets, str) else targets
        if not isinstance(targets, list) or not targets or not all(isinstance(t, str) and "." in t for t in targets):
            raise UserError(f"{path}: aliases.{alias}: expected 'component.parameter' or a list of them")
        aliases[alias] = list(targets)
    table = data.get("input")
    if table is not None and not isinstance(table, str):
        raise UserError(f"{path}: input: expected the path of a CSV table, got {table!r}")
    texts = {}
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise UserError(f"{path}: {key}: expected a string, got {data[key]!r}")
        texts[key] = data.get(key)
    return System(
        name=texts["name"] or path.stem,
        components=components,
        connections=connections,
        ports=ports,
        equilibrium=eq,
        experiment=experiment,
        outputs=_names(data.get("outputs", []), "outputs", path),
        constants={k: _number(v, f"constants.{k}", path)
                   for k, v in _table(data.get("constants", {}), "constants", path).items()},
        hinges=hinges,
        aliases=aliases,
        description=texts["description"] or "",
        plot=_names(data.get("plot", []), "plot", path),
        input=table,
        base_dir=path.parent,
        source=str(path),
    )
