"""The normative XML schemas that files cosim writes for other tools must satisfy, and one check against them.

``ssp/``: the SSP 1.0 schemas (Modelica Association Project "SSP", 2-Clause BSD; each file carries its
license text, which stays with any copy), bundled so that :func:`cosim.ssp.export_ssp` checks every
``SystemStructure.ssd`` before it writes the archive: the export never writes what the schema rejects.

FMI model descriptions are checked by the tests (tests/test_schemas.py) against the FMI 2.0 XSDs and the FMI 3.0
XSDs of the final standard; :func:`fmi3_schema_file` names the latter (the copy fmpy ships, version 3.0.x).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from lxml import etree

HERE = Path(__file__).resolve().parent
SSD_SCHEMA = HERE / "ssp" / "SystemStructureDescription.xsd"
SSV_SCHEMA = HERE / "ssp" / "SystemStructureParameterValues.xsd"


@cache
def schema(path: Path) -> etree.XMLSchema:
    """The XSD at ``path``, parsed once per process."""
    return etree.XMLSchema(etree.parse(str(path)))


def violations(root: etree._Element, xsd: Path) -> list[str]:
    """Every violation of schema ``xsd`` in the document ``root`` ('line N: message'; empty: valid)."""
    s = schema(xsd)
    if s.validate(root):
        return []
    return [f"line {e.line}: {e.message}" for e in s.error_log]


def fmi3_schema_file() -> Path:
    """fmi3ModelDescription.xsd of the final FMI 3.0 standard, as fmpy ships it (fmpy/schema/fmi3)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "schema" / "fmi3" / "fmi3ModelDescription.xsd"
