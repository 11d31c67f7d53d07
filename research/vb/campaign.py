"""One configuration of the V.B extension study, in-process, appended as a JSON line to research/vb/campaign.jsonl.

python research/vb/campaign.py LABEL PRESET LAW STOP STEP [--without NAME]... [NAME=VALUE]...

The numbers of docs/output-tracking-extended.md come from these lines.
"""

import json
import sys
import time
from pathlib import Path

import numpy as np

from cosim import runner
from cosim.paper.metrics import OUTPUT_ERROR_COLUMNS, compute_metrics

HERE = Path(__file__).parent


def main(argv: list[str]) -> None:
    label, preset, law, stop, step = argv[:5]
    rest = argv[5:]
    without = tuple(rest[i + 1] for i, a in enumerate(rest) if a == "--without")
    sets = dict(a.split("=", 1) for a in rest if "=" in a)
    run = runner.prepare(
        scenario="output-tracking",
        law=law,
        preset=preset,
        stop_time=float(stop),
        step=float(step),
        without=without,
        sets=sets,
    )
    t0 = time.time()
    res = runner.simulate(run, Path("dist"), engine="inprocess")
    wall = time.time() - t0
    m = compute_metrics(res, OUTPUT_ERROR_COLUMNS, step=run.step)
    row = dict(
        label=label,
        preset=preset,
        law=law,
        step=float(step),
        stop=float(stop),
        without=list(without),
        sets=sets,
        t_end=float(res.time[-1]),
        completed=bool(res.completed),
        stop_reason=res.stop_reason,
        wall_s=wall,
        **{
            k: m[k]
            for k in (
                "bound_ratio_max",
                "L2_error",
                "L2_rms_error",
                "Linf_error",
                "peak_thrust",
                "first_violation_time",
                "min_altitude",
            )
        },
    )
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    keep = [
        "plant.x",
        *runner.LAST_SECONDS_COLUMNS,
        "controller.x_ref",
        "controller.z_ref",
        "controller.theta_ref",
        *OUTPUT_ERROR_COLUMNS,
    ]
    stride = max(1, int(round(0.01 / float(step))))
    np.savez_compressed(
        out / f"camp_{label}.npz",
        time=res.time[::stride],
        **{k: np.asarray(res.columns[k])[::stride] for k in keep if k in res.columns},
    )
    with open(HERE / "campaign.jsonl", "a") as f:
        f.write(json.dumps(row) + "\n")
    print(json.dumps(row))


if __name__ == "__main__":
    main(sys.argv[1:])
