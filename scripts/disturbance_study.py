"""Sec V.A under disturbances (docs/disturbances.md): every number and figure of that page comes from here.

    .venv/bin/python scripts/disturbance_study.py [--jobs 2] [--seeds 5] [--out results/disturbance_study]
        [--figures docs/figures/disturbances] [--stop-time 50]

Three controllers fly the reproduction preset of Sec V.A (reference (65) read as C1, Table 1, h = 5 ms: a
200 Hz sampled-data autopilot) on the in-process engine (the FMUs' numbers to the bit, no FMI): MRAC-PP
(Thm III.1), classical MRAC (Thm II.1) and the PD controller (fmus/pdcontroller, same reference). Each case
adds optional components of the loop (cosim/loop/disturbances.py) with the values of :data:`CASES`; the
random ones (turbulence, sensor noise) run with seeds 0 .. seeds-1. One JSON row per run is written to
``<out>/rows`` as it finishes (a rerun skips the rows it has), the time series of seed 0 and of every run that
stopped to ``<out>/series``;
then ``<out>/summary.md`` (the tables of the page) and the figures.

Metrics of a run (the error e in R^6 is the controller's, x_p - x_ref in the order theta, q, x, z, vx, vz):

- ``ratio``: max of e^T M e / (kappa_outer^2 + kappa_inner^2) over the run, as the controller computes it (from
  what it measures); ``ratio_true``: the same with the true state (e - (measured - true)), which differs only
  with sensors;
- ``L2``, ``Linf``: of e (the controller's), as ``cosim.paper.metrics``; ``L2_true``, ``Linf_true`` of the true e;
- ``pos_L2``, ``pos_Linf``: of the true position error to the user's trajectory, (x - x_user, z - z_user) [m]:
  the one error all three controllers share;
- ``pitch_err``: max of |theta_cmd - theta| [rad] (true theta); ``t_cut``: the first time it exceeds the
  allocator's theta_max (35 deg), beyond which cases 4/5 of (63), (64) cut the thrust to |M_y| / l;
- ``min_alt``: lowest altitude -z after take-off [m]; ``peak_cmd``: largest commanded total thrust
  T_upper + T_lower of the allocator [N]; ``peak_real``: the same realized by the motors (if in the loop);
  ``sat``: fraction of the steps in which a pair's command exceeds the motors' T_max.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim import runner  # noqa: E402
from cosim.core.results import Results  # noqa: E402
from cosim.loop.disturbances import PRESETS, Disturbances  # noqa: E402
from cosim.paper.metrics import STATE_ERROR_COLUMNS, compute_metrics, l2_norm  # noqa: E402
from fmus.allocator.ports import PORTS as ALLOCATOR_PORTS  # noqa: E402
from fmus.controller.parameters import M_PAPER  # noqa: E402

CONTROLLERS = ("mrac-pp", "mrac", "pd")
#: case -> (components, values on top of their presets, random: the seed goes to these components)
CASES: dict[str, tuple[Disturbances, dict[str, object], tuple[str, ...]]] = {
    "nominal": (Disturbances(), {}, ()),
    "dryden-light": (Disturbances("dryden"), {"wind.W20": 7.72}, ("wind",)),
    "dryden-moderate": (Disturbances("dryden"), {"wind.W20": 15.43}, ("wind",)),
    "gust-down-3": (Disturbances("gust"), {}, ()),
    "gust-down-6": (Disturbances("gust"), {"wind.gust_amplitude": 6.0}, ()),
    "gust-up-3": (Disturbances("gust"), {"wind.gust_direction": -math.pi / 2}, ()),
    "gust-head-3": (Disturbances("gust"), {"wind.gust_direction": math.pi}, ()),
    "sensors-rtk": (Disturbances(sensors=True), {}, ("sensors",)),
    "sensors-0.2m": (Disturbances(sensors=True), {"sensors.noise_x": 0.2, "sensors.noise_z": 0.2}, ("sensors",)),
    "sensors-1m": (Disturbances(sensors=True), {"sensors.noise_x": 1.0, "sensors.noise_z": 1.0}, ("sensors",)),
    "motors-tw2": (Disturbances(motors=True), {}, ()),
    "motors-12.5N": (Disturbances(motors=True), {"motors.T_max": 12.5}, ()),
    "motors-11N": (Disturbances(motors=True), {"motors.T_max": 11.0}, ()),
    "motors-10.5N": (Disturbances(motors=True), {"motors.T_max": 10.5}, ()),
    "combined": (Disturbances("dryden", True, True), {"wind.W20": 15.43}, ("wind", "sensors")),
}
ORDER = ("theta", "q", "x", "z", "vx", "vz")  # of e, as STATE_ERROR_COLUMNS
THETA_MAX = next(p.start for p in ALLOCATOR_PORTS if p.name == "theta_max")  # 35 deg (Table 1)
SERIES = (
    "plant.x",
    "plant.z",
    "plant.theta",
    "plant.q",
    "controller.theta_cmd",
    "controller.K_norm",
    "reference.x_user",
    "reference.z_user",
    "controller.eMe",
    "controller.eMe_bound",
    "allocator.T_upper",
    "allocator.T_lower",
    "motors.T_upper",
    "motors.T_lower",
    "wind.w_x",
    "wind.w_z",
)


def prepare(controller: str, case: str, seed: int, stop_time: float | None) -> runner.Run:
    """The run of one (controller, case, seed)."""
    d, values, random = CASES[case]
    sets = {k: str(v) for k, v in values.items()}
    sets.update({f"{c}.seed": str(seed) for c in random})
    if controller == "pd":  # the preset's reading of (65), at the scenario's step and horizon
        sets["reference.trajectory"] = "state-tracking-c1"
        return runner.prepare(
            system="closed-loop",
            controller="PDController",
            sets=sets,
            stop_time=stop_time or 50.0,
            step=0.005,
            disturbances=d,
        )
    return runner.prepare(scenario="state-tracking", law=controller, sets=sets, stop_time=stop_time, disturbances=d)


def _norms(time_: np.ndarray, e: np.ndarray) -> tuple[float | None, float | None]:
    n = np.sqrt(np.sum(e * e, axis=1))
    ok = np.isfinite(n)
    return (l2_norm(time_[ok], n[ok]), float(np.max(n[ok]))) if ok.any() else (None, None)


def metrics(run: runner.Run, r: Results) -> dict:
    """The metrics of the module docstring."""
    t = np.asarray(r.time)
    m = compute_metrics(r, STATE_ERROR_COLUMNS, step=run.step)
    row: dict = {
        "completed": m["completed"],
        "final_time": m["final_time"],
        "stop_reason": m["stop_reason"],
        "min_alt": m["min_altitude"],
        "L2": m["L2_error"],
        "Linf": m["Linf_error"],
        "ratio": m["bound_ratio_max"],
    }
    if all(c in r for c in STATE_ERROR_COLUMNS):
        e = np.column_stack([r[c] for c in STATE_ERROR_COLUMNS])
        if "sensors.x" in r:  # the true error: take the measurement error out
            e = e - np.column_stack([r[f"sensors.{c}"] - r[f"plant.{c}"] for c in ORDER])
        row["L2_true"], row["Linf_true"] = _norms(t, e)
        eme = np.einsum("ki,ij,kj->k", e, M_PAPER, e)
        ok = np.isfinite(eme)
        row["ratio_true"] = float(np.max(eme[ok] / r["controller.eMe_bound"][ok])) if ok.any() else None
    if "controller.theta_cmd" in r:  # the pitch error the allocator's cases 4/5 of (63), (64) cut the thrust at
        e_theta = np.abs(r["controller.theta_cmd"] - r["plant.theta"])
        row["pitch_err"] = float(np.nanmax(e_theta))
        theta_max = float(run.system.parameters.get("allocator", {}).get("theta_max", THETA_MAX))
        cut = np.flatnonzero(e_theta > theta_max)
        row["t_cut"] = float(t[cut[0]]) if cut.size else None
    pos = np.column_stack([r["plant.x"] - r["reference.x_user"], r["plant.z"] - r["reference.z_user"]])
    row["pos_L2"], row["pos_Linf"] = _norms(t, pos)
    cmd = r["allocator.T_upper"] + r["allocator.T_lower"]
    row["peak_cmd"] = float(np.nanmax(cmd))
    if "motors.T_upper" in r:
        row["peak_real"] = float(np.nanmax(r["motors.T_upper"] + r["motors.T_lower"]))
        t_max = float(run.system.parameters["motors"]["T_max"])
        over = (r["allocator.T_upper"] > t_max) | (r["allocator.T_lower"] > t_max)
        row["sat"] = float(np.mean(over))
    return row


def task(controller: str, case: str, seed: int, stop_time: float | None, series_dir: str) -> dict:
    """Run one (controller, case, seed): its row, and its time series for seed 0 and for a run that stopped."""
    run = prepare(controller, case, seed, stop_time)
    start = time.perf_counter()
    r = runner.simulate(run, Path("dist"), engine="inprocess")
    row = {"controller": controller, "case": case, "seed": seed, "wall_s": time.perf_counter() - start}
    row.update(metrics(run, r))
    if seed == 0 or not r.completed:
        cols = {c.replace(".", "__"): np.asarray(r[c]) for c in SERIES if c in r}
        name = f"{controller}_{case}" + ("" if seed == 0 else f"_{seed}")
        np.savez_compressed(Path(series_dir) / f"{name}.npz", time=np.asarray(r.time), **cols)
    return row


def tasks(seeds: int) -> list[tuple[str, str, int]]:
    out = []
    for case, (_, _, random) in CASES.items():
        for controller in CONTROLLERS:
            out += [(controller, case, s) for s in (range(seeds) if random else (0,))]
    return out


def run_all(out: Path, seeds: int, jobs: int, stop_time: float | None) -> list[dict]:
    rows_dir, series_dir = out / "rows", out / "series"
    rows_dir.mkdir(parents=True, exist_ok=True)
    series_dir.mkdir(parents=True, exist_ok=True)
    todo = [k for k in tasks(seeds) if not (rows_dir / f"{k[0]}_{k[1]}_{k[2]}.json").exists()]
    print(f"{len(todo)} runs to do, {jobs} at a time", file=sys.stderr)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(task, *k, stop_time, str(series_dir)): k for k in todo}
        for f in as_completed(futures):
            row = f.result()
            (rows_dir / f"{row['controller']}_{row['case']}_{row['seed']}.json").write_text(json.dumps(row, indent=1))
            print(f"{row['controller']} {row['case']} {row['seed']}: {row['wall_s']:.0f} s", file=sys.stderr)
    keep = {f"{c}_{k}_{s}" for c, k, s in tasks(seeds)}
    return [json.loads(p.read_text()) for p in sorted(rows_dir.glob("*.json")) if p.stem in keep]


# ------------------------------------------------------------------ tables
def _fmt(v: object, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def _cell(rows: list[dict], key: str) -> str:
    """One value, or median [min, max] over the seeds (of the runs that have it); t_cut: each time."""
    values = [r[key] for r in rows if r.get(key) is not None]
    if key == "t_cut" and values:
        times = ", ".join(_fmt(v) for v in values)
        return times if len(rows) == 1 else f"{len(values)}/{len(rows)}: {times}"
    if not values:
        return "-"
    if len(rows) == 1:
        return _fmt(values[0])
    return f"{_fmt(float(np.median(values)))} [{_fmt(min(values))}, {_fmt(max(values))}]"


def _ends(rows: list[dict]) -> str:
    done = sum(bool(r["completed"]) for r in rows)
    if done == len(rows):
        return "all" if len(rows) > 1 else "yes"
    stops = ", ".join(_fmt(r["final_time"]) for r in rows if not r["completed"])
    return f"{done}/{len(rows)} (stopped at {stops} s)" if len(rows) > 1 else f"no: {stops} s"


#: The two tables of each controller: the bound and the thrust cut; the errors, altitude and thrust.
TABLES = (
    ("bound", ("ratio", "ratio_true", "pitch_err", "t_cut")),
    ("performance", ("L2", "L2_true", "Linf", "Linf_true", "pos_L2", "pos_Linf", "min_alt", "peak_cmd", "peak_real")),
)


def summary(rows: list[dict]) -> str:
    lines = ["Median [min, max] over the seeds where a case has several; `-`: not defined for that controller.", ""]
    for controller in CONTROLLERS:
        for title, keys in TABLES:
            keys = (*keys, "sat") if title == "performance" else keys
            lines += [f"### {controller}: {title}", "", "| case | runs | completed | " + " | ".join(keys) + " |"]
            lines.append("|" + "---|" * (3 + len(keys)))
            for case in CASES:
                sel = [r for r in rows if r["controller"] == controller and r["case"] == case]
                if sel:
                    cells = [_cell(sel, k) for k in keys]
                    lines.append(f"| {case} | {len(sel)} | {_ends(sel)} | " + " | ".join(cells) + " |")
            lines.append("")
    lines += changes(rows)
    reasons = sorted({(r["controller"], r["case"], r["stop_reason"]) for r in rows if not r["completed"]})
    lines += ["Stop reasons:", ""] + [f"- {c} {k}: {s}" for c, k, s in reasons]
    return "\n".join(lines) + "\n"


def failures(rows: list[dict], series: Path) -> list[str]:
    """How each MRAC-PP run that stopped ended: thrust cut, then bound (from its saved time series)."""
    lines = ["### How the MRAC-PP runs that stopped ended", ""]
    lines += [
        "| case | seed | first thrust cut t_cut [s] | max e^T M e / bound before it | stop [s] | stop - t_cut [s] |"
    ]
    lines.append("|---|---|---|---|---|---|")
    for r in rows:
        if r["controller"] != "mrac-pp" or r["completed"]:
            continue
        name = f"mrac-pp_{r['case']}" + ("" if r["seed"] == 0 else f"_{r['seed']}")
        with np.load(series / f"{name}.npz") as data:
            ratio = data["controller__eMe"] / data["controller__eMe_bound"]
            t = data["time"]
        cut = r.get("t_cut")
        before = float(np.max(ratio[t < cut])) if cut is not None else None
        gap = r["final_time"] - cut if cut is not None else None
        cells = (r["case"], r["seed"], _fmt(cut), _fmt(before, 2), _fmt(r["final_time"]), _fmt(gap, 2))
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return [*lines, ""]


CHANGED = ("L2", "Linf", "pos_L2", "pos_Linf", "peak_cmd")


def changes(rows: list[dict]) -> list[str]:
    """Median change from the nominal run, over the runs of a case that completed (a stopped run's norms cover
    a shorter flight): percent for the norms and the peak thrust, millimetres for the lowest altitude."""
    lines = ["### Change from the nominal flight (completed runs only)", ""]
    lines += ["| controller | case | completed | " + " | ".join(f"{k} %" for k in CHANGED) + " | min_alt mm |"]
    lines.append("|" + "---|" * (4 + len(CHANGED)))
    for controller in CONTROLLERS:
        nominal = next((r for r in rows if r["controller"] == controller and r["case"] == "nominal"), None)
        if nominal is None or not nominal["completed"]:
            continue
        for case in CASES:
            done = [r for r in rows if r["controller"] == controller and r["case"] == case and r["completed"]]
            if case == "nominal" or not done:
                continue
            cells = []
            for key in CHANGED:
                values = [100.0 * (r[key] / nominal[key] - 1.0) for r in done if r.get(key) is not None]
                cells.append(f"{np.median(values):+.0f}" if values and nominal.get(key) else "-")
            alt = [1000.0 * (r["min_alt"] - nominal["min_alt"]) for r in done if r.get("min_alt") is not None]
            cells.append(f"{np.median(alt):+.1f}" if alt else "-")
            total = sum(1 for r in rows if r["controller"] == controller and r["case"] == case)
            lines.append(f"| {controller} | {case} | {len(done)}/{total} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="results/disturbance_study")
    p.add_argument("--figures", default="docs/figures/disturbances")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--stop-time", type=float, default=None, help="shorter horizon, for a try (default: 50 s)")
    p.add_argument("--no-figures", action="store_true")
    args = p.parse_args()
    out = Path(args.out)
    rows = run_all(out, args.seeds, args.jobs, args.stop_time)
    (out / "rows.json").write_text(json.dumps(rows, indent=1))
    text = summary(rows) + "\n".join(failures(rows, out / "series"))
    (out / "summary.md").write_text(text)
    print(text)
    if args.no_figures:
        return 0
    from disturbance_figures import write_figures  # noqa: PLC0415 - matplotlib only for the figures

    for path in write_figures(out / "series", Path(args.figures), PRESETS):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
