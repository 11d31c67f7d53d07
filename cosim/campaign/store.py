"""A campaign folder: each finished task written at once, the tables consolidated at the end.

docs/design.md section 11.

Layout of ``DIR``:

- ``campaign.json``: the spec's digest, its source and the list of laws (a resume must match the digest);
  ``provenance``, the :func:`cosim.provenance.record` of the client that started it (version, commit and dirty
  flag, ``code_digest``, FMU build hashes, package versions); ``code_digests``, the code digests of the rows
  written, in the order they first appeared; ``resumes``, the record of each client that resumed it. A resume
  under a code digest no row has yet is refused unless asked for (``allow_code_change``);
- ``spec.toml``: the spec resolved (its ``base`` merged, :func:`.spec.spec_toml`), so the folder needs no other
  file; ``spec.source.toml``: the text of the spec file as given, for the record;
- ``tasks/s000012__mrac-pp.parquet`` (``nominal__mrac-pp.parquet`` for the nominal run): one file per finished
  task, one row: the row's columns (``code_digest`` the last) and the downsampled trajectory as list columns
  ``traj.<signal>``. It is written to a temporary name, flushed to disk (fsync) and renamed, then the folder is
  flushed, so a file that exists is whole, whatever killed the writer or the machine. A resume sets aside a
  task file that does not read back (``*.parquet.corrupt``, e.g. truncated by a full disk) and runs its task
  again;
- ``results.parquet``: every row, sorted by (sample id, law), no trajectories;
- ``trajectories.parquet``: the trajectories in long form (sample_id, law, time, x, z, theta, ...).

A resume is the set difference between the campaign's tasks and the (readable) files in ``tasks/``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import BinaryIO

import pyarrow as pa
import pyarrow.parquet as pq

from .imports import TailsitterError, record
from .spec import CampaignSpec, spec_toml
from .tasks import TRAJECTORY, TaskResult

MANIFEST = "campaign.json"
SPEC = "spec.toml"
SPEC_SOURCE = "spec.source.toml"
CORRUPT = ".corrupt"
TASKS = "tasks"
RESULTS = "results.parquet"
TRAJECTORIES = "trajectories.parquet"
TRAJ_PREFIX = "traj."
#: Row columns after the sample id, the law and the sampled values, with their Arrow types.
ROW_FIELDS: tuple[tuple[str, pa.DataType], ...] = (
    ("completed", pa.bool_()),
    ("stop_category", pa.string()),
    ("stop_reason", pa.string()),
    ("bound_ratio_max", pa.float64()),
    ("bound_violated", pa.bool_()),
    ("first_violation_time", pa.float64()),
    ("L2_error", pa.float64()),
    ("Linf_error", pa.float64()),
    ("L2_position", pa.float64()),
    ("Linf_position", pa.float64()),
    ("min_altitude", pa.float64()),
    ("peak_thrust", pa.float64()),
    ("final_time", pa.float64()),
    ("wall_time_s", pa.float64()),
    ("code_digest", pa.string()),
)


def row_schema(spec: CampaignSpec) -> pa.Schema:
    """The schema of ``results.parquet``: sample id, law, one column per sampled parameter, the metrics."""
    fields = [pa.field("sample_id", pa.int64()), pa.field("law", pa.string())]
    for p in spec.parameters:
        fields.append(pa.field(p.name, pa.float64() if p.distribution.continuous else pa.int64()))
    return pa.schema(fields + [pa.field(n, t) for n, t in ROW_FIELDS])


def task_schema(spec: CampaignSpec) -> pa.Schema:
    """The schema of one task file: the row, then ``traj.time`` and one list column per trajectory signal."""
    traj = [pa.field(TRAJ_PREFIX + n, pa.list_(pa.float64())) for n in ("time", *TRAJECTORY)]
    return pa.schema(list(row_schema(spec)) + traj)


def task_filename(sample_id: int, law: str) -> str:
    return f"nominal__{law}.parquet" if sample_id < 0 else f"s{sample_id:06d}__{law}.parquet"


def _parse_filename(name: str) -> tuple[int, str] | None:
    stem, sep, law = name.removesuffix(".parquet").partition("__")
    if not sep or not name.endswith(".parquet"):
        return None
    if stem == "nominal":
        return (-1, law)
    return (int(stem[1:]), law) if stem.startswith("s") and stem[1:].isdigit() else None


class CampaignStore:
    """The folder of one campaign (see the module docstring)."""

    def __init__(self, out: Path, spec: CampaignSpec) -> None:
        self.out = Path(out)
        self.spec = spec
        self.tasks_dir = self.out / TASKS
        self.schema = task_schema(spec)
        #: Code digests of the rows written (``campaign.json``'s ``code_digests``), in order of appearance.
        self.code_digests: list[str] = []
        #: Task files a resume set aside (:meth:`damaged`): (the file, its new name, why it did not read back).
        self.set_aside: list[tuple[Path, Path, str]] = []

    def manifest(self) -> dict | None:
        """The folder's ``campaign.json``, or None if it has none."""
        path = self.out / MANIFEST
        if not path.exists():
            return None
        try:
            info = json.loads(path.read_text())
        except ValueError as exc:
            raise TailsitterError(f"{path}: not valid JSON ({exc}): not a campaign folder this code can read") from None
        if not isinstance(info, dict):
            raise TailsitterError(f"{path}: not a JSON object: not a campaign folder this code can read")
        return info

    def _check_out(self) -> None:
        """Refuse an ``out`` that is, or lies under, something other than a folder (a regular file)."""
        for path in (self.out, *self.out.parents):
            if path.exists():
                if not path.is_dir():
                    what = "a file" if path == self.out else f"under {path}, a file"
                    raise TailsitterError(f"--out {self.out}: {what}, not a folder: choose another --out")
                return

    def check(self, resume: bool, code: str, allow_code_change: bool = False) -> None:
        """Refuse an ``out`` that cannot be a folder, a folder that holds a campaign unless ``resume``; a resume
        with another spec, or under a code digest (``code``) the campaign's rows do not have yet unless
        ``allow_code_change``."""
        self._check_out()
        old = self.manifest()
        if old is None:
            if self.tasks_dir.exists() and any(self.tasks_dir.iterdir()):
                raise TailsitterError(f"{self.out}/{TASKS} has task files but no {MANIFEST}: not a campaign folder")
            return
        if not resume:
            raise TailsitterError(f"{self.out} holds a campaign already: --resume finishes it, or choose another --out")
        if old.get("digest") != self.spec.digest():
            raise TailsitterError(
                f"{self.out} was started with another spec ({old.get('source')}): the samples would differ; "
                "resume with the same spec, or choose another --out"
            )
        started = (old.get("provenance") or {}).get("code_digest")
        known = [d for d in (started, *old.get("code_digests", [])) if d]
        if code not in known and not allow_code_change:
            was = ", ".join(dict.fromkeys(known)) or "unknown (its campaign.json predates code digests)"
            raise TailsitterError(
                f"{self.out} was run with code {was} and this client runs code {code}: its table would mix model "
                "versions; "
                "resume from the campaign's code, or add --allow-code-change (each row records its code_digest)"
            )

    def open(
        self,
        resume: bool,
        spec_text: str,
        provenance: dict[str, object] | None = None,
        allow_code_change: bool = False,
        damaged: Mapping[Path, str] | None = None,
    ) -> set[tuple[int, str]]:
        """Create the folder, or check it is this spec's when resuming (:meth:`check`); return the keys done.

        ``spec_text`` is the spec file as given (``spec.source.toml``); ``spec.toml`` is the spec resolved, written
        at every open (a folder of an older version, which kept only the text, gets it on resume).
        ``provenance`` (default :func:`cosim.provenance.record` of the installed sources) is the client's: the
        campaign's ``provenance`` when it starts, one more entry of ``resumes`` when it resumes. ``damaged``
        (:meth:`damaged`) are set aside (``*.parquet.corrupt``, listed in :attr:`set_aside`): their tasks are
        not done.
        """
        provenance = record() if provenance is None else provenance
        self.check(resume, str(provenance["code_digest"]), allow_code_change)
        try:
            self.tasks_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise TailsitterError(f"--out {self.out}: cannot create the campaign folder ({exc.strerror})") from None
        info = self.manifest()
        if info is not None and not (self.out / SPEC_SOURCE).exists() and (self.out / SPEC).exists():
            os.replace(self.out / SPEC, self.out / SPEC_SOURCE)  # an older version's folder: spec.toml is the text
        if info is None:
            _durable_write(self.out / SPEC_SOURCE, spec_text.encode())
            info = {"digest": self.spec.digest(), "source": self.spec.source, "laws": list(self.spec.laws)}
            info.update(provenance=provenance, code_digests=[], resumes=[])
        else:
            info["resumes"] = [*info.get("resumes", []), provenance]
        header = "# The spec of this campaign, resolved (its base merged); spec.source.toml is the file as given.\n"
        _durable_write(self.out / SPEC, (header + spec_toml(self.spec)).encode())
        self.code_digests = list(info.get("code_digests", []))
        self._write_manifest(info)
        ours = (*self.out.glob(f".{MANIFEST}.*.tmp"), *self.out.glob(".spec*.tmp"))  # not a report's tables
        for stale in [*self.tasks_dir.glob(".*.tmp"), *ours]:
            stale.unlink()  # a write the kill interrupted: its task is not done
        for path, why in (damaged or {}).items():
            self.set_aside.append((path, _set_aside(path), why))
        if self.set_aside:
            _fsync_dir(self.tasks_dir)
        return self.done()

    def _write_manifest(self, info: dict) -> None:
        _durable_write(self.out / MANIFEST, (json.dumps(info, indent=2) + "\n").encode())

    def damaged(self) -> dict[Path, str]:
        """Task files that do not read back as one row of this campaign's table, with why (Arrow's words): a file
        truncated under its final name (a full disk, a copy cut short) would fail every resume and report."""
        out = {}
        for path in sorted(self.tasks_dir.glob("*.parquet")):
            if _parse_filename(path.name) is None:
                continue
            try:
                rows = pq.read_table(path, schema=self.schema).num_rows
            except (pa.ArrowException, OSError, ValueError) as exc:
                out[path] = _first_line(exc)
            else:
                if rows != 1:
                    out[path] = f"{rows} rows, not 1"
        return out

    def done(self, without: Iterable[Path] = ()) -> set[tuple[int, str]]:
        """Keys (sample id, law) of the tasks whose file exists, but those of the files ``without`` (damaged ones)."""
        skip = set(without)
        keys = (_parse_filename(p.name) for p in self.tasks_dir.glob("*.parquet") if p not in skip)
        return {k for k in keys if k is not None}

    def write(self, result: TaskResult) -> Path:
        """Write one finished task (atomically: a temporary file renamed); a row under a code digest the
        campaign has no row of yet adds it to ``campaign.json``'s ``code_digests``."""
        row = dict(result.row)
        for name in ("time", *TRAJECTORY):
            row[TRAJ_PREFIX + name] = [float(v) for v in result.trajectory[name]]
        table = pa.Table.from_pylist([row], schema=self.schema)
        path = self.tasks_dir / task_filename(int(result.row["sample_id"]), str(result.row["law"]))  # type: ignore[arg-type]
        _durable_write(path, lambda f: pq.write_table(table, f))
        digest = row.get("code_digest")
        if isinstance(digest, str) and digest not in self.code_digests:
            self.code_digests.append(digest)
            info = self.manifest()
            if info is not None:
                self._write_manifest({**info, "code_digests": list(self.code_digests)})
        return path

    def read_tasks(self) -> pa.Table:
        """Every task file as one table (row and list columns), sorted by sample id, then law."""
        tables = []
        for path in sorted(self.tasks_dir.glob("*.parquet")):
            try:
                tables.append(pq.read_table(path, schema=self.schema))
            except (pa.ArrowException, OSError, ValueError) as exc:
                raise TailsitterError(
                    f"{path}: not a whole task file ({_first_line(exc)}): `tailsitter campaign SPEC --out {self.out} "
                    f"--resume` sets it aside as {path.name}{CORRUPT} and runs its task again"
                ) from None
        table = pa.concat_tables(tables) if tables else self.schema.empty_table()
        return table.sort_by([("sample_id", "ascending"), ("law", "ascending")])

    def consolidate(self) -> tuple[Path, Path]:
        """Write ``results.parquet`` and ``trajectories.parquet`` from the task files (each whole or not at all)."""
        table = self.read_tasks()
        rows = table.select([f.name for f in row_schema(self.spec)])
        _durable_write(self.out / RESULTS, lambda f: pq.write_table(rows, f))
        traj_cols = [TRAJ_PREFIX + n for n in ("time", *TRAJECTORY)]
        lengths = table.column(traj_cols[0]).combine_chunks().value_lengths().to_pylist() if len(table) else []
        ids = [i for i, n in zip(table.column("sample_id").to_pylist(), lengths, strict=True) for _ in range(n or 0)]
        laws = [w for w, n in zip(table.column("law").to_pylist(), lengths, strict=True) for _ in range(n or 0)]
        long = {"sample_id": pa.array(ids, pa.int64()), "law": pa.array(laws, pa.string())}
        for c in traj_cols:
            long[c.removeprefix(TRAJ_PREFIX)] = table.column(c).combine_chunks().flatten() if len(table) else []
        _durable_write(self.out / TRAJECTORIES, lambda f: pq.write_table(pa.table(long), f))
        return self.out / RESULTS, self.out / TRAJECTORIES


def _first_line(exc: BaseException) -> str:
    return next((line.strip() for line in str(exc).splitlines() if line.strip()), type(exc).__name__)


def _fsync_dir(folder: Path) -> None:
    """Flush a folder's entries to disk (a rename in it survives a crash: POSIX fsync(2) on the directory)."""
    if os.name != "posix":
        return
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _durable_write(path: Path, data: bytes | Callable[[BinaryIO], object]) -> None:
    """Write ``path`` whole or not at all: a temporary name of this process, fsync, rename over ``path``, fsync
    of the folder; ``data`` is the bytes or a function that writes them to the open file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            if isinstance(data, bytes):
                f.write(data)
            else:
                data(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def _set_aside(path: Path) -> Path:
    """Rename ``path`` to ``NAME.corrupt`` (``NAME.corrupt.1``... if taken): kept for a look, no longer a task."""
    target, n = path.with_name(path.name + CORRUPT), 0
    while target.exists():
        n += 1
        target = path.with_name(f"{path.name}{CORRUPT}.{n}")
    os.replace(path, target)
    return target


def expected_keys(tasks: Iterable[object]) -> set[tuple[int, str]]:
    """The keys of a list of :class:`~.tasks.Task`."""
    return {t.key for t in tasks}  # type: ignore[attr-defined]
