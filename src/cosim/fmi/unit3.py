"""FMI 3.0 Co-Simulation units: model description reading and one FMU instance, behind the FMI 2.0 interface.

:func:`read_info` turns an FMI 3.0 modelDescription.xml into the master's :class:`~cosim.fmi.unit.ModelInfo`
(``ModelInfo.read`` dispatches here on ``fmiVersion``), and :class:`Unit3` is the FMI 3.0 adapter of
:class:`~cosim.fmi.unit.Unit` (its private FMI calls, through :mod:`cosim.fmi.fmi3`; every public method is the base's,
``Unit(...)`` constructs one for an FMI 3.0 FMU), so the master, scenarios, coupling methods and checkpoints
use both versions alike and a scenario may mix them.

Types: Float64 and Float32 are the master's ``Real`` (exchanged, recorded), Int8..UInt64 ``Integer``,
Boolean ``Boolean``, String ``String``, Enumeration ``Enumeration`` (an Int64), Binary ``Binary`` (bytes;
:meth:`Unit3.get_value` / :meth:`Unit3.set_value` only). Arrays of fixed size (dimensions given by a
``start`` or by a structural parameter's start value) appear element by element, row-major, as
``y[1]``, ``A[1,2]``; changing a structural parameter (configuration mode) is not supported.
Order of calls: as for FMI 2.0; :meth:`Unit3.setup` only records the experiment, which FMI 3.0 passes to
fmi3EnterInitializationMode.
"""

from __future__ import annotations

import ctypes
import itertools
from ctypes import POINTER, byref, c_bool, c_char_p, c_double, c_size_t, c_uint, c_uint8, c_void_p, cast
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FmuError, ModelError, article
from . import fmi3
from .unit import (
    FmiNames,
    ModelInfo,
    Unit,
    Variable,
    _bound,
    _check_binary,
    _check_value_references,
)

MASTER_TYPE = {"Float64": "Real", "Float32": "Real", "Boolean": "Boolean", "String": "String",
               "Binary": "Binary", "Enumeration": "Enumeration", "Clock": "Clock",
               **{t: "Integer" for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")}}
NUMERIC = {t for t, m in MASTER_TYPE.items() if m in ("Real", "Integer", "Boolean", "Enumeration")}


@dataclass(frozen=True)
class Variable3(Variable):
    """A variable (or one element of an array variable) of an FMI 3.0 FMU; ``type`` is the master's type."""

    fmi_type: str = "Float64"
    element: int = -1  # row-major position in its array variable; -1 for a scalar
    size: int = 1  # elements of the array variable (1 for a scalar)


def _shape(v, md_vars: dict[int, object], path: Path) -> tuple[int, ...]:
    dims = []
    for d in v.dimensions or []:
        if d.start is not None:
            dims.append(int(d.start))
            continue
        sp = d.variable or md_vars.get(d.valueReference)
        if sp is None or sp.start is None:
            raise ModelError(f"{path}: array {v.name}: dimension size of value reference {d.valueReference} unknown")
        dims.append(int(sp.start))
    return tuple(dims)


def _element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    return [f"{name}[{','.join(str(i + 1) for i in idx)}]" for idx in itertools.product(*[range(n) for n in shape])]


def read_info(path: Path, md, root, names: list[str], kind: str = "cs", cs=None) -> ModelInfo:
    """The master's view of FMI 3.0 FMU ``path`` (``md``: its fmpy model description, ``root`` its checked XML,
    ``names`` the archive's entries; ``kind`` "cs" or "me" and ``cs`` that interface's element, as chosen by
    :func:`cosim.fmi.me.choose_interface`); the checks of :meth:`ModelInfo.read` with FMI 3.0's platform tuple."""
    cs = cs if cs is not None else md.coSimulation
    _check_binary(path, cs.modelIdentifier, names, fmi3.platform_folder())
    by_vr = {v.valueReference: v for v in md.modelVariables}
    declared: dict[str, Variable3] = {}  # one entry per FMI variable (an array's first element)
    variables: dict[str, Variable3] = {}
    elements: dict[str, list[str]] = {}  # FMI variable name -> its names in the master
    for i, v in enumerate(md.modelVariables):
        if v.name in elements:
            raise ModelError(f"{path}: variable name {v.name!r} is declared twice (variable {i + 1})")
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
        shape = _shape(v, by_vr, path)
        names = _element_names(v.name, shape) if shape else [v.name]
        items = (tuple((it.name, int(it.value)) for it in v.declaredType.items)
                 if v.type == "Enumeration" and v.declaredType is not None else ())
        starts = v.start.split() if isinstance(v.start, str) and shape and v.type not in ("String", "Binary") else None
        for k, name in enumerate(names):
            start = v.start
            if starts is not None:
                start = starts[k] if len(starts) == len(names) else (starts[0] if len(starts) == 1 else None)
            variables[name] = Variable3(
                name, v.valueReference, MASTER_TYPE.get(v.type, v.type), v.causality, v.variability, unit,
                v.description or "", start, i + 1, _bound(v, "min"), _bound(v, "max"), items, fmi_type=v.type,
                element=k if shape else -1, size=len(names))
        elements[v.name] = names
        declared[v.name] = variables[names[0]]
    _check_value_references(path, declared)
    depends: dict[str, list[str] | None] = {}
    for u in md.outputs:
        deps = None if u.dependencies is None else [n for d in u.dependencies for n in elements[d.name]]
        for name in elements[u.variable.name]:
            depends[name] = deps
    info = ModelInfo(
        path=path, model_name=md.modelName, model_identifier=cs.modelIdentifier, guid=md.instantiationToken,
        variables=variables, depends=depends, can_get_set_state=bool(cs.canGetAndSetFMUstate),
        can_handle_variable_step=kind == "me" or bool(cs.canHandleVariableCommunicationStepSize),
        generation_tool=md.generationTool or "", fmi_version=md.fmiVersion, interface=kind,
        can_serialize_state=bool(cs.canSerializeFMUstate),
        only_once=bool(getattr(cs, "canBeInstantiatedOnlyOncePerProcess", False)))
    if kind == "me":
        from .me import details

        info.me = details(md)
    info._read_annotation(root)
    return info


class _Group:
    """The variables of one FMI type inside a :class:`Block3`: whole arrays travel, elements are picked."""

    def __init__(self, unit: Unit3, fmi_type: str, variables: list[tuple[int, Variable3]]) -> None:
        self.call = fmi3.CALL_TYPE[fmi_type]
        vrs: dict[int, tuple[int, int]] = {}  # vr -> (offset in the buffer, size)
        total = 0
        for _, v in variables:
            if v.vr not in vrs:
                vrs[v.vr] = (total, v.size)
                total += v.size
        self.n_vr, self.total = len(vrs), total
        self.vr = (c_uint * len(vrs))(*vrs)
        self.buf = (fmi3.CTYPES[self.call] * total)()
        self.array = np.ctypeslib.as_array(self.buf)
        self.dst = np.array([pos for pos, _ in variables], dtype=int)
        self.src = np.array([vrs[v.vr][0] + max(v.element, 0) for _, v in variables], dtype=int)
        self.partial = len(set(self.src.tolist())) < total  # an array not covered whole: read it before a set
        # the buffer is the block's values itself: Float64 scalars, each once, in the block's order
        self.direct = (self.call == "Float64" and total == len(variables) == len(vrs)
                       and np.array_equal(self.dst, np.arange(total)) and np.array_equal(self.src, np.arange(total)))
        self.unit = unit
        self._get_name, self._set_name = f"fmi3Get{self.call}", f"fmi3Set{self.call}"
        self._get_fn, self._set_fn = getattr(unit._lib, self._get_name), getattr(unit._lib, self._set_name)

    def read(self) -> None:
        """Fill the buffer (one FMI call)."""
        unit = self.unit
        before = unit.errors_logged
        status = self._get_fn(unit._c, self.vr, self.n_vr, self.buf, self.total)
        if status > fmi3.WARNING or unit.errors_logged > before:
            unit._raise(self._get_name, status, before)

    def get(self, values: np.ndarray) -> None:
        self.read()
        values[self.dst] = self.array[self.src]

    def set(self, values: np.ndarray) -> None:
        if self.partial:
            self.read()
        self.array[self.src] = values[self.dst]
        self.write()

    def write(self) -> None:
        """Send the buffer (one FMI call)."""
        unit = self.unit
        before = unit.errors_logged
        status = self._set_fn(unit._c, self.vr, self.n_vr, self.buf, self.total)
        if status > fmi3.WARNING or unit.errors_logged > before:
            unit._raise(self._set_name, status, before)


class Block3:
    """A fixed list of numeric variables (Real, also Integer, Boolean, Enumeration as floats) of an FMI 3.0
    unit moved in one FMI call per type; ``values`` as in :class:`cosim.fmi.unit.RealBlock`."""

    def __init__(self, unit: Unit3, names: list[str]) -> None:
        self.unit = unit
        self.names = list(names)
        self.values = np.zeros(len(self.names))
        by_type: dict[str, list[tuple[int, Variable3]]] = {}
        for pos, name in enumerate(self.names):
            v = unit.info.variables[name]
            if v.fmi_type not in NUMERIC:
                raise ModelError(f"{unit.info.path}: {name} is {article(v.fmi_type)}; only numeric variables are "
                                 "exchanged")
            by_type.setdefault(v.fmi_type, []).append((pos, v))
        self._groups = [_Group(unit, t, vs) for t, vs in by_type.items()]
        self._direct = self._groups[0] if len(self._groups) == 1 and self._groups[0].direct else None
        if self._direct is not None:
            self.values = self._direct.array  # a view on the FMI buffer, as RealBlock's

    @property
    def addressable(self) -> bool:
        """Float64 scalars only, the FMI buffer the values: :attr:`vr_address` and :attr:`buffer_address` describe
        the block (one fmi3GetFloat64 / fmi3SetFloat64 of ``len(names)`` values), for the compiled loop."""
        return self._direct is not None

    @property
    def vr_address(self) -> int:
        """Address of the value references (fmi3ValueReference = uint32, one per name) of an addressable block."""
        return ctypes.addressof(self._addressed().vr)

    @property
    def buffer_address(self) -> int:
        """Address of the value buffer behind :attr:`values` (double, one per name) of an addressable block."""
        return ctypes.addressof(self._addressed().buf)

    def _addressed(self) -> _Group:
        if self._direct is None:
            raise ValueError(f"{self.unit.name}: block {self.names} is not Float64 scalars only; it has no C layout")
        return self._direct

    def get(self) -> np.ndarray:
        if self._direct is not None:
            self._direct.read()
            return self.values
        for g in self._groups:
            g.get(self.values)
        return self.values

    def set(self, values: np.ndarray | None = None) -> None:
        if values is not None:
            self.values[:] = values
        if self._direct is not None:
            self._direct.write()
            return
        for g in self._groups:
            g.set(self.values)


class TextBlock3:
    """Scalar String variables of an FMI 3.0 unit moved in one fmi3GetString / fmi3SetString call; values a list
    of str (as :class:`cosim.fmi.unit.TypedBlock` has them for String)."""

    def __init__(self, unit: Unit3, names: list[str]) -> None:
        self.unit, self.names, self.type = unit, list(names), "String"
        variables = [unit.info.variables[n] for n in self.names]
        arrays = [v.name for v in variables if v.size > 1]
        if arrays:
            raise ModelError(f"{unit.info.path}: String array elements {', '.join(arrays)} are not exchanged")
        self._n = len(variables)
        self._vr = (c_uint * max(self._n, 1))(*[v.vr for v in variables])
        self._buf = (c_char_p * max(self._n, 1))()

    def get(self) -> list[str]:
        self.unit._call("fmi3GetString", self._vr, self._n, self._buf, self._n)
        return [(b or b"").decode("utf-8", "replace") for b in self._buf[:self._n]]

    def set(self, values: list) -> None:
        for i, v in enumerate(values):
            self._buf[i] = str(v).encode()  # the array keeps the bytes alive during the call
        self.unit._call("fmi3SetString", self._vr, self._n, self._buf, self._n)


class BinaryBlock3:
    """Binary variables (scalars, or elements of Binary arrays) of an FMI 3.0 unit read in one fmi3GetBinary
    call; values a list of bytes (copied out of the FMU's buffers, which are valid only until its next call).
    Binary values are recorded, not exchanged: :meth:`set` writes them one variable at a time."""

    def __init__(self, unit: Unit3, names: list[str]) -> None:
        self.unit, self.names, self.type = unit, list(names), "Binary"
        variables = [unit.info.variables[n] for n in self.names]
        vrs: dict[int, tuple[int, int]] = {}  # vr -> (offset in the buffers, size)
        total = 0
        for v in variables:
            if v.vr not in vrs:
                vrs[v.vr] = (total, v.size)
                total += v.size
        self._n_vr, self._total = len(vrs), total
        self._vr = (c_uint * max(len(vrs), 1))(*vrs)
        self._sizes = (c_size_t * max(total, 1))()
        self._data = (POINTER(c_uint8) * max(total, 1))()
        self._pick = [vrs[v.vr][0] + max(v.element, 0) for v in variables]

    def get(self) -> list[bytes]:
        self.unit._call("fmi3GetBinary", self._vr, self._n_vr, self._sizes, self._data, self._total)
        sizes, data = self._sizes, self._data
        return [ctypes.string_at(data[k], sizes[k]) if sizes[k] else b"" for k in self._pick]

    def set(self, values: list) -> None:
        for name, value in zip(self.names, values):
            self.unit.set_value(name, value)


FMI3_NAMES = FmiNames(3, "fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep", "fmi3ExitInitializationMode",
                      "fmi3Terminate", "fmi3Reset", "fmi3FreeInstance",
                      "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize",
                      "fmi3SerializeFMUState", "fmi3DeserializeFMUState")


class Unit3(Unit):
    """The FMI 3.0 adapter of :class:`~cosim.fmi.unit.Unit` (Co-Simulation, constructed by ``Unit(...)`` for an
    FMI 3.0 FMU; :class:`cosim.fmi.me.MeUnit3` adds Model Exchange). Only FMI 3.0's private calls live here."""

    fmi = FMI3_NAMES

    def _instantiate(self, unzip: Path, logging: bool) -> int:
        self._experiment: tuple[float, float | None, float | None] = (0.0, None, None)
        self._flags = (c_bool * 3)()  # eventHandlingNeeded, terminateSimulation, earlyReturn (contiguous: C reads it)
        self._last_time = c_double(0.0)
        self._out_args = (*[byref(c_bool.from_buffer(self._flags, k)) for k in range(3)],  # fmi3DoStep's
                          byref(self._last_time))
        self._log_key = fmi3.register_sink(lambda status, category, message: self._on_log("", status, category,
                                                                                          message))
        resources = (str(unzip / "resources") + "/").encode()
        if self.info.interface == "me":
            call = "fmi3InstantiateModelExchange"
            c = self._lib.fmi3InstantiateModelExchange(self.name.encode(), self.info.guid.encode(), resources, False,
                                                       bool(logging), c_void_p(self._log_key), fmi3.LOGGER)
        else:
            call = "fmi3InstantiateCoSimulation"
            c = self._lib.fmi3InstantiateCoSimulation(
                self.name.encode(), self.info.guid.encode(), resources, False, bool(logging), False, False, None, 0,
                c_void_p(self._log_key), fmi3.LOGGER, None)
        if not c:
            fmi3.release_sink(self._log_key)
            raise FmuError(self.name, 0.0, call, fmi3.ERROR, self._recent())
        return c

    def _release_log(self) -> None:
        fmi3.release_sink(self._log_key)

    def _setup(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        """Record the experiment (FMI 3.0 passes it to fmi3EnterInitializationMode)."""
        self._experiment = (start_time, stop_time, tolerance)

    def _enter_initialization(self) -> None:
        start, stop, tol = self._experiment
        self._call("fmi3EnterInitializationMode", tol is not None, tol or 0.0, start, stop is not None, stop or 0.0)

    def _fmi_do_step(self, t: float, h: float) -> int:
        """fmi3DoStep; a step that asked to terminate or returned early answers at least fmi3Discard (the
        flags tell which, :meth:`_terminated`, :meth:`_discard_detail`)."""
        flags = self._flags
        flags[1] = flags[2] = False
        status = self._lib.fmi3DoStep(self._c, t, h, True, *self._out_args)
        return max(status, fmi3.DISCARD) if flags[1] or flags[2] else status

    def _discard_detail(self) -> str:
        return f"returned early at t={self._last_time.value:.9g} s; " if self._flags[2] else ""

    def _terminated(self) -> bool:
        """The last fmi3DoStep asked to end the simulation (terminateSimulation)."""
        return bool(self._flags[1])

    def _c_step_outputs(self) -> tuple[int, int]:
        """Addresses of fmi3DoStep's out-arguments (:attr:`cosim.fmi.unit.Unit.c_step_outputs`)."""
        return ctypes.addressof(self._flags), ctypes.addressof(self._last_time)

    def _last_successful_time(self) -> float:
        """lastSuccessfulTime of the last fmi3DoStep (s)."""
        return self._last_time.value

    # -------------------------------------------------------------- values
    def _block(self, names: list[str]) -> Block3 | TextBlock3 | BinaryBlock3:
        """:class:`Block3` for numeric variables, :class:`TextBlock3` for String variables only,
        :class:`BinaryBlock3` for Binary variables only."""
        if names and all(self.info.variables[n].fmi_type == "String" for n in names):
            return TextBlock3(self, names)
        if names and all(self.info.variables[n].fmi_type == "Binary" for n in names):
            return BinaryBlock3(self, names)
        return Block3(self, names)

    def _whole(self, var: Variable3) -> tuple[object, int]:
        """The current values of ``var``'s whole array (or scalar) in a ctypes buffer."""
        call = fmi3.CALL_TYPE[var.fmi_type]
        vr = (c_uint * 1)(var.vr)
        if call == "Binary":
            sizes, data = (c_size_t * var.size)(), (POINTER(c_uint8) * var.size)()
            self._call("fmi3GetBinary", vr, 1, sizes, data, var.size)
            return [bytes(cast(data[k], POINTER(c_uint8 * sizes[k])).contents) if sizes[k] else b""
                    for k in range(var.size)], var.size
        buf = (fmi3.CTYPES[call] * var.size)()
        self._call(f"fmi3Get{call}", vr, 1, buf, var.size)
        return buf, var.size

    def _get(self, var: Variable3) -> float | int | bool | str | bytes:
        """One variable (or array element) of any FMI 3.0 type."""
        if var.fmi_type == "Clock":
            raise ModelError(f"{self.info.path}: {var.name} is a Clock; clocks are not supported")
        buf, _ = self._whole(var)
        value = buf[max(var.element, 0)]
        if var.fmi_type == "String":
            return (value or b"").decode()
        return value

    def _set(self, var: Variable3, value: float | int | bool | str | bytes) -> None:
        """Set one variable (or array element), ``value`` already coerced (integer ranges by the FMI 3.0 type);
        a Binary takes bytes or a hex string (as its start attribute is written)."""
        call = fmi3.CALL_TYPE[var.fmi_type] if var.fmi_type in fmi3.CALL_TYPE else None
        if call is None:
            raise ModelError(f"{self.info.path}: {var.name} is {article(var.fmi_type)}; it cannot be set")
        vr = (c_uint * 1)(var.vr)
        k = max(var.element, 0)
        if call == "Binary":
            items, _ = self._whole(var) if var.size > 1 else ([b""], 1)
            items[k] = value if isinstance(value, bytes) else bytes.fromhex(str(value))
            keep = [(c_uint8 * max(len(b), 1)).from_buffer_copy(b.ljust(1, b"\0")) for b in items]
            sizes = (c_size_t * var.size)(*[len(b) for b in items])
            data = (POINTER(c_uint8) * var.size)(*[cast(x, POINTER(c_uint8)) for x in keep])
            self._call("fmi3SetBinary", vr, 1, sizes, data, var.size)
            return
        buf = self._whole(var)[0] if var.size > 1 else (fmi3.CTYPES[call] * 1)()
        if call == "String":
            buf[k] = str(value).encode()  # the array keeps the bytes alive during the call
        elif call == "Boolean":
            buf[k] = bool(value)
        elif call in ("Float64", "Float32"):
            buf[k] = float(value)
        else:
            buf[k] = int(value)
        self._call(f"fmi3Set{call}", vr, 1, buf, var.size)
