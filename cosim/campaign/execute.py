"""Run a campaign's tasks on dask.distributed: a LocalCluster by default, an existing scheduler by address.

The client builds every task from the spec (the samples are drawn here, from the seed alone), skips those
whose file exists (resume), submits the rest, one Dask task per (sample, law), and writes each result the
moment it arrives (:mod:`.store`). A progress bar over tasks (tqdm, stderr) estimates the time left.

Workers: each is a separate process with one thread. A LocalCluster's worker processes get
``OPENBLAS_NUM_THREADS=1`` (and OMP/MKL) in their environment before they start, through Dask's
``distributed.nanny.pre-spawn-environ``; workers of an existing cluster get the same from their nanny
(``dask worker`` without ``--no-nanny``), see README (Campaigns). With ``engine = "fmu"`` the client reads the
FMUs once and scatters their bytes to every worker, which writes them to a content-addressed folder in its
temporary directory (:func:`.tasks.fmu_cache`): no shared file system is needed.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from .kernel import TailsitterError
from .sampling import NOMINAL_ID, draw_samples
from .spec import CampaignSpec
from .store import CampaignStore
from .tasks import Task, run_task
from .validate import validate_spec

#: Environment of each LocalCluster worker process, set before it imports numpy.
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@dataclass
class CampaignRun:
    """What :func:`run_campaign` did."""

    total: int
    skipped: int
    ran: int = 0
    failed: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    workers: int = 0
    #: OPENBLAS_NUM_THREADS seen by each worker process (its address -> the value, None if unset).
    worker_blas: dict[str, str | None] = field(default_factory=dict)


def build_tasks(spec: CampaignSpec, engine: str = "inprocess") -> list[Task]:
    """Every task of the campaign: the nominal run of each law (if asked), then each sample with each law."""
    nominal = validate_spec(spec)
    samples = draw_samples(spec, nominal)
    common = {
        "scenario": spec.scenario,
        "preset": spec.preset,
        "sets": tuple(spec.sets.items()),
        "stop_time": spec.stop_time,
        "step": spec.step,
        "engine": engine,
        "points": spec.trajectory_points,
        "disturbances": tuple(spec.disturbances.items()),
    }
    tasks = []
    if spec.nominal:
        values = tuple((p.name, nominal[p.name]) for p in spec.parameters)
        tasks += [Task(NOMINAL_ID, law, values=values, **common) for law in spec.laws]
    for s in samples:
        values = tuple((p.name, s.values[p.name]) for p in spec.parameters)
        tasks += [Task(s.sample_id, law, values=values, **common) for law in spec.laws]
    return tasks


def fmu_bytes(tasks: list[Task], fmu_dir: Path) -> dict[str, bytes]:
    """The FMU files the tasks' loops use, built into ``fmu_dir`` if missing, as bytes."""
    from fmus.packaging import build_all
    from fmus.packaging.catalog import CATALOG

    from .tasks import prepare_run

    names: set[str] = set()
    for law in sorted({t.law for t in tasks}):
        t = next(t for t in tasks if t.law == law)
        names |= set(
            prepare_run(t.scenario, t.preset, law, {}, t.stop_time, t.step, t.disturbances).system.components.values()
        )
    known = {f"{s.model_identifier}.fmu": s.model_identifier for s in CATALOG}
    missing = [known[n] for n in sorted(names) if n in known and not (fmu_dir / n).exists()]
    if missing:
        print(f"building {', '.join(missing)} into {fmu_dir}", file=sys.stderr)
        build_all(fmu_dir, missing)
    return {n: (fmu_dir / n).read_bytes() for n in sorted(names)}


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[object]:
    """A Client on a new LocalCluster of ``workers`` processes (one thread each), or on ``scheduler``."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise TailsitterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or 1
    env = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_ENV}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            # No dashboard; the scheduler's small HTTP server (health routes) on a free port of 127.0.0.1.
            dashboard_address=None,
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        )
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def blas_threads() -> str | None:
    """OPENBLAS_NUM_THREADS in this process's environment (run on each worker by :func:`run_campaign`)."""
    return os.environ.get("OPENBLAS_NUM_THREADS")


def _progress(total: int, initial: int):  # noqa: ANN202 - a tqdm bar
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", file=sys.stderr, smoothing=0.1, dynamic_ncols=True)


def run_campaign(
    spec: CampaignSpec,
    spec_text: str,
    out: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    engine: str = "inprocess",
    fmu_dir: Path = Path("dist"),
    progress: bool = True,
) -> CampaignRun:
    """Run (or finish, with ``resume``) a campaign into ``out``; the tables are consolidated once all are done."""
    if workers is not None and scheduler is not None:
        raise TailsitterError("--workers and --scheduler exclude each other (a scheduler has its own workers)")
    if workers is not None and workers < 1:
        raise TailsitterError(f"--workers {workers}: must be at least 1")
    tasks = build_tasks(spec, engine)
    store = CampaignStore(out, spec)
    done = store.open(resume, spec_text)
    todo = [t for t in tasks if t.key not in done]
    summary = CampaignRun(total=len(tasks), skipped=len(tasks) - len(todo))
    t0 = time.perf_counter()
    if todo:
        from distributed import as_completed

        payload = fmu_bytes(todo, Path(fmu_dir)) if engine == "fmu" else None
        with dask_client(workers, scheduler) as client:
            summary.worker_blas = client.run(blas_threads)  # type: ignore[attr-defined]
            summary.workers = len(summary.worker_blas)
            fmus = client.scatter(payload, broadcast=True) if payload else None  # type: ignore[attr-defined]
            tag = spec.digest()[:10]
            keys = [f"campaign-{tag}-{t.sample_id}-{t.law}" for t in todo]
            futures = client.map(run_task, todo, fmus=fmus, key=keys, pure=False)  # type: ignore[attr-defined]
            bar = _progress(len(tasks), summary.skipped) if progress else None
            try:
                for future in as_completed(futures):
                    try:
                        store.write(future.result())
                        summary.ran += 1
                    except Exception as exc:  # noqa: BLE001 - one failed task must not lose the others
                        summary.failed.append(f"{future.key}: {type(exc).__name__}: {exc}")
                    if bar is not None:
                        bar.update(1)
            finally:
                if bar is not None:
                    bar.close()
    summary.wall_s = time.perf_counter() - t0
    if not summary.failed:
        store.consolidate()
    return summary
