"""Build hook: the unit sources ``models/`` go into the wheel as package data ``cosim/_models`` (cosim.paths).

Everything else is declared in pyproject.toml. An editable install keeps using the checkout's ``models/``.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithModels(build_py):
    """build_py that also copies ``models/<system>/*.py`` and ``models/cosim_units`` (with its data files)."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        src = Path(__file__).resolve().parent / "models"
        dest = Path(self.build_lib) / "cosim" / "_models"
        if dest.exists():
            shutil.rmtree(dest)
        shutil.copytree(src, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


setup(cmdclass={"build_py": BuildPyWithModels})
