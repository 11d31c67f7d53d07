"""Regenerate fmus/controller/published_designs.json: the solved matrices of every published V.B design.

``python scripts/published_designs.py [--check]`` builds the controller design of each preset of the
output-tracking scenario (the presets' controller parameters, as ``tailsitter simulate`` sets them) on this
machine, without the shipped data, solves the LMI (33) for each distinct design with Clarabel
(:func:`fmus.controller.lmi.solve_lmi`, optimality certified by the dual bound), and writes its Riccati,
Lyapunov and matching results, M~ with its certificate and the versions that made them. ``--check`` writes
nothing: it verifies the shipped file against today's designs and says which preset uses which entry.

Regenerating changes the V.B trajectories (another point of the optimal face): rerun the V.B baselines
(``python bench/baseline_trajectories.py``) and the numbers in docs/output-tracking*.md after it.
"""

from __future__ import annotations

import argparse
import sys
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim import runner  # noqa: E402
from cosim.paper import PRESETS  # noqa: E402
from fmus.controller import published  # noqa: E402
from fmus.controller.extended_design import build_design  # noqa: E402
from fmus.controller.lmi import solve_lmi  # noqa: E402
from fmus.controller.output_parameters import OutputParams  # noqa: E402

SCENARIO, LAW = "output-tracking", "mrac-pp-output"


def designs(shipped: bool = False) -> dict[str, object]:
    """Preset name -> the output-tracking design under that preset (unverified M~), computed here unless
    ``shipped`` (then with the shipped matrices where they are the computed ones up to round-off)."""
    saved = published.SHIPPED
    published.SHIPPED = saved if shipped else ()
    out = {}
    for preset in PRESETS:
        run = runner.prepare(scenario=SCENARIO, law=LAW, preset=preset)
        values = dict(run.system.parameters["controller"], M_tilde_source="parameter")
        params = OutputParams.from_values(values)
        out[preset] = build_design(params, check=False)
    published.SHIPPED = saved
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="verify the shipped file against today's designs")
    args = p.parse_args(argv)
    found = designs(shipped=args.check)
    if args.check:
        shipped = published.load()
        bad = 0
        for preset, d in found.items():
            try:
                sol = published.shipped_solution(d.A_ref, shipped)
            except ValueError as exc:
                print(f"{preset}: {exc}")
                bad += 1
                continue
            where = sol.solver if sol else "no shipped entry (solved at initialization)"
            gap = f", condition {sol.condition:.10g}, certified gap {sol.gap:.2g}" if sol else ""
            print(f"{preset}: {where}{gap}")
        return 1 if bad else 0
    made_with = {k: metadata.version(k) for k in ("cvxpy", "clarabel", "numpy", "scipy")}
    made_with["python"] = sys.version.split()[0]
    groups: list[tuple[list[str], object]] = []  # presets sharing one A~_ref, and that design
    for preset, d in found.items():
        for presets, first in groups:
            if published.close(d.A_ref, first.A_ref):
                presets.append(preset)
                break
        else:
            groups.append(([preset], d))
    entries: list[dict[str, object]] = []
    for presets, d in groups:
        sol = solve_lmi(d.A_ref)
        name = f"{SCENARIO}/{'+'.join(presets)}"
        entries.append(published.entry(name, d, sol, made_with))
        print(f"{name}: condition {sol.condition:.10g}, lower bound {sol.lower_bound:.10g}, gap {sol.gap:.2g}")
    published.DATA.write_text(published.dumps(entries))
    print(f"wrote {published.DATA.relative_to(ROOT)} ({len(entries)} designs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
