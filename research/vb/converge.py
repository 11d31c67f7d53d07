"""Step convergence of the extended preset, in-process: one run per step, metrics appended to campaign.jsonl.

python research/vb/converge.py LAW STOP STEP [STEP ...]   (label conv_<law>_<stop>_<step>; progress on stderr)

The metrics are those of the compare report (cosim.runner.run_metrics: e~ in R^9 for the output laws), so
that runs of different steps over the same horizon can be set side by side (docs/output-tracking-extended.md,
section 6).
"""

import json
import sys
import time
from pathlib import Path

from cosim import runner

HERE = Path(__file__).parent
KEYS = ("bound_ratio_max", "L2_error", "L2_rms_error", "Linf_error", "peak_thrust", "first_violation_time")


def progress(n: int):  # noqa: ANN201 - the runner's progress protocol
    t0, every = time.time(), max(1, n // 20)

    def tick(i: int, _n: int) -> None:
        if i % every == 0:
            print(f"{i}/{n} steps, {time.time() - t0:.0f} s", file=sys.stderr, flush=True)

    return tick


def main(argv: list[str]) -> None:
    law, stop, steps = argv[0], float(argv[1]), [float(h) for h in argv[2:]]
    for h in steps:
        run = runner.prepare(scenario="output-tracking", law=law, preset="extended", stop_time=stop, step=h)
        t0 = time.time()
        res = runner.simulate(run, Path("dist"), engine="inprocess", progress=progress)
        m = runner.run_metrics(run, res)
        row = dict(
            label=f"conv_{law}_{stop:g}_{h:g}",
            preset="extended",
            law=law,
            step=h,
            stop=stop,
            without=[],
            sets={},
            t_end=float(res.time[-1]),
            completed=bool(res.completed),
            stop_reason=res.stop_reason,
            wall_s=time.time() - t0,
            **{k: m.get(k) for k in (*KEYS, "min_altitude")},
        )
        with open(HERE / "campaign.jsonl", "a") as f:
            f.write(json.dumps(row) + "\n")
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
