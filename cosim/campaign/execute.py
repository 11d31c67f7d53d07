"""Run a campaign's tasks on dask.distributed: a LocalCluster by default, an existing scheduler by address.

The client builds every task from the spec (the samples are drawn here, from the seed alone), skips those
whose file exists (resume), submits the rest, one Dask task per (sample, law), and writes each result the
moment it arrives (:mod:`.collect`, :mod:`.store`). A progress bar over tasks (tqdm, stderr) estimates the time
left. A lost scheduler, or no worker for ``--worker-timeout`` s, stops the campaign in one line.

Workers: each is a separate process with one thread (one of more threads is refused, :mod:`.guard`). A
LocalCluster's worker processes get ``OPENBLAS_NUM_THREADS=1`` (and OMP/MKL) in their environment before they
start, through Dask's ``distributed.nanny.pre-spawn-environ``; workers of an existing cluster get the same from
their nanny (``dask worker`` without ``--no-nanny``), see README (Campaigns). With ``engine = "fmu"`` the client
reads the FMUs once and scatters their bytes to every worker, which writes them to a content-addressed folder of
its own (:func:`.tasks.fmu_cache`): no shared file system is needed.

One model version per table (:mod:`.guard`): every worker reports its code digest and package versions on
first contact, and the campaign does not start if one differs from the client's; a worker that joins later is
caught by its first row (each row carries the digest of the code that computed it): the client does not write
it, writes the other rows already computed, and stops the campaign.
"""

from __future__ import annotations

import logging
import math
import re
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

from .collect import CampaignRun, Watch, collect
from .defaults import WORKER_TIMEOUT
from .guard import worker_identity, worker_refusal
from .imports import TailsitterError, builds_needed, record
from .sampling import NOMINAL_ID, draw_samples, nominal_values
from .spec import CampaignSpec
from .store import CampaignStore, task_filename
from .tasks import Task, run_task
from .validate import validate_spec

#: Environment of each LocalCluster worker process, set before it imports numpy.
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: Loggers of a Dask client's background work, quiet while a campaign runs on a remote scheduler.
QUIET_LOGS = ("distributed.client", "tornado.application")
#: What ``Client`` dials: ``[scheme://]host:port``; group 1 is the port.
_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})$")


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
        "interval": spec.trajectory_interval,
        "disturbances": tuple(spec.disturbances.items()),
    }
    tasks = []
    if spec.nominal:
        values = tuple(nominal_values(spec, nominal).items())  # the spec's centres, not the model's values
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

    from .tasks import prepare_run

    names: set[str] = set()
    for law in sorted({t.law for t in tasks}):
        t = next(t for t in tasks if t.law == law)
        names |= set(
            prepare_run(t.scenario, t.preset, law, {}, t.stop_time, t.step, t.disturbances).system.components.values()
        )
    missing, stale = builds_needed(fmu_dir, sorted(names))
    if missing or stale:
        build_all(fmu_dir, missing + stale)
    return {n: (fmu_dir / n).read_bytes() for n in sorted(names)}


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[object]:
    """A Client on a new LocalCluster of ``workers`` processes (one thread each), or on ``scheduler``."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        # what the client's machinery logs of a lost scheduler or worker (tracebacks of its background gathers,
        # "rescheduling") the campaign says in one line (:mod:`.collect`)
        logs = [logging.getLogger(name) for name in QUIET_LOGS]
        levels = [log.level for log in logs]
        for log in logs:
            log.setLevel(logging.CRITICAL)
        try:
            try:
                client = Client(scheduler, timeout="20s")
            except OSError as exc:
                raise TailsitterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
            try:
                yield client
            finally:
                client.close()
        finally:
            for log, level in zip(logs, levels, strict=True):
                log.setLevel(level)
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


def scheduler_address(text: str) -> str:
    """``text`` if it is a scheduler address Dask can dial (``tcp://HOST:PORT``, also tls/ws/wss or no scheme),
    else a one-line error naming ``--scheduler`` and the form."""
    m = _ADDRESS.match(text)
    if m is None or not 1 <= int(m.group(1)) <= 65535:
        raise TailsitterError(
            f"--scheduler {text!r}: expected tcp://HOST:PORT (PORT 1-65535), e.g. tcp://10.0.0.1:8786"
        )
    return text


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
    worker_timeout: float = WORKER_TIMEOUT,
) -> CampaignRun:
    """Run (or finish, with ``resume``) a campaign into ``out``; the tables are consolidated once all are done.

    ``allow_code_change`` lets a resume run under another code digest than the campaign's rows: the new rows
    carry the new digest. A worker or a row of other code than the client's stops the campaign (TailsitterError),
    as do a lost scheduler and ``worker_timeout`` seconds without a worker (after the rows received are written).
    A resume sets aside the task files that do not read back (:meth:`.store.CampaignStore.damaged`) and runs
    their tasks again.
    """
    if workers is not None and scheduler is not None:
        raise TailsitterError("--workers and --scheduler exclude each other (a scheduler has its own workers)")
    if workers is not None and workers < 1:
        raise TailsitterError(f"--workers {workers}: must be at least 1")
    if not (math.isfinite(worker_timeout) and worker_timeout > 0):
        raise TailsitterError(f"--worker-timeout {worker_timeout:g}: must be a number of seconds > 0")
    if scheduler is not None:
        scheduler_address(scheduler)
    if allow_code_change and not resume:
        raise TailsitterError("--allow-code-change goes with --resume (a new campaign runs one code)")
    mine = worker_identity()
    code = str(mine["code_digest"])
    tasks = build_tasks(spec, engine)
    store = CampaignStore(out, spec)
    store.check(resume, code, allow_code_change)  # before any FMU is built
    damaged = store.damaged() if resume else {}
    done = store.done(without=damaged)
    pending = [t for t in tasks if t.key not in done]
    payload = fmu_bytes(pending, Path(fmu_dir)) if engine == "fmu" and pending else None
    files = {n.removesuffix(".fmu"): Path(fmu_dir) / n for n in payload} if payload else None
    t0 = time.perf_counter()
    # the workers are asked first: a refused one leaves the folder as it was (nothing written)
    with dask_client(workers, scheduler) if pending else nullcontext() as client:
        reports = _first_contact(client, scheduler, worker_timeout) if client is not None else {}
        refusal = worker_refusal(reports, mine)
        if refusal:
            raise TailsitterError(refusal)
        done = store.open(resume, spec_text, record(files), allow_code_change, damaged)
        for path, new, why in store.set_aside:
            print(
                f"{path}: not a whole task file ({why}): set aside as {new.name}, its task runs again", file=sys.stderr
            )
        todo = [t for t in tasks if t.key not in done]
        summary = CampaignRun(total=len(tasks), skipped=len(tasks) - len(todo), workers=len(reports))
        summary.worker_blas = {a: r.get("blas") if isinstance(r, dict) else None for a, r in reports.items()}
        if todo and client is not None:
            fmus = client.scatter(payload, broadcast=True) if payload else None  # type: ignore[attr-defined]
            tag = spec.digest()[:10]
            keys = [f"campaign-{tag}-{t.sample_id}-{t.law}" for t in todo]
            names = {k: task_filename(t.sample_id, t.law)[: -len(".parquet")] for k, t in zip(keys, todo, strict=True)}
            bar = _progress(len(tasks), summary.skipped) if progress else None
            watch = Watch(client, scheduler or "the local cluster", worker_timeout)
            futures = client.map(run_task, todo, fmus=fmus, key=keys, pure=False)  # type: ignore[attr-defined]
            try:  # collect empties the list and releases each result once written: no other reference is kept
                collect(client, futures, names, store, summary, code, bar, watch)
            finally:
                if bar is not None:
                    bar.close()
    summary.wall_s = time.perf_counter() - t0
    if not summary.failed:
        store.consolidate()
    return summary


def _first_contact(client: Any, scheduler: str | None, timeout: float) -> dict[str, object]:
    """Every worker's :func:`.guard.worker_identity`, once at least one has joined ``scheduler`` (``timeout`` s)."""
    if scheduler is not None:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:
            raise TailsitterError(
                f"no Dask worker joined the scheduler at {scheduler} in {timeout:g} s (--worker-timeout): start "
                "workers (README, Campaigns); nothing ran"
            ) from None
    return client.run(worker_identity, on_error="return")
