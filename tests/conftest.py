"""Shared fixtures: the FMUs of models/ are built once per session into fmus/ (real pythonfmu builds)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.build import build_all, fmus_dir


@pytest.fixture(scope="session", autouse=True)
def built_fmus() -> dict[str, Path]:
    """Build every unit of models/ (fresh) and return {model name: path}."""
    return {p.stem: p for p in build_all(fmus_dir())}


_EXIT_STATUS = {"code": None}


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _EXIT_STATUS["code"] = int(exitstatus)


def pytest_unconfigure(config: pytest.Config) -> None:
    """End the test process without interpreter teardown, keeping pytest's exit status.

    Teardown after hundreds of pythonfmu instances is where the open pythonfmu 0.7 heap issue (README)
    can strike, after every result is reported; it must not turn a green run red, nor a red run green.
    """
    import os
    import sys

    if _EXIT_STATUS["code"] is not None:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS["code"])
