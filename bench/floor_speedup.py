"""The floor's own speed-up: the model code of another commit against this work tree's, interleaved.

``python bench/floor_speedup.py [--commit REV] [--stop-time 50] [--runs 3]`` extracts ``fmus/`` of REV
(default: the commit before the speed-ups) with ``git archive`` into a temporary folder and times
:func:`cosim.floor.run_floor` on Sec V.A in child processes, alternating the two model codes; each child
reports the loop's own wall time (imports excluded). Prints the medians and their ratio, and checks that
both codes fly the same trajectory (to the bit: the speed-ups only share and reorder nothing).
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

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import hashlib, json, sys
from cosim.bench.floor import run_floor
from cosim.loop.systems import closed_loop
import fmus
system = closed_loop().with_parameters(json.loads(sys.argv[1]))
res = run_floor(system, {stop}, {step})
digest = hashlib.sha256(b"".join(res[c].tobytes() for c in res.columns)).hexdigest()
print(json.dumps({{"wall_s": res.wall_time_s, "completed": res.completed, "sha256": digest, "fmus": fmus.__file__}}))
"""


def child(code_dir: Path | None, stop: float, step: float, parameters: dict) -> dict:
    """One floor run in a fresh process, with the model code of ``code_dir`` (None: this work tree)."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    if code_dir is not None:  # its fmus/ first on the path; cosim (the floor) from this work tree
        env["PYTHONPATH"] = os.pathsep.join([str(code_dir), str(ROOT)])
    code = CHILD.format(stop=stop, step=step)
    cwd = code_dir or ROOT  # python -c puts the current folder first on sys.path
    argv = [sys.executable, "-c", code, json.dumps(parameters)]
    out = subprocess.run(argv, env=env, capture_output=True, text=True, cwd=cwd)
    if out.returncode:
        raise SystemExit(out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--commit", default="668e9a6", help="revision of the first measurement (default: 668e9a6)")
    p.add_argument("--stop-time", type=float, default=50.0)
    p.add_argument("--runs", type=int, default=3)
    args = p.parse_args()
    from cosim import runner

    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=args.stop_time)
    flat = {f"{c}.{k}": v for c, values in run.system.parameters.items() for k, v in values.items()}
    with tempfile.TemporaryDirectory(prefix="floor_baseline_") as tmp:
        git = ["git", "-C", str(ROOT), "archive", args.commit, "fmus"]
        archive = subprocess.run(git, capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
        runs: dict[str, list[dict]] = {args.commit: [], "work tree": []}
        for _ in range(args.runs):
            runs[args.commit].append(child(Path(tmp), run.stop_time, run.step, flat))
            runs["work tree"].append(child(None, run.stop_time, run.step, flat))
    med = {k: statistics.median(r["wall_s"] for r in v) for k, v in runs.items()}
    same = {r["sha256"] for v in runs.values() for r in v}
    for k, v in runs.items():
        walls = ", ".join(f"{r['wall_s']:.3f}" for r in v)
        print(f"floor, model code of {k:<10}: median {med[k]:.3f} s over {args.runs} runs ({walls}); {v[0]['fmus']}")
    print(f"speed-up of the floor: {med[args.commit] / med['work tree']:.2f}x ({args.stop_time:g} s of Sec V.A)")
    print("trajectories: identical to the bit" if len(same) == 1 else f"trajectories DIFFER ({len(same)} digests)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
