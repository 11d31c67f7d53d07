"""Print research/vb/runs.jsonl (the 0-95 s runs docs/output-tracking-extended.md quotes) as a table.

One line per run: label, law, how far, ratio = max e~^T M~ e~ / kappa^2, L2 and L_inf of ||e~||, peak
T_upper + T_lower, lowest altitude, and the preset version. research/README.md says what made the rows.

python research/vb/summary.py      (instant)
"""

from __future__ import annotations

import json
from pathlib import Path

RUNS = Path(__file__).with_name("runs.jsonl")


def line(r: dict) -> str:
    """One row of the table."""
    ended = "completed" if r["completed"] else f"stopped at {r['t_end']:.3f} s"
    return (
        f"{r['label']:36s} {r['law']:15s} {ended:20s} ratio {r['bound_ratio_max']:<8.4g} L2 {r['L2_error']:<7.4g} "
        f"Linf {r['Linf_error']:<7.4g} T {r['peak_thrust']:<7.4g} z_min {r['min_altitude']:<10.4g} "
        f"{r['preset_version']}"
    )


if __name__ == "__main__":
    for text in RUNS.read_text().splitlines():
        print(line(json.loads(text)))
