"""Redraw the Fig. 11-16 of a compare folder from its results.csv and metrics.json (no simulation).

python research/vb/refigure.py FOLDER [PRESET]   (PRESET: what the titles say, default extended)

Used once for results/vb-extended: that compare run was started before the figure titles carried the
preset's note (cosim.paper.scenario.title_note); the numbers are the run's, only the titles change.
"""

import json
import sys
from dataclasses import replace
from pathlib import Path

from cosim import paper, runner
from cosim.core.results import Results


def main(folder: Path, preset: str) -> None:
    runs = {}
    for law in ("mrac-output", "mrac-pp-output"):
        m = json.loads((folder / law / "metrics.json").read_text())
        res = Results.read_csv(folder / law / "results.csv")
        runs[law.upper()] = replace(res, completed=bool(m["completed"]), stop_reason=m["stop_reason"], stop=None)
    for p in runner.scenario_figures(paper.get("output-tracking"), runs, folder, preset):
        print(p)


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else "extended")
