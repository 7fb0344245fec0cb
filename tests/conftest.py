"""Shared fixtures: the FMUs of models/ are built once per session into fmus/ (real pythonfmu builds)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.build import build_all, fmus_dir


@pytest.fixture(scope="session", autouse=True)
def built_fmus() -> dict[str, Path]:
    """Build every unit of models/ (fresh) and return {model name: path}."""
    return {p.stem: p for p in build_all(fmus_dir())}
