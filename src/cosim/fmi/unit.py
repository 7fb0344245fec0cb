"""One FMU instance: value references resolved once, batched transfers, state save/restore.

A :class:`Unit` is the master's only door to an FMU. FMI status codes become typed exceptions that name
the unit, the simulation time, the FMI call and the FMU's own log messages.

Every unit kind implements :class:`cosim.fmi.protocol.UnitProtocol`: :class:`Unit` holds the
FMI-independent logic once, :class:`Unit2` (here) and :class:`cosim.fmi.unit3.Unit3` are thin FMI-version adapters.

Typed value interface (every FMI 2.0 type; FMI 3.0 units offer the same methods): :meth:`Unit.get_value` /
:meth:`Unit.set_value` one variable by name (values converted to the declared type by
:func:`cosim.fmi.values.coerce`), :meth:`Unit.block` a batched transfer of variables of one type
(:class:`RealBlock`, :class:`TypedBlock`; ``get()`` / ``set(values)``).

Order of calls (every unit kind): ``Unit(...)`` (instantiate) -> :meth:`Unit.setup` -> :meth:`Unit.enter_initialization`
-> set parameters/inputs -> :meth:`Unit.exit_initialization` -> [set inputs, :meth:`Unit.do_step`, get outputs]*
-> :meth:`Unit.terminate` -> :meth:`Unit.free`.
"""

from __future__ import annotations

import copy
import ctypes
import functools
import os
import re
from ctypes import byref, c_char_p, c_double, c_int, c_uint, c_void_p
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import read_model_description, sharedLibraryExtension

from ..errors import FmuError, ModelError, StepDiscarded, TerminateRequested
from . import fmi2
from .archive import check_zip, open_zip, parse_xml, read_member
from .unpack import acquire, mark_loaded, release
from .values import coerce


@dataclass(frozen=True)
class Variable:
    """A model variable as declared in modelDescription.xml (units SI strings, or '' if undeclared)."""

    name: str
    vr: int
    type: str
    causality: str
    variability: str
    unit: str
    description: str
    start: str | None
    index: int
    min: float | None = None  # declared range (modelDescription min/max, SI units)
    max: float | None = None
    items: tuple[tuple[str, int], ...] = ()  # Enumeration: (item name, value) of its declared type


MAX_VARIABLES = 20_000  # more is refused: fmpy's reader takes ~0.1 ms and ~6 kB per variable (COSIM_MAX_VARIABLES)
_C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _bound(v, which: str) -> float | None:
    """A variable's ``min`` or ``max`` (its own, else its declared type's) as a float, or None."""
    value = getattr(v, which, None)
    if value is None and v.declaredType is not None:
        value = getattr(v.declaredType, which, None)
    try:
        return None if value is None else float(value)
    except (TypeError, ValueError):
        return None


def _check_binary(path: Path, identifier: str, names: list[str], platform: str | None = None) -> None:
    """The FMU must carry ``binaries/<platform>/<modelIdentifier>.<ext>`` for this platform (``platform``: the
    FMI 3.0 platform tuple; default the FMI 2.0 folder name)."""
    if not _C_IDENTIFIER.fullmatch(identifier or ""):
        raise ModelError(f"{path}: modelIdentifier {identifier!r} is not a C identifier (FMI requires one)")
    platform = platform or fmi2.platform_folder()
    wanted = f"binaries/{platform}/{identifier}{sharedLibraryExtension}"
    if wanted in names:
        return
    have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2
                   and n.split("/")[1]})
    raise ModelError(f"{path}: no binary for this platform ({wanted} is missing); the FMU has binaries for: "
                     f"{', '.join(have) or 'no platform (a source-only FMU?)'}")


def _check_value_references(path: Path, variables: dict[str, Variable]) -> None:
    """Two variables of one type sharing a value reference are aliases; two settable ones are refused."""
    settable: dict[tuple[str, int], str] = {}
    for v in variables.values():
        if v.causality not in ("parameter", "input"):
            continue
        key = ("Integer" if v.type == "Enumeration" else v.type, v.vr)
        other = settable.get(key)
        if other is not None:
            raise ModelError(f"{path}: variables {other!r} and {v.name!r} share {key[0]} value reference {v.vr} "
                             "and both are settable (setting one would change the other); refused")
        settable[key] = v.name


@dataclass
class PortInfo:
    """A mechanical port from the cosim vendor annotation: role ('body'/'element') and variable names."""

    name: str
    kind: str
    variables: dict[str, str]


_ONCE_LIVE: dict[tuple[str, str], int] = {}  # live instances in this process of FMUs that allow only one


def once_instantiated(info: ModelInfo, change: int) -> None:
    """Count an instance of an FMU declaring canBeInstantiatedOnlyOncePerProcess made (+1) or freed (-1) here."""
    if info.only_once:
        key = (info.model_identifier, info.guid)
        _ONCE_LIVE[key] = _ONCE_LIVE.get(key, 0) + change


def once_live(info: ModelInfo) -> int:
    """Live instances in this process of ``info``'s FMU (same model identifier and GUID), if it allows only one
    (canBeInstantiatedOnlyOncePerProcess); 0 for any other FMU."""
    return _ONCE_LIVE.get((info.model_identifier, info.guid), 0) if info.only_once else 0


_INFOS: dict[tuple, ModelInfo] = {}  # file_key + interface -> what ModelInfo.read found


@dataclass
class ModelInfo:
    """What the master needs to know about an FMU, read once from its modelDescription.xml (treat it as
    read-only: :meth:`read` hands the same object to every reader of an unchanged file)."""

    path: Path
    model_name: str
    model_identifier: str
    guid: str
    variables: dict[str, Variable]
    depends: dict[str, list[str] | None]
    can_get_set_state: bool
    can_handle_variable_step: bool
    generation_tool: str
    can_serialize_state: bool = False
    ports: dict[str, PortInfo] = field(default_factory=dict)
    rates: dict[str, str] = field(default_factory=dict)
    positive: set[str] = field(default_factory=set)  # parameters declared > 0 (cosim annotation; FMI min is >=)
    fmi_version: str = "2.0"  # "3.0": read by cosim.fmi.unit3, instantiated as a cosim.fmi.unit3.Unit3
    only_once: bool = False  # canBeInstantiatedOnlyOncePerProcess: a second instance runs in a worker process
    interface: str = "cs"  # "me": a Model Exchange FMU run as a unit by cosim.fmi.me (CVODE between points)
    me: object = None  # cosim.fmi.me.MeDetails of an "me" unit (states, event indicators)
    # what outputs(), inputs() and output_depends() derive (the info is read-only): the wiring of the tractor
    # asked them ~300 times a call, each a pass over the variables
    _derived: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def read(cls, path: str | Path, interface: str | None = None) -> ModelInfo:
        """Parse ``path`` (an .fmu file); raises :class:`ModelError` naming the file if it is unusable.

        ``interface``: "cs" or "me" (Model Exchange, run by :mod:`cosim.fmi.me`); None takes Co-Simulation when
        the FMU has it, else Model Exchange (:func:`cosim.fmi.me.choose_interface`).

        The archive and its XML pass the checks of :mod:`cosim.fmi.archive` first (zip bombs, escaping or
        symlinked entries, DTDs); then the FMU must be FMI 2.0 or 3.0 with the chosen interface, a C-identifier
        modelIdentifier, a binary for this platform, unique variable names, at most :data:`MAX_VARIABLES`
        variables (environment variable ``COSIM_MAX_VARIABLES``) and no two settable variables sharing a value
        reference.

        Read once per :func:`cosim.build.cache.file_key` of the file (a rebuilt or replaced FMU is read anew)
        and interface: the same :class:`ModelInfo` object is returned while the file is unchanged (a file changed
        less than 2 s ago: within one :func:`cosim.build.cache.one_look`)."""
        from ..build.cache import file_key, looked

        path = path if isinstance(path, Path) else Path(path)  # Path(a Path) took 10 us (once a component)
        key = file_key(path)
        if key is not None:
            key = (*key, interface, os.environ.get("COSIM_MAX_VARIABLES"))
            if key in _INFOS:
                return _INFOS[key]
        else:  # a file written just now (an SSP's FMUs, extracted): read once per pre-run look
            return looked(("ModelInfo", str(path.resolve()), interface, os.environ.get("COSIM_MAX_VARIABLES")),
                          lambda: cls._read(path, interface))
        info = cls._read(path, interface)
        if key is not None:
            _INFOS[key] = info
        return info

    @classmethod
    def _read(cls, path: Path, interface: str | None) -> ModelInfo:
        if not path.is_file():
            raise ModelError(f"{path}: FMU file not found (run `cosim build` or check the path)")
        with open_zip(path, "FMU") as z:
            names = [i.filename for i in check_zip(z, path)]
            root = parse_xml(read_member(z, path, "modelDescription.xml"), f"{path}: modelDescription.xml")
        variables_el = root.find("ModelVariables")
        count = 0 if variables_el is None else len(variables_el)  # FMI 2.0 ScalarVariable, FMI 3.0 typed elements
        limit = int(os.environ.get("COSIM_MAX_VARIABLES", MAX_VARIABLES))
        if count > limit:
            raise ModelError(f"{path}: {count} variables, more than cosim's limit of {limit}; refused "
                             "(COSIM_MAX_VARIABLES raises it)")
        try:
            md = read_model_description(str(path), validate=False)
        except Exception as exc:  # noqa: BLE001 - fmpy raises many kinds
            raise ModelError(f"{path}: not a readable FMU ({exc})") from None
        if not md.fmiVersion.startswith("3.") and md.fmiVersion != "2.0":
            raise ModelError(f"{path}: FMI version {md.fmiVersion}, cosim needs FMI 2.0 or 3.0 (Co-Simulation or "
                             "Model Exchange)")
        if interface in (None, "cs") and md.coSimulation is not None:  # without importing Model Exchange's CVODE
            kind, cs = "cs", md.coSimulation
        else:
            from .me import choose_interface

            kind, cs = choose_interface(path, md, interface)
        if md.fmiVersion.startswith("3."):
            from .unit3 import read_info

            return read_info(path, md, root, names, kind, cs)
        _check_binary(path, cs.modelIdentifier, names)
        variables = {}
        for i, v in enumerate(md.modelVariables):
            if v.name in variables:
                raise ModelError(f"{path}: variable name {v.name!r} is declared twice (ScalarVariable {i + 1})")
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
            items = (tuple((it.name, int(it.value)) for it in v.declaredType.items)
                     if v.type == "Enumeration" and v.declaredType is not None else ())
            variables[v.name] = Variable(
                v.name, v.valueReference, v.type, v.causality, v.variability, unit,
                v.description or "", v.start, i + 1, _bound(v, "min"), _bound(v, "max"), items,
            )
        _check_value_references(path, variables)
        depends: dict[str, list[str] | None] = {}
        for u in md.outputs:
            deps = u.dependencies
            depends[u.variable.name] = None if deps is None else [d.name for d in deps]
        info = cls(
            path=path,
            model_name=md.modelName,
            model_identifier=cs.modelIdentifier,
            guid=md.guid,
            variables=variables,
            depends=depends,
            can_get_set_state=bool(cs.canGetAndSetFMUstate),
            can_handle_variable_step=kind == "me" or bool(cs.canHandleVariableCommunicationStepSize),
            generation_tool=md.generationTool or "",
            can_serialize_state=bool(cs.canSerializeFMUstate),
            only_once=bool(getattr(cs, "canBeInstantiatedOnlyOncePerProcess", False)),
            interface=kind, me=_me_details(md) if kind == "me" else None,
        )
        info._read_annotation(root)
        return info

    @property
    def pythonfmu(self) -> bool:
        """True for an FMU running in pythonfmu's wrapper: a plain pythonfmu build, or a cosim unit-form
        unit built for the Python runtime (generationTool ``cosim X (python runtime)``)."""
        tool = self.generation_tool
        return tool.startswith("PythonFMU") or tool.endswith("(python runtime)")

    @property
    def never_discards(self) -> bool:
        """True when fmi2DoStep can only answer ok or error (never discard, pending or terminated):
        pythonfmu builds (the wrapper knows no other status) and cosim's native units (template.c)."""
        found = self._derived.get("never_discards")  # asked for every unit of every run (the compiled loop's checks)
        if found is None:
            found = self._derived["never_discards"] = self.pythonfmu or (
                self.generation_tool.startswith("cosim ") and self.generation_tool.endswith("(native runtime)"))
        return found

    @property
    def state_holds_inputs(self) -> bool:
        """True when a restored FMU state gives back every input value set before it was saved, and the outputs
        depend on that state only: cosim's own units (native: the Reals ``Model.r`` are the head of the state,
        template.c; Python runtime: every instance attribute, cosim_units.base). Not claimed for third-party FMUs."""
        tool = self.generation_tool
        return tool.startswith("cosim ") and tool.endswith(("(native runtime)", "(python runtime)"))

    @property
    def inputs_read_back(self) -> bool:
        """True when fmi2GetReal of an input gives back the bits last set (native: ``Model.r`` stored as set,
        template.c ``cs_set_reals``; Python runtime: the instance attribute): cosim's own units. Not claimed for
        third-party FMUs."""
        tool = self.generation_tool
        return tool.startswith("cosim ") and tool.endswith(("(native runtime)", "(python runtime)"))

    @property
    def resets_completely(self) -> bool:
        """True when fmi2Reset is known to return an instance to its state right after fmi2Instantiate, so a
        reset instance gives the same results as a new one: cosim's own units, native (template.c
        ``cs_reset_values``: every variable, state, flag, table and cached propagator) and Python runtime
        (pythonfmu 0.7's wrapper answers fmi2Reset by constructing a new instance of the unit's Python class).
        Not claimed for third-party FMUs: FMI requires reset but cannot show it is complete."""
        tool = self.generation_tool
        return tool.startswith("cosim ") and tool.endswith(("(native runtime)", "(python runtime)"))

    def _read_annotation(self, root=None) -> None:
        if root is None:  # the model description, read through the checks of cosim.fmi.archive
            with open_zip(self.path, "FMU") as z:
                root = parse_xml(read_member(z, self.path, "modelDescription.xml"),
                                 f"{self.path}: modelDescription.xml")
        tool = root.find("VendorAnnotations/Tool[@name='cosim']")  # FMI 2.0
        if tool is None:
            tool = root.find("Annotations/Annotation[@type='cosim']")  # FMI 3.0
        if tool is None:
            return
        for p in tool.iterfind("CosimUnit/Ports/Port"):
            attrs = dict(p.attrib)
            name, kind = attrs.pop("name", None), attrs.pop("kind", None)
            if name is None or kind not in ("body", "element"):
                raise ModelError(f"{self.path}: cosim annotation: a Port needs a name and kind 'body' or 'element', "
                                 f"got {dict(p.attrib)}")
            self.ports[name] = PortInfo(name, kind, attrs)
        for r in tool.iterfind("CosimUnit/Rates/Rate"):
            self.rates[r.get("input")] = r.get("rate")
        self.positive = {p.get("name") for p in tool.iterfind("CosimUnit/Positive/Parameter")}

    def outputs(self) -> list[str]:
        """Names of all output variables, in declaration order."""
        return list(self._names("output"))

    def inputs(self) -> list[str]:
        """Names of all input variables, in declaration order."""
        return list(self._names("input"))

    def _names(self, causality: str) -> tuple[str, ...]:
        names = self._derived.get(causality)
        if names is None:
            names = self._derived[causality] = tuple(n for n, v in self.variables.items() if v.causality == causality)
        return names

    def output_depends(self, output: str) -> list[str]:
        """Inputs that ``output`` depends on directly (all inputs when the FMU does not say)."""
        key = ("depends", output)
        deps = self._derived.get(key)
        if deps is None:
            given = self.depends.get(output)
            deps = self._derived[key] = self._names("input") if given is None else tuple(
                d for d in given if self.variables[d].causality == "input")
        return list(deps)

    def layout(self, names: list[str]) -> tuple[tuple[str, ...], bytes]:
        """The FMI types of ``names`` (sorted, unique) and their value references as a C ``unsigned int``
        array's bytes (one zero entry when ``names`` is empty); once per model description and list of names."""
        key = ("layout", tuple(names))
        kept = self._derived.get(key)
        if kept is None:
            vrs = np.zeros(max(len(names), 1), dtype=np.uintc)
            vrs[:len(names)] = [self.variables[x].vr for x in names]
            kept = self._derived[key] = (tuple(sorted({self.variables[x].type for x in names})), vrs.tobytes())
        return kept

    def dependents(self, input_: str) -> tuple[str, ...]:
        """Outputs that depend directly on ``input_`` (:meth:`output_depends`), in declaration order; computed
        once per model description for all its inputs."""
        feeds = self._derived.get("dependents")
        if feeds is None:
            feeds = {}
            for out in self.outputs():
                for inp in self.output_depends(out):
                    outs = feeds.setdefault(inp, [])
                    if not outs or outs[-1] != out:  # an input listed twice feeds ``out`` once
                        outs.append(out)
            feeds = self._derived["dependents"] = {k: tuple(v) for k, v in feeds.items()}
        return feeds.get(input_, ())


_LIBRARIES: dict[str, object] = {}  # FMU content key -> its loaded shared library (process lifetime)


def _library(key: str, unzip: Path, info: ModelInfo):
    """The FMU's shared library (:class:`cosim.fmi.fmi2.Fmi2Library`, or :class:`cosim.fmi.fmi3.Fmi3Library` for FMI
    3.0), loaded once per process and FMU content."""
    lib = _LIBRARIES.get(f"{key}:{info.model_identifier}")  # ME and CS may name different binaries
    if lib is None:
        from .fmi3 import Fmi3Library

        v3 = info.fmi_version.startswith("3.")
        kind = Fmi3Library if v3 else fmi2.Fmi2Library
        try:
            lib = kind(unzip, info.model_identifier)
        except OSError as exc:  # one line: the FMU, its binary and why (a missing dependency named)
            from . import fmi3

            folder = (fmi3 if v3 else fmi2).platform_folder()
            binary = Path("binaries") / folder / (info.model_identifier + sharedLibraryExtension)
            raise ModelError(f"{info.path}: cannot load {binary.as_posix()}: "
                             f"{fmi2.load_failure(str(exc), unzip / binary)}") from None
        _LIBRARIES[f"{key}:{info.model_identifier}"] = lib
        mark_loaded(key)
    return lib


_PINNED: list[object] = []
_OWNED_MODULES: dict[str, object] = {}
_PYTHONFMU_LIBRARIES: list[ctypes.CDLL] = []


def _pythonfmu_exit_guard(lib: ctypes.CDLL) -> None:
    """Work around a use-after-free of the pythonfmu 0.7 wrapper at process exit.

    The wrapper's C++ static destructor frees its interpreter guard and its ``__attribute__((destructor))``
    then releases it again through ``finalizePythonInterpreter``, writing into freed heap memory (glibc:
    ``corrupted double-linked list``, found with valgrind). Calling that exported function once at
    interpreter shutdown, while the guard is alive, resets it so both destructors find it empty. cosim's
    own units do this themselves (``cosim_units.wrapper_lifetime``); this covers third-party pythonfmu
    FMUs. The library handle is kept, so the library stays loaded until exit.
    """
    import atexit

    reset = getattr(lib, "finalizePythonInterpreter", None)
    if reset is None or any(held is lib for held in _PYTHONFMU_LIBRARIES):
        return
    reset.restype = None
    reset.argtypes = []
    if not _PYTHONFMU_LIBRARIES:
        atexit.register(lambda: [held.finalizePythonInterpreter() for held in _PYTHONFMU_LIBRARIES])
    _PYTHONFMU_LIBRARIES.append(lib)


@functools.lru_cache(maxsize=256)
def _resources_uri(unzip: str) -> bytes:
    """The ``file:`` URI of the ``resources`` folder of the FMU unpacked in ``unzip``, encoded for
    fmi2Instantiate (a function of the path alone; pathlib took about 10 us a unit)."""
    return (Path(unzip) / "resources").as_uri().encode()


def _pythonfmu_module_guard(unzip: Path, fmu: Path) -> None:
    """Work around a reference-count bug of the pythonfmu 0.7 wrapper.

    Its ``findClass`` (run by every fmi2Instantiate) takes the model script's module dictionary with
    ``PyModule_GetDict`` (a borrowed reference) and releases it with ``Py_DECREF`` at the end. So every
    instantiation drops one reference the wrapper never owned: the module's ``__dict__`` is freed while the
    module in ``sys.modules`` still points at it, the next instantiation fails ("findClass") and anything
    walking ``sys.modules`` (pickle, inspect, pytest) can crash the host.

    Before every instantiation cosim makes sure the script module in ``sys.modules`` is one it imported
    from the FMU's resources (re-importing it if its namespace was damaged by another host) and adds the
    one reference to its ``__dict__`` that the wrapper is about to drop. No-op for FMUs not made by
    pythonfmu. A script that raises on import raises :class:`ModelError` naming ``fmu``, the script and the
    cause (the wrapper would fail the same way inside fmi2Instantiate, without a message).
    """
    import importlib.util
    import sys

    marker = os.path.join(unzip, "resources", "slavemodule.txt")  # os.path: pathlib's 35 us a unit
    if not os.path.exists(marker):
        return
    name = Path(marker).read_text().strip()
    module = _OWNED_MODULES.get(name)
    if module is None or sys.modules.get(name) is not module:
        resources = str(unzip / "resources")
        if resources not in sys.path:
            sys.path.insert(0, resources)
        script = unzip / "resources" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(name, script)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except (Exception, SystemExit) as exc:  # noqa: BLE001 - any error of a user's script: one line
            sys.modules.pop(name, None)
            raise ModelError(f"{fmu}: its model script {script.name} raises on import: {_script_error(exc, script)}"
                             ) from None
        _OWNED_MODULES[name] = module
    _PINNED.append(vars(module))


def _script_error(exc: BaseException, script: Path) -> str:
    """``Type: message (at FILE:LINE)``, the line being the innermost one in the FMU's resources folder (a
    SyntaxError's message names its line already)."""
    import traceback

    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if Path(f.filename).is_relative_to(script.parent)]
    if isinstance(exc, SyntaxError) or not frames:
        return text
    return f"{text} (at {Path(frames[-1].filename).relative_to(script.parent).as_posix()}:{frames[-1].lineno})"


def _me_details(md) -> object:
    from .me import details

    return details(md)


class RealBlock:
    """A fixed list of real variables of one unit moved in one FMI call through preallocated buffers.

    ``values`` is a numpy view on the ctypes buffer: :meth:`get` fills it, :meth:`set` sends it.
    """

    def __init__(self, unit: Unit, names: list[str]) -> None:
        self.unit = unit
        self.names = list(names)
        n = len(self.names)
        m = n if n else 1
        self._vr = fmi2.carray(c_uint, m).from_buffer_copy(unit.info.layout(self.names)[1])  # in one go
        self._buf = fmi2.carray(c_double, m)()
        self.values = np.frombuffer(self._buf, dtype=np.float64)[:n]
        self._n = n

    def get(self) -> np.ndarray:
        if self._n:
            unit = self.unit
            before = unit.errors_logged
            if self._get_args[0] is not unit._c:  # FMI function and arguments bound once (hot path)
                self._bind()
            status = self._get_fn(*self._get_args)
            if status > fmi2.WARNING or unit.errors_logged > before:
                unit._raise("fmi2GetReal", status, before)
        return self.values

    def set(self, values: np.ndarray | None = None) -> None:
        if values is not None:
            self.values[:] = values
        if self._n:
            unit = self.unit
            before = unit.errors_logged
            if self._get_args[0] is not unit._c:
                self._bind()
            status = self._set_fn(*self._get_args)
            if status > fmi2.WARNING or unit.errors_logged > before:
                unit._raise("fmi2SetReal", status, before)

    _get_args: tuple = (None,)

    @property
    def vr_address(self) -> int:
        """Address of the value references (unsigned int, one per name), for the compiled loop."""
        return ctypes.addressof(self._vr)

    @property
    def buffer_address(self) -> int:
        """Address of the value buffer behind :attr:`values` (double, one per name)."""
        return ctypes.addressof(self._buf)

    addressable = True  # vr_address and buffer_address describe the block (FMI 3.0: Block3.addressable)

    def _bind(self) -> None:
        lib = self.unit._lib
        self._get_fn, self._set_fn = lib.fmi2GetReal, lib.fmi2SetReal
        self._get_args = (self.unit._c, self._vr, self._n, self._buf)


_TYPED_CALLS = {"Integer": ("fmi2GetInteger", "fmi2SetInteger", c_int),
                "Enumeration": ("fmi2GetInteger", "fmi2SetInteger", c_int),
                "Boolean": ("fmi2GetBoolean", "fmi2SetBoolean", c_int),
                "String": ("fmi2GetString", "fmi2SetString", c_char_p)}


class TypedBlock:
    """A fixed list of Integer, Enumeration, Boolean or String variables of one unit (all of one type) moved in
    one FMI call. Values as :class:`RealBlock` has them, float64 (Integer and Enumeration exact, Boolean 0/1),
    except String: a list of str."""

    def __init__(self, unit: Unit, names: list[str], kind: str) -> None:
        self.unit, self.names, self.type = unit, list(names), kind
        self._get, self._set, ctype = _TYPED_CALLS[kind]
        n = self._n = len(self.names)
        self._vr = fmi2.carray(c_uint, max(n, 1))(*[unit.info.variables[x].vr for x in self.names])
        self._buf = (ctype * max(n, 1))()

    def get(self) -> np.ndarray | list[str]:
        unit = self.unit
        before = unit.errors_logged
        unit._check(self._get, getattr(unit._lib, self._get)(unit._c, self._vr, self._n, self._buf), before)
        raw = self._buf[:self._n]
        if self.type == "String":
            return [(b or b"").decode("utf-8", "replace") for b in raw]
        if self.type == "Boolean":
            return np.array([1.0 if b else 0.0 for b in raw])
        return np.array(raw, dtype=float)

    def set(self, values: np.ndarray | list) -> None:
        if self.type == "String":
            for i, v in enumerate(values):
                self._buf[i] = str(v).encode()
        else:
            for i, v in enumerate(values):
                self._buf[i] = int(v)
        unit = self.unit
        before = unit.errors_logged
        unit._check(self._set, getattr(unit._lib, self._set)(unit._c, self._vr, self._n, self._buf), before)


@dataclass(frozen=True)
class FmiNames:
    """The C names of the FMI functions an FMI version's adapter calls with the same arguments in both versions
    (the instance first; state functions take the FMU state as FMI 2.0 and 3.0 both define it), the version's
    Real transfers and doStep (whose arguments differ: the compiled loop calls each version's own, ``version``)."""

    version: int  # 2 or 3: the FMI major version (the compiled loop's cosim_unit.fmi)
    get_real: str  # fmi2GetReal / fmi3GetFloat64
    set_real: str  # fmi2SetReal / fmi3SetFloat64
    do_step: str
    exit_initialization: str
    terminate: str
    reset: str
    free_instance: str
    get_state: str
    set_state: str
    free_state: str
    state_size: str
    serialize: str
    deserialize: str

    def rollback(self) -> tuple[str, str, str]:
        return self.get_state, self.set_state, self.free_state

    def serialization(self) -> tuple[str, str, str]:
        return self.state_size, self.serialize, self.deserialize


class Unit:
    """An instantiated FMU: the FMI-independent logic of every unit kind (bookkeeping, error messages, state
    slots, serialization), written once; :class:`Unit2` (FMI 2.0), :class:`cosim.fmi.unit3.Unit3` (FMI 3.0) and
    the Model Exchange units of :mod:`cosim.fmi.me` add only their FMI version's private adapters (``_instantiate``,
    ``_setup``, ``_enter_initialization``, ``_fmi_do_step``, ``_terminated``, ``_last_successful_time``,
    ``_release_log``, ``_get``, ``_set``, ``_block``) and their :class:`FmiNames`. Implements
    :class:`cosim.fmi.protocol.UnitProtocol` (order of calls there).

    ``Unit(path, name, info)`` is the one place where the kind is chosen: it constructs a :class:`Unit2`, a
    :class:`~cosim.fmi.unit3.Unit3` or a Model Exchange unit (:func:`cosim.fmi.me.unit_class`) from the FMU's
    :class:`ModelInfo`."""

    isolated = False  # in this process (cosim.fmi.isolation.proxy.IsolatedUnit: True)
    fmi: FmiNames  # set by each FMI version's adapter class
    _interface: str | None = None  # ModelInfo.read's interface when no info is given ("me": Model Exchange units)

    def __new__(cls, path: str | Path | None = None, name: str = "", info: ModelInfo | None = None,
                logging: bool = True) -> Unit:
        if cls is not Unit:
            return super().__new__(cls)
        info = info or ModelInfo.read(path)
        if info.interface == "me":
            from .me import unit_class

            return super().__new__(unit_class(info))
        if info.fmi_version.startswith("3."):
            from .unit3 import Unit3

            return super().__new__(Unit3)
        return super().__new__(Unit2)

    def __init__(self, path: str | Path, name: str, info: ModelInfo | None = None, logging: bool = True) -> None:
        self.name = name
        self.info = info or ModelInfo.read(path, self._interface)
        self.time = 0.0
        self.messages: list[str] = []
        self.errors_logged = 0  # pythonfmu reports a failed callback as ok/discard: its error log tells
        self._errors_c = ctypes.c_int64(0)  # errors_logged mirrored for the compiled loop (cosim.run.fastloop)
        self.fmi_calls = {"doStep": 0, "getState": 0, "setState": 0}
        self._c = c_void_p(None)
        self._saved: c_void_p | None = None
        self._saved_time = 0.0
        # pythonfmu's fmi2GetFMUstate ignores a state passed for reuse (the old one would leak)
        self._reuse_state = not self.info.pythonfmu
        self._unpacked, unzip = acquire(self.info.path)  # released in free(): the folder goes with the unit
        try:
            _pythonfmu_module_guard(unzip, self.info.path)
            self._lib = _library(self._unpacked, unzip, self.info)
            c = self._instantiate(unzip, logging)
        except BaseException:
            release(self._unpacked)
            raise
        self._c = c_void_p(c)
        once_instantiated(self.info, +1)

    def _instantiate(self, unzip: Path, logging: bool) -> int:
        """Instantiate the FMU (unpacked in ``unzip``) for this unit's interface; the instance pointer, or
        FmuError (the log routing released again)."""
        raise NotImplementedError

    # -------------------------------------------------------------- logging and errors
    def _on_log(self, instance: str, status: int, category: str, message: str) -> None:
        self.messages.append(f"[{fmi2.STATUS_NAMES[min(status, 5)]}] {message}")
        del self.messages[:-50]
        if status >= fmi2.ERROR:
            self.errors_logged += 1
            self._errors_c.value = self.errors_logged

    def _recent(self) -> str:
        return "; ".join(m.splitlines()[0] for m in self.messages[-3:])

    def _raise(self, call: str, status: int, errors_before: int | None = None) -> None:
        if errors_before is not None and self.errors_logged > errors_before:
            raise FmuError(self.name, self.time, call, max(status, fmi2.ERROR), self._recent())
        if status == fmi2.DISCARD and call == self.fmi.do_step:
            if self.terminated():
                raise TerminateRequested(self.name, self.time, self._recent())
            raise StepDiscarded(self.name, self.time, call, status, self._discard_detail() + self._recent())
        raise FmuError(self.name, self.time, call, status, self._recent())

    def _discard_detail(self) -> str:
        """What the FMU told beyond its status about a discarded step (FMI 3.0: an early return)."""
        return ""

    def _check(self, call: str, status: int, errors_before: int | None = None) -> None:
        """Raise for an error status, or for an error the FMU logged during the call."""
        if status > fmi2.WARNING or (errors_before is not None and self.errors_logged > errors_before):
            self._raise(call, status, errors_before)

    def _call(self, call: str, *args: object) -> None:
        """One FMI call on the instance; raises FmuError on an error status or an error the FMU logged during it."""
        before = self.errors_logged
        self._check(call, getattr(self._lib, call)(self._c, *args), before)

    # -------------------------------------------------------------- lifecycle
    @property
    def alive(self) -> bool:
        """True from instantiation until :meth:`free`."""
        return bool(self._c)

    def setup(self, start_time: float, stop_time: float | None = None, tolerance: float | None = None) -> None:
        """The experiment: start and stop time (s), relative tolerance (FMI 2.0 fmi2SetupExperiment; FMI 3.0
        passes it to fmi3EnterInitializationMode)."""
        self.time = start_time
        self._setup(start_time, stop_time, tolerance)

    def enter_initialization(self) -> None:
        """Enter initialization mode (parameters and start values are set next)."""
        self._enter_initialization()

    def exit_initialization(self) -> None:
        """Leave initialization mode; the unit is at :meth:`setup`'s start time, ready to step."""
        self._call(self.fmi.exit_initialization)

    def do_step(self, t: float, h: float) -> None:
        """One communication step [t, t+h] (s); raises StepDiscarded / TerminateRequested / FmuError."""
        self.fmi_calls["doStep"] += 1
        before = self.errors_logged
        status = self._fmi_do_step(t, h)
        if status > fmi2.WARNING or self.errors_logged > before:
            self.step_failed(t, status, before)
        self.time = t + h

    def step_failed(self, t: float, status: int, errors_before: int) -> None:
        """Raise for a failed step from ``t`` (s) that answered ``status`` after ``errors_before`` errors were
        logged (also called when the compiled loop made the doStep call)."""
        self.time = t
        self._raise(self.fmi.do_step, status, errors_before)

    def terminated(self) -> bool:
        """The FMU asked to end the simulation."""
        return self._terminated()

    @property
    def last_successful_time(self) -> float | None:
        """The time the last step reached (s), or None when the FMU does not tell."""
        return self._last_successful_time()

    def terminate(self) -> None:
        """End the run (fmiXTerminate); FmuError when it returns error (or logs one)."""
        self._call(self.fmi.terminate)

    @property
    def can_reset(self) -> bool:
        """True if the FMU exports its version's reset function."""
        return self._lib.has(self.fmi.reset)

    def reset(self) -> None:
        """fmiXReset: the instance returns to its state after instantiation (same library, callbacks and
        instance name), ready for :meth:`setup` again; saved states are freed first, messages and counters
        cleared. Raises :class:`FmuError` when the FMU refuses."""
        if self._saved is not None:
            self.free_state(self._saved)
            self._saved = None
        self._call(self.fmi.reset)
        self.time = 0.0
        self.messages.clear()
        self.errors_logged = 0
        self._errors_c.value = 0  # same object: the compiled loop holds its address
        self.fmi_calls = {"doStep": 0, "getState": 0, "setState": 0}

    def free(self) -> None:
        """Free the instance (saved states first) and release its unpacked folder; a second call does nothing."""
        if self._c:
            if self._saved is not None:  # states must go before their instance (pythonfmu crashes in GC)
                self.free_state(self._saved)
                self._saved = None
            getattr(self._lib, self.fmi.free_instance)(self._c)
            self._c = c_void_p(None)
            once_instantiated(self.info, -1)
            self._release_log()
            release(self._unpacked)

    def report(self) -> dict:
        """What the unit did beyond FMI calls, for result metadata (a Model Exchange unit's solver); {} here."""
        return {}

    # -------------------------------------------------------------- values
    def block(self, names: list[str]) -> RealBlock | TypedBlock:
        """A reusable batched transfer of the given variables (one FMI call per type where the version
        allows; :class:`cosim.fmi.protocol.BlockProtocol`)."""
        return self._block(list(names))

    def set_value(self, name: str, value: float | int | bool | str | bytes) -> None:
        """Set one variable of any FMI type (slow path: parameters and start values); ``value`` is converted
        to the declared type by :func:`cosim.fmi.values.coerce` (UserError naming the variable when it cannot)."""
        var = self.info.variables[name]
        self._set(var, coerce(var, value, f"{self.name}.{name}"))

    def get_value(self, name: str) -> float | int | bool | str | bytes:
        """Get one variable of any FMI type (slow path): float, int (Integer, Enumeration), bool, str (or bytes,
        FMI 3.0 Binary)."""
        return self._get(self.info.variables[name])

    # -------------------------------------------------------------- state
    @property
    def can_rollback(self) -> bool:
        """True if the FMU declares canGetAndSetFMUstate and exports the get, set and free state functions (found
        once: the library and its model description stay this unit's)."""
        found = self.__dict__.get("_can_rollback")
        if found is None:
            found = self._can_rollback = bool(self.info.can_get_set_state
                                              and all(self._lib.has(f) for f in self.fmi.rollback()))
        return found

    def get_state(self, state: c_void_p | None = None) -> c_void_p:
        """Save the FMU state (into ``state`` if given, reusing its memory as FMI allows)."""
        self.fmi_calls["getState"] += 1
        state = state if state is not None else c_void_p()
        self._call(self.fmi.get_state, byref(state))
        return state

    def set_state(self, state: c_void_p, time: float) -> None:
        """Restore a state saved at ``time`` (s)."""
        self.fmi_calls["setState"] += 1
        self._call(self.fmi.set_state, state)
        self.time = time

    def free_state(self, state: c_void_p) -> None:
        """Free a state from :meth:`get_state`."""
        getattr(self._lib, self.fmi.free_state)(self._c, byref(state))

    @property
    def can_serialize(self) -> bool:
        """True if the FMU declares canSerializeFMUstate and exports the serialization functions."""
        return self.can_rollback and self.info.can_serialize_state and all(
            self._lib.has(f) for f in self.fmi.serialization())

    def serialize_state(self) -> bytes:
        """The FMU's current state as bytes (get state + serialize, the FMU's own format; for checkpoints)."""
        state = c_void_p()
        self._call(self.fmi.get_state, byref(state))
        try:
            size = ctypes.c_size_t()
            self._call(self.fmi.state_size, state, byref(size))
            buf = ctypes.create_string_buffer(size.value)
            self._call(self.fmi.serialize, state, buf, size.value)
            return buf.raw
        finally:
            self.free_state(state)

    def deserialize_state(self, data: bytes, time: float) -> None:
        """Put the FMU into a state from :meth:`serialize_state` (reached at ``time`` s)."""
        state = c_void_p()
        buf = ctypes.create_string_buffer(data, len(data))
        self._call(self.fmi.deserialize, buf, len(data), byref(state))
        try:
            self._call(self.fmi.set_state, state)
        finally:
            self.free_state(state)
        self.time = time

    def save_state(self) -> None:
        """Make the current state the unit's rollback point (one slot per unit, memory reused where the
        FMU allows; freed with the unit). Every coupling method saves at the start of a step."""
        if self._saved is not None and not self._reuse_state:
            self.free_state(self._saved)
            self._saved = None
        self._saved = self.get_state(self._saved)
        self._saved_time = self.time

    def restore_state(self) -> None:
        """Return to the last :meth:`save_state` point."""
        self.set_state(self._saved, self._saved_time)

    # -------------------------------------------------------------- what the compiled loop reads (cosim.run.fastloop)
    def c_function(self, name: str) -> int:
        """Address of the FMU's FMI function ``name`` (e.g. ``"fmi2DoStep"``), for the compiled loop."""
        return self._lib.address(name)

    @property
    def c_instance(self) -> int | None:
        """The FMU instance handle (fmi2Component) as an address; None once freed."""
        return self._c.value

    @property
    def c_errors(self) -> int:
        """Address of the int64 count of error messages the FMU logged (kept by its logger callback)."""
        return ctypes.addressof(self._errors_c)

    @property
    def c_step_outputs(self) -> tuple[int, int] | None:
        """FMI 3.0: addresses of fmi3DoStep's out-arguments, the unit's own (``bool[3]`` eventHandlingNeeded,
        terminateSimulation, earlyReturn; ``double`` lastSuccessfulTime), which the compiled loop passes so that
        :meth:`terminated` and :attr:`last_successful_time` tell about its steps too; None for FMI 2.0."""
        return self._c_step_outputs()

    def _c_step_outputs(self) -> tuple[int, int] | None:
        """The FMI version's :attr:`c_step_outputs` (FMI 2.0's doStep has no out-arguments)."""
        return None

    @property
    def reuses_state(self) -> bool:
        """fmi2GetFMUstate may overwrite the saved state in place (not pythonfmu)."""
        return self._reuse_state

    def state_slot(self) -> int:
        """Address of the pointer to this unit's saved FMU state (:meth:`save_state`), which the compiled
        loop fills and frees as Python does."""
        if self._saved is None:
            self._saved = c_void_p()
        return ctypes.addressof(self._saved)

    def saved_at(self, t: float) -> None:
        """The state in :meth:`state_slot` is the one at time ``t`` (s) (set after the compiled loop saved it)."""
        self._saved_time = t

    def raise_error(self, call: str, status: int, errors_before: int | None = None) -> None:
        """Raise the typed error of FMI call ``call`` that returned ``status`` (after ``errors_before`` logged
        errors), as this unit's own calls do."""
        self._raise(call, status, errors_before)


FMI2_NAMES = FmiNames(2, "fmi2GetReal", "fmi2SetReal", "fmi2DoStep", "fmi2ExitInitializationMode", "fmi2Terminate",
                      "fmi2Reset", "fmi2FreeInstance",
                      "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize",
                      "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate")


class Unit2(Unit):
    """The FMI 2.0 adapter of :class:`Unit` (Co-Simulation; :class:`cosim.fmi.me.MeUnit2` adds Model Exchange)."""

    fmi = FMI2_NAMES

    def _instantiate(self, unzip: Path, logging: bool) -> int:
        if self.info.generation_tool.startswith("PythonFMU"):
            _pythonfmu_exit_guard(self._lib.dll)
        self._terminated_flag = c_int(0)
        self._callbacks, self._log_key = fmi2.make_callbacks(self._on_log)
        c = self._lib.fmi2Instantiate(
            self.name.encode(), 0 if self.info.interface == "me" else 1, self.info.guid.encode(),
            _resources_uri(os.fspath(unzip)), ctypes.cast(byref(self._callbacks), c_void_p), 0, int(logging))
        if not c:
            fmi2.release_callbacks(self._log_key)
            raise FmuError(self.name, 0.0, "fmi2Instantiate", fmi2.ERROR, self._recent())
        return c

    def _release_log(self) -> None:
        fmi2.release_callbacks(self._log_key)

    def _setup(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self._check("fmi2SetupExperiment", self._lib.fmi2SetupExperiment(
            self._c, tolerance is not None, tolerance or 0.0, start_time, stop_time is not None, stop_time or 0.0))

    def _enter_initialization(self) -> None:
        self._check("fmi2EnterInitializationMode", self._lib.fmi2EnterInitializationMode(self._c))

    def _fmi_do_step(self, t: float, h: float) -> int:
        return self._lib.fmi2DoStep(self._c, t, h, 1)

    def _terminated(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated)."""
        if not self._lib.has("fmi2GetBooleanStatus"):
            return False
        status = self._lib.fmi2GetBooleanStatus(self._c, fmi2.TERMINATED, byref(self._terminated_flag))
        return status <= fmi2.WARNING and bool(self._terminated_flag.value)

    def _last_successful_time(self) -> float | None:
        """fmi2GetRealStatus(fmi2LastSuccessfulTime) (s), or None when the FMU does not tell."""
        if not self._lib.has("fmi2GetRealStatus"):
            return None
        out = c_double(self.time)
        if self._lib.fmi2GetRealStatus(self._c, fmi2.LAST_SUCCESSFUL_TIME, byref(out)) > fmi2.WARNING:
            return None
        return out.value

    def _block(self, names: list[str]) -> RealBlock | TypedBlock:
        """A :class:`RealBlock` for Real variables, a :class:`TypedBlock` otherwise (ValueError for mixed types)."""
        kinds = self.info.layout(names)[0]
        if len(kinds) > 1:
            raise ValueError(f"{self.name}: one block moves one FMI type, got {sorted(kinds)} for {names}")
        kind = kinds[0] if kinds else "Real"
        return RealBlock(self, names) if kind == "Real" else TypedBlock(self, names, kind)

    def _set(self, var: Variable, value: float | int | bool | str) -> None:
        vr = fmi2.carray(c_uint, 1)(var.vr)
        if var.type == "Real":
            self._check("fmi2SetReal", self._lib.fmi2SetReal(self._c, vr, 1, fmi2.carray(c_double, 1)(value)))
        elif var.type in ("Integer", "Enumeration"):
            self._check("fmi2SetInteger", self._lib.fmi2SetInteger(self._c, vr, 1, fmi2.carray(c_int, 1)(value)))
        elif var.type == "Boolean":
            self._check("fmi2SetBoolean", self._lib.fmi2SetBoolean(self._c, vr, 1, fmi2.carray(c_int, 1)(int(value))))
        else:
            buf = fmi2.carray(c_char_p, 1)(value.encode())
            self._check("fmi2SetString", self._lib.fmi2SetString(self._c, vr, 1, buf))

    def _get(self, var: Variable) -> float | int | bool | str:
        vr = fmi2.carray(c_uint, 1)(var.vr)
        if var.type == "Real":
            out = fmi2.carray(c_double, 1)()
            self._check("fmi2GetReal", self._lib.fmi2GetReal(self._c, vr, 1, out))
            return out[0]
        if var.type in ("Integer", "Enumeration", "Boolean"):
            iout = fmi2.carray(c_int, 1)()
            call = "fmi2GetBoolean" if var.type == "Boolean" else "fmi2GetInteger"
            self._check(call, getattr(self._lib, call)(self._c, vr, 1, iout))
            return bool(iout[0]) if var.type == "Boolean" else iout[0]
        sout = fmi2.carray(c_char_p, 1)()
        self._check("fmi2GetString", self._lib.fmi2GetString(self._c, vr, 1, sout))
        return (sout[0] or b"").decode()


class UnitPool:
    """Units kept between runs of one process (a sweep worker): :meth:`take` hands out a unit for a component
    and FMU, reset by fmi2Reset when one was given back, :meth:`give` takes it back; model descriptions are
    read once per FMU file (:meth:`info`). ``Execution(..., pool=pool)`` uses it instead of instantiating and
    freeing its units.

    A unit is reset and kept only when that is valid (:attr:`ModelInfo.resets_completely`, the FMU exports
    fmi2Reset) and its run logged no FMU error; otherwise it is freed and the next run instantiates anew.
    ``reused`` / ``created`` count what :meth:`take` did.

    What a run derives from its System and the model descriptions alone (the preflight of
    :class:`cosim.run.execution.Execution`: FMU files, links, recorded variables, checks; its exchange plan) is kept
    too (:meth:`plans`), for the runs of an equal System; ``planned`` counts the runs that found plans kept. The
    pool is for runs of FMU files that do not change while it lives (a sweep).
    """

    def __init__(self) -> None:
        self._idle: dict[tuple, list[Unit]] = {}
        self._plans: dict[tuple, dict] = {}
        self._planned_for: object = None  # a copy of the System the plans were made for
        self.reused = 0
        self.created = 0
        self.planned = 0

    def plans(self, system: object) -> dict[tuple, dict]:
        """The plans kept for ``system`` (key -> values derived from it alone, never changed once kept; the
        caller reads and adds to it): those of the previous runs when ``system`` equals the copy taken when they
        were made (one comparison a run), else a new, empty set."""
        if self._planned_for is None or self._planned_for != system:
            self._plans = {}
            self._planned_for = copy.deepcopy(system)
        elif self._plans:
            self.planned += 1
        return self._plans

    def info(self, path: str | Path, interface: str | None = None) -> ModelInfo:
        """:meth:`ModelInfo.read`: the same object while the file is unchanged (its own cache, per
        :func:`cosim.build.cache.file_key`), which :meth:`take` relies on."""
        return ModelInfo.read(path, interface)

    @staticmethod
    def _key(name: str, info: ModelInfo) -> tuple:
        return name, str(info.path), info.guid  # take() hands out only units of this very info object

    def has_idle(self, name: str, info: ModelInfo) -> bool:
        """True if :meth:`take` would hand out a kept unit (no new instance) for this component and FMU."""
        return any(u.info is info for u in self._idle.get(self._key(name, info), []))

    def take(self, name: str, info: ModelInfo, logging: bool = True) -> Unit:
        idle = self._idle.get(self._key(name, info))
        while idle:
            unit = idle.pop()
            if unit.info is info:  # the same model description object: the same FMU file, unchanged
                self.reused += 1
                return unit
            unit.free()
        self.created += 1
        return Unit(info.path, name, info, logging=logging)

    def give(self, unit: Unit) -> None:
        """End the unit's run (fmi2Terminate); reset and keep it when valid, free it otherwise."""
        if not unit.alive:
            return
        try:
            unit.terminate()
        except Exception:  # noqa: BLE001 - a unit in error state may refuse; reset or free decides
            pass
        keep = unit.errors_logged == 0 and unit.info.resets_completely and unit.can_reset
        if keep:
            try:
                unit.reset()
            except Exception:  # noqa: BLE001 - refused: a new instance next time
                keep = False
        if keep:
            self._idle.setdefault(self._key(unit.name, unit.info), []).append(unit)
            return
        try:
            unit.free()
        except Exception:  # noqa: BLE001 - giving back must not mask the run's own error
            pass

    def close(self) -> None:
        """Free every idle unit."""
        for units in self._idle.values():
            for unit in units:
                unit.free()
        self._idle.clear()
        self._plans, self._planned_for = {}, None
