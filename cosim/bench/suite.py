"""The benchmark: our master against the floor (the models alone) and against three other engines.

Every case runs in turn, ``runs`` rounds, interleaved (round r starts at case r mod N), so that the noise of a
shared machine hits every case alike; the figures are the ratios of medians of one run. Each run has a fresh
child process of its own (:mod:`cosim.bench.isolate`; ``--same-process`` for all in this one): in one process
the peers' runs slowed the master's later ones.

Cases, on the same FMUs (built from this work tree unless ``fmus`` is given), the same step and horizon:

- ``floor``: :func:`cosim.bench.floor.run_floor`, the models' own code as kernel units;
- ``master-gs`` / ``master-jacobi``: :func:`cosim.core.master.simulate`, Gauss-Seidel and Jacobi;
- ``fmpy.ssp``: ``fmpy.ssp.simulate_ssp`` on the exported SSP (:func:`cosim.interop.engines.run_fmpy`);
- ``libcosim``: the SSP in libcosimpy, its own loop (``simulate_until``) and its buffered time-series observer
  on every output;
- ``ecos``: the SSP in ecospy, its own loop (``step``) and its CSV writer on every output.

Every wall time is end to end (load, instantiate, initialize, step, record, free), for every case alike.
Two loops run: Sec V.A (MRAC-PP, ``reproduction`` preset, h = 0.005 s) and the PD loop (PDController, the
printed (65)), on which fmpy.ssp completes (on V.A it refuses the first step: its inputs start at 0.0).
Scaling (10, 50, 200 s of V.A) and peak RSS run in child processes (:func:`child_run`), results in memory.
The FMI floor (:mod:`cosim.bench.fmi_cost`): FMUs that do nothing, built by pythonfmu at the V.A loop's port
counts, timed per call; their sum over one step's calls against the master's FMI overhead (master-gs minus
floor, per step), whose target is at most :data:`FMI_TARGET` times that.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from .. import runner
from ..core.master import simulate
from ..interop import engines
from ..interop.ssp import export_ssp
from . import fmus_or_build
from .cases import CASES, COUPLING, PEERS, WHAT, case_runners
from .floor import run_floor
from .fmi_cost import fmi_floor
from .isolate import LOOPS, isolated_runners, loop_run
from .peers import timed

SCALING = (10.0, 50.0, 200.0)
#: The master's FMI overhead per step may be at most this many times what its calls cost pythonfmu (issue #12).
FMI_TARGET = 1.2


def time_cases(runners: dict[str, Callable], runs: int, log: Callable[[str], None] = print) -> dict[str, dict]:
    """Run every case ``runs`` times, interleaved; per case its wall times and outcome."""
    names = list(runners)
    out: dict[str, dict] = {n: {"wall_s": []} for n in names}
    for r in range(runs):
        for i in range(len(names)):
            name = names[(r + i) % len(names)]
            res = timed(runners[name])  # an isolated runner brings its child's own clock
            wall = res.wall_s
            out[name]["wall_s"].append(wall)
            if res.loop_s is not None:
                out[name].setdefault("loop_s", []).append(res.loop_s)
            out[name].update(completed=res.completed, t_end=res.t_end, reason=res.reason)
            log(f"  round {r + 1}/{runs} {name:<14} {wall:8.3f} s  {res.reason[:90]}")
    return out


def summarize(cases: dict[str, dict], stop: float, step: float | None = None) -> dict:
    """Median, min, max, simulated seconds per wall second, microseconds per step and the ratios, per case."""
    for c in cases.values():
        w = c["wall_s"]
        c.update(median_s=statistics.median(w), min_s=min(w), max_s=max(w))
        c["sim_s_per_wall_s"] = c["t_end"] / c["median_s"] if c["median_s"] > 0 else None
        c["us_per_step"] = c["median_s"] / (stop / step) * 1e6 if c["completed"] and step else None
        loop = c.get("loop_s")  # the stepping loop alone (our engines): per step, and the rest of the run
        c["loop_us_per_step"] = (
            statistics.median(loop) / (stop / step) * 1e6 if loop and c["completed"] and step else None
        )
        c["setup_s"] = statistics.median([w - s for w, s in zip(c["wall_s"], loop, strict=True)]) if loop else None
    peers = [p for p in PEERS if p in cases and cases[p]["completed"]]
    fastest = min(peers, key=lambda p: cases[p]["median_s"]) if peers else None
    floor = cases["floor"]["median_s"] if "floor" in cases else None
    for c in cases.values():
        c["over_floor"] = c["median_s"] / floor if floor else None
        c["over_fastest_peer"] = c["median_s"] / cases[fastest]["median_s"] if fastest else None
    return {"stop_time": stop, "fastest_peer": fastest, "cases": cases}


def table(title: str, block: dict) -> str:
    """The printed table of one loop."""

    def f(v: float | None, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    head = f"{'case':<14} {'completed':<22} {'median s':>9} {'min s':>8} {'max s':>8} {'sim s/s':>8} {'us/step':>8} "
    lines = [title, head + f"{'/floor':>7} {'/fastest peer':>14} {'loop us/step':>13} {'setup s':>8}"]
    for name, c in block["cases"].items():
        done = "yes" if c["completed"] else f"no, at {c['t_end']:g} s"
        lines.append(
            f"{name:<14} {done:<22} {c['median_s']:>9.3f} {c['min_s']:>8.3f} {c['max_s']:>8.3f} "
            f"{f(c['sim_s_per_wall_s'], '.2f'):>8} {f(c.get('us_per_step'), '.1f'):>8} {f(c['over_floor'], '.3f'):>7} "
            f"{f(c['over_fastest_peer'], '.3f'):>14} {f(c.get('loop_us_per_step'), '.1f'):>13} "
            f"{f(c.get('setup_s'), '.3f'):>8}"
        )
    lines.append(f"fastest completed peer: {block['fastest_peer']}")
    for name, c in block["cases"].items():
        if not c["completed"]:
            lines.append(f"  {name}: {c['reason']}")
    return "\n".join(lines)


def child_run(case: str, stop: float, fmu_dir: str) -> dict:
    """One V.A run in this process (a child of :func:`scaling`): wall time and outcome."""
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=stop)
    t0 = time.perf_counter()
    if case == "floor":
        res = run_floor(run.system, stop, run.step)
    else:
        res = simulate(run.system, fmu_dir, stop, run.step, coupling=COUPLING[case])
    wall = time.perf_counter() - t0
    hwm = _vm_hwm_mib()
    return {"wall_s": wall, "completed": res.completed, "t_end": float(res.time[-1]), "rows": len(res.time), **hwm}


def _vm_hwm_mib() -> dict:
    """This process's peak RSS (VmHWM of /proc/self/status, per address space: reset at exec) [MiB]."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return {"peak_rss_mib": int(line.split()[1]) / 1024.0}
    except OSError:
        pass
    return {}


def scaling(fmu_dir: Path, cases: tuple[str, ...] = ("floor", "master-gs"), stops: tuple[float, ...] = SCALING) -> list:
    """Wall time and peak RSS of one run per (case, horizon), each in a fresh child process."""
    out = []
    for case in cases:
        for stop in stops:
            cmd = [sys.executable, "-m", "cosim.bench", "--child", case, repr(stop), str(fmu_dir)]
            env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, env=env, text=True)
            stdout = proc.stdout.read() if proc.stdout else ""
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
            row = json.loads(stdout.strip().splitlines()[-1]) if proc.returncode == 0 else {"error": proc.returncode}
            # wait4's ru_maxrss would do on most systems, but Linux carries the parent's high-water mark across
            # fork + exec into it (about the size of this benchmark process): VmHWM of the child is its own.
            row.update(case=case, stop_time=stop, wait4_maxrss_mib=usage.ru_maxrss / 1024.0)
            if "wall_s" in row:
                row["wall_s_per_sim_s"] = row["wall_s"] / stop
            out.append(row)
    return out


SCALING_NOTE = (
    "Sec V.A under the reproduction preset runs on past 50 s: the reference holds (x, z) = (110, 0) m from 45 s on "
    "and the vehicle hovers there (200 s: completed, e^T M e <= 2.4 % of its bound), so 200 s is the preset itself. "
    "One run per row, each in a fresh child process (wall time of the run inside it; peak RSS of the child: its "
    "VmHWM); the master keeps its results in memory (a preallocated array of every output), not streamed."
)


def scaling_table(rows: list) -> str:
    lines = ["Scaling: " + SCALING_NOTE]
    lines.append(f"{'case':<10} {'sim s':>6} {'wall s':>8} {'wall/sim':>9} {'peak RSS MiB':>13}  completed")
    for r in rows:
        lines.append(
            f"{r['case']:<10} {r['stop_time']:>6g} {r.get('wall_s', float('nan')):>8.3f} "
            f"{r.get('wall_s_per_sim_s', float('nan')):>9.4f} {r['peak_rss_mib']:>13.1f}  {r.get('completed')}"
        )
    return "\n".join(lines)


def benchmark(
    fmu_dir: Path | None = None,
    runs: int = 5,
    stop_time: float | None = None,
    with_scaling: bool = True,
    log: Callable[[str], None] = print,
    with_fmi_floor: bool = True,
    fmi_calls: int = 2000,
    isolated: bool = True,
) -> tuple[dict, str]:
    """Run the whole benchmark; return the JSON document and the printed tables."""
    with tempfile.TemporaryDirectory(prefix="tailsitter_bench_") as tmp_name:
        tmp = Path(tmp_name)
        fmu_dir = fmus_or_build(fmu_dir, tmp, log)
        loops = {key: loop_run(key, stop_time) for key in LOOPS}
        doc: dict = {"runs": runs, "what": WHAT, "loops": {}, "isolated": isolated}
        texts = []
        for key, run in loops.items():
            ssp = export_ssp(run.system, fmu_dir, tmp / f"{key}.ssp", run.stop_time, run.step)
            log(f"{key}: {run.label}, {run.stop_time:g} s, h = {run.step:g} s, {runs} interleaved runs per case")
            if isolated:  # each run in a fresh child process (cosim.bench.isolate)
                runners = isolated_runners(key, CASES, run.stop_time, Path(fmu_dir), ssp, tmp)
            else:
                runners = case_runners(run.system, Path(fmu_dir), ssp, run.stop_time, run.step, tmp)
            block = summarize(time_cases(runners, runs, log), run.stop_time, run.step)
            fm = block["cases"].get("fmpy.ssp")
            if fm is not None and not fm["completed"]:  # say why, with the FMU's own message (untimed)
                same = simulate(run.system, fmu_dir, run.stop_time, run.step, **engines.MASTER_OPTIONS["fmpy"])
                fm["reason"] += f"; the master under fmpy.ssp's protocol (zero-inputs) stops too: {same.stop_reason}"
            block.update(label=run.label, step=run.step)
            doc["loops"][key] = block
            title = f"{key}: {run.label}, {run.stop_time:g} s simulated, h = {run.step:g} s, median of {runs} runs"
            texts.append(table(title, block))
        va = doc["loops"]["V.A"]["cases"]
        fastest = doc["loops"]["V.A"]["fastest_peer"]
        doc["master_over_floor"] = va["master-gs"]["over_floor"]
        doc["master_jacobi_over_floor"] = va["master-jacobi"]["over_floor"]
        doc["master_over_fastest_peer"] = va["master-jacobi"]["over_fastest_peer"] if fastest else None
        doc["master_gs_over_fastest_peer"] = va["master-gs"]["over_fastest_peer"] if fastest else None
        if with_fmi_floor:
            log("FMI floor: FMUs that do nothing at the V.A loop's port counts (pythonfmu), timed per call")
            doc["fmi_floor"] = fmi_overhead(
                fmi_floor(loops["V.A"].system, Path(fmu_dir), tmp / "fmi", calls=fmi_calls), va
            )
            texts.append(fmi_table(doc["fmi_floor"]))
        pd = doc["loops"]["PD"]
        doc["pd_master_over_fastest_peer"] = pd["cases"]["master-jacobi"]["over_fastest_peer"]
        if with_scaling:
            log("scaling: 10, 50, 200 s of V.A in child processes")
            doc["scaling"] = scaling(Path(fmu_dir))
            doc["scaling_note"] = SCALING_NOTE
            texts.append(scaling_table(doc["scaling"]))
        texts.append(
            f"master/floor = {doc['master_over_floor']:.3f} (Gauss-Seidel), {doc['master_jacobi_over_floor']:.3f} "
            f"(Jacobi); master/fastest peer ({fastest}) = {_fmt(doc['master_over_fastest_peer'])} (Jacobi), "
            f"{_fmt(doc['master_gs_over_fastest_peer'])} (Gauss-Seidel); PD loop: master Jacobi/fastest peer "
            f"({pd['fastest_peer']}) = {_fmt(doc['pd_master_over_fastest_peer'])}"
        )
    return doc, "\n\n".join(texts)


def fmi_overhead(floor: dict, cases: dict) -> dict:
    """:func:`~cosim.bench.fmi_cost.fmi_floor` with the master's FMI overhead per step and its ratio to what the same
    calls cost pythonfmu (target :data:`FMI_TARGET`).

    Three differences of medians, microseconds per step: ``master_overhead_us_per_step``, master-gs minus floor end
    to end (load, extraction, instantiation and the results included, spread over the steps);
    ``master_loop_overhead_us_per_step``, the same for the stepping loops alone (adapters and transport: what
    every step pays); ``transport_loop_us_per_step``, master-gs minus inprocess in the loop (the issue's "through
    the FMUs against in-process": the same slave classes, with and without FMI between them).
    """
    cost = floor["per_step_us"]["pythonfmu"]

    def diff(a: str, b: str, key: str) -> float | None:
        x, y = cases.get(a, {}).get(key), cases.get(b, {}).get(key)
        return x - y if x is not None and y is not None else None

    overhead = diff("master-gs", "floor", "us_per_step")
    loop = diff("master-gs", "floor", "loop_us_per_step")
    transport = diff("master-gs", "inprocess", "loop_us_per_step")

    def ratio(v: float | None) -> float | None:
        return v / cost if v is not None and cost > 0 else None

    return {
        **floor,
        "master_overhead_us_per_step": overhead,
        "master_overhead_over_pythonfmu": ratio(overhead),
        "master_loop_overhead_us_per_step": loop,
        "master_loop_overhead_over_pythonfmu": ratio(loop),
        "transport_loop_us_per_step": transport,
        "transport_loop_over_pythonfmu": ratio(transport),
        "target": FMI_TARGET,
    }


def fmi_table(doc: dict) -> str:
    """The FMI floor: per component its port counts and microseconds per call; the step's sum; the master's."""
    lines = [
        f"FMI floor: FMUs that do nothing, at the V.A loop's port counts (pythonfmu), {doc['calls_per_step']} FMI "
        "calls per step (no fmi2SetReal to an FMU without connected inputs)",
        f"{'component':<11} {'FMU':<16} {'in':>3} {'out':>4} {'calls':>5} {'SetReal':>8} {'DoStep':>8} "
        f"{'GetReal':>8}  us",
    ]
    for name, c in doc["components"].items():
        r = doc["per_call_us"]["pythonfmu"][name]
        lines.append(
            f"{name:<11} {c['fmu']:<16} {len(c['inputs']):>3} {len(c['outputs']):>4} {c['calls']:>5} "
            f"{r['set_real']:>8.2f} {r['do_step']:>8.2f} {r['get_real']:>8.2f}"
        )
    lines.append(f"one step's calls on pythonfmu: {doc['per_step_us']['pythonfmu']:.1f} us; the master's FMI overhead:")
    for what, key in (
        ("master-gs - floor, end to end", "master_overhead"),
        ("master-gs - floor, stepping loops", "master_loop_overhead"),
        ("master-gs - inprocess, stepping loops (transport)", "transport_loop"),
    ):
        v = doc.get(f"{key}_us_per_step")
        lines.append(
            f"  {what:<50} {'-' if v is None else f'{v:.1f}':>7} us per step = "
            f"{_fmt(doc.get(f'{key}_over_pythonfmu'))} x (target <= {doc['target']:g} x)"
        )
    return "\n".join(lines)


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.3f}"


def main(argv: list[str] | None = None) -> int:
    """``python -m cosim.bench`` (also ``tailsitter bench`` and ``bench/run.py``)."""
    import argparse

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--child"]:
        print(json.dumps(child_run(argv[1], float(argv[2]), argv[3])))
        return 0
    p = argparse.ArgumentParser(prog="python -m cosim.bench", description=__doc__.splitlines()[0])
    add_arguments(p)
    return run_cli(p.parse_args(argv), "python -m cosim.bench " + " ".join(argv))


def add_arguments(p) -> None:  # noqa: ANN001 - an argparse parser
    """The options of ``tailsitter bench`` (and ``python -m cosim.bench``)."""
    p.add_argument("--fmus", default=None, help="folder of built FMUs (default: build this work tree's FMUs)")
    p.add_argument("--json", default="bench.json", help="JSON file to write (default: bench.json)")
    p.add_argument("--runs", type=int, default=5, help="timed runs per case (default: 5)")
    p.add_argument("--stop-time", type=float, default=None, help="horizon of the timed runs (default: V.A's 50 s)")
    p.add_argument("--no-scaling", action="store_true", help="skip the 10/50/200 s scaling and RSS runs")
    p.add_argument("--no-fmi-floor", action="store_true", help="skip the FMI floor (empty pythonfmu FMUs, per call)")
    p.add_argument("--fmi-calls", type=int, default=2000, help="calls per timed batch of the FMI floor (default: 2000)")
    p.add_argument(
        "--same-process", action="store_true", help="time every run in this process (default: each in a fresh child)"
    )


def run_cli(args, command: str) -> int:  # noqa: ANN001 - argparse namespace
    """Run the benchmark for parsed options, print the tables and write the JSON."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    fmus = Path(args.fmus) if args.fmus else None
    doc, text = benchmark(
        fmus,
        args.runs,
        args.stop_time,
        not args.no_scaling,
        lambda s: print(s, file=sys.stderr),
        not getattr(args, "no_fmi_floor", False),  # tailsitter bench (cosim/cli) has no such options yet
        getattr(args, "fmi_calls", 2000),
        not getattr(args, "same_process", False),
    )
    doc["command"] = command.strip()
    Path(args.json).write_text(json.dumps(doc, indent=2) + "\n")
    print(text)
    print(f"\nJSON: {args.json}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
