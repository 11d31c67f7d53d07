"""Campaign failure paths and untrusted inputs (issue #23): nothing computed is lost, every failure is one line.

Without a cluster: the workers' FMU cache (private, content-checked), the folder's resolved spec (a spec with
base), bad --scheduler / --worker-timeout / --out, a truncated task file (named; set aside on resume), the fsyncs
of a task file, Ctrl-C (every result computed is written). The cluster test runs a real `dask scheduler` and
`dask worker` processes on 127.0.0.1: a worker of two threads is refused; two workers are SIGKILLed mid-campaign
(no task on disk runs again, the client stops when none is left); a resume is cut by a SIGKILLed scheduler (one
line, exit 2). The campaigns fly 0.2 s of Sec. V.A.
"""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from processes import kill_group
from test_campaign_provenance import _Client, _Future
from test_campaign_run import SPEC, _dask, _free_port, _spec_file

from cosim.campaign import execute, tasks
from cosim.campaign.execute import build_tasks, run_campaign
from cosim.campaign.guard import worker_identity, worker_refusal
from cosim.campaign.spec import load_spec, parse_spec, spec_toml, tomllib  # tomllib, or tomli on 3.10
from cosim.campaign.store import CORRUPT, SPEC_SOURCE, TASKS, CampaignStore, task_filename
from cosim.campaign.tasks import Task, fmu_cache, run_task
from cosim.cli import main
from cosim.core.errors import TailsitterError

FAST = SPEC.replace("stop_time = 0.5", "stop_time = 0.2").replace("trajectory_points = 50", "trajectory_points = 20")
N_TASKS = 12
#: Two tasks (the nominal run and one sample of PDController): the store's tests.
TINY = FAST.replace('laws = ["mrac-pp", "mrac", "PDController"]', 'laws = ["PDController"]').replace(
    "samples = 3", "samples = 1"
)
#: Seconds each task of the cluster test waits before it runs: the kills land mid-campaign.
PACE = 0.3


def _files(out: Path) -> dict[str, tuple[int, int]]:
    """Task files by name: (inode, mtime in ns), which a rewrite (a temporary file renamed over it) changes."""
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in (out / TASKS).glob("*.parquet")}


def _loop(folder: Path, text: str) -> tuple[Path, Path]:
    """The campaign of ``text`` by a plain loop into ``folder/out``; (its spec file, the folder)."""
    path = _spec_file(folder, text)
    out = folder / "out"
    spec = load_spec(path)
    store = CampaignStore(out, spec)
    store.open(False, path.read_text())
    for task in build_tasks(spec):
        store.write(run_task(task))
    return path, out


# -- item 1: the workers' FMU cache ---------------------------------------------------------------------------


def test_the_fmu_cache_is_private_and_a_file_is_reused_only_with_the_bytes_sent(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(tasks, "_FMU_ROOT", None)
    fmus = {"A.fmu": b"the client's A" * 50, "B.fmu": b"the client's B" * 20}
    # where the cache was: a fixed name of the shared temporary directory, reused when the size matched
    digest = hashlib.sha256(b"".join(hashlib.sha256(fmus[k]).digest() for k in sorted(fmus))).hexdigest()[:16]
    planted = tmp_path / f"tailsitter-campaign-fmus-{digest}"
    planted.mkdir()
    (planted / "A.fmu").write_bytes(b"x" * len(fmus["A.fmu"]))  # another user's file, same name and size

    folder = fmu_cache(fmus)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == fmus
    assert (planted / "A.fmu").read_bytes() == b"x" * len(fmus["A.fmu"])  # not used, not touched
    root = folder.parent
    assert root.parent == tmp_path and root != planted and root.name.startswith("tailsitter-campaign-fmus-")
    assert root.stat().st_mode & 0o777 == 0o700 and root.stat().st_uid == os.getuid()

    (folder / "A.fmu").write_bytes(b"y" * len(fmus["A.fmu"]))  # a cached file whose content differs
    assert fmu_cache(fmus) == folder
    assert (folder / "A.fmu").read_bytes() == fmus["A.fmu"]  # written again
    with pytest.raises(TailsitterError, match=r"FMU file name '\.\./A\.fmu': must be a plain NAME\.fmu"):
        fmu_cache({"../A.fmu": b""})


# -- item 2: the folder holds the resolved spec ---------------------------------------------------------------


def test_the_report_of_a_spec_with_a_base_needs_no_other_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _spec_file(tmp_path / "specs", TINY, "base.toml")
    text = '[campaign]\nbase = "base.toml"\nseed = 12\n\n[sets]\n"plant.h_max" = 0.001\n'
    path = _spec_file(tmp_path / "specs", text, "child.toml")
    spec = load_spec(path)
    assert spec.seed == 12 and spec.laws == ("PDController",)
    out = tmp_path / "out"
    store = CampaignStore(out, spec)
    store.open(False, text)
    for task in build_tasks(spec):
        store.write(run_task(task))
    (tmp_path / "specs" / "base.toml").unlink()  # the folder stands on its own
    assert main(["campaign-report", str(out)]) == 0, capsys.readouterr().err
    assert (out / "report.md").exists()
    assert load_spec(out / "spec.toml").digest() == spec.digest()
    assert (out / SPEC_SOURCE).read_text() == text  # the file as given, for the record
    # a folder of the version that kept only the text as spec.toml gets the resolved spec on resume, the text kept
    (out / "spec.toml").write_text(text)
    (out / SPEC_SOURCE).unlink()
    CampaignStore(out, spec).open(True, text)
    assert load_spec(out / "spec.toml").digest() == spec.digest() and (out / SPEC_SOURCE).read_text() == text


def test_the_resolved_spec_reads_back_as_the_same_spec() -> None:
    """spec_toml of every shipped spec (the turbulence study has a base) and of names TOML must quote or escape."""
    root = Path(__file__).resolve().parents[1] / "examples"
    for name in ("campaign-smoke.toml", "campaign-va.toml", "campaign-va-turbulence.toml"):
        spec = load_spec(root / name)
        assert parse_spec(tomllib.loads(spec_toml(spec))).digest() == spec.digest(), name
    data = tomllib.loads(TINY.replace("trajectory_points = 20", "trajectory_interval = 0.05"))
    data["sets"] = {'plant."odd"\\name\x7f\n': 'a "quoted"\tvalue \u00e9 \U0001f600'}
    spec = parse_spec(data)
    again = parse_spec(tomllib.loads(spec_toml(spec)))
    assert again == spec and again.digest() == spec.digest()


# -- item 3: options, a truncated task file, durable writes ---------------------------------------------------


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--scheduler", "tcp://127.0.0.1:notaport"],
            "--scheduler 'tcp://127.0.0.1:notaport': expected tcp://HOST:PORT (PORT 1-65535), e.g. tcp://10.0.0.1:8786",
        ),
        (
            ["--scheduler", "tcp://127.0.0.1:99999"],
            "--scheduler 'tcp://127.0.0.1:99999': expected tcp://HOST:PORT (PORT 1-65535), e.g. tcp://10.0.0.1:8786",
        ),
        (["--worker-timeout", "0"], "--worker-timeout 0: must be a number of seconds > 0"),
        (["--worker-timeout", "nan"], "--worker-timeout nan: must be a number of seconds > 0"),
    ],
)
def test_a_bad_option_is_one_line_naming_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    out = tmp_path / "out"
    assert main(["campaign", str(_spec_file(tmp_path, TINY)), "--out", str(out), "--no-progress", *args]) == 2
    assert capsys.readouterr().err == f"tailsitter: error: {message}\n"
    assert not out.exists()


def test_an_out_that_is_a_file_is_one_line_naming_the_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = str(_spec_file(tmp_path, TINY))
    file = tmp_path / "results.txt"
    file.write_text("a user's file\n")
    for out, what in ((file, "a file"), (file / "campaign", f"under {file}, a file")):
        assert main(["campaign", spec, "--out", str(out), "--workers", "1", "--no-progress"]) == 2
        assert (
            capsys.readouterr().err == f"tailsitter: error: --out {out}: {what}, not a folder: choose another --out\n"
        )
    assert file.read_text() == "a user's file\n"


def test_a_truncated_task_file_is_named_and_a_resume_sets_it_aside_and_runs_its_task_again(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, out = _loop(tmp_path, TINY)
    victim = out / TASKS / "s000000__PDController.parquet"
    whole = victim.read_bytes()
    victim.write_bytes(whole[: len(whole) // 2])  # a copy cut short, a full disk: under its final name

    assert main(["campaign-report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"tailsitter: error: {victim}: not a whole task file (")
    assert err.endswith(
        f"): `tailsitter campaign SPEC --out {out} --resume` sets it aside as {victim.name}{CORRUPT} and runs its "
        "task again\n"
    )

    argv = ["campaign", str(path), "--out", str(out), "--resume", "--workers", "1", "--no-progress"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert re.search(
        rf"^{re.escape(str(victim))}: not a whole task file \(.+\): set aside as {victim.name}{CORRUPT}, its task runs "
        "again$",
        captured.err,
        re.M,
    )
    assert ": 1 run(s) on 1 worker(s) in " in captured.out and "; 1 already done; 2 in all" in captured.out
    assert (out / TASKS / f"{victim.name}{CORRUPT}").read_bytes() == whole[: len(whole) // 2]  # kept for a look
    row = pq.read_table(victim).to_pylist()[0]
    again = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["sample_id"] for r in again] == [-1, 0] and row["completed"] is True


class _Interrupted:
    """``as_completed(with_results=True)`` that hands over A, then is interrupted (Ctrl-C) with B fetched."""

    def __init__(self, futures: list[_Future], with_results: bool = False) -> None:
        assert with_results
        self.calls, self.futures = 0, list(futures)  # collect empties the list it was given

    def is_empty(self) -> bool:
        return False

    def next_batch(self, block: bool = True) -> list[tuple[_Future, object]]:
        self.calls += 1
        if self.calls == 1:
            return [(self.futures[0], self.futures[0].result())]
        if self.calls == 2:
            raise KeyboardInterrupt
        return [(self.futures[1], self.futures[1].result())]


def test_ctrl_c_writes_every_result_already_computed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A handed over, then Ctrl-C: B (fetched, not handed over) and C (finished on a worker) are written too, D (still
    running) is cancelled, and the interrupt goes on."""
    import distributed

    from cosim.campaign.collect import CampaignRun, collect

    spec = parse_spec(tomllib.loads(FAST))
    store = CampaignStore(tmp_path / "out", spec)
    store.open(False, FAST)
    pd_tasks = [t for t in build_tasks(spec) if t.law == "PDController"]
    futures = [_Future(k, run_task(t)) for k, t in zip("ABCD", pd_tasks, strict=True)]
    futures[3].status = "pending"
    monkeypatch.setattr(distributed, "as_completed", _Interrupted)
    monkeypatch.setattr(_Future, "released", [])
    client, summary = _Client(), CampaignRun(total=N_TASKS, skipped=0)
    with pytest.raises(KeyboardInterrupt):
        collect(client, list(futures), {}, store, summary, worker_identity()["code_digest"], None)
    assert {p.name for p in store.tasks_dir.glob("*.parquet")} == {task_filename(*t.key) for t in pd_tasks[:3]}
    assert client.cancelled == ["D"] and summary.ran == 3


def test_a_task_file_is_flushed_before_its_rename_and_its_folder_after(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = parse_spec(tomllib.loads(TINY))
    store = CampaignStore(tmp_path / "out", spec)
    store.open(False, TINY)
    result = run_task(build_tasks(spec)[0])
    store.write(result)  # the first row of this code also records it in campaign.json
    events: list[tuple[str, str]] = []
    fsync, replace = os.fsync, os.replace

    def spy_fsync(fd: int) -> None:
        events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}")))
        fsync(fd)

    def spy_replace(src: Path, dst: Path) -> None:
        events.append(("replace", f"{src} -> {dst}"))
        replace(src, dst)

    monkeypatch.setattr(os, "fsync", spy_fsync)
    monkeypatch.setattr(os, "replace", spy_replace)
    path = store.write(result)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    assert events == [("fsync", str(tmp)), ("replace", f"{tmp} -> {path}"), ("fsync", str(store.tasks_dir))]


# -- items 3 and 4 on a real cluster --------------------------------------------------------------------------


def _logged(log: Path) -> Callable[..., object]:
    """run_task, after a line ``sample_id law`` in ``log`` (every execution counted) and a pause of PACE s.

    A closure: Dask pickles it by value (cloudpickle), so the workers need not import this module.
    """
    path = str(log)

    def logged_run_task(task: Task, fmus: dict[str, bytes] | None = None) -> object:
        with open(path, "a") as f:
            f.write(f"{task.sample_id} {task.law}\n")
        time.sleep(PACE)
        return run_task(task, fmus)

    return logged_run_task


#: ``tailsitter`` whose tasks wait ``sys.argv[1]`` s first (a function of ``__main__``: pickled by value).
PACED_CLI = """
import sys, time
from cosim.campaign import execute
from cosim.campaign.tasks import run_task

PACE = float(sys.argv[1])  # read here: the function travels with its globals' values


def paced_run_task(task, fmus=None):
    time.sleep(PACE)
    return run_task(task, fmus)

execute.run_task = paced_run_task
from cosim.cli import main
sys.exit(main(sys.argv[2:]))
"""


class _Cluster:
    """`dask scheduler` and `dask worker` processes on 127.0.0.1, each in a session of its own (killpg)."""

    def __init__(self) -> None:
        self.address = f"tcp://127.0.0.1:{_free_port()}"
        port = self.address.rsplit(":", 1)[1]
        self.scheduler = _dask("scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard")
        self.workers: list[subprocess.Popen] = []

    def worker(self, nthreads: int = 1) -> subprocess.Popen:
        args = ("--nthreads", str(nthreads), "--nworkers", "1", "--host", "127.0.0.1", "--no-dashboard")
        self.workers.append(_dask("worker", self.address, *args))
        return self.workers[-1]

    def wait(self, n: int) -> dict[str, int]:
        """Block until the scheduler has ``n`` workers; their threads by address."""
        from distributed import Client

        with Client(self.address, timeout="60s") as client:
            deadline = time.monotonic() + 120
            while len(threads := client.nthreads()) != n:
                assert time.monotonic() < deadline, threads
                time.sleep(0.1)
        return threads

    kill = staticmethod(kill_group)

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            self.kill(p)


@pytest.fixture
def cluster() -> Iterator[_Cluster]:
    c = _Cluster()
    try:
        yield c
    finally:
        c.stop()


def test_a_worker_of_two_threads_is_refused_in_one_line() -> None:
    mine = worker_identity()
    reports = {"tcp://10.0.0.2:4000": {**mine, "nthreads": 1}, "tcp://10.0.0.3:4000": {**mine, "nthreads": 4}}
    assert worker_refusal(reports, mine) == (
        "worker tcp://10.0.0.3:4000 runs 4 threads (start it with `dask worker --nthreads 1`): refused, nothing ran; "
        "start every worker from the client's tree and environment, with one thread (README, Campaigns)"
    )
    assert worker_refusal({"tcp://10.0.0.2:4000": {**mine, "nthreads": 1}}, mine) is None


def test_killed_workers_recompute_nothing_on_disk_and_a_killed_scheduler_stops_in_one_line(
    tmp_path: Path, cluster: _Cluster, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _spec_file(tmp_path, FAST)
    out = tmp_path / "out"
    argv = ["campaign", str(path), "--out", str(out), "--scheduler", cluster.address, "--no-progress"]

    # first contact: a worker of two threads is refused, nothing is written
    two = cluster.worker(nthreads=2)
    a, b = cluster.worker(), cluster.worker()
    threads = cluster.wait(3)
    assert main(argv) == 2
    two_address = next(w for w, n in threads.items() if n == 2)
    assert capsys.readouterr().err == (
        f"tailsitter: error: worker {two_address} runs 2 threads (start it with `dask worker --nthreads 1`): refused, "
        "nothing ran; start every worker from the client's tree and environment, with one thread (README, Campaigns)\n"
    )
    assert not out.exists()
    cluster.kill(two)
    cluster.wait(2)

    # two workers SIGKILLed in turn: every task execution is logged on the workers
    log = tmp_path / "executions.log"
    monkeypatch.setattr(execute, "run_task", _logged(log))
    seen: list[dict[str, tuple[int, int]]] = []  # the task files right after each kill
    killed_at: list[float] = []

    def kill_at(count: int, worker: subprocess.Popen) -> None:
        deadline = time.monotonic() + 120
        while len(_files(out)) < count and time.monotonic() < deadline:
            time.sleep(0.02)
        cluster.kill(worker)
        seen.append(_files(out))
        killed_at.append(time.monotonic())

    raised: list[BaseException] = []
    stopped_at: list[float] = []

    def campaign() -> None:
        try:
            run_campaign(load_spec(path), FAST, out, scheduler=cluster.address, progress=False, worker_timeout=2.0)
        except BaseException as exc:  # noqa: BLE001 - checked below
            raised.append(exc)
        stopped_at.append(time.monotonic())

    killer = threading.Thread(target=lambda: (kill_at(3, a), kill_at(6, b)))
    killer.start()
    client = threading.Thread(target=campaign, daemon=True)  # daemon: a client that waits forever fails the test
    client.start()
    client.join(timeout=90)
    killer.join()
    assert not client.is_alive(), "the client still waits, with no worker left"
    on_disk = _files(out)
    assert len(raised) == 1 and isinstance(raised[0], TailsitterError), raised
    assert str(raised[0]) == (
        f"no Dask worker for 2 s (--worker-timeout) on {cluster.address}: {len(on_disk)} of {N_TASKS} rows are in "
        f"{out / TASKS}; rerun with --resume (the same options) to finish the campaign"
    )
    assert stopped_at[0] - killed_at[1] < 2.0 + 5.0  # the timeout, a check a second, the scheduler's notice
    assert 3 <= len(seen[0]) and 6 <= len(seen[1]) and len(on_disk) < N_TASKS
    runs = log.read_text().splitlines()
    for name in seen[0]:  # on disk when the first worker died: not run again (its result was released)
        stem = name.removesuffix(".parquet")
        sample, law = stem.split("__")
        key = f"{-1 if sample == 'nominal' else int(sample[1:])} {law}"
        assert runs.count(key) == 1, (name, runs)
    for name, stat in {**seen[0], **seen[1]}.items():
        assert on_disk[name] == stat, name  # no task file written twice

    # a resume, its scheduler SIGKILLed mid-way: one line, exit 2, the rows written kept
    cluster.worker()
    cluster.wait(1)
    before = len(on_disk)
    cmd = [sys.executable, "-c", PACED_CLI, str(PACE), *argv, "--resume"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while len(_files(out)) <= before and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    cluster.kill(cluster.scheduler)
    killed = time.monotonic()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and time.monotonic() - killed < 30
    kept = _files(out)
    assert before < len(kept) < N_TASKS  # the first of the resume's rows, not all of them
    assert err == (
        f"tailsitter: error: lost the Dask scheduler of {cluster.address}: {len(kept)} of {N_TASKS} rows are in "
        f"{out / TASKS}; rerun with --resume (the same options) to finish the campaign\n"
    )
    assert all(kept[n] == s for n, s in on_disk.items())
