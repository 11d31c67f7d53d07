"""The models' speed-up: the model code of another commit against this work tree's, side by side, interleaved.

``python bench/floor_speedup.py [--commit REV] [--runs 3] [--cases va5,va1,vb1]`` extracts ``fmus/`` and
``cosim/`` of REV (default 4a9d2cd, the commit before issue #12) with ``git archive`` into a temporary folder
and times, in child processes that alternate between the two trees (ABBA order within a round), each tree's
own code end to end, so that API changes between the two do not matter:

- ``va5``, ``va1``: Sec V.A (state tracking, mrac-pp, reproduction preset, 0-50 s) at h = 5 ms and 1 ms,
  through the tree's floor, the models called directly, no FMI: 4a9d2cd's ``cosim.floor.run_floor`` (a plain
  loop); in this tree :func:`cosim.bench.floor.run_bare` (the floor units in a hand-written loop, the like of
  the old one; default) or, with ``--floor kernel``, :func:`cosim.bench.floor.run_floor` (the same units on
  the co-simulation kernel: the kernel's own cost included);
- ``va1i``: ``va1`` through the tree's in-process engine (the FMUs' slave classes without FMI);
- ``vb1``: Sec V.B (output tracking, mrac-pp-output, reproduction preset, h = 1 ms) through the tree's
  in-process engine (``cosim.runner.simulate(engine="inprocess")``: the slave classes without FMI); the run
  stops where it leaves its bound (about 11.5 s); ``vb1-ideal``: the ``ideal-actuation`` diagnostic, 0-95 s.

Each child reports the loop's own wall time as its tree's engine measures it (imports excluded; the design of
the controller excluded too, except in 4a9d2cd's floor, whose clock starts before it builds the models: a
fraction of a second, which on runs shortened by ``--stop-time`` favours this tree). Cut to 5 s, the V.B run
is still at hover, where M_y and u_inner are round-off (1e-16, range below 1e-12) and their distance says
nothing; tests/test_baseline_trajectories.py compares the whole runs. Prints the
medians in microseconds per step, their ratio (the speed-up), and, per case, how far the two trees'
trajectories are apart: max over the recorded signals of max |new - old| / (max - min of old), the range
taken at least :data:`FLOOR`.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline_trajectories import FLOOR, deviation, extract, speed  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "4a9d2cd"

#: Case name -> (scenario, law, step [s], stop time [s], engine, diagnostic).
CASES: dict[str, tuple[str, str, float, float, str, str | None]] = {
    "va5": ("state-tracking", "mrac-pp", 0.005, 50.0, "floor", None),
    "va1": ("state-tracking", "mrac-pp", 0.001, 50.0, "floor", None),
    "va1i": ("state-tracking", "mrac-pp", 0.001, 50.0, "inprocess", None),
    "vb1": ("output-tracking", "mrac-pp-output", 0.001, 95.0, "inprocess", None),
    "vb1-ideal": ("output-tracking", "mrac-pp-output", 0.001, 95.0, "inprocess", "ideal-actuation"),
}

CHILD = """
import json, sys, time
case = json.loads(sys.argv[1])
if case["clock"] == "cpu":  # the engines time their loop with time.perf_counter: make it this process's CPU time
    time.perf_counter = time.process_time
from pathlib import Path
import numpy as np
import cosim, fmus
from cosim import runner
run = runner.prepare(scenario=case["scenario"], law=case["law"], stop_time=case["stop"], step=case["step"],
                     diagnostic=case["diagnostic"])
if case["engine"] == "floor":
    try:  # the tree after issue #11: the floor units, on the kernel or in their bare loop
        from cosim.bench import floor
        run_floor = floor.run_bare if case["floor"] == "bare" else floor.run_floor
    except ImportError:  # 4a9d2cd: cosim/floor.py, a plain loop
        from cosim.floor import run_floor
    res = run_floor(run.system, run.stop_time, run.step)
else:
    res = runner.simulate(run, Path("."), engine="inprocess")
if case["save"]:
    np.savez(case["save"], time=res.time, **{c: res[c] for c in res.columns})
print(json.dumps({"wall_s": res.wall_time_s, "completed": bool(res.completed), "t_end": float(res.time[-1]),
                  "steps": len(res.time) - 1, "fmus": fmus.__file__, "cosim": cosim.__file__}))
"""


def child(tree: Path, case: dict) -> dict:
    """One run in a fresh process, with the fmus/ and cosim/ of ``tree`` first on the path."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(tree)}
    argv = [sys.executable, "-c", CHILD, json.dumps(case)]
    out = subprocess.run(argv, env=env, capture_output=True, text=True, cwd=tree)  # -c puts cwd first on sys.path
    if out.returncode:
        raise SystemExit(f"child in {tree} failed:\n{out.stderr}")
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    if not doc["fmus"].startswith(str(tree)) or not doc["cosim"].startswith(str(tree)):
        raise SystemExit(f"child in {tree} imported {doc['fmus']} and {doc['cosim']}")
    return doc


def distance(old: Path, new: Path) -> tuple[float, str, int, int]:
    """max over signals of max |new - old| / range(old) on the common steps; the worst signal; both lengths."""
    a, b = np.load(old), np.load(new)
    n = min(len(a["time"]), len(b["time"]))
    worst, name = 0.0, ""
    v_old = speed({c: a[c][:n] for c in ("plant.vx", "plant.vz")})
    for c in a.files:
        if c == "time" or c not in b.files:
            continue
        x, y = a[c][:n], b[c][:n]
        scale = max(float(np.ptp(x)), FLOOR)
        d = deviation(c, x, y, scale, v_old)
        if not d <= worst:
            worst, name = d, c
    return worst, name, len(a["time"]), len(b["time"])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--commit", default=BASELINE, help=f"revision to compare against (default: {BASELINE})")
    p.add_argument("--runs", type=int, default=3, help="runs per tree and case (default: 3)")
    p.add_argument("--cases", default="va5,va1,vb1", help=f"comma-separated, of {', '.join(CASES)}")
    p.add_argument("--stop-time", type=float, default=None, help="override every case's stop time [s]")
    p.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="what the loop's time is: wall-clock (default) or the child's CPU time (steadier on a busy machine)",
    )
    p.add_argument(
        "--floor",
        choices=("bare", "kernel"),
        default="bare",
        help="this tree's floor for va5/va1: the units' bare loop (default, like the old plain loop) or the kernel",
    )
    args = p.parse_args(argv)
    names = [c for c in args.cases.split(",") if c]
    unknown = [c for c in names if c not in CASES]
    if unknown:
        p.error(f"--cases: unknown {', '.join(unknown)}; allowed: {', '.join(CASES)}")
    with tempfile.TemporaryDirectory(prefix="speedup_") as tmp:
        base = extract(args.commit, Path(tmp) / "baseline")
        trees = {args.commit: base, "work tree": ROOT}
        runs: dict[tuple[str, str], list[dict]] = {(c, k): [] for c in names for k in trees}
        for r in range(args.runs):
            for name in names:
                scenario, law, step, stop, engine, diagnostic = CASES[name]
                order = list(trees) if r % 2 == 0 else list(trees)[::-1]
                for label in order:
                    save = str(Path(tmp) / f"{name}-{label.replace(' ', '_')}.npz") if r == 0 else ""
                    case = dict(
                        scenario=scenario,
                        law=law,
                        step=step,
                        stop=args.stop_time or stop,
                        engine=engine,
                        diagnostic=diagnostic,
                        save=save,
                        clock=args.clock,
                        floor=args.floor,
                    )
                    runs[(name, label)].append(child(trees[label], case))
        print(
            f"model code of {args.commit} against the work tree; {args.runs} interleaved runs each, medians "
            f"({args.clock} time of the loop)"
        )
        for name in names:
            scenario, law, step, *_ = CASES[name]
            med = {}
            for label in trees:
                rs = runs[(name, label)]
                med[label] = statistics.median(r["wall_s"] / max(r["steps"], 1) for r in rs)
                walls = ", ".join(f"{r['wall_s']:.2f}" for r in rs)
                end = rs[0]["t_end"]
                print(f"  {name:<9} {label:<10}: {1e6 * med[label]:8.1f} us/step  (walls {walls} s; t_end {end:g} s)")
            worst, signal, n_old, n_new = distance(*(Path(tmp) / f"{name}-{k.replace(' ', '_')}.npz" for k in trees))
            steps = "same steps" if n_old == n_new else f"{n_old - 1} vs {n_new - 1} steps"
            print(
                f"  {name:<9} speed-up {med[args.commit] / med['work tree']:.2f}x; trajectories: max |new - old| / "
                f"range {worst:.2g} ({signal}; {steps})"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
