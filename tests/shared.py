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


def write_mixed_reference_scenario(folder: Path, step: float, mu_gain: float | None = None) -> Path:
    """``folder/mixed.toml`` and its four Reference FMUs beside it: FMI 2.0 Dahlquist driving the FMI 3.0
    Feedthrough, FMI 3.0 BouncingBall and VanDerPol beside them, 6 s at ``step`` (s); with ``mu_gain`` the
    Feedthrough's output also sets VanDerPol's mu (times mu_gain, plus 1)."""
    for version, name in ((2, "Dahlquist"), (3, "Feedthrough"), (3, "BouncingBall"), (3, "VanDerPol")):
        (folder / f"{name}{version}.fmu").write_bytes(reference_fmu(version, name).read_bytes())
    mu = "" if mu_gain is None else f"""[[connections]]
from = "ft.Float64_continuous_output"
to = "vdp.mu"
gain = {mu_gain!r}
offset = 1.0
"""
    path = folder / "mixed.toml"
    path.write_text(f"""name = "mixed"
outputs = ["dq.x", "ft.Float64_continuous_output", "ball.h", "ball.v", "vdp.x0", "vdp.x1"]
[experiment]
stop_time = 6.0
step = {step!r}
[components.dq]
fmu = "Dahlquist2.fmu"
[components.ft]
fmu = "Feedthrough3.fmu"
[components.ball]
fmu = "BouncingBall3.fmu"
[components.vdp]
fmu = "VanDerPol3.fmu"
[[connections]]
from = "dq.x"
to = "ft.Float64_continuous_input"
{mu}""")
    return path


def shared(*parts: str) -> Path:
    """A file of ``../shared`` beside the project root."""
    return SHARED.joinpath(*parts)
