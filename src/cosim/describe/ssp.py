"""SSP 1.0 (System Structure and Parameterization) import and export.

:func:`load_ssp` reads an ``.ssp`` archive (a zip with ``SystemStructure.ssd``) into a
:class:`~cosim.describe.system.System`: components (FMUs inside the archive, e.g. ``resources/x.fmu``, or paths
relative to the archive's folder), signal connections (``ssc:LinearTransformation`` factor/offset become
gain/offset), parameter bindings (``.ssv`` parameter sets, inline or in the archive, honouring
``prefix``) applied as component parameters, and ``ssd:DefaultExperiment`` start/stop times. The
archive is extracted once into a cache folder keyed by its content hash; entries that would escape that
folder (absolute paths, ``..``) are refused before anything is written.

:func:`export_ssp` writes the reverse: ``SystemStructure.ssd`` with the FMUs in ``resources/``. Every value
cosim sets on a unit before the run (scenario parameters with aliases resolved, overrides, the equilibrium
solution) is bound inline on its component in a parameter set named :data:`PARAMETER_SET`: libcosim applies
each component's first set by default, Ecos applies the sets of one name when initialized with it; neither
reads system-level bindings nor ``prefix`` (docs/ssp.md). Port connections are expanded into signal
connections. What SSP 1.0 cannot express (:func:`losses`: hinges, transport delays, rate inputs driven by
cosim's extrapolation, methods other than Jacobi, sub-steps) is exported with a warning each
(:class:`SspExportWarning`) or refused with ``strict``, and kept, with everything else cosim-specific, in an
``ssc:Annotation type="org.cosim"`` so that a cosim re-import round-trips the scenario exactly. The fixed
step is also written as the OSP annotation (``osp:FixedStepAlgorithm``) that libcosim reads.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
import shutil
import tempfile
import time
import warnings
import zipfile
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlparse

from lxml import etree

from ..errors import UserError, unprefixed
from ..fmi.archive import check_zip, extract_to, open_zip, parse_xml, unsafe_name
from .system import Component, Connection, Equilibrium, Experiment, PortConnection, System

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"  # OMSimulator's annotation
COSIM = "urn:org.cosim:ssp:1"
COSIM_TYPE = "org.cosim"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSD_NAME = "SystemStructure.ssd"
PARAMETER_SET = "initialValues"  # name of the exported parameter set (Ecos: EcosSimulation.init(parameter_set=...))

_PREFIX = {SSD: "ssd", SSC: "ssc", SSV: "ssv", OSP: "osp", OMS: "oms", COSIM: "cosim"}


class SspIgnoredWarning(UserWarning):
    """An SSP archive holds content the standard allows but cosim does not use (named in the message)."""


# SSD content SSP 1.0 allows that cosim reads nothing from, by parent element: warned about by name on load
_IGNORED = {"SystemStructureDescription": {"Enumerations", "Units", "MetaData", "SignalDictionaries"},
            "System": {"Connectors", "SignalDictionaries", "ElementGeometry", "GraphicalElements", "Annotations"},
            "Component": {"ElementGeometry", "Annotations"},
            "Connection": {"ConnectionGeometry", "Annotations"},
            "ParameterBinding": {"ParameterMapping"}}
_USED_ANNOTATIONS = {COSIM_TYPE, "com.opensimulationplatform"}


def ignored_content(root: etree._Element, own: bool = False) -> list[str]:
    """The SSD elements and annotations (by type) under ``root`` that cosim ignores, with counts, in the order
    met: e.g. ``["ssd:ElementGeometry (2)", "ssd:Annotation type='org.example'"]``. Units are not listed: cosim
    takes every unit from the FMUs, which the exported Units repeat. ``own``: the archive carries cosim's
    annotation, so its OMSimulator master annotation is cosim's own (its step repeats the experiment's)."""
    used = _USED_ANNOTATIONS | ({"org.openmodelica"} if own else set())
    counts: dict[str, int] = {}
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        parent = el.getparent()
        pname = etree.QName(parent).localname if parent is not None else ""
        name = etree.QName(el).localname
        if name == "Annotation" and el.get("type") not in used:
            key = f"ssd:Annotation type={el.get('type')!r}"
        elif name in _IGNORED.get(pname, ()) and name not in ("Annotations", "Units"):
            key = f"ssd:{name}"
        else:
            continue
        counts[key] = counts.get(key, 0) + 1
    return [k if n == 1 else f"{k} ({n})" for k, n in counts.items()]


class SspExportWarning(UserWarning):
    """Part of a scenario that SSP 1.0 cannot express (kept only in the cosim annotation), or that libcosim and
    Ecos do not apply (Enumeration values)."""


# ====================================================================== import
def _tag(el: etree._Element) -> str:
    q = etree.QName(el)
    return f"{_PREFIX.get(q.namespace, q.namespace or '')}:{q.localname}".lstrip(":")


class _Doc:
    """One XML file of an archive, for error messages that name file, line and element."""

    def __init__(self, archive: Path, member: str, data: bytes) -> None:
        self.archive, self.member = archive, member
        self.root = parse_xml(data, f"{archive}: {member}")  # no DTD, no entity expansion (cosim.fmi.archive)

    def error(self, el: etree._Element, message: str) -> UserError:
        return UserError(f"{self.archive}: {self.member}, line {el.sourceline}, element <{_tag(el)}>: {message}")

    def attr(self, el: etree._Element, name: str, default: str | None = None) -> str:
        value = el.get(name, default)
        if value is None:
            raise self.error(el, f"missing attribute '{name}'")
        return value

    def number(self, el: etree._Element, name: str, default: float | None = None) -> float:
        text = el.get(name)
        if text is None:
            if default is None:
                raise self.error(el, f"missing attribute '{name}'")
            return default
        try:
            value = float(text)
        except ValueError:
            raise self.error(el, f"attribute {name}={text!r} is not a number") from None
        if not math.isfinite(value):
            raise self.error(el, f"attribute {name}={text!r} is not finite")
        return value


def _cache_root() -> Path:
    return Path(os.environ.get("COSIM_SSP_CACHE", Path(tempfile.gettempdir()) / "cosim-ssp-cache"))


CACHE_KEEP = 8  # extracted archives always kept (the most recently used)
CACHE_IDLE_S = 3600.0  # older extractions beyond those are removed when they were not used for an hour


def _prune_cache(root: Path, now: float) -> None:
    """Bound the cache: keep the :data:`CACHE_KEEP` most recently used extractions and any used within
    :data:`CACHE_IDLE_S`; remove the rest, and unfinished work folders older than that (a killed process)."""
    entries = []
    for d in root.iterdir():
        stamp = d / ".complete"
        try:
            used = stamp.stat().st_mtime if stamp.exists() else d.stat().st_mtime
        except OSError:
            continue
        entries.append((used, d))
    entries.sort(reverse=True)
    for i, (used, d) in enumerate(entries):
        done = (d / ".complete").exists()
        if now - used > CACHE_IDLE_S and (i >= CACHE_KEEP or not done):
            shutil.rmtree(d, ignore_errors=True)


def extract_archive(archive: Path) -> Path:
    """Extract ``archive`` into a content-addressed cache folder (once); refuse escaping entries. The cache
    stays bounded (:func:`_prune_cache`)."""
    data = archive.read_bytes()
    key = hashlib.sha256(data).hexdigest()[:16]
    with open_zip(archive, "SSP archive") as z:
        check_zip(z, archive)  # escaping or symlinked entries, zip bombs: refused before anything is written
        root = _cache_root()
        target = root / f"{archive.stem}-{key}"
        if (target / ".complete").exists():
            os.utime(target / ".complete")  # most recently used
            return target
        root.mkdir(parents=True, exist_ok=True)
        _prune_cache(root, time.time())
        work = Path(tempfile.mkdtemp(prefix=f".{archive.stem}-", dir=root))
        try:
            extract_to(z, archive, work)
            (work / ".complete").write_text(str(archive))
            try:
                os.replace(work, target)
            except OSError:  # another process won the race: use its copy
                shutil.rmtree(work, ignore_errors=True)
        except BaseException:
            shutil.rmtree(work, ignore_errors=True)
            raise
    return target


def _member(folder: Path, archive: Path, ref: str, names: set[str]) -> tuple[Path | None, str]:
    """A file referenced from the SSD: inside the archive first, else relative to the archive's folder."""
    parsed = urlparse(ref)
    if parsed.scheme and parsed.scheme != "file" and len(parsed.scheme) > 1:
        return None, f"unsupported URI scheme '{parsed.scheme}'"
    path = unquote(parsed.path if parsed.scheme == "file" else ref)
    inner = str(PurePosixPath(path.replace("\\", "/")))
    if inner.startswith("./"):
        inner = inner[2:]
    if inner in names and unsafe_name(inner) is None:
        return folder / inner, ""
    outside = Path(path) if Path(path).is_absolute() else archive.parent / path
    if outside.is_file():
        return outside, ""
    return None, f"not found in the archive nor at {outside}"


def _parameter_set(doc: _Doc, pset: etree._Element) -> list[tuple[str, object, etree._Element]]:
    if etree.QName(pset).namespace != SSV or etree.QName(pset).localname != "ParameterSet":
        raise doc.error(pset, "expected <ssv:ParameterSet>")
    out: list[tuple[str, object, etree._Element]] = []
    for p in pset.iterfind(f"{{{SSV}}}Parameters/{{{SSV}}}Parameter"):
        name = doc.attr(p, "name")
        typed = [c for c in p if etree.QName(c).namespace == SSV and etree.QName(c).localname != "Annotations"]
        if len(typed) != 1:
            raise doc.error(p, f"parameter '{name}': expected one value element (ssv:Real, Integer, Boolean, String)")
        v = typed[0]
        kind = etree.QName(v).localname
        if kind == "Real":
            value: object = doc.number(v, "value")
        elif kind == "Integer":
            text = doc.attr(v, "value")
            try:
                value = int(text)
            except ValueError:
                raise doc.error(v, f"parameter '{name}': value {text!r} is not an integer") from None
        elif kind == "Boolean":
            text = doc.attr(v, "value")
            if text not in ("true", "false", "1", "0"):
                raise doc.error(v, f"parameter '{name}': value {text!r} is not a boolean")
            value = text in ("true", "1")
        elif kind in ("String", "Enumeration"):
            value = doc.attr(v, "value")
        else:
            raise doc.error(v, f"parameter '{name}': type ssv:{kind} is not supported")
        out.append((name, value, p))
    return out


def _bindings(doc: _Doc, parent: etree._Element, folder: Path, archive: Path, names: set[str]
              ) -> list[tuple[str, list[tuple[str, object, etree._Element]], _Doc]]:
    """(prefix, parameters, document) of every ssd:ParameterBinding under ``parent``."""
    out = []
    for b in parent.iterfind(f"{{{SSD}}}ParameterBindings/{{{SSD}}}ParameterBinding"):
        if b.find(f"{{{SSD}}}ParameterMapping") is not None:
            raise doc.error(b, "ssd:ParameterMapping is not supported")
        prefix = b.get("prefix", "")
        source = b.get("source")
        if source is not None:
            if source.startswith("#"):
                raise doc.error(b, f"parameter source {source!r}: references into the SSD are not supported")
            path, why = _member(folder, archive, source, names)
            if path is None:
                raise doc.error(b, f"parameter source '{source}' {why}")
            member = source if path.is_relative_to(folder) else str(path)
            ssv = _Doc(archive, member, path.read_bytes())
            out.append((prefix, _parameter_set(ssv, ssv.root), ssv))
        else:
            values = b.find(f"{{{SSD}}}ParameterValues")
            if values is None or len(values) == 0:
                raise doc.error(b, "ParameterBinding has neither 'source' nor ssd:ParameterValues")
            out.append((prefix, _parameter_set(doc, values[0]), doc))
    return out


def _cosim_annotation(doc: _Doc) -> dict | None:
    """The org.cosim annotation: under ssd:System (written since OMSimulator refuses root-level annotations)
    or under the root (earlier exports)."""
    for ann in [*doc.root.iterfind(f"{{{SSD}}}System/{{{SSD}}}Annotations/*"),
                *doc.root.iterfind(f"{{{SSD}}}Annotations/*")]:
        if etree.QName(ann).localname == "Annotation" and ann.get("type") == COSIM_TYPE:
            data = ann.find(f"{{{COSIM}}}Scenario")
            if data is None or not (data.text or "").strip():
                raise doc.error(ann, "org.cosim annotation without a cosim:Scenario element")
            try:
                extra = json.loads(data.text)
            except (json.JSONDecodeError, RecursionError) as exc:
                raise doc.error(data, f"org.cosim annotation is not valid JSON: {exc}") from None
            problem = _annotation_problem(extra, f"{doc.archive}: {doc.member}: org.cosim annotation")
            if problem:
                raise doc.error(data, f"org.cosim annotation: {problem}")
            return extra
    return None


def _annotation_problem(extra: object, where: str) -> str | None:
    """Why the org.cosim annotation's JSON does not have the shape :func:`export_ssp` writes, or None
    (unknown keys are ignored: a later cosim may add some)."""
    from .scenario import _experiment
    from .system import Hinge, HingeSide

    def strs(x: object) -> bool:
        return isinstance(x, list) and all(isinstance(i, str) for i in x)

    def num(x: object) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    def pairs(x: object) -> bool:
        return isinstance(x, list) and all(strs(p) and len(p) == 2 for p in x)

    def delays(x: object) -> bool:
        return isinstance(x, list) and all(isinstance(d, dict) and isinstance(d.get("from"), str)
                                           and isinstance(d.get("to"), str)
                                           and (num(d.get("delay")) or isinstance(d.get("delay"), str)) for d in x)

    def hinges(x: object) -> bool:
        fields, sides = {f.name for f in dataclasses.fields(Hinge)}, {f.name for f in dataclasses.fields(HingeSide)}
        return isinstance(x, list) and all(
            isinstance(h, dict) and set(h) <= fields and {"name", "a", "b"} <= set(h)
            and all(isinstance(h[k], dict) and set(h[k]) <= sides and "component" in h[k] for k in ("a", "b"))
            for h in x)

    def equilibrium(x: object) -> bool:
        return x is None or (isinstance(x, dict) and strs(x.get("unknowns")) and strs(x.get("residuals"))
                             and len(x["unknowns"]) == len(x["residuals"])
                             and (x.get("guess") is None or (isinstance(x["guess"], list)
                                                             and all(num(g) for g in x["guess"])))
                             and num(x.get("tolerance", 1e-12))
                             and isinstance(x.get("hold", {}), dict)
                             and all(num(v) for v in x.get("hold", {}).values()))

    shapes = {
        "name": lambda x: isinstance(x, str), "description": lambda x: isinstance(x, str),
        "plot": strs, "outputs": strs, "solved": strs, "ports": pairs, "port_links": pairs, "delays": delays,
        "constants": lambda x: isinstance(x, dict) and all(num(v) for v in x.values()),
        "aliases": lambda x: isinstance(x, dict) and all(strs(v) for v in x.values()),
        "substeps": lambda x: isinstance(x, dict) and all(isinstance(v, int) and not isinstance(v, bool) and v >= 1
                                                          for v in x.values()),
        "experiment": lambda x: isinstance(x, dict), "hinges": hinges, "equilibrium": equilibrium,
        "elements": lambda x: isinstance(x, dict) and all(isinstance(k, str) and isinstance(v, str)
                                                          for k, v in x.items()),
        "strings": lambda x: isinstance(x, dict) and all(isinstance(k, str) and isinstance(v, str)
                                                         for k, v in x.items()),
        "interface": lambda x: isinstance(x, dict) and all(v in ("cs", "me") for v in x.values()),
        "tolerance": lambda x: isinstance(x, dict) and all(num(v) and 0 < v < 1 for v in x.values()),
    }
    if not isinstance(extra, dict):
        return f"expected a JSON object, got {type(extra).__name__}"
    for key, ok in shapes.items():
        if key in extra and not ok(extra[key]):
            return f"field '{key}' has the wrong shape: {json.dumps(extra[key])[:80]}"
    if "experiment" in extra:
        try:
            _experiment(extra["experiment"], Path(where))
        except UserError as exc:
            prefix = f"{Path(where)}: "
            return str(exc)[len(prefix):] if str(exc).startswith(prefix) else str(exc)
    return None


def load_ssp(path: str | Path) -> System:
    """Read the SSP 1.0 archive ``path`` into a System (FMUs extracted into the cache folder)."""
    archive = Path(path)
    if not archive.is_file():
        raise UserError(f"{archive}: SSP file not found")
    folder = extract_archive(archive)
    with open_zip(archive, "SSP archive") as z:
        names = {n for n in z.namelist() if not n.endswith("/")}
    if SSD_NAME not in names:
        raise UserError(f"{archive}: no {SSD_NAME} in the archive (entries: {', '.join(sorted(names)) or 'none'})")
    doc = _Doc(archive, SSD_NAME, (folder / SSD_NAME).read_bytes())
    root = doc.root
    if etree.QName(root).namespace != SSD or etree.QName(root).localname != "SystemStructureDescription":
        raise doc.error(root, f"root element must be ssd:SystemStructureDescription in namespace {SSD}")
    system_el = root.find(f"{{{SSD}}}System")
    if system_el is None:
        raise doc.error(root, "missing ssd:System")
    extra = _cosim_annotation(doc) or {}
    renamed = extra.get("elements", {})  # SSD element name (identifier form) -> cosim's component name
    ignored = ignored_content(root, own=bool(extra))
    if ignored:
        warnings.warn(f"{archive}: SSP content cosim ignores: {', '.join(ignored)}", SspIgnoredWarning,
                      stacklevel=2)

    components: dict[str, Component] = {}
    elements = system_el.find(f"{{{SSD}}}Elements")
    for el in (elements if elements is not None else []):
        kind = etree.QName(el).localname
        if kind != "Component":
            raise doc.error(el, f"ssd:{kind} is not supported (only ssd:Component elements with FMUs)")
        name = doc.attr(el, "name")
        name = renamed.get(name, name)
        if name in components:
            raise doc.error(el, f"duplicate component name '{name}'")
        ctype = el.get("type", FMU_TYPE)
        if ctype != FMU_TYPE:
            raise doc.error(el, f"component '{name}': type '{ctype}' is not supported (only {FMU_TYPE})")
        source = doc.attr(el, "source")
        fmu, why = _member(folder, archive, source, names)
        if fmu is None:
            raise doc.error(el, f"component '{name}': FMU '{source}' {why}")
        comp = Component(name, str(fmu))
        substeps = extra.get("substeps", {}).get(name)
        if substeps is not None:
            comp.substeps = int(substeps)
        comp.isolate = name in extra.get("isolate", [])
        comp.interface = extra.get("interface", {}).get(name)  # "me" | "cs" (cosim.fmi.me); None: CS if present
        comp.tolerance = extra.get("tolerance", {}).get(name)
        for prefix, params, _ in _bindings(doc, el, folder, archive, names):
            for pname, value, _ in params:
                if pname.startswith(prefix):
                    comp.parameters[pname[len(prefix):]] = value
        components[name] = comp
    for prefix, params, pdoc in _bindings(doc, system_el, folder, archive, names):
        for pname, value, pel in params:  # system level: 'component.variable' names
            if not pname.startswith(prefix):
                continue
            cname, _, var = pname[len(prefix):].partition(".")
            if cname not in components or not var:
                raise pdoc.error(pel, f"system parameter '{pname}' does not name a component variable")
            components[cname].parameters[var] = value

    for pname, value in extra.get("strings", {}).items():  # String parameters at their start, not bound
        cname, _, var = pname.partition(".")
        if cname in components and var:
            components[cname].parameters.setdefault(var, value)
    if extra.get("equilibrium"):  # values of the solve bound for other tools: cosim solves them again
        for name in extra.get("solved", []):
            cname, _, var = name.partition(".")
            if cname in components:
                components[cname].parameters.pop(var, None)
    port_links = {tuple(x) for x in extra.get("port_links", [])}
    delays = {f"{d['from']} -> {d['to']}": d["delay"] for d in extra.get("delays", [])}
    connections: list[Connection] = []
    conns = system_el.find(f"{{{SSD}}}Connections")
    for c in (conns if conns is not None else []):
        if etree.QName(c).localname != "Connection":
            continue
        if c.get("startElement") is None or c.get("endElement") is None:
            raise doc.error(c, "connections to the system's own connectors are not supported "
                               "(startElement and endElement are required)")
        start, end_el = (renamed.get(c.get(k), c.get(k)) for k in ("startElement", "endElement"))
        src = f"{start}.{doc.attr(c, 'startConnector')}"
        dst = f"{end_el}.{doc.attr(c, 'endConnector')}"
        for end in (start, end_el):
            if end not in components:
                raise doc.error(c, f"connection {src} -> {dst}: no component '{end}'")
        gain, offset, converts = 1.0, 0.0, False
        for t in c:
            local = etree.QName(t).localname
            if local == "LinearTransformation":  # a declared conversion, as an explicit gain in TOML
                gain, offset, converts = doc.number(t, "factor", 1.0), doc.number(t, "offset", 0.0), True
            elif local.endswith("Transformation"):
                raise doc.error(t, f"connection {src} -> {dst}: ssc:{local} is not supported")
        if (src, dst) in port_links:
            continue  # re-created from the cosim port connections below
        connections.append(Connection(src, dst, gain, offset, delays.get(f"{src} -> {dst}", 0.0), converts))
    connections += [Connection(c["source"], c["target"], float(c["gain"]), float(c["offset"]), c["delay"],
                               bool(c.get("converts", False))) for c in extra.get("unexported", [])]

    exp = Experiment()
    de = root.find(f"{{{SSD}}}DefaultExperiment")
    for key, value in extra.get("experiment", {}).items():
        setattr(exp, key, value)
    if de is not None:
        exp.start_time = doc.number(de, "startTime", exp.start_time)
        exp.stop_time = doc.number(de, "stopTime", exp.stop_time)
        if "experiment" not in extra:
            fixed = de.find(f"{{{SSD}}}Annotations/*/{{{OSP}}}Algorithm/{{{OSP}}}FixedStepAlgorithm")
            if fixed is not None:
                exp.step = doc.number(fixed, "baseStepSize")
    eq = None
    if extra.get("equilibrium"):
        e = extra["equilibrium"]
        eq = Equilibrium(list(e["unknowns"]), list(e["residuals"]), e.get("guess"), float(e.get("tolerance", 1e-12)),
                         dict(e.get("hold", {})))
    system = System(
        name=extra.get("name") or root.get("name") or archive.stem,
        components=components,
        connections=connections,
        ports=[PortConnection(a, b) for a, b in extra.get("ports", [])],
        equilibrium=eq,
        experiment=exp,
        outputs=list(extra.get("outputs", [])),
        constants={k: float(v) for k, v in extra.get("constants", {}).items()},
        aliases={k: list(v) for k, v in extra.get("aliases", {}).items()},
        description=extra.get("description", system_el.get("description", "")),
        plot=list(extra.get("plot", [])),
        base_dir=folder,
        source=str(archive),
    )
    if extra.get("hinges"):
        from .system import Hinge, HingeSide

        system.hinges = [Hinge(**{**h, "a": HingeSide(**h["a"]), "b": HingeSide(**h["b"])}) for h in extra["hinges"]]
    if extra.get("input"):
        system.input = extra["input"]  # the packed table, relative to the extraction folder (base_dir)
    return system


# ====================================================================== export
def _e(parent: etree._Element, ns: str, tag: str, **attrs: str | None) -> etree._Element:
    return etree.SubElement(parent, f"{{{ns}}}{tag}", {k: v for k, v in attrs.items() if v is not None})


def _num(x: float) -> str:
    return repr(float(x))


_KINDS = {"input": "input", "output": "output", "parameter": "parameter", "calculatedParameter": "calculatedParameter"}
_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}


def _unit_definitions(fmu: Path) -> dict[str, dict[str, str]]:
    with zipfile.ZipFile(fmu) as z:
        root = etree.fromstring(z.read("modelDescription.xml"))
    out = {}
    for u in root.iterfind("UnitDefinitions/Unit"):
        base = u.find("BaseUnit")
        out[u.get("name")] = dict(base.attrib) if base is not None else {}
    return out


def identifiers(names: list[str]) -> dict[str, str]:
    """Each name in identifier form (letters, digits, ``_``, a letter first), distinct: the SSD system and
    element names other tools require (OMSimulator refuses ``quarter-car``: 'is not a valid ident'). A name
    already in that form is kept; cosim's own names travel in the org.cosim annotation."""
    out: dict[str, str] = {}
    taken = {n for n in names if re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", n)}
    for n in names:
        if n in taken:
            out[n] = n
            continue
        base = re.sub(r"[^A-Za-z0-9_]", "_", n)
        base = base if base[:1].isalpha() else f"x{base}"
        ident, i = base, 1
        while ident in taken:
            i += 1
            ident = f"{base}_{i}"
        taken.add(ident)
        out[n] = ident
    return out


def _safe_name(name: str, used: set[str]) -> str:
    base = re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "x"
    out, i = base, 1
    while out.lower() in used:
        i += 1
        out = f"{base}_{i}"
    used.add(out.lower())
    return out


def _ssv_value(parent: etree._Element, vtype: str, value: object, where: str) -> None:
    if vtype == "Real":
        try:
            _e(parent, SSV, "Real", value=_num(float(value)))
        except (TypeError, ValueError):
            raise UserError(f"parameter {where}: expected a number, got {value!r}") from None
    elif vtype in ("Integer", "Enumeration"):
        _e(parent, SSV, "Integer", value=str(int(value)))
    elif vtype == "Boolean":
        _e(parent, SSV, "Boolean", value="true" if bool(value) else "false")
    else:
        _e(parent, SSV, "String", value=str(value))


@dataclasses.dataclass(frozen=True)
class Loss:
    """One part of a scenario that SSP 1.0 cannot express: ``what`` names it (e.g. ``hinge kingpin``),
    ``why`` says what another tool does instead."""

    what: str
    why: str

    def __str__(self) -> str:
        return f"{self.what}: {self.why}"


def unexported(infos: dict, links: list) -> list:
    """The links an SSP export leaves out of its connections: Integer to Real and Enumeration connections,
    which libcosim and Ecos refuse (connectors of one type only; no FMI 2.0 Enumeration variables)."""
    out = []
    for ln in links:
        src, dst = infos[ln.src[0]].variables[ln.src[1]].type, infos[ln.dst[0]].variables[ln.dst[1]].type
        if src != dst or "Enumeration" in (src, dst):
            out.append(ln)
    return out


def losses(system: System, infos: dict, links: list) -> list[Loss]:
    """What an SSP 1.0 export of ``system`` cannot express, or expresses in a form libcosim and Ecos refuse:
    hinges, transport delays, rate inputs the coupling drives (extrapolation order > 0), coupling methods other
    than fixed-step Jacobi, sub-steps, an input table, Integer to Real and Enumeration connections."""
    out: list[Loss] = []
    for ln in unexported(infos, links):
        src, dst = infos[ln.src[0]].variables[ln.src[1]].type, infos[ln.dst[0]].variables[ln.dst[1]].type
        why = ("Enumeration: libcosim 0.0.6 and Ecos 0.7.2 have no FMI 2.0 Enumeration variables" if src == dst else
               f"{src} to {dst}: libcosim and Ecos connect connectors of one type only")
        out.append(Loss(f"connection {'.'.join(ln.src)} -> {'.'.join(ln.dst)}", f"{why} (they refuse the archive); "
                        "not exported as a connection (kept in the org.cosim annotation)"))
    table = getattr(system, "input", None)
    if table is not None:
        out.append(Loss(f"input table {table}", "signals over time driving unconnected inputs; SSP 1.0 has no input "
                        "signals: other tools keep those inputs at their start or bound values (the table is packed "
                        "for cosim)"))
    for h in getattr(system, "hinges", []):
        out.append(Loss(f"hinge {h.name}", f"rigid joint {h.a.component} -- {h.b.component}: SSP 1.0 has signal "
                        "connections only; not exported as connections (kept in the org.cosim annotation)"))
    for c in system.connections:
        if c.delay not in (0, 0.0, "0", ""):
            out.append(Loss(f"delay {c.source} -> {c.target}", f"transport delay {c.delay!r} s cannot be expressed in "
                            "SSP 1.0; exported as a direct connection (kept in the org.cosim annotation)"))
    order = system.experiment.extrapolation
    if order > 0:
        for ln in links:
            comp, var = ln.dst
            rate = infos[comp].rates.get(var)
            if rate is not None:
                start = infos[comp].variables[rate].start
                out.append(Loss(f"rate input {comp}.{rate}", f"cosim sets it to the slope of {comp}.{var} over each "
                                f"step (extrapolation order {order}); SSP 1.0 has no such coupling: other tools leave "
                                f"it at its start value {start} (zero-order hold, as cosim --extrapolation 0)"))
    if system.experiment.method != "jacobi":
        out.append(Loss(f"method {system.experiment.method}", "SSP 1.0 (osp:FixedStepAlgorithm) describes only "
                        "fixed-step Jacobi coupling with inputs held over the step"))
    for c in system.components.values():
        if getattr(c, "substeps", 1) > 1:
            out.append(Loss(f"substeps of {c.name}", f"{c.substeps} sub-steps per macro step: written as "
                            "osp:StepSizeHint, which libcosim reads only as a multiple of the base step and Ecos "
                            "ignores"))
    return out


def initial_values(system: System, parameters: dict | None = None, runtime: str = "python"
                   ) -> tuple[dict[str, float | int | bool | str], dict[str, float]]:
    """Every value cosim's master sets on a unit before the run: the parameters (scenario values, aliases
    resolved, ``parameters`` applied; Real as float) and the equilibrium solution (one initialization of the
    real FMUs when the scenario has an ``[equilibrium]``; hold values are restored after the solve)."""
    from ..run.execution import Execution

    ex = Execution(system, parameters=parameters, runtime=runtime)
    if system.equilibrium is None:
        return dict(ex.parameters), {}
    try:
        ex.initialize()
        return dict(ex.parameters), dict(ex.equilibrium)
    finally:
        ex.close()


def export_ssp(system: System, path: str | Path, infos: dict | None = None, runtime: str = "python",
               parameters: dict | None = None, strict: bool = False) -> list[str]:
    """Write ``system`` as the SSP 1.0 archive ``path``; returns (and warns) what SSP cannot express.

    Every value cosim sets before the run (:func:`initial_values`: parameters with ``parameters`` and aliases
    applied, the equilibrium solution) is bound on its component as an inline parameter set named
    :data:`PARAMETER_SET`, the form libcosim applies by default and Ecos applies when initialized with that
    set name (docs/ssp.md). ``infos`` maps component names to :class:`~cosim.fmi.unit.ModelInfo` (read from the
    FMUs when omitted); ``runtime="native"`` packs the native FMUs of cosim's units. Port connections are
    expanded into signal connections; every connection is checked first. ``strict``: refuse (UserError, one
    line naming them, nothing written) a scenario with parts SSP 1.0 cannot express (:func:`losses`); the
    returned notes also name what SSP expresses but libcosim and Ecos skip (Enumeration values), which
    ``strict`` lets pass.
    """
    from ..run.coupling.wiring import expand_ports, resolve_links
    from .checks import merge_parameters, read_infos

    path = Path(path)
    if infos is None:
        infos, problems = read_infos(system, runtime)
        if problems:
            raise UserError(f"{system.source}: " + "; ".join(unprefixed(system.source, problems)))
    merged, problems = merge_parameters(system, infos, parameters)
    names = {**system.constants, **{k: v for k, v in merged.items() if isinstance(v, (int, float))}}
    port_conns = expand_ports(system, infos, [])
    links, link_problems = resolve_links(system, infos, names)
    if problems or link_problems:
        raise UserError(f"{system.source}: cannot export: "
                        + "; ".join(unprefixed(system.source, problems + link_problems)))
    lost = losses(system, infos, links)
    if strict and lost:
        raise UserError(f"{system.source}: SSP 1.0 cannot carry {'; '.join(x.what for x in lost)} to other tools "
                        "(--strict: nothing written; without --strict these are exported with a warning each)")
    left_out = {(ln.src, ln.dst) for ln in unexported(infos, links)}
    bound, equilibrium = initial_values(system, parameters, runtime)
    bound.update(equilibrium)
    per_component: dict[str, dict[str, object]] = {}
    caveats: list[str] = []
    at_start: dict[str, str] = {}  # String values equal to the FMU's start: not bound (kept in the annotation)
    caveats += [f"component {n} runs the FMU's Model Exchange interface (kept in the org.cosim annotation); "
                "other tools choose the interface themselves (libcosim and Ecos run Co-Simulation only)"
                for n, info in infos.items() if getattr(info, "interface", "cs") == "me"]
    for name, value in bound.items():
        comp, _, var = name.partition(".")
        v = infos[comp].variables[var]
        if v.type == "String" and str(value) == str(v.start):
            at_start[name] = str(value)  # OMSimulator 3.0 refuses ssv:String ('Unknown ParameterBinding-type')
            continue
        per_component.setdefault(comp, {})[var] = value
        if v.type == "String":
            caveats.append(f"parameter {name} (String) = {value!r}: bound as ssv:String, which cosim, libcosim and "
                           "Ecos apply; OMSimulator 3.0 cannot import ssv:String and refuses the archive")
        if v.type == "Enumeration":
            caveats.append(f"parameter {name} (Enumeration) = {value}: bound as ssv:Integer, which cosim applies; "
                           "libcosim 0.0.6 and Ecos 0.7.2 expose no FMI 2.0 Enumeration variable and skip it "
                           "(and cannot load ssv:Enumeration)")

    nsmap = {"ssd": SSD, "ssc": SSC, "ssv": SSV}
    ident = identifiers([system.name])[system.name]
    element = identifiers(list(system.components))  # cosim name -> SSD element name (identifier form)
    root = etree.Element(f"{{{SSD}}}SystemStructureDescription", nsmap=nsmap, version="1.0", name=ident)
    sys_el = _e(root, SSD, "System", name=ident, description=system.description or None)
    elements = _e(sys_el, SSD, "Elements")
    files: dict[str, Path] = {}
    used: set[str] = {SSD_NAME.lower()}
    fmu_member: dict[Path, str] = {}
    units: dict[str, dict[str, str]] = {}
    for comp in system.components.values():
        info = infos[comp.name]
        fmu = Path(info.path).resolve()
        if fmu not in fmu_member:
            fmu_member[fmu] = "resources/" + _safe_name(fmu.name, used)
            files[fmu_member[fmu]] = fmu
            units.update(_unit_definitions(fmu))
        el = _e(elements, SSD, "Component", name=element[comp.name], type=FMU_TYPE, source=fmu_member[fmu])
        connectors = _e(el, SSD, "Connectors")
        for v in info.variables.values():  # String parameters have no connector: OMSimulator 3.0 refuses them
            if v.causality in _KINDS and v.type in _TYPES and not (v.type == "String" and v.causality == "parameter"):
                con = _e(connectors, SSD, "Connector", name=v.name, kind=_KINDS[v.causality])
                _e(con, SSC, v.type, unit=v.unit or None) if v.type == "Real" else _e(con, SSC, v.type)
        values = per_component.get(comp.name)
        if values:
            pset = etree.SubElement(_e(_e(_e(el, SSD, "ParameterBindings"), SSD, "ParameterBinding"), SSD,
                                       "ParameterValues"), f"{{{SSV}}}ParameterSet", version="1.0", name=PARAMETER_SET)
            plist = _e(pset, SSV, "Parameters")
            for k, value in values.items():
                _ssv_value(_e(plist, SSV, "Parameter", name=k), info.variables[k].type, value, f"{comp.name}.{k}")
        if getattr(comp, "substeps", 1) > 1:  # multirate: libcosim reads the OSP step size hint
            hint = etree.SubElement(_e(el, SSD, "Annotations"), f"{{{SSC}}}Annotation",
                                    {"type": "com.opensimulationplatform"}, nsmap={"osp": OSP})
            _e(hint, OSP, "StepSizeHint", value=_num(system.experiment.step / comp.substeps))
    exported = [ln for ln in links if (ln.src, ln.dst) not in left_out]
    connections = _e(sys_el, SSD, "Connections") if exported else None  # the schema wants >= 1 Connection
    for ln in exported:
        c = _e(connections, SSD, "Connection", startElement=element[ln.src[0]], startConnector=ln.src[1],
               endElement=element[ln.dst[0]], endConnector=ln.dst[1])
        if ln.gain != 1.0 or ln.offset != 0.0 or ln.converts:  # an explicit gain = 1.0 stays a declared conversion
            _e(c, SSC, "LinearTransformation", factor=_num(ln.gain), offset=_num(ln.offset))
    # OMSimulator imports a system only with its own annotation naming the master (else '[NewSystem] internal
    # error'): its fixed-step master at the scenario's step; the SSD schema takes any annotation content here
    sys_annotations = _e(sys_el, SSD, "Annotations")
    oms = etree.SubElement(sys_annotations, f"{{{SSC}}}Annotation", {"type": "org.openmodelica"}, nsmap={"oms": OMS})
    _e(_e(_e(oms, OMS, "Annotations"), OMS, "SimulationInformation"), OMS, "FixedStepMaster", description="oms-ma",
       stepSize=_num(system.experiment.step))
    used_units = sorted({v.unit for info in infos.values() for v in info.variables.values() if v.unit})
    if used_units:
        units_el = _e(root, SSD, "Units")
        for u in used_units:
            unit_el = _e(units_el, SSC, "Unit", name=u)
            _e(unit_el, SSC, "BaseUnit", **units.get(u, {}))
    table = system.input_path() if getattr(system, "input", None) is not None else None
    if table is not None:
        if not table.is_file():
            raise UserError(f"{system.source}: input: table {table} not found")
        files["resources/" + _safe_name(table.name, used)] = table
    exp = system.experiment
    de = _e(root, SSD, "DefaultExperiment", startTime=_num(exp.start_time), stopTime=_num(exp.stop_time))
    osp = etree.SubElement(_e(de, SSD, "Annotations"), f"{{{SSC}}}Annotation", {"type": "com.opensimulationplatform"},
                           nsmap={"osp": OSP})
    _e(_e(osp, OSP, "Algorithm"), OSP, "FixedStepAlgorithm", baseStepSize=_num(exp.step))
    eq = system.equilibrium
    data = {
        "format": 1, "name": system.name, "description": system.description, "plot": system.plot,
        "outputs": system.outputs, "constants": system.constants, "aliases": system.aliases,
        "experiment": {"step": exp.step, "method": exp.method, "extrapolation": exp.extrapolation,
                       **({} if exp.forcing_period is None else {"forcing_period": exp.forcing_period})},
        "ports": [[p.a, p.b] for p in system.ports],
        "port_links": [[c.source, c.target] for c in port_conns],
        "delays": [{"from": c.source, "to": c.target, "delay": c.delay} for c in system.connections
                   if c.delay not in (0, 0.0)],
        "unexported": [dataclasses.asdict(c) for c in system.connections
                       if (tuple(c.source.split(".", 1)), tuple(c.target.split(".", 1))) in left_out],
        "substeps": {c.name: c.substeps for c in system.components.values() if getattr(c, "substeps", 1) != 1},
        "isolate": [c.name for c in system.components.values() if getattr(c, "isolate", False)],
        "interface": {c.name: c.interface for c in system.components.values() if getattr(c, "interface", None)},
        "tolerance": {c.name: c.tolerance for c in system.components.values()
                      if getattr(c, "tolerance", None) is not None},
        "hinges": [dataclasses.asdict(h) for h in getattr(system, "hinges", [])],
        "equilibrium": None if eq is None else {"unknowns": eq.unknowns, "residuals": eq.residuals, "guess": eq.guess,
                                                "tolerance": eq.tolerance, "hold": eq.hold},
        "solved": sorted(equilibrium),  # bound for other tools; cosim solves them again on import
        "input": None if table is None else next(m for m, f in files.items() if f == table),
        "elements": {e: c for c, e in element.items() if e != c},  # read back as cosim's names
        "strings": at_start,  # String parameters at their FMU start value, not bound: set again on import
    }
    # under the system, beside OMSimulator's: OMSimulator refuses an SSD with root-level annotations
    ann = etree.SubElement(sys_annotations, f"{{{SSC}}}Annotation", {"type": COSIM_TYPE}, nsmap={"cosim": COSIM})
    _e(ann, COSIM, "Scenario", format="json").text = json.dumps(data, indent=1)
    ssd = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    from .schemas import SSD_SCHEMA, SSV_SCHEMA, violations

    written = etree.fromstring(ssd)  # never write what the SSP 1.0 schemas reject (inline sets: the SSV schema)
    bad = violations(written, SSD_SCHEMA) + [
        f"{pset.get('name')}: {v}" for pset in written.iter(f"{{{SSV}}}ParameterSet")
        for v in violations(etree.fromstring(etree.tostring(pset)), SSV_SCHEMA)]
    if bad:
        raise UserError(f"{system.source}: cannot export: the {SSD_NAME} written would break the SSP 1.0 schema "
                        f"({'; '.join(bad[:3])}); this is a cosim defect, please report it")

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(SSD_NAME, ssd)
        for member, fmu in files.items():
            z.write(fmu, member)
    os.replace(tmp, path)
    notes = [str(x) for x in lost] + caveats
    for note in notes:
        warnings.warn(note, SspExportWarning, stacklevel=2)
    return notes
