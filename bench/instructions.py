"""Instructions per step, counted by callgrind: the FMI overhead of the master measured without the machine's noise.

``python bench/instructions.py [--fmus DIR] [--step 0.001] [--steps 100] [--jobs 2] [--json FILE]``

Wall times on this 2-core machine move by 10-30 % from run to run, which hides differences of 50 us in 500.
``valgrind --tool=callgrind`` counts the instructions a process executes: the same count for the same code and
inputs whatever else the machine does. Each case runs in a child process under callgrind, from this work tree,
with ``PYTHONHASHSEED=0``; the child calls ``os.getppid()`` (callgrind ``--dump-before=getppid``) at step
:data:`FIRST` and at the last step of the run (the kernel's progress callback), so the second dump holds the
instructions of exactly those steps of the loop: imports, design, load and initialization are outside it.

Cases, Sec V.A (state tracking, mrac-pp, reproduction preset), Gauss-Seidel, on the same kernel:

- ``floor``: the models' own code as kernel units (:func:`cosim.bench.floor.floor_kernel`: no adapter, no FMI);
- ``inprocess``: the FMUs' slave classes in process (:mod:`cosim.loop.inprocess`: the adapters, no FMI);
- ``master``: the built FMUs through FMI (:class:`cosim.core.master.Master`).

and the FMI floor: for the loop's port counts (:func:`cosim.bench.fmi_cost.loop_ports`) the empty FMUs of
:mod:`cosim.bench.fmi_cost` (``pythonfmu``, ``bare``, ``adapter``), each driven through ctypes as
:mod:`cosim.core.fmi` drives it (fmi2SetReal of the connected inputs, fmi2DoStep, fmi2GetReal of the outputs),
:data:`FLOOR_CALLS` steps counted the same way. Prints instructions per step and the differences:
master - floor (everything FMI costs this loop: adapters and transport), master - inprocess (the transport: the
issue's "through the FMUs against in-process") and inprocess - floor (the adapters), each against the empty
pythonfmu FMUs' calls. An instruction is not a nanosecond (cache misses, branches), but on the same interpreter
the ratios of counts follow the ratios of times; ``tailsitter bench`` gives the times.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.bench import fmus_or_build  # noqa: E402

#: The first counted step: steps before it (first calls, caches filled) are not counted.
FIRST = 5
#: Steps of the empty FMUs counted per FMU.
FLOOR_CALLS = 200
LOOP_CASES = ("floor", "inprocess", "master")
KINDS = ("pythonfmu", "bare", "adapter")
#: Instructions below which a part is a mark's (between two getppid calls in a row: 700-900 seen).
EMPTY = 5_000

LOOP_CHILD = """
import os, sys
from pathlib import Path
from cosim import runner
case, step, steps, fmus = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
stop = step * (steps + FIRST)
run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=stop, step=step)
if case == "floor":
    from cosim.bench.floor import floor_kernel
    kernel = floor_kernel(run.system)
elif case == "inprocess":
    from cosim.loop.inprocess import InProcessMaster
    kernel = InProcessMaster(run.system)
else:
    from cosim.core.master import Master
    kernel = Master(run.system, Path(fmus))
def mark(k, n):
    if k == FIRST or k == n:
        os.getppid(), os.getppid()  # a mark: two dumps with nothing between (callgrind --dump-before=getppid)
with kernel:
    res = kernel.run(stop, step, progress=mark)
assert res.completed, res.stop_reason
assert len(res.time) - 1 == steps + FIRST, len(res.time)
"""

FLOOR_CHILD = """
import ctypes, json, os, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path, work, calls = sys.argv[1], sys.argv[2], int(sys.argv[3])
md = read_model_description(path)
real = [v for v in md.modelVariables if v.type == "Real"]
ins = [v.valueReference for v in real if v.causality == "input"]
outs = [v.valueReference for v in real if v.causality == "output"]
ident = md.coSimulation.modelIdentifier
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, unzipdir=work), modelIdentifier=ident, instanceName="floor")
fmu.instantiate(); fmu.setupExperiment(startTime=0.0); fmu.enterInitializationMode(); fmu.exitInitializationMode()
raw, c = fmu._functions, fmu.component
do_step, get_real, set_real = raw["fmi2DoStep"], raw["fmi2GetReal"], raw["fmi2SetReal"]
in_vr, out_vr = (ctypes.c_uint * len(ins))(*ins), (ctypes.c_uint * len(outs))(*outs)
in_buf, out_buf = (ctypes.c_double * len(ins))(*[0.1] * len(ins)), (ctypes.c_double * len(outs))()
n_in, n_out = len(ins), len(outs)
def one():
    if n_in:
        set_real(c, in_vr, n_in, in_buf)
    do_step(c, 0.0, 0.001, 1)
    get_real(c, out_vr, n_out, out_buf)
for _ in range(FIRST):
    one()
os.getppid(), os.getppid()
for _ in range(calls):
    one()
os.getppid(), os.getppid()
fmu.terminate(); fmu.freeInstance()
"""


def _count(script: str, args: list[str], out: Path) -> int:
    """Run ``script`` under callgrind in ROOT; the instructions between its two marks.

    A mark is two ``os.getppid()`` calls in a row: callgrind dumps before each, so a mark leaves a part with
    (almost) nothing in it, and the part between the two marks' empty parts is what was measured. Anything
    else in the process that calls getppid (an import that runs ldconfig does) only adds parts before it.
    """
    env = {**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    code = f"FIRST = {FIRST}\n" + script
    cmd = ["valgrind", "--tool=callgrind", "--dump-before=getppid", f"--callgrind-out-file={out}",
           sys.executable, "-c", code, *args]  # fmt: skip
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["?"])[-1]
        raise RuntimeError(f"callgrind child {args[:1]} failed (rc {proc.returncode}): {tail}")
    parts = []
    k = 1
    while (part := Path(f"{out}.{k}")).exists():
        parts.append(next(int(x.split()[1]) for x in part.read_text().splitlines() if x.startswith("totals:")))
        k += 1
    around = [i + 1 for i in range(len(parts) - 2) if parts[i] < EMPTY > parts[i + 2] and parts[i + 1] >= EMPTY]
    if len(around) != 1:
        raise RuntimeError(f"callgrind child {args[:1]}: parts {parts} do not show two marks around one part")
    return parts[around[0]]


def count_loops(
    fmu_dir: Path, step: float, steps: int, work: Path, jobs: int, cases: tuple[str, ...] = LOOP_CASES
) -> dict[str, float]:
    """Instructions per step of each loop case (:data:`LOOP_CASES`)."""

    def one(case: str) -> tuple[str, float]:
        n = _count(LOOP_CHILD, [case, repr(step), str(steps), str(fmu_dir)], work / f"{case}.cg")
        return case, n / steps

    with ThreadPoolExecutor(jobs) as pool:
        return dict(pool.map(one, cases))


def count_floor(fmu_dir: Path, work: Path, jobs: int) -> dict:
    """Per kind of empty FMU: instructions per step of the loop's calls, per component and summed."""
    from cosim import runner
    from cosim.bench.fmi_cost import build, loop_ports

    loop = loop_ports(runner.prepare(scenario="state-tracking", law="mrac-pp").system, fmu_dir)
    paths = {
        (kind, name): build(kind, c["fmu"], tuple(c["inputs"]), tuple(c["outputs"]), work / kind / name)
        for kind in KINDS
        for name, c in loop.items()
    }

    def one(key: tuple[str, str]) -> tuple[tuple[str, str], float]:
        kind, name = key
        args = [str(paths[key]), str(work / f"x_{kind}_{name}"), str(FLOOR_CALLS)]
        return key, _count(FLOOR_CHILD, args, work / f"floor_{kind}_{name}.cg") / FLOOR_CALLS

    with ThreadPoolExecutor(jobs) as pool:
        counted = dict(pool.map(one, paths))
    per = {kind: {name: counted[(kind, name)] for name in loop} for kind in KINDS}
    return {"components": loop, "per_component": per, "per_step": {k: sum(v.values()) for k, v in per.items()}}


def report(loops: dict[str, float], floor: dict, step: float, steps: int) -> str:
    """The printed table."""
    empty = floor["per_step"]["pythonfmu"]
    lines = [f"Sec V.A, mrac-pp, h = {step:g} s: instructions per step (callgrind), steps {FIRST + 1}-{FIRST + steps}"]
    for case in loops:
        lines.append(f"  {case:<10} {loops[case] / 1e3:10.1f} k")
    calls = sum(c["calls"] for c in floor["components"].values())
    lines.append(f"empty FMUs at the loop's port counts, {calls} FMI calls per step:")
    for kind in KINDS:
        lines.append(f"  {kind:<10} {floor['per_step'][kind] / 1e3:10.1f} k")
    for label, a, b in (
        ("master - floor (adapters + transport)", "master", "floor"),
        ("master - inprocess (transport)", "master", "inprocess"),
        ("inprocess - floor (adapters)", "inprocess", "floor"),
    ):
        if a not in loops or b not in loops:
            continue
        d = loops[a] - loops[b]
        lines.append(f"{label:<40} {d / 1e3:8.1f} k = {d / empty:5.2f} x the empty pythonfmu FMUs' calls")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fmus", type=Path, default=None, help="folder of built FMUs (default: build this work tree's)")
    p.add_argument("--step", type=float, default=0.001, help="communication step [s] (default 0.001)")
    p.add_argument("--steps", type=int, default=100, help="steps counted (default 100)")
    p.add_argument("--jobs", type=int, default=2, help="children under callgrind at once (default 2)")
    p.add_argument("--cases", default=",".join(LOOP_CASES), help="loop cases, comma-separated (default: all)")
    p.add_argument("--no-floor", action="store_true", help="skip the empty FMUs")
    p.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = p.parse_args(argv)
    if subprocess.run(["valgrind", "--version"], capture_output=True).returncode != 0:
        print("bench/instructions.py: valgrind is not installed (apt-get install valgrind)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="instructions_") as tmp:
        work = Path(tmp)
        fmu_dir = fmus_or_build(args.fmus, work).resolve()
        cases = tuple(c for c in args.cases.split(",") if c)
        unknown = sorted(set(cases) - set(LOOP_CASES))
        if unknown:
            p.error(f"--cases: {', '.join(unknown)} not among {', '.join(LOOP_CASES)}")
        loops = count_loops(fmu_dir, args.step, args.steps, work, args.jobs, cases)
        floor = (
            {"per_step": {k: float("nan") for k in KINDS}, "components": {}}
            if args.no_floor
            else (count_floor(fmu_dir, work, args.jobs))
        )
    print(report(loops, floor, args.step, args.steps))
    if args.json:
        doc = {"step": args.step, "steps": args.steps, "first": FIRST, "loops": loops, "fmi_floor": floor}
        args.json.write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
