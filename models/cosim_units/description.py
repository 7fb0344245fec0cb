"""From a unit-form class to its traced equations and to its modelDescription.xml (both runtimes).

:func:`trace_unit` calls the unit's functions on traced values (:mod:`.trace`): it checks the
equations' dimensions against the declared units, derives each output's direct feedthrough (the inputs
its expression reads) and, for exact propagation, checks that the derivatives are affine in the states
and inputs. :func:`model_description` writes the XML that both FMUs of a unit carry; only
``needsExecutionTool`` and ``generationTool`` tell the runtimes apart.
"""

from __future__ import annotations

import hashlib
import uuid
from dataclasses import dataclass, field
from typing import Any
from xml.etree.ElementTree import Element, SubElement, tostring

from . import __version__
from .dimensions import describe, dimension, fmi_base_unit, named_by
from .form import REAL_VR0, STRING_VR0, FormUnit, Spec, Values
from .mathns import m as MATH
from .trace import DIMLESS, ChoiceSym, DimensionError, Graph, Node, Sym, TableSym, TranslationError


class _StringRef:
    """A free string parameter inside a traced function: only table builders may read it."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __getattr__(self, item: str) -> Any:
        raise TranslationError(f"string parameter {self.name!r} used in a function (only table builders read it)")


@dataclass
class UnitGraph:
    """The traced equations of a unit: node indices of each output (by value reference) and derivative."""

    spec: Spec
    graph: Graph
    outputs: dict[int, int] = field(default_factory=dict)
    derivatives: list[int] = field(default_factory=list)
    depends: dict[str, list[str]] = field(default_factory=dict)
    initial: dict[str, list[str]] = field(default_factory=dict)  # output -> knowns at initialization
    affine: bool = True
    unit: Any = None  # the unit class (check_exact re-traces a Select's exact options)


def _values(spec: Spec, g: Graph, stage: bool) -> Values:
    v = Values()
    d = v.__dict__
    for i, var in enumerate(spec.reals):
        dim = dimension(var.unit)
        if var.kind == "parameter":
            d[var.name] = g.add(Node("p", value=i, dim=dim))
        elif var.kind == "input":
            d[var.name] = g.add(Node("u", value=i, dim=dim, inputs=frozenset({i}), degree=1))
    for j, var in enumerate(spec.strings):
        if var.kind == "choice":
            sym = g.add(Node("c", value=j, dim=DIMLESS))
            d[var.name] = ChoiceSym(g, sym.index, var.name, var.choices)
        else:
            d[var.name] = _StringRef(var.name)
    for k, s in enumerate(spec.states):
        d[s.name] = g.add(Node("x", value=k, dim=dimension(s.unit), degree=1))
    for k, t in enumerate(spec.tables):
        d[t.name] = TableSym(k, t.name)
    for key in [k for k in d if "." in k]:
        d[key.replace(".", "_")] = d[key]
    d["time"] = g.add(Node("t", dim=(0, 0, 1, 0, 0, 0, 0), timed=True))
    return v


def _lift(g: Graph, value: Any, where: str) -> Sym:
    if isinstance(value, Sym):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return g.const(float(value))
    raise TranslationError(f"{where} returned a {type(value).__name__}, not a number")


def _check_dim(sym: Sym, unit: str, where: str) -> None:
    got = sym.node.dim
    want = dimension(unit)
    if got is not None and got != want:
        raise DimensionError(f"{where} is declared in {unit} but its equation gives {describe(got)}")


def trace_unit(cls: type[FormUnit]) -> UnitGraph:
    """Trace ``cls``'s functions; raises TranslationError/DimensionError naming the unit and variable."""
    spec = cls.spec()
    obj = cls.blank()
    g = Graph()
    out = UnitGraph(spec, g, unit=cls)
    v = _values(spec, g, stage=False)
    inputs = {i: var.name for i, var in enumerate(spec.reals) if var.kind == "input"}
    try:
        with named_by([var.unit for var in spec.reals]):  # messages name dimensions as the unit declares them
            _trace_into(out, obj, v, g, spec, inputs)
    except TranslationError as exc:
        raise type(exc)(f"unit {spec.name}: {exc}") from None
    return out


def _trace_into(out: UnitGraph, obj, v, g: Graph, spec, inputs: dict[int, str]) -> None:
    """The body of :func:`trace_unit`: outputs, feedthrough, initial knowns and derivatives into ``out``."""
    wanted = {var.name: i for i, var in enumerate(spec.reals) if var.kind == "output" and var.state is None}
    got = obj.outputs(v, MATH) or {}
    extra = set(got) - set(wanted)
    missing = set(wanted) - set(got)
    if extra or missing:
        raise TranslationError(f"outputs() must return exactly the declared outputs; missing "
                               f"{sorted(missing)}, undeclared {sorted(extra)}")
    for name, vr in wanted.items():
        sym = _lift(g, got[name], f"output {name}")
        _check_dim(sym, spec.reals[vr].unit, f"output {name}")
        out.outputs[vr] = sym.index
        out.depends[name] = [inputs[i] for i in sorted(sym.node.inputs)]
        out.initial[name] = _knowns(spec, g, sym.index)
    for var in spec.reals:
        if var.state is not None:
            out.depends[var.name] = []
            out.initial[var.name] = _state_knowns(spec, var.state)
    if spec.states:
        derivs = obj.derivatives(v, MATH) or {}
        names = [s.name for s in spec.states]
        if set(derivs) != set(names):
            raise TranslationError(f"derivatives() must return one value per state {names}, got {sorted(derivs)}")
        for s in spec.states:
            sym = _lift(g, derivs[s.name], f"derivative of {s.name}")
            want = tuple(e - (1 if b == 2 else 0) for b, e in enumerate(dimension(s.unit)))
            got_dim = sym.node.dim
            if got_dim is not None and got_dim != want:
                raise DimensionError(f"derivative of state {s.name} ({s.unit}) should be in "
                                     f"{describe(want)} but its equation gives {describe(got_dim)}")
            out.derivatives.append(sym.index)
            if sym.node.degree > 1 or sym.node.timed:
                out.affine = False


def _state_knowns(spec: Spec, state: str) -> list[str]:
    """The parameter a state starts from (none for a numeric start)."""
    start = next(s.start for s in spec.states if s.name == state)
    return [start] if isinstance(start, str) else []


def _knowns(spec: Spec, g: Graph, root: int) -> list[str]:
    """Names of the knowns of initialization (parameters, choices, inputs; a state stands for the parameter it
    starts from; a table for the parameters it is built from) that node ``root`` reads, in declaration order."""
    seen, todo, names = set(), [root], set()
    while todo:
        i = todo.pop()
        if i in seen:
            continue
        seen.add(i)
        node = g.nodes[i]
        if node.op in ("p", "u"):
            names.add(spec.reals[node.value].name)
        elif node.op == "c":
            names.add(spec.strings[node.value].name)
        elif node.op == "x":
            names.update(_state_knowns(spec, spec.states[node.value].name))
        for a in node.args:
            if isinstance(a, tuple) and a[0] == "table":
                names.update(spec.tables[a[1]].args)
            elif isinstance(a, int):
                todo.append(a)
    order = [v.name for v in spec.reals + spec.strings]
    return sorted(names, key=order.index)


def check_exact(ug: UnitGraph) -> None:
    """Exact propagation needs derivatives affine in states and inputs without explicit time.

    For ``Select(by, ...)`` the derivatives are traced again for each choice that selects ``Exact()``, with
    the choice parameter ``by`` a plain string: a comparison ``v.by == "..."`` is then a Python bool, so a
    unit may pick that choice's equations with a plain branch on it (the full trace keeps every branch)."""
    integ = ug.spec.integrator
    if integ.kind == "select":
        for choice, option in integ.options.items():
            if option.kind == "exact" and not ug.affine:
                _check_affine(ug.spec, _pinned_derivatives(ug, integ.by, choice), f" ({integ.by} = {choice!r})")
        return
    if integ.kind == "exact" and not ug.affine:
        _check_affine(ug.spec, [ug.graph.nodes[i] for i in ug.derivatives], "")


def _check_affine(spec: Spec, nodes: list[Node], where: str) -> None:
    for k, node in enumerate(nodes):
        if node.degree > 1 or node.timed:
            why = "depends on time" if node.timed else "is not affine in the states and inputs"
            raise TranslationError(f"unit {spec.name}: Exact() integrator{where}, but the derivative of "
                                   f"{spec.states[k].name} {why}; use RK4")


def _pinned_derivatives(ug: UnitGraph, by: str, choice: str) -> list[Node]:
    g = Graph()
    v = _values(ug.spec, g, stage=False)
    v.__dict__[by] = v.__dict__[by.replace(".", "_")] = choice
    try:
        derivs = ug.unit.blank().derivatives(v, MATH) or {}
        return [_lift(g, derivs[s.name], f"derivative of {s.name}").node for s in ug.spec.states]
    except TranslationError as exc:
        raise type(exc)(f"unit {ug.spec.name} ({by} = {choice!r}): {exc}") from None


def _traced(cls: type[FormUnit]) -> tuple[UnitGraph | None, str | None]:
    try:
        ug = trace_unit(cls)
        check_exact(ug)
        return ug, None
    except DimensionError:
        raise
    except TranslationError as exc:
        return None, str(exc)


def dependencies(cls: type[FormUnit]) -> tuple[dict[str, list[str]] | None, str | None]:
    """Outputs' direct feedthrough from tracing; (None, reason) when the unit cannot be traced (all inputs
    are then assumed). Dimension errors are raised: an inconsistent unit never builds."""
    ug, reason = _traced(cls)
    return (None, reason) if ug is None else (ug.depends, None)


def _fmt(x: float) -> str:
    return repr(float(x))


def cosim_annotation(parent: Element, spec, reals: list) -> None:
    """The ``CosimUnit`` annotation under ``parent`` (FMI 2.0 VendorAnnotations/Tool, FMI 3.0
    Annotations/Annotation): mechanical ports, rate inputs, and the parameters that must be > 0 (masses,
    inertias, lengths: the master refuses 0 before running, which FMI's inclusive ``min`` cannot say)."""
    ann = SubElement(parent, "CosimUnit")
    ports = SubElement(ann, "Ports")
    for p in spec.ports:
        SubElement(ports, "Port", p)
    rates = SubElement(ann, "Rates")
    for v in reals:
        if v.rate_of:
            SubElement(rates, "Rate", {"input": v.rate_of, "rate": v.name})
    positives = [v.name for v in reals if v.kind == "parameter" and v.positive]
    if positives:
        node = SubElement(ann, "Positive")
        for name in positives:
            SubElement(node, "Parameter", {"name": name})


def units_categories_experiment(root: Element, units: list[str], spec) -> None:
    """The UnitDefinitions (SI base-unit exponents), LogCategories and DefaultExperiment elements, the same
    in FMI 2.0 and FMI 3.0 model descriptions."""
    ud = SubElement(root, "UnitDefinitions")
    for u in units:
        SubElement(SubElement(ud, "Unit", {"name": u}), "BaseUnit", fmi_base_unit(u))
    cats = SubElement(root, "LogCategories")
    for name, text in (("logStatusError", "errors: bad calls, failed checks, faults"),
                       ("logStatusWarning", "warnings"), ("logAll", "every message")):
        SubElement(cats, "Category", {"name": name, "description": text})
    SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stopTime": _fmt(spec.default_stop),
                                           "stepSize": _fmt(spec.default_step)})


def model_description(cls: type[FormUnit], runtime: str) -> Element:
    """modelDescription.xml of ``cls`` for ``runtime`` 'python' (pythonfmu) or 'native'."""
    spec = cls.spec()
    ug, reason = _traced(cls)
    if ug is None and getattr(cls, "native", True) is not False:  # one rule for both builds: what the native
        raise TranslationError(reason)  # build refuses (an `if` on a traced value...) the pythonfmu build does too
    depends, initial = (ug.depends, ug.initial) if ug is not None else (None, None)
    reals = spec.reals
    names = [v.name for v in reals] + [v.name for v in spec.strings]
    inputs = [v.name for v in reals if v.kind == "input"]
    if depends is None:
        depends = {v.name: ([] if v.state else inputs) for v in reals if v.kind == "output"}

    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": spec.name, "guid": "", "description": spec.description,
        "generationTool": f"cosim {__version__} ({runtime} runtime)", "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0"})
    SubElement(root, "CoSimulation", {
        "modelIdentifier": spec.name, "needsExecutionTool": "true" if runtime == "python" else "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess":
        "false", "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    units = sorted({v.unit for v in reals if v.unit and v.unit != "1"} | ({"1"} if any(v.unit == "1" for v in reals)
                                                                          else set()))
    units_categories_experiment(root, units, spec)
    cosim_annotation(SubElement(SubElement(root, "VendorAnnotations"), "Tool", {"name": "cosim"}), spec, reals)
    mv = SubElement(root, "ModelVariables")
    for vr, v in enumerate(reals, start=REAL_VR0):
        attrs = {"name": v.name, "valueReference": str(vr), "description": f"{v.description} [{v.unit}]"}
        real: dict[str, str] = {}
        if v.kind == "parameter":
            attrs.update(causality="parameter", variability="tunable" if v.tunable else "fixed", initial="exact")
            real["start"] = _fmt(v.start)
            if v.positive and v.min is None:  # FMI min is inclusive: "> 0" is in the cosim annotation below
                real["min"] = _fmt(0.0)
            if v.min is not None:
                real["min"] = _fmt(v.min)
            if v.max is not None:
                real["max"] = _fmt(v.max)
        elif v.kind == "input":
            attrs.update(causality="input", variability="continuous")
            real["start"] = _fmt(v.start)
        else:  # outputs depend on parameters at least: their values exist only after initialization
            attrs.update(causality="output", variability="continuous", initial="calculated")
        if v.unit:
            real["unit"] = v.unit
        sv = SubElement(mv, "ScalarVariable", attrs)
        SubElement(sv, "Real", real)
    for j, v in enumerate(spec.strings, start=STRING_VR0):
        text = v.description + (f"; one of {', '.join(v.choices)}" if v.kind == "choice" else "")
        sv = SubElement(mv, "ScalarVariable", {"name": v.name, "valueReference": str(j), "description": text,
                                               "causality": "parameter", "variability": "fixed",
                                               "initial": "exact"})
        SubElement(sv, "String", {"start": str(v.start)})
    index = {n: i + 1 for i, n in enumerate(names)}
    ms = SubElement(root, "ModelStructure")
    outs = [v for v in reals if v.kind == "output"]
    if outs:
        node = SubElement(ms, "Outputs")
        for v in outs:
            deps = depends.get(v.name, inputs)
            attrs = {"index": str(index[v.name]), "dependencies": " ".join(str(index[d]) for d in deps)}
            if deps:
                attrs["dependenciesKind"] = " ".join("dependent" for _ in deps)
            SubElement(node, "Unknown", attrs)
        init = SubElement(ms, "InitialUnknowns")  # every output is initial="calculated"
        for v in outs:  # knowns: inputs and initial="exact" variables; untraced: no attribute (all knowns)
            attrs = {"index": str(index[v.name])}
            if initial is not None:
                attrs["dependencies"] = " ".join(str(index[d]) for d in initial[v.name])
            SubElement(init, "Unknown", attrs)
    root.set("guid", stable_guid(root))
    return root


def stable_guid(root: Element) -> str:
    """A GUID derived from the description's content, the same for both runtimes of a unit."""
    parts = [root.get("modelName", "")]
    for tag in ("UnitDefinitions", "ModelVariables", "ModelStructure", "VendorAnnotations"):
        el = root.find(tag)
        if el is not None:
            parts.append(tostring(el, encoding="unicode"))
    digest = hashlib.sha256("\n".join(parts).encode()).hexdigest()
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "cosim:" + digest)) + "}"
