"""modelDescription.xml of a unit's FMI 3.0 Co-Simulation build (``cosim build --native --fmi 3``).

The same traced unit information as the FMI 2.0 description (:mod:`cosim_units.description`: the spec,
the outputs' direct feedthrough, the SI units) written in FMI 3.0 form: typed variable elements
(``Float64``, ``String``), value references unique across types as template3.c numbers them, from 1 (Reals
1..NR, Strings NR+1.., the independent variable ``time`` last), ``Output`` / ``InitialUnknown`` by value
reference, and the cosim port and rate annotation under ``Annotations/Annotation[@type='cosim']``.
Runs in the native build's child process, beside the units.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from cosim_units import __version__
from cosim_units.description import _traced, cosim_annotation, stable_guid, units_categories_experiment
from cosim_units.form import REAL_VR0


def _fmt(x: float) -> str:
    return repr(float(x))


def model_description3(cls: type) -> Element:
    """FMI 3.0 modelDescription.xml of unit-form class ``cls`` (native runtime)."""
    spec = cls.spec()
    ug, _ = _traced(cls)
    depends, initial = (ug.depends, ug.initial) if ug is not None else (None, None)
    reals, strings = spec.reals, spec.strings
    inputs = [v.name for v in reals if v.kind == "input"]
    if depends is None:
        depends = {v.name: ([] if v.state else inputs) for v in reals if v.kind == "output"}
    vr = {v.name: REAL_VR0 + i for i, v in enumerate(reals)}  # from 1: OMSimulator refuses 0 in dependencies
    vr.update({v.name: REAL_VR0 + len(reals) + j for j, v in enumerate(strings)})
    time_vr = REAL_VR0 + len(reals) + len(strings)

    root = Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": spec.name, "instantiationToken": "", "description": spec.description,
        "generationTool": f"cosim {__version__} (native runtime)", "variableNamingConvention": "structured"})
    SubElement(root, "CoSimulation", {
        "modelIdentifier": spec.name, "needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true", "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false", "canHandleVariableCommunicationStepSize": "true",
        "maxOutputDerivativeOrder": "0", "providesIntermediateUpdate": "false", "mightReturnEarlyFromDoStep": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false", "hasEventMode": "false"})
    units = sorted({v.unit for v in reals if v.unit} | {"s"})
    units_categories_experiment(root, units, spec)
    mv = SubElement(root, "ModelVariables")
    for v in reals:
        attrs = {"name": v.name, "valueReference": str(vr[v.name]), "description": f"{v.description} [{v.unit}]"}
        if v.kind == "parameter":
            attrs.update(causality="parameter", variability="tunable" if v.tunable else "fixed", initial="exact")
        elif v.kind == "input":
            attrs.update(causality="input", variability="continuous")
        else:  # outputs depend on parameters at least: their values exist only after initialization
            attrs.update(causality="output", variability="continuous", initial="calculated")
        if v.unit:
            attrs["unit"] = v.unit
        if v.kind != "output":
            attrs["start"] = _fmt(v.start)
        if v.kind == "parameter" and (v.min is not None or v.positive):  # "> 0": the annotation's <Positive>
            attrs["min"] = _fmt(v.min if v.min is not None else 0.0)
        if v.kind == "parameter" and v.max is not None:
            attrs["max"] = _fmt(v.max)
        SubElement(mv, "Float64", attrs)
    for v in strings:
        text = v.description + (f"; one of {', '.join(v.choices)}" if v.kind == "choice" else "")
        el = SubElement(mv, "String", {"name": v.name, "valueReference": str(vr[v.name]), "description": text,
                                       "causality": "parameter", "variability": "fixed", "initial": "exact"})
        SubElement(el, "Start", {"value": str(v.start)})
    SubElement(mv, "Float64", {"name": "time", "valueReference": str(time_vr),
                               "causality": "independent", "variability": "continuous",
                               "description": "simulation time [s]", "unit": "s"})
    ms = SubElement(root, "ModelStructure")
    outs = [v for v in reals if v.kind == "output"]
    for v in outs:
        deps = depends.get(v.name, inputs)
        attrs = {"valueReference": str(vr[v.name]), "dependencies": " ".join(str(vr[d]) for d in deps)}
        if deps:
            attrs["dependenciesKind"] = " ".join("dependent" for _ in deps)
        SubElement(ms, "Output", attrs)
    for v in outs:  # knowns: inputs and initial="exact" variables, as traced (the FMI 2.0 InitialUnknowns);
        attrs = {"valueReference": str(vr[v.name])}  # untraced: no attribute (every known)
        if initial is not None:
            attrs["dependencies"] = " ".join(str(vr[d]) for d in initial[v.name])
        SubElement(ms, "InitialUnknown", attrs)
    cosim_annotation(SubElement(SubElement(root, "Annotations"), "Annotation", {"type": "cosim"}), spec, reals)
    root.set("instantiationToken", stable_guid(root))
    return root
