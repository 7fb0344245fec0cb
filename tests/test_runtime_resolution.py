"""The runtime a run reports is the runtime it ran (issue 18, section 5), and ``runtime="auto"`` is the default.

A native runtime replaces an FMU only when its content shows cosim built it from a unit source, by the native
build of that very source; a user's FMU that merely has a built-in unit's file name is never replaced by the
built-in. Real FMUs throughout: a user's unit folder outside the checkout (a copy of ``cosim_units`` and a
suspension script with the built-in's class name but three times its damping) built by ``cosim build --models
DIR --out DIR/fmus``; a reference FMU renamed to a built-in unit's file name; SSP archives of native FMUs.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.build import describe_runtimes, find_fmu, summarize_runtimes, unit_source
from cosim.build.native import native_dir
from cosim.cli import main
from cosim.describe.scenario import builtin_path, load
from cosim.run.execution import Execution

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
REFERENCE = ROOT.parent / "shared" / "fmus" / "reference" / "fmi2"
STOP = 0.3  # s, 3000 steps of the quarter car


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory, built_fmus) -> Path:
    """A user's folder outside the checkout: units/ (own suspension, class QuarterCarSuspension with 3x the
    damping, and a copy of cosim_units), built into fmus/; qc.toml: the quarter car with that suspension named
    by path (the other units by their built-in names)."""
    d = tmp_path_factory.mktemp("user")
    src = d / "units"
    src.mkdir()
    shutil.copytree(MODELS / "cosim_units", src / "cosim_units", ignore=shutil.ignore_patterns("__pycache__"))
    text = (MODELS / "quarter_car" / "qc_suspension.py").read_text()
    mine = text.replace('"c": quarter_car("cs")}', '"c": 3.0 * quarter_car("cs")}')
    assert mine != text
    (src / "my_suspension.py").write_text(mine)
    assert main(["build", "--models", str(src), "--out", str(d / "fmus")]) == 0
    assert (d / "fmus" / "QuarterCarSuspension.fmu").is_file()
    scenario = builtin_path("quarter-car").read_text()
    assert 'fmu = "QuarterCarSuspension.fmu"' in scenario
    (d / "qc.toml").write_text(scenario.replace('fmu = "QuarterCarSuspension.fmu"',
                                                'fmu = "./fmus/QuarterCarSuspension.fmu"'))
    return d


def _run(scenario, runtime: str, **kw):
    return cosim.simulate(scenario, stop_time=STOP, progress=False, runtime=runtime, **kw)


def test_user_unit_named_like_a_builtin_runs_its_own_source_natively(user_folder, native_fmus):
    """--runtime native on the user's suspension (named by path, file name of the built-in): the native build of
    the user's own source, never the built-in native unit. Same model as its pythonfmu build (1e-12 relative,
    the tolerance of the two runtimes on every built-in scenario), a different one from the built-in (3x
    damping: differs by more than 1 % of the response)."""
    builtin_native = native_dir() / "QuarterCarSuspension.fmu"
    before = _sha(builtin_native)
    toml = user_folder / "qc.toml"
    py, nat = _run(toml, "python"), _run(toml, "native")
    assert py.attrs["runtimes"]["suspension"] == "python" and nat.attrs["runtimes"]["suspension"] == "native"
    assert set(nat.attrs["runtimes"].values()) == {"native"} and nat.attrs["runtime"] == "native"
    assert py.attrs["runtime"] == "python" and py.attrs["runtime_requested"] == "python"
    with Execution(load(toml), stop_time=STOP, runtime="native") as ex:
        used = Path(ex.infos["suspension"].path)
    assert used != builtin_native and used.parent.parent.name == "sources"
    assert unit_source(user_folder / "fmus" / "QuarterCarSuspension.fmu").digest.startswith(used.parent.name)
    assert _sha(builtin_native) == before  # the built-in native unit was neither used nor overwritten
    x_py, x_nat = py["sprung.x"].to_numpy(), nat["sprung.x"].to_numpy()
    scale = np.max(np.abs(x_py))
    assert np.max(np.abs(x_nat - x_py)) <= 1e-12 * scale
    builtin = _run("quarter-car", "native")["sprung.x"].to_numpy()
    assert np.max(np.abs(builtin - x_nat)) > 1e-2 * scale  # the user's model, not the built-in
    auto = _run(toml, "auto")  # beside: the default picks the same native build
    assert auto.attrs["runtime_requested"] == "auto" and auto.attrs["runtimes"]["suspension"] == "native"
    assert np.array_equal(auto["sprung.x"].to_numpy(), x_nat)


def test_cli_header_of_the_user_scenario_says_what_ran(user_folder, native_fmus, capsys):
    assert main(["run", str(user_folder / "qc.toml"), "--runtime", "native", "--stop-time", "0.01"]) == 0
    assert "steps, native runtime\n" in capsys.readouterr().err
    assert main(["run", str(user_folder / "qc.toml"), "--stop-time", "0.01"]) == 0
    assert "steps, native runtime (auto)\n" in capsys.readouterr().err


@pytest.mark.skipif(not (REFERENCE / "Dahlquist.fmu").is_file(), reason="reference FMUs not found beside the checkout")
def test_third_party_fmu_named_like_a_builtin_is_never_replaced(tmp_path):
    """A reference FMU (Dahlquist) saved as ./QuarterCarSuspension.fmu: every runtime runs it as it is."""
    fake = tmp_path / "QuarterCarSuspension.fmu"
    shutil.copy(REFERENCE / "Dahlquist.fmu", fake)
    (tmp_path / "d.toml").write_text('name = "d"\n[experiment]\nstop_time = 1.0\nstep = 0.1\n'
                                     '[components.x]\nfmu = "./QuarterCarSuspension.fmu"\n')
    for runtime in ("native", "auto", "python"):
        assert find_fmu("./QuarterCarSuspension.fmu", [tmp_path], runtime) == tmp_path / "./QuarterCarSuspension.fmu"
        df = cosim.simulate(tmp_path / "d.toml", progress=False, runtime=runtime)
        assert df.attrs["runtimes"] == {"x": "third-party"} and df.attrs["runtime"] == "third-party"
        # Dahlquist x' = -k x, x(0) = 1, k = 1: its own solution (forward Euler at its 0.1 s step), not a spring
        assert df["x.x"].iloc[-1] == pytest.approx(0.9 ** 10, rel=1e-9)


def test_pythonfmu_build_without_rollback_is_not_replaced(tmp_path, native_fmus):
    """A cosim unit built without state save/restore is another FMU than its native build: kept, reported
    as the python runtime it is."""
    from cosim.build import build_units

    script = MODELS / "oscillators" / "sig_mass.py"
    fmu = build_units([script], tmp_path, rollback=False)[0]
    assert unit_source(fmu) is None
    assert find_fmu(str(fmu), [], "native") == fmu


def test_ssp_of_native_fmus_reports_native_whatever_runtime_is_asked(tmp_path, native_fmus, capsys):
    """`cosim run file.ssp` runs the archive's FMUs: native ones are reported native, also with --runtime
    python (which replaces nothing)."""
    ssp = tmp_path / "qc.ssp"
    assert main(["export", "quarter-car", "--ssp", str(ssp), "--runtime", "native"]) == 0
    capsys.readouterr()
    for extra in (["--runtime", "python"], []):
        assert main(["run", str(ssp), "--stop-time", "0.01", *extra]) == 0
        err = capsys.readouterr().err
        assert "native runtime" in err and "python runtime" not in err
    df = cosim.simulate(ssp, stop_time=0.01, progress=False, runtime="python")
    assert set(df.attrs["runtimes"].values()) == {"native"} and df.attrs["runtime"] == "native"


def test_ssp_of_pythonfmu_units_gets_native_builds_of_the_bundled_sources(tmp_path, native_fmus):
    """The pythonfmu FMUs inside an archive are identified by content: the native runtime runs the native
    builds of their bundled sources (here identical to models/, so the fmus/native builds), and says so;
    python runs them as they are. Same results to 1e-12 relative."""
    ssp = tmp_path / "qc.ssp"
    assert main(["export", "quarter-car", "--ssp", str(ssp), "--runtime", "python"]) == 0
    py = cosim.simulate(ssp, stop_time=STOP, progress=False, runtime="python")
    nat = cosim.simulate(ssp, stop_time=STOP, progress=False, runtime="native")
    assert set(py.attrs["runtimes"].values()) == {"python"} and set(nat.attrs["runtimes"].values()) == {"native"}
    scale = np.max(np.abs(py["sprung.x"].to_numpy()))
    assert np.max(np.abs(nat["sprung.x"].to_numpy() - py["sprung.x"].to_numpy())) <= 1e-12 * scale


def test_auto_is_the_default_and_falls_back_to_python_without_a_compiler(monkeypatch, native_fmus, capsys):
    df = cosim.simulate("quarter-car", stop_time=0.01, progress=False)
    assert df.attrs["runtime_requested"] == "auto" and df.attrs["runtime"] == "native"
    monkeypatch.setenv("CC", "cosim-no-such-compiler")
    df = cosim.simulate("quarter-car", stop_time=0.01, progress=False)
    assert df.attrs["runtime_requested"] == "auto" and df.attrs["runtime"] == "python"
    assert set(df.attrs["runtimes"].values()) == {"python"}
    assert main(["run", "quarter-car", "--stop-time", "0.01"]) == 0
    assert "steps, python runtime (auto)\n" in capsys.readouterr().err
    # asked for explicitly, native runs the native builds already made (running them needs no compiler)
    df = cosim.simulate("quarter-car", stop_time=0.01, progress=False, runtime="native")
    assert df.attrs["runtime"] == "native" and df.attrs["runtime_requested"] == "native"


def test_runtime_summary_and_header_words():
    assert summarize_runtimes({"a": "native", "b": "native"}) == "native"
    assert summarize_runtimes({"a": "native", "b": "native"}, {"a", "b"}) == "native3"
    assert summarize_runtimes({"a": "native", "b": "python", "c": "third-party"}) == "mixed"
    assert summarize_runtimes({"a": "native", "c": "third-party"}) == "native"
    assert summarize_runtimes({"c": "third-party"}) == "third-party"
    runtimes = {"a": "native", "b": "python", "c": "third-party", "d": "native"}
    assert describe_runtimes(runtimes, "mixed") == "native runtime: a, d; python runtime: b; third-party FMUs: c"
    assert describe_runtimes({"a": "python"}, "python") == "python runtime"
    assert describe_runtimes({"c": "third-party"}, "third-party") == "third-party FMUs"


def test_a_python_only_unit_beside_native_ones_is_reported_as_such(tmp_path, native_fmus, capsys):
    """The fault injector is Python-only (native = False): under --runtime native it runs its pythonfmu build
    beside the native mass, and the run says so per component ("mixed"), in attrs and in the CLI header."""
    (tmp_path / "m.toml").write_text('name = "m"\n[experiment]\nstop_time = 0.05\nstep = 0.01\n'
                                     '[components.mass]\nfmu = "SignalMass.fmu"\n'
                                     '[components.fault]\nfmu = "FaultInjector.fmu"\n')
    df = cosim.simulate(tmp_path / "m.toml", progress=False, runtime="native")
    assert df.attrs["runtimes"] == {"mass": "native", "fault": "python"} and df.attrs["runtime"] == "mixed"
    assert "skipped" in df.attrs["runtime_notes"]["fault"] and "mass" not in df.attrs["runtime_notes"]
    assert main(["run", str(tmp_path / "m.toml"), "--runtime", "native"]) == 0
    assert "steps, native runtime: mass; python runtime: fault\n" in capsys.readouterr().err


def test_fmu_of_an_older_support_package_still_builds_natively(tmp_path, built_fmus):
    """A pythonfmu FMU bundling a ``cosim_units`` older than this cosim's generator (here: without the name
    ``output_groups``, which came on 2026-12-24; its own runtime uses the same function under another name)
    builds natively from its bundled source: the generator takes its graph helpers from this cosim's own copy.
    Native and pythonfmu within 1e-12 of the response (the two runtimes' tolerance on every scenario). The
    script carries this run's folder name, so its digest, and so its native build, are new every run."""
    src = tmp_path / "units"
    src.mkdir()
    shutil.copytree(MODELS / "cosim_units", src / "cosim_units", ignore=shutil.ignore_patterns("__pycache__"))
    for f in (src / "cosim_units").glob("*.py"):
        f.write_text(f.read_text().replace("output_groups", "groups_of_outputs"))
    assert "output_groups" not in (src / "cosim_units" / "pycode.py").read_text()
    text = (MODELS / "quarter_car" / "qc_suspension.py").read_text()
    mine = text.replace('"c": quarter_car("cs")}', '"c": 2.0 * quarter_car("cs")}') + f"# {tmp_path}\n"
    (src / "old_suspension.py").write_text(mine)
    assert main(["build", "--models", str(src), "--out", str(tmp_path / "fmus")]) == 0
    scenario = builtin_path("quarter-car").read_text()
    toml = tmp_path / "qc.toml"
    toml.write_text(scenario.replace('fmu = "QuarterCarSuspension.fmu"', 'fmu = "./fmus/QuarterCarSuspension.fmu"'))
    digest = unit_source(tmp_path / "fmus" / "QuarterCarSuspension.fmu").digest
    built = native_dir() / "sources" / digest[:24]
    assert not built.exists()
    try:
        py, nat = _run(toml, "python"), _run(toml, "native")
        assert nat.attrs["runtimes"]["suspension"] == "native" and py.attrs["runtimes"]["suspension"] == "python"
        assert (built / "QuarterCarSuspension.fmu").is_file()  # built from the bundle, in this run
        x_py, x_nat = py["sprung.x"].to_numpy(), nat["sprung.x"].to_numpy()
        assert np.max(np.abs(x_nat - x_py)) <= 1e-12 * np.max(np.abs(x_py))
    finally:
        shutil.rmtree(built, ignore_errors=True)
