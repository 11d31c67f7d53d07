"""What pythonfmu itself costs per FMI call, and what the project's adapter adds, through ctypes as the master calls.

``python bench/pythonfmu_floor.py [--fmus DIR] [--calls 2000] [--repeats 5] [--json out.json]`` builds, for the
port counts the master exchanges with each FMU of the Sec V.A loop (the connected Real inputs it writes, the
Real outputs it reads), FMUs whose models do nothing, of the three kinds of :mod:`cosim.bench.fmi_cost`
(``pythonfmu``, ``bare``, ``adapter``), and prints microseconds per call (median of ``--repeats`` batches of
``--calls`` calls) and their sum over one step of the loop. ``tailsitter bench`` reports the ``pythonfmu`` kind
next to the master's FMI overhead.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim import runner  # noqa: E402
from cosim.bench import fmus_or_build  # noqa: E402
from cosim.bench.fmi_cost import fmi_floor  # noqa: E402

KINDS = ("pythonfmu", "bare", "adapter")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fmus", type=Path, default=None, help="folder of built FMUs (default: build this work tree's)")
    p.add_argument("--calls", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = p.parse_args(argv)
    run = runner.prepare(scenario="state-tracking", law="mrac-pp")
    with tempfile.TemporaryDirectory(prefix="pythonfmu_floor_") as tmp:
        work = Path(tmp)
        fmu_dir = fmus_or_build(args.fmus, work)
        doc = fmi_floor(run.system, fmu_dir, work / "floor", KINDS, args.calls, args.repeats)
    print(
        f"us per call, median of {args.repeats} x {args.calls} calls "
        "(fmi2SetReal of the connected inputs, fmi2GetReal of the outputs)"
    )
    print(f"{'ports of':<16} {'in':>3} {'out':>3}  {'FMU':<10} {'SetReal':>8} {'DoStep':>8} {'GetReal':>8}")
    for kind, rows in doc["per_call_us"].items():
        for name, r in rows.items():
            print(
                f"{doc['components'][name]['fmu']:<16} {int(r['n_in']):>3} {int(r['n_out']):>3}  {kind:<10} "
                f"{r['set_real']:>8.2f} {r['do_step']:>8.2f} {r['get_real']:>8.2f}"
            )
    print(f"one step of the loop ({doc['calls_per_step']} FMI calls: no fmi2SetReal to an FMU without inputs):")
    for kind, us in doc["per_step_us"].items():
        print(f"  {kind:<10} {us:8.1f} us")
    if args.json:
        args.json.write_text(json.dumps(doc, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
