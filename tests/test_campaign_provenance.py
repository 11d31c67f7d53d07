"""One model version per campaign table (issue #22): a worker, a row or a resume of other code is refused;
campaign.json says what made the rows; a stale FMU in ``--fmus`` is rebuilt.

The other code is a copy of ``cosim/`` and ``fmus/`` whose plant computes the dynamic pressure with 0.505
instead of 0.5 (the issue's case); ``dask worker`` and Python processes started with PYTHONPATH on the copy
run it. The campaign is the 12 tasks of 0.5 s of tests/test_campaign_run.py.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
from processes import kill_group
from test_campaign_run import N_TASKS, SPEC, _free_port, _spec_file

from cosim.campaign import execute
from cosim.campaign.collect import collect
from cosim.campaign.execute import build_tasks, run_campaign
from cosim.campaign.guard import worker_identity
from cosim.campaign.spec import load_spec
from cosim.campaign.store import MANIFEST, RESULTS, TASKS, CampaignStore, task_filename
from cosim.campaign.tasks import run_task
from cosim.cli import main
from cosim.core.errors import TailsitterError
from cosim.provenance import code_digest, fmu_build_hash, git_state, package_versions, project_version, source_hashes

MODEL_LINE = "0.5 * self.rho,"  # rho / 2 of the dynamic pressure, in PlantParameters.constants


@pytest.fixture(scope="module")
def changed_tree(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the project's code whose plant uses 0.505 for the dynamic pressure."""
    root = tmp_path_factory.mktemp("changed-tree")
    here = Path(__file__).resolve().parents[1]
    for top in ("cosim", "fmus"):
        shutil.copytree(here / top, root / top, ignore=shutil.ignore_patterns("__pycache__"))
    model = root / "fmus" / "plant" / "dynamics.py"
    text = model.read_text()
    assert text.count(MODEL_LINE) == 1
    model.write_text(text.replace(MODEL_LINE, MODEL_LINE.replace("0.5 *", "0.505 *")))
    assert code_digest(root) != code_digest()
    return root


def _env(tree: Path | None) -> dict[str, str]:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    return env


def _dask(tree: Path | None, cwd: Path, *args: str) -> subprocess.Popen:
    exe = Path(sys.executable).with_name("dask")
    return subprocess.Popen(
        [str(exe), *args],
        cwd=cwd,
        env=_env(tree),
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


@pytest.fixture(scope="module")
def cluster(changed_tree: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, str]]:
    """`dask scheduler` + a `dask worker` of this tree + one of the changed tree; (scheduler, changed worker)."""
    from distributed import Client

    cwd = tmp_path_factory.mktemp("cluster-cwd")
    address = f"tcp://127.0.0.1:{_free_port()}"
    procs = [
        _dask(None, cwd, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1], "--no-dashboard")
    ]
    try:
        worker = ("worker", address, "--nthreads", "1", "--nworkers", "1", "--host", "127.0.0.1", "--no-dashboard")
        procs += [_dask(None, cwd, *worker), _dask(changed_tree, cwd, *worker)]
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
            digests = {a: r["code_digest"] for a, r in client.run(worker_identity).items()}
        assert sorted(digests.values()) == sorted([code_digest(), code_digest(changed_tree)])
        yield address, next(a for a, d in digests.items() if d == code_digest(changed_tree))
    finally:
        for p in reversed(procs):
            kill_group(p)


def _row(row: dict, *drop: str) -> dict:
    """A row without its wall time, trajectory and ``drop`` columns, NaN as None (so that rows compare with ==)."""
    skip = {"wall_time_s", *drop}
    return {
        k: None if isinstance(v, float) and math.isnan(v) else v
        for k, v in row.items()
        if k not in skip and not k.startswith("traj.")
    }


def _task_row(out: Path, name: str) -> dict:
    return pq.read_table(out / TASKS / name).to_pylist()[0]


def test_a_worker_of_other_code_is_refused_on_first_contact(
    tmp_path: Path, cluster: tuple[str, str], changed_tree: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    address, changed = cluster
    out = tmp_path / "out"
    argv = ["campaign", str(_spec_file(tmp_path)), "--out", str(out), "--scheduler", address, "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1  # one line, no traceback
    assert err.startswith(
        f"tailsitter: error: worker {changed} runs code {code_digest(changed_tree)} (client: {code_digest()}): "
        "refused, nothing ran"
    )
    assert not out.exists()  # nothing written: the same command runs once the workers match


def test_a_row_of_a_worker_that_joined_later_is_refused_and_the_rows_computed_before_are_kept(
    tmp_path: Path, cluster: tuple[str, str], changed_tree: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The changed worker passes first contact (as one that joins after it would): its first row stops the run."""
    address, changed = cluster
    monkeypatch.setattr(execute, "worker_refusal", lambda reports, mine: None)
    spec = load_spec(_spec_file(tmp_path))
    out = tmp_path / "out"
    with pytest.raises(TailsitterError) as exc:
        run_campaign(spec, SPEC, out, scheduler=address, progress=False)
    message = str(exc.value)
    pattern = (
        rf"task (\S+) ran code {code_digest(changed_tree)} on worker {re.escape(changed)} \(client: {code_digest()}\): "
        rf"row refused, campaign stopped; (\d+) of {N_TASKS} rows are in "
    )
    m = re.match(pattern, message)
    assert m and "\n" not in message, message
    files = {p.name for p in (out / TASKS).glob("*.parquet")}
    assert f"{m.group(1)}.parquet" not in files and len(files) == int(m.group(2)) < N_TASKS
    assert not (out / RESULTS).exists()  # an incomplete campaign is not consolidated
    # every row kept is this tree's model: its digest, and the same row as a direct run of its task here
    tasks = {task_filename(t.sample_id, t.law): t for t in build_tasks(spec)}
    for name in files:
        kept = _task_row(out, name)
        assert kept["code_digest"] == code_digest() and _row(kept) == _row(run_task(tasks[name]).row)
    info = json.loads((out / MANIFEST).read_text())
    assert info["code_digests"] == ([code_digest()] if files else [])


class _Future:
    """What :func:`cosim.campaign.collect.collect` uses of a Dask future."""

    released: list[str] = []

    def __init__(self, key: str, result: object, status: str = "finished") -> None:
        self.key, self._result, self.status = key, result, status

    def result(self, timeout: float | None = None) -> object:
        return self._result

    def release(self) -> None:
        self.released.append(self.key)


class _Ready:
    """What :func:`cosim.campaign.collect.collect` uses of ``distributed.as_completed``: one batch, then none."""

    def __init__(self, futures: list[_Future], with_results: bool = False) -> None:
        assert with_results  # the results are fetched in the background: the loop never blocks on one
        self.batches = [[(f, f.result()) for f in futures[:2]]]

    def is_empty(self) -> bool:
        return False

    def next_batch(self, block: bool = True) -> list[tuple[_Future, object]]:
        return self.batches.pop(0) if self.batches else []


class _Client:
    def __init__(self) -> None:
        self.cancelled: list[str] = []

    def cancel(self, futures: list[_Future]) -> None:
        self.cancelled += [f.key for f in futures]

    def who_has(self, futures: list[_Future]) -> dict[str, tuple[str, ...]]:
        return {f.key: ("tcp://10.0.0.9:4000",) for f in futures}


def test_a_refused_row_stops_the_campaign_after_the_rows_already_computed_are_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Results A (this code), B (other code) arrive in that order; C (this code) and D (other code) are finished but
    not yet handed over, E still runs: A and C are written, B and D are not, E is cancelled."""
    import distributed

    spec = load_spec(_spec_file(tmp_path))
    store = CampaignStore(tmp_path / "out", spec)
    store.open(False, SPEC)
    tasks = build_tasks(spec)[:5]
    results = [run_task(t) for t in tasks]
    for i in (1, 3):
        results[i].row["code_digest"] = "0" * 16
    futures = [_Future(k, r) for k, r in zip("ABCDE", results, strict=True)]
    futures[4].status = "pending"
    names = {f.key: task_filename(*t.key).removesuffix(".parquet") for f, t in zip(futures, tasks, strict=True)}
    monkeypatch.setattr(distributed, "as_completed", _Ready)
    monkeypatch.setattr(_Future, "released", [])
    client, summary = _Client(), execute.CampaignRun(total=N_TASKS, skipped=0)
    with pytest.raises(TailsitterError) as exc:
        collect(client, list(futures), names, store, summary, code_digest(), None)
    assert str(exc.value).startswith(
        f"task {names['B']} ran code {'0' * 16} on worker tcp://10.0.0.9:4000 (client: {code_digest()}): row refused, "
        f"campaign stopped; 2 of {N_TASKS} rows are in {store.tasks_dir}"
    )
    assert {p.name for p in store.tasks_dir.glob("*.parquet")} == {f"{names[k]}.parquet" for k in "AC"}
    assert client.cancelled == ["E"] and summary.ran == 2
    assert _Future.released == ["A", "B"]  # each result handed over is released: Dask would recompute it


LOOP = """
import sys
from pathlib import Path
from cosim.campaign.execute import build_tasks
from cosim.campaign.spec import load_spec
from cosim.campaign.store import CampaignStore
from cosim.campaign.tasks import run_task

spec_path, out, n = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
spec = load_spec(spec_path)
store = CampaignStore(out, spec)
store.open(False, spec_path.read_text())
for task in build_tasks(spec)[:n]:
    store.write(run_task(task))
"""


def test_resume_under_changed_code_refuses_and_with_the_option_the_rows_say_which_code(
    tmp_path: Path, changed_tree: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Half the campaign by the changed tree's store and run_task (a campaign stopped half-way), then the rest here."""
    path = _spec_file(tmp_path)
    out = tmp_path / "out"
    half = N_TASKS // 2
    subprocess.run(
        [sys.executable, "-c", LOOP, str(path), str(out), str(half)], cwd=tmp_path, env=_env(changed_tree), check=True
    )
    old, new = code_digest(changed_tree), code_digest()
    assert json.loads((out / MANIFEST).read_text())["provenance"]["code_digest"] == old
    spec = load_spec(path)
    with pytest.raises(TailsitterError) as exc:
        run_campaign(spec, SPEC, out, workers=1, resume=True, progress=False)
    assert str(exc.value) == (
        f"{out} was run with code {old} and this client runs code {new}: its table would mix model versions; "
        "resume from the campaign's code, or add --allow-code-change (each row records its code_digest)"
    )
    assert len(list((out / TASKS).glob("*.parquet"))) == half
    with pytest.raises(TailsitterError, match="--allow-code-change goes with --resume"):
        run_campaign(spec, SPEC, tmp_path / "new", workers=1, allow_code_change=True, progress=False)

    argv = ["campaign", str(path), "--out", str(out), "--workers", "1", "--no-progress", "--resume"]
    assert main([*argv, "--allow-code-change"]) == 0
    printed = capsys.readouterr().out
    assert f": {N_TASKS - half} run(s) on 1 worker(s) in " in printed and f"; {half} already done; " in printed
    rows = pd.read_parquet(out / RESULTS)
    tasks = build_tasks(spec)
    by_code = {(int(r.sample_id), r.law): r.code_digest for r in rows.itertuples()}
    assert by_code == {t.key: old if i < half else new for i, t in enumerate(tasks)}
    info = json.loads((out / MANIFEST).read_text())
    assert info["code_digests"] == [old, new]
    assert [r["code_digest"] for r in info["resumes"]] == [new]  # the refused resume left no trace
    # the rows of the new code are this tree's model; those of the old code the 0.505 plant's
    here = [_row(run_task(t).row, "code_digest") for t in tasks]
    kept = [_row(_task_row(out, task_filename(*t.key)), "code_digest") for t in tasks]
    assert kept[half:] == here[half:]
    assert sum(a != b for a, b in zip(kept[:half], here[:half], strict=True)) > 0


def _stale_copy(src: Path, dst: Path) -> None:
    """``src`` with another build hash in its modelDescription (as if built from older sources)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"\(tailsitter-mrac build [0-9a-f]+\)", b"(tailsitter-mrac build 0123456789)", data)
            zout.writestr(item, data)


def test_campaign_json_records_provenance_and_a_stale_fmu_is_rebuilt(
    tmp_path: Path, fmu_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = SPEC.replace("samples = 3", "samples = 1").replace(
        'laws = ["mrac-pp", "mrac", "PDController"]', 'laws = ["mrac-pp"]'
    )
    fmus = tmp_path / "fmus"
    fmus.mkdir()
    for p in fmu_dir.glob("*.fmu"):
        shutil.copy2(p, fmus / p.name)
    _stale_copy(fmu_dir / "QuadBiplane.fmu", fmus / "QuadBiplane.fmu")
    assert fmu_build_hash(fmus / "QuadBiplane.fmu") == "0123456789"
    out = tmp_path / "out"
    argv = ["campaign", str(_spec_file(tmp_path, text)), "--out", str(out), "--workers", "1", "--no-progress"]
    assert main([*argv, "--engine", "fmu", "--fmus", str(fmus)]) == 0
    err = capsys.readouterr().err
    sources = source_hashes()
    assert (
        f"rebuilding stale {fmus / 'QuadBiplane.fmu'}: built from sources 0123456789, "
        f"the installed sources are {sources['QuadBiplane']}\n"
    ) in err
    assert fmu_build_hash(fmus / "QuadBiplane.fmu") == sources["QuadBiplane"]

    info = json.loads((out / MANIFEST).read_text())
    prov = info["provenance"]
    assert {"version", "commit", "dirty", "code_digest", "fmu_build_hashes", "packages"} <= set(prov)
    assert (prov["version"], prov["commit"], prov["dirty"]) == (project_version(), *git_state().values())
    assert prov["code_digest"] == code_digest() and prov["packages"] == package_versions()
    used = {"Reference", "MRACController", "ThrustAllocator", "QuadBiplane"}
    assert prov["fmus_from"] == "files" and prov["fmu_build_hashes"] == {m: sources[m] for m in used}
    assert info["code_digests"] == [code_digest()] and info["resumes"] == []
    rows = pd.read_parquet(out / RESULTS)
    assert len(rows) == 2 and list(rows["code_digest"]) == [code_digest()] * 2
    assert list(pq.read_schema(out / RESULTS).names)[-1] == "code_digest"
