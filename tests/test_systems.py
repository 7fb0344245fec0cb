"""Core and systems: the core imports no system; systems register modes/bode/report in cosim.describe.registry; the
generic ``cosim modes`` works for every scenario and its identified modes match the monolithic ones; the
scenario files and system packages are found in a non-editable install (a built wheel)."""

from __future__ import annotations

import ast
import importlib.machinery
import json
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "cosim"


def _system_imports(path: Path) -> list[str]:
    """Imports of cosim.systems in a core module (absolute, relative, or a module-name string)."""
    tree = ast.parse(path.read_text(), str(path))
    depth = len(path.relative_to(SRC).parts) - 1  # package depth below cosim
    bad = []
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                names = [node.module or ""]
            elif node.level == depth + 1:  # relative to the cosim package itself
                names = [f"cosim.{node.module}" if node.module else "cosim"]
                if not node.module:
                    names = [f"cosim.{a.name}" for a in node.names]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and path.name != "registry.py":
            if node.value.startswith("cosim.systems."):
                names = [node.value]  # importlib.import_module("cosim.systems.x"): only the registry may
        bad += [f"{path.relative_to(SRC)}:{node.lineno}: {n}" for n in names
                if n == "cosim.systems" or n.startswith("cosim.systems.")]
    return bad


def test_core_imports_no_system() -> None:
    files = [p for p in SRC.rglob("*.py") if "systems" not in p.relative_to(SRC).parts]
    assert len(files) > 30
    bad = [b for p in files for b in _system_imports(p)]
    assert not bad, bad


def test_scan_catches_a_system_import(tmp_path) -> None:
    """The scan itself: absolute, relative and string imports are found."""
    probe = SRC / "analysis" / "_probe_for_test.py"
    try:
        probe.write_text("from ..systems.quarter_car import reference\nimport cosim.systems.hinge\n"
                         "M = 'cosim.systems.tractor_semitrailer'\n")
        assert len(_system_imports(probe)) == 3
    finally:
        probe.unlink()


def test_every_system_registers_and_every_scenario_has_an_owner() -> None:
    from cosim.describe import registry
    from cosim.describe.scenario import builtin_names, builtin_path

    names = registry.system_names()
    assert {"quarter_car", "tractor_semitrailer", "hinge", "oscillators"} <= set(names)
    for scenario in builtin_names():
        assert builtin_path(scenario).parent.parent.name == "systems", scenario
    reg = registry.discover()
    assert {"modes"} <= set(reg["quarter-car"]) and {"modes"} <= set(reg["oscillator-chain"])
    assert {"modes", "cosim_modes", "bode", "report"} <= set(reg["tractor-semitrailer"])
    assert "bench" in reg["hinge"] and "averaging" in reg["quarter-car"]


@pytest.mark.parametrize("command", ["bode", "report"])
def test_command_without_registration_is_one_line_exit_2(command, capsys) -> None:
    from cosim.cli import main

    assert main([command, "quarter-car"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"no {command} registered" in err and "tractor-semitrailer" in err


def test_system_options_unknown_word_is_exit_2(capsys) -> None:
    from cosim.cli import main

    assert main(["report", "tractor-semitrailer", "--bogus", "1"]) == 2
    assert "--settle" in capsys.readouterr().err
    assert main(["modes", "quarter-car", "--bogus"]) == 2


def _modes_json(scenario: str, capsys, *args: str) -> dict:
    from cosim.cli import main

    assert main(["modes", scenario, "--json", *args]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scenario"] == scenario and set(doc) == {"scenario", "monolithic", "cosim"}
    for m in doc["monolithic"] + doc["cosim"]:
        assert set(m) >= {"frequency_hz", "period_s", "damping_ratio", "label"}
    for side in ("monolithic", "cosim"):
        f = [m["frequency_hz"] for m in doc[side]]
        assert f == sorted(f), side
    return doc


def _oscillatory(modes: list[dict]) -> list[float]:
    return [m["frequency_hz"] for m in modes if m["period_s"] is not None]


@pytest.mark.parametrize("scenario", ["quarter-car", "oscillator-chain"])
def test_cosim_modes_json_match_monolithic(scenario, capsys) -> None:
    """Identified from co-simulated free responses within 1 % of the monolithic linear model (acceptance;
    measured 1.3e-10 / 1.7e-8 on the quarter car, 3.3e-6 / 4.2e-6 on the oscillator chain)."""
    doc = _modes_json(scenario, capsys)
    mono, cos = _oscillatory(doc["monolithic"]), _oscillatory(doc["cosim"])
    assert len(mono) == 2 and len(cos) == len(mono), doc
    rel = [abs(c - m) / m for c, m in zip(cos, mono)]
    print(f"\n{scenario}: monolithic {mono} Hz, co-simulated {cos} Hz, rel. diff {max(rel):.1e}")
    assert max(rel) <= 1e-2
    if scenario == "oscillator-chain":  # s - (x2 - x1) is conserved: one zero root on both sides
        for side in ("monolithic", "cosim"):
            drift = [m for m in doc[side] if m["label"] == "rigid-body/drift"]
            assert len(drift) == 1 and drift[0]["frequency_hz"] == 0.0 and drift[0]["period_s"] is None, side


def test_quarter_car_monolithic_modes_are_the_hand_frequencies(capsys) -> None:
    """With the dampers off (--set), the registered monolithic modes are tests/test_quarter_car.py's hand
    derivation, and the identification follows the --set values."""
    from test_quarter_car import hand_frequencies

    doc = _modes_json("quarter-car", capsys, "--set", "suspension.c=0", "--set", "tire.c=0")
    mono, cos = _oscillatory(doc["monolithic"]), _oscillatory(doc["cosim"])
    assert mono == pytest.approx(list(hand_frequencies()), rel=1e-9)
    assert cos == pytest.approx(mono, rel=1e-3)
    assert all(abs(m["damping_ratio"]) < 1e-12 for m in doc["monolithic"])


def test_modes_without_monolithic_model(capsys) -> None:
    """hinge-chain registers no monolithic model: modes still lists the identified ones (empty monolithic)."""
    doc = _modes_json("hinge-chain", capsys)
    assert doc["monolithic"] == [] and len(_oscillatory(doc["cosim"])) >= 3


def test_non_editable_copy_finds_scenarios_and_systems(tmp_path) -> None:
    """A non-editable install (setuptools build_py of pyproject's packages and package data into a folder,
    what a wheel holds) finds every scenario file, system package and the unit data through
    importlib.resources, with the repository out of reach."""
    root = SRC.parents[1]
    out = tmp_path / "site"
    res = subprocess.run([sys.executable, "-c", "from setuptools import setup; setup()", "-q", "build_py", "-d",
                          str(out)], cwd=root, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    code = ("import json, cosim, cosim.describe.registry as r, cosim.describe.scenario as s\n"
            "from cosim.systems.tractor_semitrailer import reference as ref\n"
            "print(json.dumps([cosim.__file__, s.builtin_names(), r.system_names(), sorted(r.discover()),"
            " str(ref.DATA_FILE), ref.DATA_FILE.exists(), len(r.lookup('tractor-semitrailer', 'modes')())]))")
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                         env={"PYTHONPATH": str(out), "PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stderr
    file, scenarios, systems, registered, data, exists, n_modes = json.loads(res.stdout.splitlines()[-1])
    assert file.startswith(str(out)) and data.startswith(str(out)) and exists
    from cosim.describe.scenario import builtin_names

    assert scenarios == builtin_names()
    assert {"quarter_car", "tractor_semitrailer", "hinge", "oscillators"} <= set(systems)
    assert {"quarter-car", "tractor-semitrailer", "oscillator-chain", "hinge"} <= set(registered)
    assert n_modes == 6


def test_normalize_reports_zero_modes_as_rigid_body_drift() -> None:
    """A system's zero modes (frequency 0, infinite period) come out as rigid-body/drift with period null."""
    from cosim.analysis.modes import normalize

    out = normalize([{"frequency_hz": 1.0, "period_s": 1.0, "damping_ratio": 0.0, "label": "a"},
                     {"frequency_hz": 0.0, "period_s": float("inf"), "damping_ratio": 0.0, "label": "spin"}])
    assert out[0] == {"frequency_hz": 0.0, "period_s": None, "damping_ratio": None, "label": "rigid-body/drift",
                      "description": "spin"}
    assert json.loads(json.dumps(out, allow_nan=False))[1]["label"] == "a"


def test_units_dir_ignores_a_bundled_copy_in_sys_modules(tmp_path, monkeypatch):
    """A pythonfmu FMU imports its bundled cosim_units from its unpack folder, which is removed with the run;
    the master's view of the package (data files, references) must not follow that copy."""
    import sys
    import types

    from cosim.build.units_support import units_data, units_dir

    gone = tmp_path / "cosim_TsRoad.x" / "resources" / "cosim_units"
    bundled = types.ModuleType("cosim_units")
    bundled.__path__ = [str(gone)]
    bundled.__file__ = str(gone / "__init__.py")
    bundled.__spec__ = importlib.machinery.ModuleSpec("cosim_units", None, is_package=True)
    bundled.__spec__.submodule_search_locations = [str(gone)]
    monkeypatch.setitem(sys.modules, "cosim_units", bundled)
    assert units_dir() != gone and (units_dir() / "data" / "tractor-semitrailer.json").is_file()
    assert units_data("tractor-semitrailer")
