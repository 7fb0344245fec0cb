"""Build the hand-written C FMI 2.0 Co-Simulation test FMUs in ``tests/c_fmus``.

Each model ``<name>`` consists of ``<name>.c`` (which includes the shared
``cfmu_common.h``) and ``<name>.xml``, its modelDescription.xml. The XML is the
single source of truth for the GUID: it is passed to the compiler as
``-DCFMU_GUID="..."`` and ``fmi2Instantiate`` rejects any other GUID. The XML is
packaged verbatim, the library is compiled with gcc against the FMI 2.0 headers
shipped with fmpy and stored as ``binaries/linux64/<modelIdentifier>.so``.

FMI functions fmpy requires: fmpy's ``FMU2Slave`` (fmpy 0.3.32, also used by
``fmpy.simulate_fmu``) resolves every ``fmi2*`` method it defines with
``getattr(dll, name)`` in its constructor, and its ``requireFunctions`` /
``require_functions`` option is ignored. Its constructor therefore raises
``AttributeError`` ("undefined symbol: ...") unless the library exports all
34 FMI 2.0 Co-Simulation functions, i.e. besides the 19 mandatory ones
(fmi2GetTypesPlatform, fmi2GetVersion, fmi2SetDebugLogging, fmi2Instantiate,
fmi2FreeInstance, fmi2SetupExperiment, fmi2EnterInitializationMode,
fmi2ExitInitializationMode, fmi2Terminate, fmi2Reset, fmi2Get/SetReal,
fmi2Get/SetInteger, fmi2Get/SetBoolean, fmi2Get/SetString, fmi2DoStep) also
the optional fmi2GetFMUstate, fmi2SetFMUstate, fmi2FreeFMUstate,
fmi2SerializedFMUstateSize, fmi2SerializeFMUstate, fmi2DeSerializeFMUstate,
fmi2GetDirectionalDerivative, fmi2SetRealInputDerivatives,
fmi2GetRealOutputDerivatives, fmi2CancelStep, fmi2GetStatus,
fmi2GetRealStatus, fmi2GetIntegerStatus, fmi2GetBooleanStatus and
fmi2GetStringStatus. The ``cminimal`` model exports only the 19 mandatory
functions, so fmpy cannot load it; a master that looks functions up lazily can.
"""

import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import fmpy

from ..paths import PACKAGE_DIR

DEFAULT_SOURCE_DIR = PACKAGE_DIR.parents[1] / "tests" / "c_fmus"
"""Folder holding the C sources and XML files of the test FMUs."""

FMI_HEADER_DIR = Path(fmpy.__file__).resolve().parent / "c-code"
"""FMI 2.0 headers (fmi2Functions.h, ...) shipped with fmpy."""


class CFmuBuildError(RuntimeError):
    """Raised when a C test FMU cannot be built."""


def _read_identity(xml_file: Path) -> tuple[str, str]:
    """Return (guid, modelIdentifier) of a Co-Simulation modelDescription.xml."""
    root = ET.parse(xml_file).getroot()
    guid = root.get("guid")
    cs = root.find("CoSimulation")
    identifier = cs.get("modelIdentifier") if cs is not None else None
    if not guid or not identifier:
        raise CFmuBuildError(
            f"{xml_file} lacks a guid or a CoSimulation modelIdentifier"
        )
    if '"' in guid or "\\" in guid:
        raise CFmuBuildError(
            f"{xml_file}: guid {guid!r} must not contain quotes or backslashes"
        )
    return guid, identifier


def build_c_fmu(name: str, out_dir: Path, source_dir: Path | None = None) -> Path:
    """Compile ``<source_dir>/<name>.c`` and package it as ``<out_dir>/<name>.fmu``.

    Raises CFmuBuildError if the platform is not linux64, gcc is missing or the
    compilation fails (the message contains the command and compiler output).
    """
    source_dir = Path(source_dir) if source_dir is not None else DEFAULT_SOURCE_DIR
    c_file = source_dir / f"{name}.c"
    xml_file = source_dir / f"{name}.xml"
    for path in (c_file, xml_file):
        if not path.is_file():
            raise CFmuBuildError(f"missing source file {path}")
    if not sys.platform.startswith("linux") or fmpy.platform != "linux64":
        raise CFmuBuildError(
            f"C test FMUs are only built for linux64, not {fmpy.platform}"
        )
    gcc = shutil.which("gcc")
    if gcc is None:
        raise CFmuBuildError(
            "gcc was not found on PATH; it is needed to compile the C test FMUs"
        )
    if not (FMI_HEADER_DIR / "fmi2Functions.h").is_file():
        raise CFmuBuildError(f"FMI 2.0 headers not found in {FMI_HEADER_DIR}")
    guid, identifier = _read_identity(xml_file)

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu_file = out_dir / f"{name}.fmu"
    with tempfile.TemporaryDirectory() as tmp:
        library = Path(tmp) / f"{identifier}.so"
        cmd = [
            gcc,
            "-shared",
            "-fPIC",
            "-O2",
            "-Wall",
            "-Wextra",
            "-fvisibility=hidden",
            f"-I{FMI_HEADER_DIR}",
            f"-I{source_dir}",
            f'-DCFMU_GUID="{guid}"',
            "-o",
            str(library),
            str(c_file),
            "-lm",
        ]
        result = subprocess.run(cmd, check=False, capture_output=True, text=True)
        if result.returncode != 0:
            raise CFmuBuildError(
                f"compiling {c_file} failed (exit code {result.returncode}):\n"
                f"$ {' '.join(cmd)}\n{result.stdout}{result.stderr}"
            )
        with zipfile.ZipFile(fmu_file, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(xml_file, "modelDescription.xml")
            zf.write(library, f"binaries/linux64/{identifier}.so")
    return fmu_file


def build_all_c_fmus(out_dir: Path, source_dir: Path | None = None) -> dict[str, Path]:
    """Build each ``<name>.c`` that has a ``<name>.xml``; return {name: fmu}."""
    source_dir = Path(source_dir) if source_dir is not None else DEFAULT_SOURCE_DIR
    names = sorted(
        c.stem for c in source_dir.glob("*.c") if c.with_suffix(".xml").is_file()
    )
    if not names:
        raise CFmuBuildError(
            f"no C FMU sources (<name>.c + <name>.xml) in {source_dir}"
        )
    return {name: build_c_fmu(name, out_dir, source_dir) for name in names}
