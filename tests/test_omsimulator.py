"""OMSimulator 3.0 (a third independent SSP master, OpenModelica's) runs cosim's exported SSPs like cosim.

The tool is the tgz in ../shared/tools/omsimulator beside the checkout, unpacked once per session into a temporary
folder (tests/hosts/oms_host.py); without it the tests skip, saying so. Its fixed-step master passes outputs on
in dependency order within a step, which is cosim's Jacobi with inputs held over the step
(``extrapolation=0``) and no lag: every recorded output agrees to 1e-12 of its range (measured 4.5e-14 on the
quarter car). The same holds at twice the step, and the two step sizes differ by far more than that, so the
comparison sees an O(H) difference.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from fmucheck import python_host_env
from hosts.oms_host import run_oms, tgz, unpack

import cosim
from cosim.describe.scenario import load
from cosim.describe.ssp import SspExportWarning, export_ssp, load_ssp

pytestmark = pytest.mark.skipif(tgz() is None, reason="OMSimulator package not found in ../shared/tools/omsimulator "
                                                      "beside the checkout")


@pytest.fixture(scope="session")
def oms(tmp_path_factory):
    return unpack(tmp_path_factory.mktemp("omsimulator"))


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_SSP_CACHE", str(tmp_path / "cache"))


CASES = [
    pytest.param("quarter-car", "native", 1e-4, 2000, id="quarter-car-native"),
    pytest.param("oscillator-chain", "native", 1e-3, 200, id="oscillator-chain-native"),
    pytest.param("quarter-car", "native3", 1e-4, 2000, id="quarter-car-native3"),  # FMI 3.0 units
    pytest.param("quarter-car", "python", 1e-4, 2000, id="quarter-car-python"),  # libpython preloaded
]


@pytest.mark.parametrize("scenario, runtime, h, n", CASES)
def test_omsimulator_runs_exported_ssp_like_cosim(request, tmp_path, oms, scenario, runtime, h, n):
    """The exported archive (identifier names: OMSimulator refuses ``quarter-car``) runs in OMSimulator's
    command-line tool; every output cosim records agrees with cosim's ``extrapolation=0`` run to 1e-12 of its
    range, at H and at 2H; the H and 2H runs differ by > 1e-7 of the range (the comparison can fail)."""
    if runtime == "native":
        request.getfixturevalue("native_fmus")  # native3: built on first use by the export
    system = load(scenario)
    env = python_host_env() if runtime == "python" else None
    runs = {}
    for k, step in enumerate((h, 2 * h)):
        system.experiment.step = step  # OMSimulator takes the step of the SSD's annotation over --stepSize
        path = tmp_path / f"{scenario}-{k}.ssp"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SspExportWarning)  # rate inputs: held at 0, as in OMSimulator
            export_ssp(system, path, runtime=runtime)
        assert load_ssp(path).name == scenario  # cosim reads its own name back
        ours = cosim.simulate(system, stop_time=n * h, extrapolation=0, progress=False, runtime=runtime)
        cols = list(ours.columns)
        theirs = run_oms(oms, path, step, n * h, cols, tmp_path / f"run{k}", env)
        assert theirs.shape == (len(ours), len(cols) + 1)
        np.testing.assert_allclose(theirs[:, 0], ours.index.to_numpy(), rtol=0, atol=1e-12)
        span = np.ptp(ours.to_numpy(), axis=0)
        scale = np.where(span > 0, span, 1.0)
        assert np.count_nonzero(span > 1e-6) >= 2, dict(zip(cols, span))  # it moves
        err = np.abs(theirs[:, 1:] - ours.to_numpy()).max(axis=0) / scale
        assert err.max() <= 1e-12, dict(zip(cols, err))
        runs[step] = (ours, scale)
    fine, scale = runs[h]
    coarse = runs[2 * h][0]
    diff = np.abs(fine.to_numpy()[::2] - coarse.to_numpy()).max(axis=0) / scale
    assert diff.max() > 1e-7, dict(zip(fine.columns, diff))
