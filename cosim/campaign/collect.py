"""Receive a campaign's results from Dask: each row written the moment it arrives, every failure one line.

:func:`collect` releases each result once it is in this process, so a worker lost later makes Dask recompute
only the tasks whose rows are not on disk; a row of other code than the client's (:mod:`.guard`), a lost
scheduler, no worker for a while (:class:`Watch`) or Ctrl-C stop the campaign after the rows already computed
are written.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from .guard import row_refusal
from .imports import TailsitterError
from .store import CampaignStore
from .tasks import TaskResult

#: Seconds a drain waits for each finished result (its worker may have died meanwhile).
DRAIN_TIMEOUT = 10.0


@dataclass
class CampaignRun:
    """What :func:`.execute.run_campaign` did."""

    total: int
    skipped: int
    ran: int = 0
    failed: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    workers: int = 0
    #: OPENBLAS_NUM_THREADS seen by each worker process (its address -> the value, None if unset).
    worker_blas: dict[str, str | None] = field(default_factory=dict)


class Watch:
    """What :func:`collect` checks while no result arrives: the scheduler is there, and so is a worker (a campaign
    with none for ``timeout`` s stops; Dask would wait for one forever, in silence)."""

    def __init__(self, client: Any, where: str, timeout: float, every: float = 1.0) -> None:
        self.client, self.where, self.timeout, self.every = client, where, timeout, every
        self.last_seen = self.last_check = time.monotonic()

    def lost(self) -> bool:
        """True if the client lost its scheduler (Dask then cancels every future)."""
        return self.client.status not in ("running", "newly-created")

    def check(self, store: CampaignStore, summary: CampaignRun) -> None:
        """Raise (one line, with the rows kept and --resume) if the scheduler or every worker is gone."""
        now = time.monotonic()
        if now - self.last_check < self.every and not self.lost():
            return
        self.last_check = now
        if self.lost():
            raise TailsitterError(f"lost the Dask scheduler of {self.where}: {_kept(store, summary)}")
        try:
            workers = self.client.nthreads()
        except Exception:  # noqa: BLE001 - the scheduler went while asked
            raise TailsitterError(f"lost the Dask scheduler of {self.where}: {_kept(store, summary)}") from None
        if workers:
            self.last_seen = now
        elif now - self.last_seen >= self.timeout:
            raise TailsitterError(
                f"no Dask worker for {self.timeout:g} s (--worker-timeout) on {self.where}: {_kept(store, summary)}"
            )


def _kept(store: CampaignStore, summary: CampaignRun) -> str:
    return (
        f"{len(store.done())} of {summary.total} rows are in {store.tasks_dir}; rerun with --resume (the same "
        "options) to finish the campaign"
    )


def collect(
    client: Any,
    futures: list[Any],
    names: dict[str, str],
    store: CampaignStore,
    summary: CampaignRun,
    code: str,
    bar: Any,
    watch: Watch | None = None,
    poll: float = 0.05,
) -> None:
    """Write each result the moment it arrives; at the first row of other code than ``code``, write the rows
    already computed, cancel the rest and stop (TailsitterError); on Ctrl-C write those computed, then stop.

    ``futures`` is emptied, and each result released once received: Dask then forgets it, so a worker lost later
    makes it recompute only the tasks whose rows are not on disk (a future kept would be computed again). The
    results are fetched in the background (``as_completed(with_results=True)``): this loop never blocks on a
    result whose worker died, so a lost scheduler or no worker for ``watch.timeout`` s stops the campaign in one
    line (:class:`Watch`).
    """
    from distributed import as_completed

    pending = {f.key: f for f in futures}  # not yet handed over: for the drains
    ready = as_completed(futures, with_results=True)
    futures.clear()
    inbox: list[tuple[Any, object]] = []  # results in this process, not yet on disk
    holders: dict[str, str | None] = {}
    try:
        while inbox or not ready.is_empty():
            if not inbox:
                inbox = ready.next_batch(block=False)
                if not inbox:
                    if watch is not None:
                        watch.check(store, summary)
                    time.sleep(poll)
                    continue
                for future, result in inbox:  # released at once: the results are here, Dask may forget them
                    if isinstance(result, TaskResult) and result.row.get("code_digest") != code:
                        holders[future.key] = _holder(client, future)  # for the refusal: asked before release
                    future.release()
            future, result = inbox[0]
            refusal = _hand_over(future, result, names, store, summary, code, watch, holders.get(future.key))
            if refusal is not None:
                _drain(client, pending, store, summary, code, [*inbox[1:], *ready.next_batch(block=False)])
                raise TailsitterError(
                    f"{refusal}: row refused, campaign stopped; {len(store.done())} of {summary.total} rows are in "
                    f"{store.tasks_dir} (--resume finishes it once every worker runs the client's code)"
                )
            pending.pop(future.key, None)  # after its row is on disk: a Ctrl-C in the write drains it again
            del inbox[0], future, result
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        _drain(client, pending, store, summary, code, [*inbox, *ready.next_batch(block=False)])
        raise


def _hand_over(
    future: Any,
    result: object,
    names: dict[str, str],
    store: CampaignStore,
    summary: CampaignRun,
    code: str,
    watch: Watch | None,
    holder: str | None = None,
) -> str | None:
    """Write one task's result or record its failure; return why a row of other code than ``code`` is refused
    (``holder``: the worker that computed it). ``result`` is what ``as_completed(with_results=True)`` gives: the
    value, (type, exception, traceback) of a task that raised, or the CancelledError of a cancelled future."""
    if isinstance(result, BaseException):  # cancelled: by a lost scheduler (every future at once), or by Dask
        if getattr(result, "reason", None) == "scheduler-connection-lost" or (watch is not None and watch.lost()):
            where = watch.where if watch is not None else "the campaign"
            raise TailsitterError(f"lost the Dask scheduler of {where}: {_kept(store, summary)}")
        summary.failed.append(f"{future.key}: {type(result).__name__}: {_one_line(result)}")
        return None
    if not isinstance(result, TaskResult):
        exc = result[1] if isinstance(result, tuple) and len(result) == 3 else result
        summary.failed.append(f"{future.key}: {type(exc).__name__}: {_one_line(exc)}")  # type: ignore[arg-type]
        return None
    if result.row.get("code_digest") != code:  # a worker of other code: its row is not written
        return row_refusal(names[future.key], result.row, code, holder)
    _write(store, summary, future.key, result)
    return None


def _write(store: CampaignStore, summary: CampaignRun, key: str, result: TaskResult) -> None:
    try:
        store.write(result)
        summary.ran += 1
    except Exception as exc:  # noqa: BLE001 - one failed task must not lose the others
        summary.failed.append(f"{key}: {type(exc).__name__}: {_one_line(exc)}")


def _drain(
    client: Any,
    pending: dict[str, Any],
    store: CampaignStore,
    summary: CampaignRun,
    code: str,
    fetched: Sequence[tuple[Any, object]] = (),
) -> None:
    """Write the results of this code already finished but not handed over yet (``fetched``, then those still on a
    worker), cancel the rest."""
    for future, result in fetched:
        pending.pop(future.key, None)
        if isinstance(result, TaskResult) and result.row.get("code_digest") == code:
            _write(store, summary, future.key, result)
    finished = [f for f in pending.values() if f.status == "finished"]
    client.cancel([f for f in pending.values() if f.status != "finished"])
    for f in finished:
        try:
            result = f.result(timeout=DRAIN_TIMEOUT)
        except Exception:  # noqa: BLE001, S112 - a failed task (or one lost with its worker) has no row to keep
            continue
        if isinstance(result, TaskResult) and result.row.get("code_digest") == code:
            _write(store, summary, f.key, result)
    pending.clear()


def _one_line(exc: BaseException) -> str:
    return " | ".join(line.strip() for line in str(exc).splitlines() if line.strip()) or type(exc).__name__


def _holder(client: Any, future: Any) -> str | None:
    """Address of the worker that holds (computed) ``future``'s result, or None."""
    try:
        return next(iter(client.who_has([future]).get(future.key, ())), None)
    except Exception:  # noqa: BLE001 - only for the message
        return None
