"""Reference trajectories of a commit's model code (tests/test_baseline_trajectories.py reads 7d95a65's).

``python bench/baseline_trajectories.py [--commit 4a9d2cd] [--out tests/data/baseline_<commit>.npz]`` extracts
``fmus/`` and ``cosim/`` of the commit with ``git archive`` and runs, in child processes with that tree first on
the path (its own floor and in-process engine, end to end):

- ``va5``: Sec V.A, mrac-pp, reproduction preset, 0-50 s at h = 5 ms (the floor);
- ``vb1``: Sec V.B, mrac-pp-output, reproduction preset, h = 1 ms, to where the controller stops it (11.51 s);
- ``vbi``: the same with ``--diagnostic ideal-actuation``, 0-20 s (the 95 s run is bench/floor_speedup.py's
  ``vb1-ideal`` case: minutes of the old code, too long for the suite);
- ``parts``: the plant's RK4 step (thrust and direct forces), the allocation (62)-(64), the reference
  trajectories and the estimated aerodynamics at fixed random inputs, whose arithmetic did not change.

The output-tracking runs are given today's shipped M~ (fmus/controller/published_designs.json) as the M_tilde[i,j]
parameters: the commit solved the LMI (33) at initialization, whose optimal M~ is not unique and depends on
the solver build (:mod:`fmus.controller.published`), so the baseline takes the M~ the presets now ship.

It stores, per run, every recorded signal at every ``--every``-th step and at the last 20 steps (where a stopped
run ends), with each signal's range (max - min over the whole run) and the run's length and stop reason; for
``parts``, every output. A few hundred kB.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "4a9d2cd"
OUT = ROOT / "tests" / "data" / f"baseline_{BASELINE}.npz"  # --out names another file

#: Run name -> (scenario, law, step [s], stop time [s], engine, diagnostic, keep every n-th step).
RUNS = {
    "va5": ("state-tracking", "mrac-pp", 0.005, 50.0, "floor", None, 25),
    "vb1": ("output-tracking", "mrac-pp-output", 0.001, 95.0, "inprocess", None, 100),
    "vbi": ("output-tracking", "mrac-pp-output", 0.001, 20.0, "inprocess", "ideal-actuation", 200),
}

RUN_CHILD = """
import json, sys
from pathlib import Path
import numpy as np
from cosim import runner
case = json.loads(sys.argv[1])
run = runner.prepare(scenario=case["scenario"], law=case["law"], stop_time=case["stop"], step=case["step"],
                     diagnostic=case["diagnostic"], sets=case["sets"])
if case["engine"] == "floor":
    try:  # a tree after issue #11: the floor units on the kernel
        from cosim.bench.floor import run_floor
    except ImportError:  # 4a9d2cd: cosim/floor.py
        from cosim.floor import run_floor
    res = run_floor(run.system, run.stop_time, run.step)
else:
    res = runner.simulate(run, Path("."), engine="inprocess")
np.savez(case["out"], time=res.time, **{c: res[c] for c in res.columns})
print(json.dumps({"completed": bool(res.completed), "reason": res.stop_reason}))
"""

#: Smallest range a signal is measured against (SI units): a signal that stays within 1e-12 of a constant
#: (e_q at hover, say: +-3e-16) holds only round-off, which any change of the order of operations moves.
FLOOR = 1e-12

#: Signals that are angles of the velocity (alpha = atan2(zdot, xdot), gamma = theta - alpha): compared on the
#: circle (+pi and -pi are one direction; alpha jumps by 2 pi with xdot < 0: docs/design.md section 13), and
#: only where the speed is above :data:`FLOOR`: at hover the velocity is round-off (1e-32 m/s) and its direction
#: none.
ANGLES = frozenset({"plant.alpha", "plant.gamma"})


def speed(signals: Mapping[str, np.ndarray]) -> np.ndarray:
    """|v| = sqrt(xdot^2 + zdot^2) of the plant, per row: where :data:`ANGLES` are defined."""
    return np.hypot(signals["plant.vx"], signals["plant.vz"])


def deviation(name: str, old: np.ndarray, new: np.ndarray, scale: float, v_old: np.ndarray) -> float:
    """max |new - old| / scale of signal ``name``; an angle of :data:`ANGLES` on the circle where ``v_old`` > FLOOR."""
    d = np.asarray(new, dtype=float) - np.asarray(old, dtype=float)
    if name in ANGLES:
        d = np.where(v_old > FLOOR, np.remainder(d + np.pi, 2.0 * np.pi) - np.pi, 0.0)
    return float(np.max(np.abs(d))) / scale


#: Inputs of the unchanged parts: fixed by a seed, so the test regenerates them.
SEED = 12
PARTS_CHILD = """
import sys
import numpy as np
from fmus.allocator.allocation import allocate
from fmus.controller.baseline import aero_angles, estimated_aero
from fmus.plant.dynamics import PlantParameters, aero, step, step_forces
from fmus.reference.trajectories import make_trajectory
rng = np.random.default_rng(int(sys.argv[2]))
S, T, F = rng.normal(0, 2, (200, 6)), rng.uniform(0, 20, (200, 2)), rng.normal(0, 10, (200, 3))
p = PlantParameters.table2()
out = {
    "plant_step_1ms": [step(s, *t, p, 0.001, 1e-3) for s, t in zip(S, T)],
    "plant_step_5ms": [step(s, *t, p, 0.005, 1e-3) for s, t in zip(S, T)],
    "plant_forces_1ms": [step_forces(s, *f, p, 0.001, 1e-3) for s, f in zip(S, F)],
    "plant_aero": [tuple(aero(s, p)) for s in S],
    "allocation": [allocate(f[0], f[1], f[2] / 10, 1.5 + s[0] / 10, 1.5 + s[1] / 10, 0.5, 0.3) for s, f in zip(S, F)],
    "estimated_aero": [(a.L_hat, a.D_hat, a.M_hat) for a in (estimated_aero(aero_angles(s[2], s[3], s[4]), 1.0,
                                                                            0.5, 0.5, 0.01, 0.037, 0.08, 0.106,
                                                                            0.02, 0.0) for s in S)],
}
times = np.linspace(-1.0, 95.0, 3001)
for name in ("state-tracking", "state-tracking-continuous", "state-tracking-c1", "output-tracking"):
    out["trajectory_" + name] = [tuple(make_trajectory(name)(t)) for t in times]
np.savez(sys.argv[1], **{k: np.array(v, dtype=float) for k, v in out.items()})
"""


def shipped_m_tilde(preset: str = "reproduction") -> dict[str, str]:
    """``--set`` assignments that give the controller the shipped M~ of ``preset``'s output-tracking design."""
    sys.path.insert(0, str(ROOT))
    from fmus.controller import published

    (entry,) = [d for d in published.load() if preset in d.name.partition("/")[2].split("+")]
    sets = {"controller.M_tilde_source": "parameter"}
    for i, row in enumerate(entry.M, 1):
        sets.update({f"controller.M_tilde[{i},{j}]": repr(float(v)) for j, v in enumerate(row, 1)})
    return sets


def child(tree: Path, code: str, *args: str) -> str:
    """Run ``code`` in a fresh process with ``tree`` first on the path; its stdout."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True, cwd=tree)
    if out.returncode:
        raise SystemExit(f"child in {tree} failed:\n{out.stderr}")
    return out.stdout


def extract(commit: str, tree: Path) -> Path:
    """``fmus/`` and ``cosim/`` of ``commit`` (git archive) into a new folder ``tree``; returns it."""
    tree.mkdir()
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", commit, "fmus", "cosim"], capture_output=True, check=True
    )
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive.stdout, check=True)
    return tree


def keep(n: int, every: int) -> np.ndarray:
    """Indices of the stored steps: every ``every``-th and the last 20."""
    return np.union1d(np.arange(0, n, every), np.arange(max(0, n - 20), n))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--commit", default=BASELINE)
    p.add_argument("--out", type=Path, default=OUT)
    args = p.parse_args(argv)
    store: dict[str, np.ndarray] = {}
    meta: dict[str, object] = {"commit": args.commit, "runs": {}, "seed": SEED}
    with tempfile.TemporaryDirectory(prefix="baseline_") as tmp:
        tree = extract(args.commit, Path(tmp) / "tree")
        for name, (scenario, law, step, stop, engine, diagnostic, every) in RUNS.items():
            path = Path(tmp) / f"{name}.npz"
            sets = shipped_m_tilde() if scenario == "output-tracking" else {}
            case = dict(
                scenario=scenario,
                law=law,
                step=step,
                stop=stop,
                engine=engine,
                diagnostic=diagnostic,
                out=str(path),
                sets=sets,
            )
            status = json.loads(child(tree, RUN_CHILD, json.dumps(case)).strip().splitlines()[-1])
            data = np.load(path)
            n = len(data["time"])
            rows = keep(n, every)
            columns = [c for c in data.files if c != "time"]
            store[f"{name}/rows"] = rows
            store[f"{name}/time"] = data["time"][rows]
            for c in columns:
                store[f"{name}/{c}"] = data[c][rows]
                store[f"{name}/range/{c}"] = np.array(float(np.ptp(data[c])))
            case = case | {"out": None, "sets": "shipped M~" if sets else {}}
            meta["runs"][name] = {"steps": n - 1, "columns": columns, **status, "case": case}
        parts = Path(tmp) / "parts.npz"
        child(tree, PARTS_CHILD, str(parts), str(SEED))
        for k, v in np.load(parts).items():
            store[f"parts/{k}"] = v
    store["meta"] = np.array(json.dumps(meta))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, **store)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1024:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
