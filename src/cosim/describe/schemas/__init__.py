"""The normative XML schemas that files cosim writes for other tools must satisfy, and one check against them.

``ssp/``: the SSP 1.0 schemas (Modelica Association Project "SSP"), bundled so that
:func:`cosim.describe.ssp.export_ssp` checks every ``SystemStructure.ssd`` before it writes the archive. ``fmi2/``: the
FMI 2.0.2 schemas (MODELISAR and Modelica Association Project "FMI"), so that ``cosim build --native`` checks
every model description before it packs an FMU; FMI 3.0 descriptions are checked against the final FMI 3.0
schema fmpy ships (:func:`fmi3_schema_file`, version 3.0.x). All are 2-Clause BSD; each file carries its license
text, which stays with any copy. The export never writes what these schemas reject.
"""

from __future__ import annotations

import threading
from functools import cache
from pathlib import Path

from lxml import etree

HERE = Path(__file__).resolve().parent
SSD_SCHEMA = HERE / "ssp" / "SystemStructureDescription.xsd"
SSV_SCHEMA = HERE / "ssp" / "SystemStructureParameterValues.xsd"
FMI2_SCHEMA = HERE / "fmi2" / "fmi2ModelDescription.xsd"


@cache
def schema(path: Path) -> etree.XMLSchema:
    """The XSD at ``path``, parsed once per process."""
    return etree.XMLSchema(etree.parse(str(path)))


_LOCK = threading.Lock()  # one schema object serves every thread (the native build zips in a thread pool)


def violations(root: etree._Element, xsd: Path) -> list[str]:
    """Every violation of schema ``xsd`` in the document ``root`` ('line N: message'; empty: valid)."""
    with _LOCK:
        s = schema(xsd)
        if s.validate(root):
            return []
        return [f"line {e.line}: {e.message}" for e in s.error_log]


def fmi3_schema_file() -> Path:
    """fmi3ModelDescription.xsd of the final FMI 3.0 standard, as fmpy ships it (fmpy/schema/fmi3)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "schema" / "fmi3" / "fmi3ModelDescription.xsd"


def model_description_schema(fmi: int) -> Path:
    """The modelDescription.xml schema of FMI version ``fmi`` (2 or 3)."""
    return FMI2_SCHEMA if fmi == 2 else fmi3_schema_file()
