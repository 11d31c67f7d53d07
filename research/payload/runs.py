"""Flights of the payload study, one per call, kept in research/payload/out/ and summarized in runs.jsonl.

python research/payload/runs.py LABEL [--mass F] [--inertia F] [--step H] [--stop T] [--full-thrust] [NAME=VAL ...]

F: the plant's true m (I_y) as a factor of the controller's 2 kg (0.08 kg.m2); NAME=VALUE: controller
parameters on top of the reproduction preset (the payload extension: K_P_inner=36 K_D_inner=4.8);
--full-thrust: cases 4/5 of (63)/(64) read 'full'. Writes out/LABEL.npz (columns every 10 ms), out/LABEL.json
(controller snapshots every 0.5 s from 20 s to 40 s, for the frozen-gain linearization) and one JSON line in
runs.jsonl. A 50 s flight at 1 ms: 15-40 s here.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from flight import HERE, fly, preset_values, summary

from fmus.allocator.allocation import FULL, MOMENT_ONLY

SNAPSHOTS = tuple(round(20.0 + 0.5 * i, 6) for i in range(41))
OUT = HERE / "out"


def run(
    label: str,
    mass: float = 1.0,
    inertia: float = 1.0,
    h: float = 1e-3,
    stop: float = 50.0,
    full_thrust: bool = False,
    sets: dict[str, float | str] | None = None,
    save: bool = True,
) -> dict:
    """One flight; returns its summary row (also appended to runs.jsonl when ``save``)."""
    values = preset_values()
    values.update(sets or {})
    t0 = time.time()
    f = fly(
        values,
        {"m": 2.0 * mass, "I_y": 0.08 * inertia},
        stop=stop,
        h=h,
        snapshot_times=SNAPSHOTS,
        large_error_thrust=FULL if full_thrust else MOMENT_ONLY,
    )
    row = {
        "label": label,
        "mass": mass,
        "inertia": inertia,
        "step": h,
        "full_thrust": full_thrust,
        "sets": sets or {},
        **summary(f),
        "wall_s": round(time.time() - t0, 1),
    }
    if save:
        OUT.mkdir(exist_ok=True)
        np.savez_compressed(OUT / f"{label}.npz", **f.columns)
        (OUT / f"{label}.json").write_text(json.dumps({str(k): v for k, v in f.snapshots.items()}))
        with open(HERE / "runs.jsonl", "a") as fh:
            fh.write(json.dumps(row) + "\n")
    return row


def _value(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("label")
    ap.add_argument("--mass", type=float, default=1.0)
    ap.add_argument("--inertia", type=float, default=1.0)
    ap.add_argument("--step", type=float, default=1e-3)
    ap.add_argument("--stop", type=float, default=50.0)
    ap.add_argument("--full-thrust", action="store_true")
    ap.add_argument("sets", nargs="*")
    a = ap.parse_intermixed_args()
    sets = {k: _value(v) for k, v in (s.split("=", 1) for s in a.sets)}
    print(json.dumps(run(a.label, a.mass, a.inertia, a.step, a.stop, a.full_thrust, sets)), flush=True)


if __name__ == "__main__":
    main()
