"""The tables of docs/payload.md from research/payload/runs.jsonl (instant).

python research/payload/table.py [PREFIX ...]     one markdown row per flight whose label starts with a PREFIX

ratio = max e^T M e / bound over the points recorded every 10 ms; L2 = sqrt(h sum ||e||^2) and L-inf = max ||e||_inf
over every step; peak = the largest T_upper + T_lower; pitch err = max |theta_cmd - theta| (recorded points).
"""

from __future__ import annotations

import json
import sys

from flight import HERE


def rows(prefixes: tuple[str, ...] = ()) -> list[dict]:
    """The last summary of each label in runs.jsonl (in file order), filtered by label prefix."""
    last: dict[str, dict] = {}
    for line in (HERE / "runs.jsonl").read_text().splitlines():
        r = json.loads(line)
        last[r["label"]] = r
    return [r for r in last.values() if not prefixes or r["label"].startswith(prefixes)]


def markdown(rs: list[dict]) -> str:
    """A markdown table of flights."""
    head = "flight | m / 2 kg | I_y / 0.08 | step | how it ends | ratio | L2 | L-inf | peak thrust [N] | pitch err"
    out = [f"| {head} |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rs:
        stop = f"**stopped at {r['t_end']:.2f} s** ({r['reason'].split(':')[0]})"
        end = "completes 0-50 s" if r["completed"] else stop
        out.append(
            f"| {r['label']} | {r['mass']:g} | {r['inertia']:g} | {r['step'] * 1000:g} ms | {end} | "
            f"{r['ratio_max']:.4f} | {r['L2']:.3f} | {r['Linf']:.3f} | {r['peak_thrust']:.1f} | "
            f"{r['pitch_err_max']:.3f} |"
        )
    return "\n".join(out)


if __name__ == "__main__":
    print(markdown(rows(tuple(sys.argv[1:]))))
