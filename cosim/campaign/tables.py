"""The tables of a campaign folder as the report reads them: whole once every task is done, marked partial before.

``results.parquet`` and ``trajectories.parquet`` exist only when every task of the spec is done (README,
Campaigns): :func:`load_tables` consolidates them then (:meth:`.store.CampaignStore.consolidate`). On an
unfinished folder it reads the task files into memory and writes the rows so far as
``results.partial.parquet`` and ``trajectories.partial.parquet``, whose Parquet metadata says how many of the
tasks they hold; a ``results.parquet`` left there by an earlier report (every row of it still in ``tasks/``) is
removed, so no partial table carries the whole table's name.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from .imports import TailsitterError
from .sampling import NOMINAL_ID
from .spec import CampaignSpec, load_spec
from .store import RESULTS, TRAJ_PREFIX, TRAJECTORIES, CampaignStore, row_schema
from .tasks import TRAJECTORY

PARTIAL_RESULTS = "results.partial.parquet"
PARTIAL_TRAJECTORIES = "trajectories.partial.parquet"
#: Key of the Parquet metadata of a partial table: JSON ``{"tasks_done": N, "tasks_total": M}``.
PARTIAL_KEY = b"tailsitter.partial"


def read_spec(out: Path) -> CampaignSpec:
    """The spec of campaign folder ``out`` (the one place the report reads it)."""
    if not (out / "spec.toml").exists():
        raise TailsitterError(f"{out} is not a campaign folder (no spec.toml): run `tailsitter campaign` first")
    return load_spec(out / "spec.toml")


def task_keys(spec: CampaignSpec) -> set[tuple[int, str]]:
    """The keys (sample id, law) of every task of the spec: the nominal run of each law if asked, each sample."""
    ids = [*([NOMINAL_ID] if spec.nominal else []), *range(spec.samples)]
    return {(i, law) for i in ids for law in spec.laws}


@dataclass
class CampaignTables:
    """A campaign folder's spec, rows and long trajectories, and how many of its tasks they hold."""

    spec: CampaignSpec
    rows: pd.DataFrame
    traj: pd.DataFrame
    done: int
    total: int
    #: What reading the folder did to it (a stale partial table removed), for the report.
    notes: list[str] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.done >= self.total

    @property
    def label(self) -> str:
        """``"18 tasks"``, or ``"10 of 18 tasks (incomplete)"``: what every table and figure is labelled with."""
        return f"{self.total} tasks" if self.complete else f"{self.done} of {self.total} tasks (incomplete)"


def _frames(table: pa.Table, spec: CampaignSpec) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The rows and the long trajectories of the task files' table, as :meth:`.store.CampaignStore.consolidate`
    writes them."""
    rows = table.select([f.name for f in row_schema(spec)])
    columns = [TRAJ_PREFIX + n for n in ("time", *TRAJECTORY)]
    parent = pc.list_parent_indices(table.column(columns[0]))
    long = {"sample_id": pc.take(table.column("sample_id"), parent), "law": pc.take(table.column("law"), parent)}
    for c in columns:
        long[c.removeprefix(TRAJ_PREFIX)] = pc.list_flatten(table.column(c))
    return rows.to_pandas(), pa.table(long).to_pandas()


def _write_partial(path: Path, frame: pd.DataFrame, done: int, total: int) -> None:
    """``frame`` as Parquet at ``path`` with :data:`PARTIAL_KEY` metadata, written to a temporary name and renamed."""
    table = pa.Table.from_pandas(frame, preserve_index=False)
    meta = {**(table.schema.metadata or {}), PARTIAL_KEY: json.dumps({"tasks_done": done, "tasks_total": total})}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(table.replace_schema_metadata(meta), tmp)
    os.replace(tmp, path)


def _remove_stale(out: Path, done: set[tuple[int, str]], total: int) -> list[str]:
    """Remove a ``results.parquet`` (and ``trajectories.parquet``) of an unfinished folder whose rows are all in
    ``tasks/``: an earlier report's consolidation of part of the tasks. One holding other rows is left alone."""
    path = out / RESULTS
    if not path.exists():
        return []
    try:
        held = pq.read_table(path, columns=["sample_id", "law"]).to_pylist()
    except (OSError, pa.ArrowException, KeyError) as exc:
        return [f"{RESULTS} could not be read ({exc}): left as it is, not used"]
    keys = {(int(r["sample_id"]), str(r["law"])) for r in held}
    if not keys <= done:
        return [f"{RESULTS} holds rows that tasks/ does not: left as it is, not used"]
    for name in (RESULTS, TRAJECTORIES):
        (out / name).unlink(missing_ok=True)
    return [
        f"removed {RESULTS} and {TRAJECTORIES}: they held {len(keys)} of {total} tasks, every row of which is in "
        "tasks/ (an earlier report's partial tables)"
    ]


def load_tables(out: Path) -> CampaignTables:
    """The spec, rows and trajectories of campaign folder ``out``, afresh from its ``tasks/`` (see the module
    docstring): a report on a campaign still running, or killed, sees every task done so far."""
    out = Path(out)
    spec = read_spec(out)
    store = CampaignStore(out, spec)
    keys = task_keys(spec)
    done = store.done() & keys
    if done == keys:
        store.consolidate()
        for name in (PARTIAL_RESULTS, PARTIAL_TRAJECTORIES):
            (out / name).unlink(missing_ok=True)
        rows, traj = pd.read_parquet(out / RESULTS), pd.read_parquet(out / TRAJECTORIES)
        return CampaignTables(spec, rows, traj, len(done), len(keys))
    notes = _remove_stale(out, done, len(keys))
    rows, traj = _frames(store.read_tasks(), spec)
    _write_partial(out / PARTIAL_RESULTS, rows, len(done), len(keys))
    _write_partial(out / PARTIAL_TRAJECTORIES, traj, len(done), len(keys))
    notes.append(
        f"{RESULTS} is written once every task is done; the rows so far are in {PARTIAL_RESULTS} "
        f"and {PARTIAL_TRAJECTORIES}"
    )
    return CampaignTables(spec, rows, traj, len(done), len(keys), notes)


def partial_count(path: Path) -> tuple[int, int] | None:
    """(tasks done, tasks in all) of a partial table written by :func:`load_tables`; None for a whole table."""
    meta = pq.read_schema(path).metadata or {}
    if PARTIAL_KEY not in meta:
        return None
    info = json.loads(meta[PARTIAL_KEY])
    return int(info["tasks_done"]), int(info["tasks_total"])
