"""One campaign task = one (sample, law) run; :func:`run_task` is the only place a campaign calls the simulator.

A :class:`Task` is a small frozen value (picklable: it travels to a Dask worker); :func:`run_task` returns its
:class:`TaskResult`, one table row and a thinned trajectory. The row holds nothing that depends on the
worker but ``wall_time_s`` and ``code_digest``, the digest of the code that computed it (the worker's: the
client refuses a row whose digest is not its own, :mod:`.guard`).
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .imports import (
    Disturbances,
    FmuError,
    Results,
    TailsitterError,
    TimeGrid,
    closed_loop,
    code_digest,
    fmu_filename,
    l2_norm,
    runner,
    scenarios,
)

#: Signals of the stored trajectory of a run (and the names of their columns).
TRAJECTORY = {
    "x": "plant.x",
    "z": "plant.z",
    "theta": "plant.theta",
    "vx": "plant.vx",
    "vz": "plant.vz",
    "x_user": "reference.x_user",
    "z_user": "reference.z_user",
    "theta_cmd": "controller.theta_cmd",
    "eMe": "controller.eMe",
    "eMe_bound": "controller.eMe_bound",
}
#: What :func:`_position_errors` integrates: kept at every step while the trajectory's rows thin.
POSITION_COLUMNS = ("plant.x", "plant.z", "reference.x_user", "reference.z_user")
#: Metrics of :func:`cosim.paper.metrics.compute_metrics` copied into the row.
ROW_METRICS = (
    "bound_ratio_max",
    "bound_violated",
    "first_violation_time",
    "L2_error",
    "Linf_error",
    "min_altitude",
    "peak_thrust",
    "final_time",
)


@dataclass(frozen=True)
class Task:
    """One run of a campaign.

    Attributes:
        sample_id: The sample (``-1``: the nominal vehicle).
        law: The label compared: a law of the scenario (``mrac-pp``) or a controller FMU (``PDController``).
        scenario, preset: The paper scenario and its preset.
        values: The sampled values, ``(name, value)`` in spec order (the row's parameter columns).
        sets: Fixed values of the spec, ``(name, text)``, applied before ``values``.
        stop_time, step: Overrides of the scenario's (None: the scenario's).
        engine: ``"inprocess"`` or ``"fmu"``.
        points: The stored trajectory's interval is the horizon over ``points``, in whole steps (without ``interval``).
        interval: The stored trajectory's interval [s], a multiple of the step (spec.py states the rule).
        disturbances: The optional components of the loop, ``(name, value)`` of a system file's
            ``"disturbances"`` (empty: none).
    """

    sample_id: int
    law: str
    scenario: str
    preset: str
    values: tuple[tuple[str, float | int], ...]
    sets: tuple[tuple[str, str], ...] = ()
    stop_time: float | None = None
    step: float | None = None
    engine: str = "inprocess"
    points: int = 200
    disturbances: tuple[tuple[str, str | bool], ...] = ()
    interval: float | None = None

    @property
    def key(self) -> tuple[int, str]:
        return (self.sample_id, self.law)


@dataclass
class TaskResult:
    """What a task sends back: its row and its trajectory (equal-length arrays, ``time`` first)."""

    row: dict[str, object]
    trajectory: dict[str, np.ndarray]


def controller_fmus() -> tuple[str, ...]:
    """FMUs of the catalog that can replace the loop's controller: the others with every controller input."""
    from fmus.common.controller_ports import CONTROLLER_INPUTS
    from fmus.packaging.catalog import CATALOG

    needed = {p.name for p in CONTROLLER_INPUTS}
    used = set(closed_loop().components.values())
    return tuple(
        s.model_identifier
        for s in CATALOG
        if fmu_filename(s.model_identifier) not in used
        and needed <= {p.name for p in s.ports() if p.causality == "input"}
    )


def prepare_run(
    scenario: str,
    preset: str,
    law: str,
    sets: dict[str, str],
    stop_time: float | None,
    step: float | None,
    disturbances: tuple[tuple[str, str | bool], ...] = (),
) -> runner.Run:
    """The run of one law (or controller FMU) of a scenario, with ``sets`` applied last."""
    sc = scenarios.get(scenario)
    common = {
        "scenario": scenario,
        "preset": preset,
        "sets": sets,
        "stop_time": stop_time,
        "step": step,
        "disturbances": Disturbances.from_json(dict(disturbances), "campaign.disturbances"),
    }
    if law in sc.laws:
        return runner.prepare(law=law, **common)
    if law not in controller_fmus():
        choices = ", ".join((*sc.laws, *controller_fmus()))
        raise TailsitterError(f"{law!r} is neither a law of {scenario} nor a controller FMU ({choices})")
    return runner.prepare(controller=law, **common)


def stop_category(results: Results) -> str:
    """A short category of why a run ended: the kind of its stop cause (``completed``, ``refused``, ``limit``...),
    with the unit that refused (``refused:controller``: for MRAC-PP, the barrier (21) left)."""
    stop = results.stop
    assert stop is not None
    return f"{stop.kind}:{stop.component}" if stop.kind in ("refused", "call-failed") and stop.component else stop.kind


def trajectory_recording(task: Task, run: runner.Run) -> runner.Recording:
    """What a task records: the :data:`TRAJECTORY` columns at t_0, every interval and the run's end; the row's
    metrics and position errors at every step (the spec's rule, :mod:`.spec`).

    The interval is ``task.interval``, else the horizon over ``task.points`` rounded to whole steps: the same
    grid for every run of a campaign (a stopped run has fewer rows, and its last one where it stopped), so
    envelopes are taken point by point.
    """
    if task.interval is not None:
        interval, name = task.interval, "campaign.trajectory_interval"
    else:
        n = TimeGrid(0.0, run.stop_time, run.step).n
        interval, name = max(1, round(n / task.points)) * run.step, "campaign.trajectory_points"
    return runner.Recording(interval, (), tuple(TRAJECTORY.values()), POSITION_COLUMNS, name, "campaign")


def trajectory(results: Results) -> dict[str, np.ndarray]:
    """The stored trajectory: the rows the run kept (:func:`trajectory_recording`); a missing column (a
    controller without e^T M e) is NaN."""
    out = {"time": np.asarray(results.time, dtype=float)}
    n = out["time"].size
    for name, column in TRAJECTORY.items():
        out[name] = np.asarray(results[column], dtype=float) if column in results else np.full(n, np.nan)
    return out


def _position_errors(results: Results) -> tuple[float | None, float | None]:
    """L2 and L-infinity of the position error against the user's reference, (x - x_user, z - z_user).

    Unlike the paper's e = x_p - x_ref (a reference model only the MRAC laws have), this one is defined for
    every controller, so the laws and PDController compare on it. Integrated at every step, whatever the
    trajectory keeps.
    """
    results = results.at_every_step()
    try:
        ex = results["plant.x"] - results["reference.x_user"]
        ez = results["plant.z"] - results["reference.z_user"]
    except KeyError:
        return None, None
    norm = np.hypot(ex, ez)
    ok = np.isfinite(norm)
    if not ok.any():
        return None, None
    return l2_norm(results.time[ok], norm[ok]), float(np.max(norm[ok]))


#: This process's private folder of FMU copies (:func:`fmu_cache`), made on first use.
_FMU_ROOT: Path | None = None


def _private_root() -> Path:
    """A folder of this process alone (``tempfile.mkdtemp``: a fresh name, mode 0700), removed at exit.

    Not a fixed name in the shared temporary directory: another user could create it first and plant FMUs there.
    """
    global _FMU_ROOT
    if _FMU_ROOT is None or not _FMU_ROOT.is_dir():
        _FMU_ROOT = Path(tempfile.mkdtemp(prefix="tailsitter-campaign-fmus-"))
        atexit.register(shutil.rmtree, _FMU_ROOT, ignore_errors=True)
    return _FMU_ROOT


def fmu_cache(fmus: dict[str, bytes]) -> Path:
    """A folder holding these FMU files (the worker's copy of what the client scattered), written once per content.

    The folder is in this process's private root (:func:`_private_root`), named by the SHA-256 of the contents; a
    file already there is reused only if its SHA-256 is that of the bytes sent, else it is written again. A name
    must be a plain ``*.fmu`` file name: the bytes come from the client, a path must not leave the folder.
    """
    for name in fmus:
        if not isinstance(name, str) or Path(name).name != name or not name.endswith(".fmu") or name.startswith("."):
            raise TailsitterError(f"FMU file name {name!r}: must be a plain NAME.fmu (no folder)")
    sums = {name: hashlib.sha256(fmus[name]).digest() for name in sorted(fmus)}
    digest = hashlib.sha256(b"".join(sums.values())).hexdigest()[:16]
    folder = _private_root() / digest
    folder.mkdir(mode=0o700, exist_ok=True)
    for name, data in fmus.items():
        path = folder / name
        if not path.is_file() or hashlib.sha256(path.read_bytes()).digest() != sums[name]:
            tmp = path.with_name(f".{name}.{os.getpid()}.tmp")
            tmp.write_bytes(data)
            os.replace(tmp, path)
    return folder


def run_task(task: Task, fmus: dict[str, bytes] | None = None) -> TaskResult:
    """Run one task; an FMU that refuses its values gives a row (``stop_category = "init-refused"``), not an error.

    ``fmus`` (file name -> bytes) is needed by ``engine = "fmu"`` only: the FMUs travel with the campaign, so a
    worker needs no shared folder.
    """
    wall0 = time.perf_counter()
    sets = {**dict(task.sets), **{k: repr(v) if isinstance(v, float) else str(v) for k, v in task.values}}
    run = prepare_run(task.scenario, task.preset, task.law, sets, task.stop_time, task.step, task.disturbances)
    row: dict[str, object] = {"sample_id": task.sample_id, "law": task.law, **dict(task.values)}
    row["code_digest"] = code_digest()  # this process's code: what the client checks against its own
    if task.engine == "fmu" and not fmus:
        raise TailsitterError("engine 'fmu' needs the FMUs' bytes (run_task(task, fmus))")
    fmu_dir = fmu_cache(fmus) if task.engine == "fmu" and fmus else Path(".")
    run.recording = trajectory_recording(task, run)
    try:
        results = runner.simulate(run, fmu_dir, engine=task.engine)
    except FmuError as exc:
        row.update({m: None for m in ROW_METRICS})
        row.update(completed=False, stop_category="init-refused", stop_reason=str(exc))
        row.update(L2_position=None, Linf_position=None, wall_time_s=time.perf_counter() - wall0)
        return TaskResult(row, {"time": np.empty(0), **{k: np.empty(0) for k in TRAJECTORY}})
    metrics = runner.run_metrics(run, results)
    row.update({m: metrics.get(m) for m in ROW_METRICS})
    row["completed"] = bool(results.completed)
    row["stop_category"] = stop_category(results)
    row["stop_reason"] = results.stop_reason
    row["L2_position"], row["Linf_position"] = _position_errors(results)
    row["wall_time_s"] = time.perf_counter() - wall0
    return TaskResult(row, trajectory(results))
