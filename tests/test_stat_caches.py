"""What a call keeps between calls of one process (issue 23, the fixed cost) is kept per file stat
(:func:`cosim.build.cache.file_key`) and must notice every change: a model description re-read after the FMU is
rebuilt in place or replaced, a unit source digest after any script or support file changes, the unit scripts of
``models/`` after a class is renamed or a script added, and, end to end, the native build ``runtime="native"``
picks after a unit source changes and after its pythonfmu FMU is rebuilt. Files changed less than ``RACY_S`` ago
are never cached (two writes within one timestamp tick keep their stat): checked by two same-size writes in a row.
Real files, real FMUs and real builds throughout."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest

from cosim import build
from cosim.build import cache as buildcache
from cosim.cli import main
from cosim.fmi import unpack
from cosim.fmi.unit import ModelInfo

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def short_racy_window(monkeypatch):
    """0.2 s instead of 2 s: still 20x the coarsest timestamp tick (10 ms), and the tests 10x faster."""
    monkeypatch.setattr(buildcache, "RACY_S", 0.2)


def _settle() -> None:
    """Wait until every file written so far has a file_key (older than RACY_S)."""
    time.sleep(buildcache.RACY_S + 0.1)


def test_file_key_within_a_look_takes_the_stat_of_signatures(tmp_path):
    """Within one look, a path stat'ed by signatures (find_fmu's kept answer) has the file_key its own stat gives:
    None while it is racy or absent, else the same tuple; a write after the look's stat shows in the next look."""
    f, gone = tmp_path / "a.fmu", tmp_path / "gone.fmu"
    f.write_text("one")
    with buildcache.one_look():
        buildcache.signatures([str(f), str(gone)])
        assert buildcache.file_key(f) is None and buildcache.file_key(gone) is None  # racy; absent
    _settle()
    with buildcache.one_look():
        buildcache.signatures([str(f)])
        kept = buildcache.file_key(f)
    assert kept is not None and kept == buildcache.file_key(f)
    f.write_text("two, longer")
    _settle()
    with buildcache.one_look():
        buildcache.signatures([str(f)])
        assert buildcache.file_key(f) not in (None, kept) and buildcache.file_key(f) == buildcache._file_key(str(f))


def test_file_key_of_a_fresh_file_is_none_then_changes_with_every_write(tmp_path):
    f = tmp_path / "a.txt"
    f.write_text("one")
    assert buildcache.file_key(f) is None  # racy: just written
    _settle()
    k1 = buildcache.file_key(f)
    assert k1 is not None and buildcache.file_key(f) == k1
    os.utime(f, ns=(k1[4], k1[4]))  # the same times set back: the status change time still moves
    assert buildcache.file_key(f) is None
    _settle()
    assert buildcache.file_key(f) not in (None, k1)
    assert buildcache.file_key(tmp_path / "missing") is None


def test_model_description_is_read_again_after_a_rebuild_in_place_or_a_replacement(tmp_path, native_fmus):
    road, tire = native_fmus["QuarterCarRoad"], native_fmus["QuarterCarTire"]
    fmu = tmp_path / "unit.fmu"
    shutil.copyfile(road, fmu)
    a, b = ModelInfo.read(fmu), ModelInfo.read(fmu)
    assert a is not b and a.model_name == b.model_name == "QuarterCarRoad"  # just written: read each time
    key = unpack.content_key(fmu)
    _settle()
    cached = ModelInfo.read(fmu)
    assert ModelInfo.read(fmu) is cached and unpack.content_key(fmu) == key  # settled: read once
    fmu.write_bytes(tire.read_bytes())  # rebuilt in place (same inode)
    assert ModelInfo.read(fmu).model_name == "QuarterCarTire" and unpack.content_key(fmu) != key
    _settle()
    again = ModelInfo.read(fmu)
    assert again is not cached and again.model_name == "QuarterCarTire" and ModelInfo.read(fmu) is again
    other = tmp_path / "other.fmu"
    shutil.copyfile(road, other)
    _settle()
    os.replace(other, fmu)  # replaced by an older file (another inode)
    assert ModelInfo.read(fmu).model_name == "QuarterCarRoad" and unpack.content_key(fmu) == key


def _digest_uncached(script: Path) -> str:
    saved = dict(build._DIGESTS)
    build._DIGESTS.clear()
    try:
        return build.script_digest(script)
    finally:
        build._DIGESTS.update(saved)


def test_script_digest_notices_every_source_change(tmp_path):
    support = tmp_path / "cosim_units"
    (support / "data").mkdir(parents=True)
    (support / "__init__.py").write_text("")
    (support / "a.py").write_text("X = 1\n")
    (support / "data" / "t.json").write_text("{}")
    script = tmp_path / "sys" / "unit.py"
    script.parent.mkdir()
    script.write_text("class A:\n    pass\n")
    first = build.script_digest(script)
    (support / "a.py").write_text("X = 2\n")  # same size, within the same timestamp tick: never cached
    racy = build.script_digest(script)
    assert racy != first and racy == _digest_uncached(script)
    _settle()
    settled = build.script_digest(script)
    assert settled == racy and len(build._DIGESTS) and build.script_digest(script) == settled
    changes = [lambda: (support / "a.py").write_text("X = 3\n"),  # a support file, in place
               lambda: (support / "data" / "t.json").write_text("[]"),  # a data file in a subfolder
               lambda: (support / "b.py").write_text(""),  # a file added
               lambda: (support / "data" / "u.csv").write_text("1"),  # a file added to a subfolder
               lambda: (support / "b.py").unlink(),  # a file removed
               lambda: script.write_text("class A:\n    x = 1\n")]  # the script itself
    seen = {settled}
    for change in changes:
        change()
        now = build.script_digest(script)
        assert now not in seen and now == _digest_uncached(script)
        seen.add(now)
        _settle()
        assert build.script_digest(script) == now


def test_unit_scripts_follow_a_renamed_class_and_an_added_script(tmp_path, monkeypatch):
    models = tmp_path / "models"
    (models / "sys").mkdir(parents=True)
    (models / "cosim_units").mkdir()
    (models / "sys" / "u.py").write_text("class Alpha:\n    pass\n")
    monkeypatch.setenv("COSIM_MODELS", str(models))
    _settle()
    assert build._unit_script("Alpha") == models / "sys" / "u.py" and build._unit_script("Beta") is None
    (models / "sys" / "u.py").write_text("class Beta:\n    pass\n")
    assert build._unit_script("Alpha") is None and build._unit_script("Beta") == models / "sys" / "u.py"
    _settle()
    (models / "sys" / "v.py").write_text("class Gamma:\n    pass\n")
    assert build._unit_script("Gamma") == models / "sys" / "v.py"
    _settle()
    (models / "sys" / "v.py").unlink()
    assert build._unit_script("Gamma") is None and build._unit_script("Beta") == models / "sys" / "u.py"


@pytest.mark.long
def test_native_runtime_notices_a_changed_unit_source_and_a_rebuilt_fmu(tmp_path, monkeypatch):
    """A unit of a models/ folder of its own (COSIM_MODELS, COSIM_FMUS in tmp_path), built with pythonfmu:
    runtime native uses the native build of the models/ script; after the script changes (3x damping) the FMU
    bundles another source, so the native build of the bundled source is used; after the FMU is rebuilt, the
    native build of the changed script (its damping start value 3x the first)."""
    models, fmus = tmp_path / "models", tmp_path / "fmus"
    shutil.copytree(ROOT / "models" / "cosim_units", models / "cosim_units",
                    ignore=shutil.ignore_patterns("__pycache__"))
    script = models / "quarter_car" / "qc_suspension.py"
    script.parent.mkdir()
    text = (ROOT / "models" / "quarter_car" / "qc_suspension.py").read_text()
    script.write_text(text)
    monkeypatch.setenv("COSIM_MODELS", str(models))
    monkeypatch.setenv("COSIM_FMUS", str(fmus))
    assert main(["build", "--models", str(models), "--out", str(fmus)]) == 0
    fmu = fmus / "QuarterCarSuspension.fmu"

    def damping(native: Path) -> float:
        return float(ModelInfo.read(native).variables["c"].start)

    first = build.find_fmu(str(fmu), [], "native")
    assert first == fmus / "native" / "QuarterCarSuspension.fmu"
    c0 = damping(first)
    _settle()
    assert build.find_fmu(str(fmu), [], "native") == first  # cached, settled
    mine = text.replace('"c": quarter_car("cs")}', '"c": 3.0 * quarter_car("cs")}')
    assert mine != text
    script.write_text(mine)
    bundled = build.find_fmu(str(fmu), [], "native")  # the FMU still bundles the first source
    assert bundled.parent.parent.name == "sources" and damping(bundled) == c0
    _settle()
    assert main(["build", "--models", str(models), "--out", str(fmus)]) == 0  # rebuilt from the changed script
    rebuilt = build.find_fmu(str(fmu), [], "native")
    assert rebuilt == first and damping(rebuilt) == pytest.approx(3.0 * c0, rel=1e-12)


@pytest.mark.long
def test_native_runtime_notices_a_changed_shared_module_and_a_moved_script(tmp_path, monkeypatch):
    """Beside the test above, each between two calls in one process: a shared module of ``cosim_units`` changed
    (a comment: the FMU then bundles another support package, so the native build of the bundled source is
    used, never the one of the old models/ source; after the rebuild the native build is made again, its stamp
    key changed) and the script moved to another folder (the script found last is gone: models/ is listed anew
    and the moved script's native build used)."""
    models, fmus = tmp_path / "models", tmp_path / "fmus"
    shutil.copytree(ROOT / "models" / "cosim_units", models / "cosim_units",
                    ignore=shutil.ignore_patterns("__pycache__"))
    script = models / "quarter_car" / "qc_suspension.py"
    script.parent.mkdir()
    script.write_text((ROOT / "models" / "quarter_car" / "qc_suspension.py").read_text())
    monkeypatch.setenv("COSIM_MODELS", str(models))
    monkeypatch.setenv("COSIM_FMUS", str(fmus))
    assert main(["build", "--models", str(models), "--out", str(fmus)]) == 0
    fmu = fmus / "QuarterCarSuspension.fmu"
    stamp = fmus / "native" / buildcache.STAMPS / "native2" / "quarter_car--qc_suspension.json"
    first = build.find_fmu(str(fmu), [], "native")
    assert first == fmus / "native" / "QuarterCarSuspension.fmu"
    key0 = stamp.read_text()
    _settle()
    assert build.find_fmu(str(fmu), [], "native") == first  # cached, settled
    shared = models / "cosim_units" / "mechanics.py"
    shared.write_text(shared.read_text() + "# changed\n")
    bundled = build.find_fmu(str(fmu), [], "native")  # the FMU still bundles the first support package
    assert bundled.parent.parent.name == "sources"
    _settle()
    assert main(["build", "--models", str(models), "--out", str(fmus)]) == 0  # rebuilt with the changed module
    assert build.find_fmu(str(fmu), [], "native") == first and stamp.read_text() != key0
    _settle()
    moved = models / "other" / "qc_suspension.py"
    moved.parent.mkdir()
    script.rename(moved)
    found = build.find_fmu(str(fmu), [], "native")
    assert found == first and build._unit_script("QuarterCarSuspension") == moved
    assert "other--qc_suspension" in "".join(p.name for p in stamp.parent.iterdir())


def test_scenario_file_is_parsed_again_after_a_change_and_each_load_gets_its_own_copy(tmp_path):
    from cosim.describe import scenario

    src = (ROOT / "src" / "cosim" / "systems" / "quarter_car" / "quarter-car.toml").read_text(encoding="utf-8")
    f = tmp_path / "s.toml"
    f.write_text(src, encoding="utf-8")
    _settle()
    a = scenario._read_toml(f)
    key = buildcache.file_key(f)
    assert key in scenario._PARSED
    a["experiment"]["stop_time"] = -1.0  # a caller changing its copy changes no later load
    assert scenario._read_toml(f)["experiment"]["stop_time"] != -1.0
    f.write_text(src.replace("name = ", "name = \"renamed\"\nx_name = ", 1), encoding="utf-8")
    assert scenario._read_toml(f)["name"] == "renamed"  # just written: parsed anew
    _settle()
    assert scenario._read_toml(f)["name"] == "renamed" and buildcache.file_key(f) in scenario._PARSED


def test_builtin_scenarios_are_listed_again_when_a_scenario_is_added(tmp_path, monkeypatch):
    """The listing is kept per folder stat: a scenario file added to a system's folder is listed (a package
    tree in tmp_path stands for cosim's)."""
    from cosim.describe import scenario

    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "one.toml").write_text("name = 'one'\n", encoding="utf-8")
    (tmp_path / "systems" / "two").mkdir(parents=True)
    monkeypatch.setattr(scenario.resources, "files", lambda package: tmp_path)
    monkeypatch.setattr(scenario, "_ROOT", [])  # the package's folder, found once a process
    monkeypatch.setattr(scenario, "_BUILTIN", [])
    assert list(scenario._builtin_files()) == ["one"]  # just made: listed each time
    _settle()
    first = scenario._builtin_files()
    assert scenario._builtin_files() is first and list(first) == ["one"]  # settled: listed once
    (tmp_path / "systems" / "two" / "two.toml").write_text("name = 'two'\n", encoding="utf-8")
    assert list(scenario._builtin_files()) == ["one", "two"]
    _settle()
    assert list(scenario._builtin_files()) == ["one", "two"]


def test_builtin_scenarios_without_a_scenarios_folder_are_kept_and_the_folder_made_later_is_listed(
        tmp_path, monkeypatch):
    """As the package today (no ``cosim/scenarios``): the absent folder is a key too, so the listing is kept
    (it was made anew on every call); the folder made later, with a scenario in it, is listed."""
    from cosim.describe import scenario

    (tmp_path / "systems" / "two").mkdir(parents=True)
    (tmp_path / "systems" / "two" / "two.toml").write_text("name = 'two'\n", encoding="utf-8")
    monkeypatch.setattr(scenario.resources, "files", lambda package: tmp_path)
    monkeypatch.setattr(scenario, "_ROOT", [])  # the package's folder, found once a process
    monkeypatch.setattr(scenario, "_BUILTIN", [])
    _settle()
    first = scenario._builtin_files()
    assert scenario._builtin_files() is first and list(first) == ["two"]
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "one.toml").write_text("name = 'one'\n", encoding="utf-8")
    assert list(scenario._builtin_files()) == ["one", "two"]


def test_kept_fmu_answer_follows_an_fmu_added_before_it_in_the_lookup_order_and_removed(tmp_path, native_fmus,
                                                                                       monkeypatch):
    """find_fmu keeps its answer with the stats of every path it looked at: a settled look-up is answered from
    it (no look-up made), an FMU of that name put into the scenario's folder (earlier in the lookup order than
    fmus/) is found from the next call on, and once removed the one of fmus/ again; an answer deleted is no
    answer (the not-found line names the folders)."""
    scen, fmus = tmp_path / "scenario", tmp_path / "fmus"
    scen.mkdir()
    fmus.mkdir()
    monkeypatch.setenv("COSIM_FMUS", str(fmus))
    shutil.copyfile(native_fmus["QuarterCarRoad"], fmus / "Unit.fmu")
    _settle()
    assert build.find_fmu("Unit.fmu", [scen], "native") == fmus / "Unit.fmu"
    calls = []
    monkeypatch.setattr(build, "_locate", lambda *a: calls.append(a) or None)
    assert build.find_fmu("Unit.fmu", [scen], "native") == fmus / "Unit.fmu" and not calls  # the kept answer
    monkeypatch.undo()
    monkeypatch.setenv("COSIM_FMUS", str(fmus))
    shutil.copyfile(native_fmus["QuarterCarTire"], scen / "Unit.fmu")
    assert build.find_fmu("Unit.fmu", [scen], "native") == scen / "Unit.fmu"  # just written: looked up anew
    _settle()
    assert build.find_fmu("Unit.fmu", [scen], "native") == scen / "Unit.fmu"
    (scen / "Unit.fmu").unlink()
    assert build.find_fmu("Unit.fmu", [scen], "native") == fmus / "Unit.fmu"
    _settle()
    assert build.find_fmu("Unit.fmu", [scen], "native") == fmus / "Unit.fmu"
    (fmus / "Unit.fmu").unlink()
    with pytest.raises(build.UserError, match="'Unit.fmu' not found in"):
        build.find_fmu("Unit.fmu", [scen], "native")
