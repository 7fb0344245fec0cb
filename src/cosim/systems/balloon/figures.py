"""Figures of docs/models/balloon.md (``python -m cosim.systems.balloon.figures OUT_DIR``): the plots of
``cosim report balloon`` (:mod:`.report`) for cosim's own gust example (the report has no gust case): gondola
attitude and gyro rates with the report's first and second approximations side by side, the attitude and
rates of the balloon (= the load-bar cable, (3-1)), package and gondola, the gondola's attitude in the two
Euler-angle sets of section 2.3, the chain's motion and the mode shapes."""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__":
    from .report import report

    print(report(plot_dir=Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results"), runtime="native"))
