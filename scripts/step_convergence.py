#!/usr/bin/env python3
"""Step convergence of the paper's comparison metrics (issue #12): each run at step h against h/10.

Runs Sec V.A (``mrac-pp`` and ``mrac``, reproduction preset) and Sec V.B (``mrac-pp-output``, reproduction
preset, and its ``ideal-actuation`` diagnostic) on the in-process engine (the FMUs' slave classes called
directly: the same numbers as through FMI, to the bit) at several communication steps, and writes a table of
the metrics ``tailsitter compare`` reports, each with its relative difference to the run at a 10x smaller
step. Every run's metrics are cached as JSON (``--cache``), so the study resumes where it stopped: the small
steps are long (about 1.3 ms of CPU per step: 0.05 ms over 50 s is 1M steps, 20+ minutes).

    nice -n 10 .venv/bin/python scripts/step_convergence.py run            # every missing run, cheapest first
    nice -n 10 .venv/bin/python scripts/step_convergence.py run --case va-pp --steps 0.001
    .venv/bin/python scripts/step_convergence.py table --out docs/step-convergence-table.md

A metric of a run at h *agrees* with h/10 if |m(h) - m(h/10)| <= 1 % of |m(h/10)|; the altitude is compared
in metres (a relative difference of an altitude near 0 m means nothing): it agrees within
:data:`ALTITUDE_TOLERANCE`. The step chosen for ``compare`` is the largest h at which every metric agrees.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cosim import runner  # noqa: E402

#: Steps h of the table [s]; each is compared with h / 10.
STEPS = (0.005, 0.002, 0.001, 0.0005)
#: Relative agreement that makes a step converged.
TOLERANCE = 0.01
#: Agreement of the lowest altitude after take-off [m] (1 cm: the altitude is ~0 at the landing).
ALTITUDE_TOLERANCE = 0.01
#: Metrics of the table, as ``compare`` reports them (the stop time only for a run that stopped).
METRICS = (
    "bound_ratio_max", "L2_error", "Linf_error", "peak_thrust", "min_altitude", "first_violation_time", "stop_time",
)  # fmt: skip
ABSOLUTE = {"min_altitude": ALTITUDE_TOLERANCE}


@dataclass(frozen=True)
class Case:
    """One run of the study: a scenario, a law, a preset and, if any, a diagnostic."""

    key: str
    scenario: str
    law: str
    diagnostic: str | None = None
    #: Flight time [s] to expect (for ordering by cost): a run that stops early costs less.
    expected_time: float = 50.0
    #: The metrics that decide convergence: all of them, or only the times for a run that ends in a divergence
    #: (classical MRAC's norms reach 1e77; the V.B preset's are dominated by its last steps before the stop).
    judged: tuple[str, ...] = METRICS

    @property
    def title(self) -> str:
        diag = f" [diagnostic {self.diagnostic}]" if self.diagnostic else ""
        return f"{self.scenario} {self.law} (reproduction){diag}"


CASES = (
    Case("va-pp", "state-tracking", "mrac-pp", expected_time=50.0),
    Case("va-mrac", "state-tracking", "mrac", expected_time=4.0, judged=("first_violation_time", "stop_time")),
    Case(
        "vb-pp", "output-tracking", "mrac-pp-output", expected_time=12.0, judged=("first_violation_time", "stop_time")
    ),
    Case("vb-ideal", "output-tracking", "mrac-pp-output", "ideal-actuation", expected_time=95.0),
)


def _name(h: float) -> str:
    return f"{h * 1000:g}ms"


def cache_path(cache: Path, case: Case, h: float) -> Path:
    return cache / f"{case.key}_{_name(h)}.json"


def run_case(case: Case, h: float, stop_time: float | None = None) -> dict:
    """One in-process run; its compare metrics, the stop cause and the wall time."""
    run = runner.prepare(
        scenario=case.scenario, law=case.law, preset="reproduction", step=h, stop_time=stop_time,
        diagnostic=case.diagnostic,
    )  # fmt: skip
    wall0 = time.perf_counter()
    results = runner.simulate(run, ROOT / "dist", engine="inprocess")
    wall = time.perf_counter() - wall0
    m = runner.run_metrics(run, results)
    m["stop_time"] = None if m["completed"] else m["final_time"]
    keep = METRICS + ("completed", "final_time", "first_violation_time", "stop_reason", "step", "error_dim")
    out = {k: m.get(k) for k in keep}
    out.update(case=case.key, title=case.title, wall_s=wall, steps=len(results.time) - 1)
    return out


def wanted_runs(cases: tuple[Case, ...], steps: tuple[float, ...]) -> list[tuple[Case, float]]:
    """Every (case, step) the table needs (h and h/10), cheapest first."""
    runs = {(c, round(s, 9)) for c in cases for h in steps for s in (h, h / 10)}
    return sorted(runs, key=lambda r: r[0].expected_time / r[1])


def cmd_run(args: argparse.Namespace) -> int:
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    cases = tuple(c for c in CASES if not args.case or c.key in args.case)
    todo = [(c, h) for c in cases for h in args.steps] if args.exact else wanted_runs(cases, tuple(args.steps))
    for case, h in todo:
        path = cache_path(cache, case, h)
        if path.exists():
            continue
        print(f"{time.strftime('%H:%M:%S')} {case.title} at h = {_name(h)} ...", flush=True)
        metrics = run_case(case, h)
        path.write_text(json.dumps(metrics, indent=2) + "\n")
        print(f"  {metrics['steps']} steps, {metrics['wall_s']:.0f} s: " + _summary(metrics), flush=True)
    return 0


def _summary(m: dict) -> str:
    return ", ".join(f"{k} {_fmt(m.get(k))}" for k in METRICS)


def _fmt(x: object) -> str:
    return "-" if x is None else (f"{x:.4g}" if isinstance(x, float) else str(x))


def difference(key: str, coarse: float | None, fine: float | None) -> tuple[float | None, bool]:
    """(signed relative difference (m(h) - m(h/10)) / |m(h/10)| or, for the altitude, m(h) - m(h/10) [m];
    agrees?) of a metric at h against h/10."""
    if coarse is None and fine is None:
        return None, True
    if coarse is None or fine is None:
        return None, False  # one run stopped, the other did not
    if key in ABSOLUTE:
        d = coarse - fine
        return d, abs(d) <= ABSOLUTE[key]
    d = (coarse - fine) / abs(fine) if fine != 0 else (0.0 if coarse == 0 else math.inf)
    return d, abs(d) <= TOLERANCE


def worst(case: Case, coarse: dict, fine: dict) -> float:
    """The largest relative difference of the judged metrics (the altitude in units of its tolerance)."""
    out = 0.0
    for key in case.judged:
        d, ok = difference(key, coarse.get(key), fine.get(key))
        if d is None:
            out = out if ok else math.inf
        else:
            out = max(out, abs(d) * (TOLERANCE / ABSOLUTE[key] if key in ABSOLUTE else 1.0))
    return out


def load(cache: Path, case: Case, h: float) -> dict | None:
    path = cache_path(cache, case, h)
    return json.loads(path.read_text()) if path.exists() else None


def table(cache: Path, steps: tuple[float, ...]) -> tuple[str, dict[str, float | None]]:
    """The markdown table of every cached pair, and the step chosen per case (None if none converged)."""
    lines = []
    chosen: dict[str, float | None] = {}
    head = "| h | " + " | ".join(METRICS) + " | agrees with h/10 (1 %) | largest difference to h/2 or h/2.5 |"
    for case in CASES:
        lines += [f"### {case.title}", "", head, "|" + "---|" * (len(METRICS) + 3)]
        chosen[case.key] = None
        for h in sorted(set(steps) | {round(s / 10, 9) for s in steps}, reverse=True):
            m = load(cache, case, h)
            if m is None:
                continue
            fine = load(cache, case, round(h / 10, 9)) if h in steps else None
            cells, verdict = [], ""
            agree_all = fine is not None
            for key in METRICS:
                cell = _fmt(m.get(key))
                if fine is not None and key in case.judged:
                    d, ok = difference(key, m.get(key), fine.get(key))
                    agree_all = agree_all and bool(ok)
                    if d is not None:
                        cell += f" ({d * 1000:+.2g} mm)" if key in ABSOLUTE else f" ({100 * d:+.2g} %)"
                    elif not ok:
                        cell += " (only one stopped)"
                cells.append(cell)
            if fine is not None:
                verdict = "yes" if agree_all else "no"
                if agree_all and (chosen[case.key] is None or h > chosen[case.key]):
                    chosen[case.key] = h
            half = next((x for r in (2, 2.5) if (x := load(cache, case, round(h / r, 9))) is not None), None)
            near = "" if half is None else f"{100 * worst(case, m, half):.2g} %"
            lines.append(f"| {_name(h)} | " + " | ".join(cells) + f" | {verdict} | {near} |")
        lines += ["", f"Largest step that agrees with a 10x smaller step: {_chosen(chosen[case.key])}", ""]
    lines.append(
        "Only the times are judged for the runs that end in a divergence (classical MRAC, the V.B preset): their "
        "norms, peak and ratio are those of the blow-up before the stop. "
        "Differences in brackets: to the run at h/10, (m(h) - m(h/10)) / |m(h/10)| in %, the lowest altitude "
        f"m(h) - m(h/10) in mm (agrees within {ALTITUDE_TOLERANCE * 1000:g} mm). Last column: the largest relative "
        "difference of the judged metrics to the next smaller step measured (h/2 or h/2.5; the altitude in units "
        "of its tolerance, scaled to 1 %)."
    )
    return "\n".join(lines) + "\n", chosen


def _chosen(h: float | None) -> str:
    return "none of the steps measured" if h is None else _name(h)


def cmd_table(args: argparse.Namespace) -> int:
    text, _ = table(Path(args.cache), tuple(args.steps))
    print(text)
    if args.out:
        Path(args.out).write_text(text)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cache", default=str(ROOT / "results" / "step-convergence"), help="folder of the JSON cache")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run every missing (case, step), cheapest first, one at a time")
    for q in (r, t := sub.add_parser("table", help="print (and write) the table of the cached runs")):
        q.add_argument("--steps", type=float, nargs="+", default=list(STEPS), help="steps h [s] (each against h/10)")
    r.add_argument("--case", action="append", default=[], choices=[c.key for c in CASES])
    r.add_argument("--exact", action="store_true", help="run exactly --steps, in that order (not also h/10)")
    r.set_defaults(func=cmd_run)
    t.add_argument("--out", default=None, help="also write the table to this file")
    t.set_defaults(func=cmd_table)
    args = p.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
