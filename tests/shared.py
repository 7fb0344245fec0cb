"""Where the tests find shared data, relative to the checkout only (never a machine's absolute path).

The Reference FMUs the tests run (Modelica Reference FMUs, BSD 2-clause, tests/data/reference-fmus/LICENSE.txt)
are vendored in ``tests/data/reference-fmus``; the other shared files (tools, papers' data) are looked up in
``../shared`` beside the project root, as the workplace lays them out.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
SHARED = ROOT.parent / "shared"
REFERENCE_FMUS = next((p for p in (DATA / "reference-fmus", SHARED / "fmus" / "reference") if p.is_dir()),
                      DATA / "reference-fmus")


def reference_fmu(version: int, name: str) -> Path:
    """``tests/data/reference-fmus/fmi<version>/<name>.fmu`` (else ``../shared/fmus/reference``)."""
    return REFERENCE_FMUS / f"fmi{version}" / f"{name}.fmu"


def shared(*parts: str) -> Path:
    """A file of ``../shared`` beside the project root."""
    return SHARED.joinpath(*parts)
