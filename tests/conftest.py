"""Shared fixtures: the FMUs of models/ are built once per session into fmus/ (real pythonfmu builds)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.build import build_all, fmus_dir


@pytest.fixture(scope="session", autouse=True)
def built_fmus() -> dict[str, Path]:
    """Build every unit of models/ (incremental: units whose content hash is unchanged are kept) and return
    {model name: path}."""
    return {p.stem: p for p in build_all(fmus_dir())}


@pytest.fixture(scope="session")
def native_fmus(built_fmus) -> dict[str, Path]:
    """Build the native FMU of every unit-form unit of models/ (real gcc builds, incremental) into fmus/native,
    where ``runtime="native"`` looks them up; return {model name: path}. Units not (yet) in the unit form
    are skipped by the build and absent here."""
    from cosim.build import unit_sources
    from cosim.build.native import build_native, native_dir

    built, _notes = build_native(unit_sources(), native_dir())
    return {p.stem: p for p in built}
