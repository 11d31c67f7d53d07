"""One model version per campaign table: workers and rows are checked against the client's code and packages.

A worker reports :func:`worker_identity` on first contact; :func:`worker_refusal` turns the reports that
differ from the client's, or of a worker with more than one thread, into one line (and the campaign does not
start). One thread per worker process: the models' first load (pythonfmu's), the ``sys.path`` edits of
:mod:`cosim.core.fmi` and the per-instance warnings filters are not thread-safe. Workers can join a running cluster
later, so each row also carries the ``code_digest`` of the worker that computed it (:func:`.tasks.run_task`),
and :func:`row_refusal` says why the client must not write a row computed under other code.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from .imports import code_digest, package_versions


def worker_identity(dask_worker: Any = None) -> dict[str, object]:
    """What a worker says on first contact: its code digest, package versions, ``OPENBLAS_NUM_THREADS`` and the
    threads it runs tasks on (``Client.run`` passes the worker as ``dask_worker``; None in the client)."""
    return {
        "code_digest": code_digest(),
        "packages": package_versions(),
        "blas": os.environ.get("OPENBLAS_NUM_THREADS"),
        "nthreads": None if dask_worker is None else int(dask_worker.state.nthreads),
    }


def differences(theirs: Mapping[str, object], mine: Mapping[str, object]) -> list[str]:
    """What differs between a worker's identity and the client's: ``code X (client: Y)``, ``numpy A (client: B)``."""
    out = []
    if theirs.get("code_digest") != mine["code_digest"]:
        out.append(f"code {theirs.get('code_digest') or 'unknown'} (client: {mine['code_digest']})")
    their_pkgs = theirs.get("packages")
    their_pkgs = their_pkgs if isinstance(their_pkgs, Mapping) else {}
    mine_pkgs = mine["packages"]
    assert isinstance(mine_pkgs, Mapping)
    for name in sorted(set(mine_pkgs) | set(their_pkgs)):
        a, b = their_pkgs.get(name), mine_pkgs.get(name)
        if a != b:
            out.append(f"{name} {a or 'not installed'} (client: {b or 'not installed'})")
    return out


def worker_refusal(reports: Mapping[str, object], mine: Mapping[str, object]) -> str | None:
    """One line naming the first worker whose report differs from ``mine`` (None: every worker matches).

    ``reports`` maps a worker's address to its :func:`worker_identity`, or to the exception it raised (a worker
    of another tree may not have this function at all).
    """
    bad = []
    for address in sorted(reports):
        report = reports[address]
        if isinstance(report, BaseException):
            bad.append(f"worker {address} cannot report its code ({type(report).__name__}: {report})")
        elif not isinstance(report, Mapping):
            bad.append(f"worker {address} reports {report!r}, not its code")
        elif diffs := differences(report, mine):
            bad.append(f"worker {address} runs {', '.join(diffs)}")
        elif isinstance(n := report.get("nthreads"), int) and n != 1:
            bad.append(f"worker {address} runs {n} threads (start it with `dask worker --nthreads 1`)")
    if not bad:
        return None
    more = f" (and {len(bad) - 1} more worker(s))" if len(bad) > 1 else ""
    return (
        f"{bad[0]}{more}: refused, nothing ran; start every worker from the client's tree and environment, "
        "with one thread (README, Campaigns)"
    )


def row_refusal(name: str, row: Mapping[str, object], mine: str, worker: str | None) -> str | None:
    """Why the row of task ``name`` must not be written (it ran other code than the client's), or None."""
    theirs = row.get("code_digest")
    if theirs == mine:
        return None
    return f"task {name} ran code {theirs or 'unknown'} on worker {worker or '(unknown)'} (client: {mine})"


__all__ = ["differences", "row_refusal", "worker_identity", "worker_refusal"]
