"""Campaign throughput: runs per minute with 1 and 2 Dask workers, the scaling, and Dask's per-task overhead.

``python bench/campaign_throughput.py [--samples 6] [--stop-time 2] [--rounds 3] [--json FILE]`` builds a
campaign (Sec. V.A, the three laws, ``--samples`` Sobol' samples of C_la and m, ``--stop-time`` s of flight)
and times, interleaved over ``--rounds`` rounds, the same tasks

- in a plain loop in this process (:func:`cosim.campaign.tasks.run_task`, then the store's write),
- on a LocalCluster of 1 worker process and on one of 2 (one thread each), through ``client.map`` and
  ``as_completed``, each result written by the client as it arrives, as ``tailsitter campaign`` does.

The clusters start once, before the rounds, and every process runs one warm-up task first, so the numbers
are the steady state of a long campaign (the cluster's start is reported apart). Prints medians: runs/min of
each, the scaling efficiency (runs/min with 2 workers) / (2 x runs/min with 1), and the overhead of Dask per
task, (1-worker time - loop time) / tasks, also as a fraction of the loop's time per task. The difference of
two long passes drowns in the noise of a shared machine, so each round also times the same tasks cut to
``--probe-stop-time`` (two steps by default: the run is then a few ms, the rest is per-task cost) in the
loop and on the 1-worker cluster: their difference per task is Dask's overhead, measured where it dominates.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from cosim.campaign.execute import build_tasks, dask_client  # noqa: E402
from cosim.campaign.spec import parse_spec  # noqa: E402
from cosim.campaign.store import CampaignStore  # noqa: E402
from cosim.campaign.tasks import run_task  # noqa: E402


def make_spec(samples: int, stop_time: float) -> dict:
    """The benchmark's campaign (parsed TOML structure)."""
    relative = {"distribution": "uniform", "scale": "relative"}
    return {
        "campaign": {
            "scenario": "state-tracking",
            "laws": ["mrac-pp", "mrac", "PDController"],
            "samples": samples,
            "seed": 6,
            "sampler": "sobol",
            "stop_time": stop_time,
            "nominal": False,
        },
        "parameters": {
            "plant.C_la": {**relative, "low": 0.5, "high": 1.5},
            "plant.m": {**relative, "low": 0.9, "high": 1.1},
        },
    }


def loop_pass(tasks: list, store: CampaignStore) -> float:
    t0 = time.perf_counter()
    for task in tasks:
        store.write(run_task(task))
    return time.perf_counter() - t0


def dask_pass(client: object, tasks: list, store: CampaignStore) -> float:
    from distributed import as_completed

    t0 = time.perf_counter()
    futures = client.map(run_task, tasks, pure=False)  # type: ignore[attr-defined]
    for future in as_completed(futures):
        store.write(future.result())
    return time.perf_counter() - t0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=6, help="samples (x 3 laws = tasks per pass; default 6)")
    p.add_argument("--stop-time", type=float, default=2.0, help="seconds of flight per run (default 2)")
    p.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    p.add_argument("--probe-stop-time", type=float, default=0.01, help="flight of the overhead probe (default 0.01)")
    p.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    args = p.parse_args()

    spec = parse_spec(make_spec(args.samples, args.stop_time), "bench")
    tasks = build_tasks(spec)
    probe = build_tasks(parse_spec(make_spec(args.samples, args.probe_stop_time), "probe"))
    n = len(tasks)
    tmp = Path(tempfile.mkdtemp(prefix="campaign-bench-"))
    store = CampaignStore(tmp, spec)
    store.open(False, "bench")
    run_task(tasks[0])  # warm-up of this process (imports, first-run costs)
    times: dict[str, list[float]] = {"loop": [], "dask-1": [], "dask-2": [], "probe-loop": [], "probe-dask-1": []}
    t0 = time.perf_counter()
    with dask_client(1) as c1, dask_client(2) as c2:
        start = time.perf_counter() - t0
        clients = {"dask-1": c1, "dask-2": c2}
        for c in clients.values():  # warm-up of every worker process
            c.gather(c.map(run_task, [tasks[0]] * len(c.scheduler_info()["workers"]), pure=False))
        for r in range(args.rounds):
            order = ["loop", "dask-1", "dask-2"]
            order = order[r % 3 :] + order[: r % 3]  # rotate, so no case always runs first
            for case in order:
                wall = loop_pass(tasks, store) if case == "loop" else dask_pass(clients[case], tasks, store)
                times[case].append(wall)
                print(f"round {r + 1}: {case:7s} {n} runs in {wall:6.2f} s", file=sys.stderr)
            for case in ("probe-loop", "probe-dask-1") if r % 2 == 0 else ("probe-dask-1", "probe-loop"):
                wall = loop_pass(probe, store) if case == "probe-loop" else dask_pass(c1, probe, store)
                times[case].append(wall)
                print(f"round {r + 1}: {case:12s} {n} runs in {wall:6.3f} s", file=sys.stderr)
    med = {k: statistics.median(v) for k, v in times.items()}
    rpm = {k: 60.0 * n / med[k] for k in ("loop", "dask-1", "dask-2")}
    out = {
        "tasks_per_pass": n,
        "stop_time_s": args.stop_time,
        "rounds": args.rounds,
        "cpu_count": os.cpu_count(),
        "cluster_start_s": start,
        "median_pass_s": med,
        "runs_per_min": rpm,
        "scaling_efficiency_2_workers": rpm["dask-2"] / (2.0 * rpm["dask-1"]),
        "speedup_2_workers_vs_loop": med["loop"] / med["dask-2"],
        "dask_overhead_per_task_s": (med["dask-1"] - med["loop"]) / n,
        "dask_overhead_fraction": (med["dask-1"] - med["loop"]) / med["loop"],
        "probe_stop_time_s": args.probe_stop_time,
        "probe_overhead_per_task_s": (med["probe-dask-1"] - med["probe-loop"]) / n,
        "probe_loop_per_task_s": med["probe-loop"] / n,
        "all_passes_s": times,
    }
    print(f"{n} tasks per pass ({args.samples} samples x 3 laws, {args.stop_time:g} s of flight), {args.rounds} rounds")
    print(f"cluster start (1 + 2 workers): {start:.1f} s")
    for k in ("loop", "dask-1", "dask-2"):
        print(f"{k:7s}: median {med[k]:6.2f} s per pass, {rpm[k]:6.1f} runs/min")
    print(f"scaling efficiency with 2 workers: {out['scaling_efficiency_2_workers']:.2f}")
    print(f"2 workers vs the plain loop: x{out['speedup_2_workers_vs_loop']:.2f}")
    print(
        f"Dask overhead per task (1 worker vs the loop): {1000 * out['dask_overhead_per_task_s']:.1f} ms "
        f"({100 * out['dask_overhead_fraction']:+.1f} % of the loop's time)"
    )
    print(
        f"Dask overhead per task, probe of {args.probe_stop_time:g} s flights: "
        f"{1000 * out['probe_overhead_per_task_s']:.1f} ms (the loop's task alone: "
        f"{1000 * out['probe_loop_per_task_s']:.1f} ms)"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
