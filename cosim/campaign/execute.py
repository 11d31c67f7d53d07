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

One model version per table (:mod:`.guard`): every worker reports its code digest and package versions on
first contact, and the campaign does not start if one differs from the client's; a worker that joins later is
caught by its first row (each row carries the digest of the code that computed it): the client does not write
it, writes the other rows already computed, and stops the campaign.
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

from .guard import row_refusal, worker_identity, worker_refusal
from .kernel import TailsitterError, fmu_build_hash, record, source_hashes
from .sampling import NOMINAL_ID, draw_samples
from .spec import CampaignSpec
from .store import CampaignStore, task_filename
from .tasks import Task, TaskResult, run_task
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
    """The FMU files the tasks' loops use, as bytes; those missing from ``fmu_dir``, or built from other sources
    than the installed ones (the build hash in their modelDescription), are built there first, so the workers run
    the client's models."""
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
    sources = source_hashes()
    missing, stale = [], []
    for name in sorted(n for n in names if n in known):
        model, path = known[name], fmu_dir / name
        if not path.exists():
            missing.append(model)
        elif (built := fmu_build_hash(path)) != sources[model]:
            print(
                f"rebuilding {model}: {path} was built from sources {built or 'unknown'}, "
                f"the installed sources are {sources[model]}",
                file=sys.stderr,
            )
            stale.append(model)
    if missing:
        print(f"building {', '.join(missing)} into {fmu_dir}", file=sys.stderr)
    if missing or stale:
        build_all(fmu_dir, missing + stale)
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
    allow_code_change: bool = False,
) -> CampaignRun:
    """Run (or finish, with ``resume``) a campaign into ``out``; the tables are consolidated once all are done.

    ``allow_code_change`` lets a resume run under another code digest than the campaign's rows: the new rows
    carry the new digest. A worker or a row of other code than the client's stops the campaign (TailsitterError).
    """
    if workers is not None and scheduler is not None:
        raise TailsitterError("--workers and --scheduler exclude each other (a scheduler has its own workers)")
    if workers is not None and workers < 1:
        raise TailsitterError(f"--workers {workers}: must be at least 1")
    if allow_code_change and not resume:
        raise TailsitterError("--allow-code-change goes with --resume (a new campaign runs one code)")
    mine = worker_identity()
    code = str(mine["code_digest"])
    tasks = build_tasks(spec, engine)
    store = CampaignStore(out, spec)
    store.check(resume, code, allow_code_change)  # before any FMU is built
    pending = [t for t in tasks if t.key not in store.done()]
    payload = fmu_bytes(pending, Path(fmu_dir)) if engine == "fmu" and pending else None
    files = {n.removesuffix(".fmu"): Path(fmu_dir) / n for n in payload} if payload else None
    t0 = time.perf_counter()
    # the workers are asked first: a refused one leaves the folder as it was (nothing written)
    with dask_client(workers, scheduler) if pending else nullcontext() as client:
        reports = client.run(worker_identity, on_error="return") if client is not None else {}  # type: ignore[attr-defined]
        refusal = worker_refusal(reports, mine)
        if refusal:
            raise TailsitterError(refusal)
        done = store.open(resume, spec_text, record(files), allow_code_change)
        todo = [t for t in tasks if t.key not in done]
        summary = CampaignRun(total=len(tasks), skipped=len(tasks) - len(todo), workers=len(reports))
        summary.worker_blas = {a: r.get("blas") if isinstance(r, dict) else None for a, r in reports.items()}
        if todo and client is not None:
            fmus = client.scatter(payload, broadcast=True) if payload else None  # type: ignore[attr-defined]
            tag = spec.digest()[:10]
            keys = [f"campaign-{tag}-{t.sample_id}-{t.law}" for t in todo]
            futures = client.map(run_task, todo, fmus=fmus, key=keys, pure=False)  # type: ignore[attr-defined]
            names = {k: task_filename(t.sample_id, t.law)[: -len(".parquet")] for k, t in zip(keys, todo, strict=True)}
            bar = _progress(len(tasks), summary.skipped) if progress else None
            try:
                _collect(client, futures, names, store, summary, code, bar)
            finally:
                if bar is not None:
                    bar.close()
    summary.wall_s = time.perf_counter() - t0
    if not summary.failed:
        store.consolidate()
    return summary


def _collect(
    client: Any,
    futures: list[Any],
    names: dict[str, str],
    store: CampaignStore,
    summary: CampaignRun,
    code: str,
    bar: Any,
) -> None:
    """Write each result the moment it arrives; at the first row of other code than ``code``, write the rows
    already computed, cancel the rest and stop (TailsitterError)."""
    from distributed import as_completed

    seen: set[str] = set()
    for future in as_completed(futures):
        seen.add(future.key)
        try:
            result = future.result()
        except Exception as exc:  # noqa: BLE001 - one failed task must not lose the others
            summary.failed.append(f"{future.key}: {type(exc).__name__}: {exc}")
        else:
            if result.row.get("code_digest") != code:  # a worker of other code: its row is not written
                refusal = row_refusal(names[future.key], result.row, code, _holder(client, future))
                _stop(client, futures, seen, store, summary, code, refusal)
            _write(store, summary, future.key, result)
        if bar is not None:
            bar.update(1)


def _write(store: CampaignStore, summary: CampaignRun, key: str, result: TaskResult) -> None:
    try:
        store.write(result)
        summary.ran += 1
    except Exception as exc:  # noqa: BLE001 - one failed task must not lose the others
        summary.failed.append(f"{key}: {type(exc).__name__}: {exc}")


def _stop(
    client: Any,
    futures: list[Any],
    seen: set[str],
    store: CampaignStore,
    summary: CampaignRun,
    code: str,
    refusal: str | None,
) -> NoReturn:
    """Write the results of this code already finished (not yet handed over), cancel the rest, raise ``refusal``."""
    finished = [f for f in futures if f.key not in seen and f.status == "finished"]
    client.cancel([f for f in futures if f.key not in seen and f.status != "finished"])
    for f in finished:
        try:
            result = f.result()
        except Exception:  # noqa: BLE001, S112 - a failed task has no row to keep
            continue
        if result.row.get("code_digest") == code:
            _write(store, summary, f.key, result)
    raise TailsitterError(
        f"{refusal}: row refused, campaign stopped; {len(store.done())} of {summary.total} rows are in "
        f"{store.tasks_dir} (--resume finishes it once every worker runs the client's code)"
    )


def _holder(client: Any, future: Any) -> str | None:
    """Address of the worker that holds (computed) ``future``'s result, or None."""
    try:
        return next(iter(client.who_has([future]).get(future.key, ())), None)
    except Exception:  # noqa: BLE001 - only for the message
        return None
