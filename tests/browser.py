"""A real headless Chromium for the HTML report tests (Debian's ``chromium``, driven by playwright).

:func:`browser_or_skip` gives a launched browser, or skips the test with the reason: no playwright, no
Chromium executable (``apt-get install chromium``), or a launch that failed. No browser is downloaded.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]
OUTPUT = Path(__file__).resolve().parent / "output"  # screenshots, next to the test results


def chromium_path() -> str | None:
    """The system Chromium: ``$COSIM_CHROMIUM``, else chromium / chromium-browser / google-chrome on PATH."""
    given = os.environ.get("COSIM_CHROMIUM")
    if given:
        return given if Path(given).is_file() else None
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def skip_reason() -> str | None:
    """Why the browser tests cannot run here, or None."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install -e '.[test]')"
    if chromium_path() is None:
        return "no Chromium executable found (apt-get install chromium chromium-driver, or set COSIM_CHROMIUM)"
    return None


def launch(playwright):
    """Chromium launched headless from :func:`chromium_path` (``pytest.skip`` with the error if it will not)."""
    try:
        return playwright.chromium.launch(executable_path=chromium_path(), args=ARGS)
    except Exception as exc:  # noqa: BLE001 - any launch failure is a reason to skip, said in full
        pytest.skip(f"Chromium at {chromium_path()} did not start: {str(exc).splitlines()[0]}")
