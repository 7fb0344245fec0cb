"""`cosim report balloon` and `cosim report triple-pendulum` (JSON parsed, plots written), and the balloon's
geometry at its full-balloon ceiling (`--set balloon.altitude=40880`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cosim
from cosim.cli import main
from cosim.systems.balloon.reference import physics

PNG = b"\x89PNG\r\n\x1a\n"


def _pngs(folder, names):
    for name in names:
        data = (folder / name).read_bytes()
        assert len(data) > 1000 and data.startswith(PNG), name


def test_balloon_full_at_ceiling_and_chain_follows_the_radius():
    """At 40880 m the balloon is full (volume = the full volume within 1e-3), the load-bar cable is 5 m plus
    the radius computed from the altitude (the chain hangs 5 m below the surface), and the hinge gaps stay
    below 1e-9 m over a short run."""
    bl, _m = physics()
    df = cosim.simulate("balloon", stop_time=5.0, parameters={"balloon.altitude": 40880.0, "wind.kind": "constant"},
                        runtime="native", progress=False)
    first = df.iloc[0]
    assert abs(first["balloon.volume"] / bl.data("balloon_volume_full_m3") - 1.0) < 1e-3
    radius = first["balloon.radius"]
    assert radius == pytest.approx(bl.default_float(40880.0)["radius"], rel=1e-12)
    assert radius > bl.default_float(36000.0)["radius"] + 10.0
    extra = bl.data("cable_balloon_to_load_bar_extra_m")
    assert df["load_bar.cable_length"].iloc[0] == pytest.approx(extra + radius, rel=1e-12)
    below_surface = -(df["load_bar.bottom.z"] - df["balloon.centre.z"]) - radius
    assert np.abs(below_surface - 5.0).max() < 1e-6
    assert first["package.top.z"] == pytest.approx(-(extra + radius), rel=1e-12)
    assert first["gondola.top.z"] == pytest.approx(-(extra + radius + bl.data("cable_load_bar_to_package_m")),
                                                   rel=1e-12)
    gaps = [c for c in df.columns if c.endswith(".gap")]
    assert df[gaps].abs().max().max() < 1e-9


def test_balloon_default_altitude_geometry_unchanged():
    bl, _m = physics()
    df = cosim.simulate("balloon", stop_time=0.05, parameters={"wind.kind": "constant"}, runtime="native",
                        progress=False)
    assert df["load_bar.cable_length"].iloc[0] == bl.load_bar_cable()


@pytest.mark.long
def test_cosim_report_balloon(tmp_path, capsys):
    assert main(["report", "balloon", "--plot-dir", str(tmp_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    first, second = doc["peaks"]["first"], doc["peaks"]["second"]
    assert first["gondola.roll"] == pytest.approx(2e-3, rel=1e-2)  # the initial roll: no wind reaction
    assert second["gondola.pitch"] > 10 * first["gondola.pitch"]  # the gust swings the chain (drag)
    assert second["balloon horizontal excursion [m]"] > 5.0 > first["balloon horizontal excursion [m]"]
    assert max(first["max hinge gap [m]"], second["max hinge gap [m]"]) < 1e-9
    labels = [m["label"] for m in doc["mode_shapes"]]
    assert labels[0].startswith("bounce") and len(labels) == 4
    freqs = [m["frequency_hz"] for m in doc["mode_shapes"][1:]]
    assert freqs == pytest.approx([1 / 17.7466, 1 / 6.13596, 1 / 2.12370], rel=1e-4)  # the balloon on cable 1 (3-1)
    assert second["load_bar.pitch"] > 0.0 and second["gondola psi (report set, 2-9)"] > 0.0
    _pngs(tmp_path, ["balloon-gondola.png", "balloon-bodies.png", "balloon-euler-sets.png", "balloon-chain.png",
                     "balloon-modes.png"])


def test_cosim_report_balloon_table_short(tmp_path, capsys):
    """The text table (short run, no plots)."""
    assert main(["report", "balloon", "--stop-time", "2", "--no-plot"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split()[1:] for line in out.splitlines() if line.startswith("gondola.")}
    assert set(rows) == {"gondola.roll", "gondola.pitch", "gondola.yaw", "gondola.p", "gondola.q", "gondola.r"}
    assert float(rows["gondola.roll"][0]) == pytest.approx(2e-3, rel=1e-2)
    assert not list(tmp_path.iterdir())


@pytest.mark.long
def test_cosim_report_triple_pendulum(tmp_path, capsys):
    assert main(["report", "triple-pendulum", "--plot-dir", str(tmp_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for amplitude in ("0.01", "1.0"):
        row = doc["trajectories"][amplitude]
        assert row["max_error_over_amplitude"] < 1e-4
        assert row["energy_drift_relative"] < 1e-6
        assert max(row["omega_error_over_amplitude"]) < 1e-4  # Fig. 2(d)-(f), Fig. 3
    assert all(abs(m["relative_difference"]) < 1e-3 for m in doc["modes"]) and len(doc["modes"]) == 3
    paper = np.array(doc["roots"]["paper_44"])
    assert sorted({round(v, 5) for v in paper[:, 0]}) == [-0.70257, 0.28207, 0.42051]
    assert np.abs(np.array(doc["roots"]["correct"])[:, 0]).max() < 1e-12
    _pngs(tmp_path, ["triple-pendulum-chain.png", "triple-pendulum-fig2-3.png", "triple-pendulum-modes.png"])
