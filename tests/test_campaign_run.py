"""Campaigns that run: a LocalCluster, a real `dask scheduler` with two `dask worker`, kills, resume, the report.

Every campaign here flies 0.5 s of Sec. V.A (the three laws, 3 samples + the nominal run: 12 tasks). The
reference table is a plain loop over the same tasks in *reverse* order: every other way of running them
(2 local workers, 2 remote workers one of which is SIGKILLed, a client SIGKILLed then resumed) must give
the same table, to the bit, but for the wall times.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
from processes import kill_group

from cosim import runner
from cosim.campaign.execute import build_tasks, run_campaign
from cosim.campaign.report import summarize, write_report
from cosim.campaign.spec import load_spec
from cosim.campaign.stats import Z95
from cosim.campaign.store import RESULTS, TASKS, TRAJECTORIES, CampaignStore
from cosim.campaign.tasks import run_task
from cosim.core.errors import TailsitterError

SPEC = """
[campaign]
scenario = "state-tracking"
laws = ["mrac-pp", "mrac", "PDController"]
samples = 3
seed = 11
sampler = "sobol"
stop_time = 0.5
trajectory_points = 50

[parameters."plant.C_la"]
distribution = "uniform"
scale = "relative"
low = 0.5
high = 1.5

[parameters."plant.m"]
distribution = "uniform"
scale = "relative"
low = 0.9
high = 1.1
"""
N_TASKS = 12


def _spec_file(folder: Path, text: str = SPEC, name: str = "spec.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def _tables(out: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    rows = pd.read_parquet(out / RESULTS).drop(columns="wall_time_s")
    return rows, pd.read_parquet(out / TRAJECTORIES)


def _loop_campaign(folder: Path, text: str, reverse: bool = False) -> CampaignStore:
    """The campaign of spec ``text`` by a plain loop over its tasks (reversed with ``reverse``), written through
    the store into ``folder / "out"``; returns the store."""
    spec = load_spec(_spec_file(folder, text))
    out = folder / "out"
    store = CampaignStore(out, spec)
    store.open(False, text)
    tasks = build_tasks(spec)
    for task in reversed(tasks) if reverse else tasks:
        store.write(run_task(task))
    return store


def _assert_same_tables(out: Path, reference: tuple[pd.DataFrame, pd.DataFrame]) -> None:
    rows, traj = _tables(out)
    pd.testing.assert_frame_equal(rows, reference[0], check_exact=True)
    pd.testing.assert_frame_equal(traj, reference[1], check_exact=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The campaign by a plain loop, tasks in reverse order, written through the same store."""
    store = _loop_campaign(tmp_path_factory.mktemp("campaign-loop"), SPEC, reverse=True)
    store.consolidate()
    rows, traj = _tables(store.out)
    assert len(rows) == N_TASKS and set(rows["stop_category"]) >= {"completed", "refused:plant"}
    return rows, traj


def test_local_cluster_gives_the_loops_table_and_one_blas_thread(
    tmp_path: Path, reference: tuple[pd.DataFrame, pd.DataFrame]
) -> None:
    path = _spec_file(tmp_path)
    summary = run_campaign(load_spec(path), SPEC, tmp_path / "out", workers=2, progress=False)
    assert (summary.ran, summary.skipped, summary.failed, summary.workers) == (N_TASKS, 0, [], 2)
    assert list(summary.worker_blas.values()) == ["1", "1"]  # set before each worker process imported numpy
    assert len(list((tmp_path / "out" / TASKS).glob("*.parquet"))) == N_TASKS
    _assert_same_tables(tmp_path / "out", reference)
    # what the row says is what the run did: mrac-pp's nominal row against a direct run
    rows = reference[0]
    nominal = rows[(rows["sample_id"] == -1) & (rows["law"] == "mrac-pp")].iloc[0]
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=0.5)
    m = runner.run_metrics(run, runner.simulate(run, Path("."), engine="inprocess"))
    for metric in ("bound_ratio_max", "L2_error", "Linf_error", "peak_thrust", "final_time"):
        assert nominal[metric] == m[metric]
    assert pd.isna(nominal["min_altitude"]) and m["min_altitude"] is None  # 0.5 s: not yet at 0.1 m (take-off)


def test_resume_after_sigkill_of_the_client_runs_only_what_is_missing(
    tmp_path: Path, reference: tuple[pd.DataFrame, pd.DataFrame]
) -> None:
    path = _spec_file(tmp_path)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cosim.cli", "campaign", str(path), "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 180
        while len(list((out / TASKS).glob("*.parquet"))) < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, "the campaign ended before it could be killed"
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # the orphaned worker processes this test started
        except ProcessLookupError:
            pass
    done = len(list((out / TASKS).glob("*.parquet")))
    assert 3 <= done < N_TASKS and not (out / RESULTS).exists()
    spec = load_spec(path)
    with pytest.raises(TailsitterError, match="holds a campaign already: --resume"):
        run_campaign(spec, SPEC, out, workers=1, progress=False)
    other = load_spec(_spec_file(tmp_path, SPEC.replace("seed = 11", "seed = 12"), "other.toml"))
    with pytest.raises(TailsitterError, match="was started with another spec"):
        run_campaign(other, SPEC, out, workers=1, resume=True, progress=False)
    summary = run_campaign(spec, SPEC, out, workers=1, resume=True, progress=False)
    assert (summary.skipped, summary.ran, summary.failed) == (done, N_TASKS - done, [])
    _assert_same_tables(out, reference)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args: str) -> subprocess.Popen:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    exe = Path(sys.executable).with_name("dask")
    return subprocess.Popen(
        [str(exe), *args], start_new_session=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


def test_real_scheduler_two_workers_one_killed_then_the_fmus(
    tmp_path: Path, reference: tuple[pd.DataFrame, pd.DataFrame], fmu_dir: Path
) -> None:
    """`dask scheduler` + 2 `dask worker` on 127.0.0.1; one worker SIGKILLed mid-campaign; then --engine fmu."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")]
    try:
        worker = ("worker", address, "--nthreads", "1", "--nworkers", "1", "--host", "127.0.0.1", "--no-dashboard")
        procs += [_dask(*worker), _dask(*worker)]
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        out = tmp_path / "out"
        killed: list[int] = []

        def kill_one_worker() -> None:
            deadline = time.monotonic() + 180
            while not list((out / TASKS).glob("*.parquet")) and time.monotonic() < deadline:
                time.sleep(0.02)
            killed.append(len(list((out / TASKS).glob("*.parquet"))))
            os.killpg(procs[1].pid, signal.SIGKILL)  # the worker and its nanny

        killer = threading.Thread(target=kill_one_worker)
        killer.start()
        summary = run_campaign(load_spec(_spec_file(tmp_path)), SPEC, out, scheduler=address, progress=False)
        killer.join()
        assert summary.workers == 2 and summary.failed == [] and killed and killed[0] < N_TASKS
        assert procs[1].wait(timeout=10) == -signal.SIGKILL
        _assert_same_tables(out, reference)

        # The FMUs through FMI, their bytes shipped by the client: the same rows as the in-process engine.
        fmu_spec = SPEC.replace("samples = 3", "samples = 1").replace('"mrac", ', "")
        path = _spec_file(tmp_path, fmu_spec, "fmu.toml")
        out_fmu = tmp_path / "out-fmu"
        summary = run_campaign(load_spec(path), fmu_spec, out_fmu, scheduler=address, engine="fmu", fmu_dir=fmu_dir)
        assert summary.failed == [] and summary.ran == 4
        rows, _ = _tables(out_fmu)
        same = reference[0][reference[0]["sample_id"].isin([-1, 0]) & (reference[0]["law"] != "mrac")]
        pd.testing.assert_frame_equal(rows, same.reset_index(drop=True), check_exact=True)
    finally:
        for p in reversed(procs):
            kill_group(p)


def test_samples_equal_to_the_nominal_give_the_nominal_metrics(tmp_path: Path) -> None:
    """No sampled parameter (the mass fixed at its nominal 2 kg): every sample is the nominal run, exactly."""
    text = SPEC.split("[parameters")[0].replace('"mrac", ', "") + '\n[sets]\n"plant.m" = 2.0\n'
    report, figures = write_report(_loop_campaign(tmp_path, text).out)
    rows = pd.read_parquet(tmp_path / "out" / RESULTS)
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=0.5, sets={"plant.m": "2.0"})
    direct = runner.run_metrics(run, runner.simulate(run, Path("."), engine="inprocess"))
    pp = summarize(rows, "mrac-pp", [])
    assert pp.n == 3 and pp.completed == 3
    for metric in ("bound_ratio_max", "L2_error", "Linf_error", "L2_position", "peak_thrust"):
        value = direct.get(metric, rows.loc[rows["law"] == "mrac-pp", metric].iloc[0])
        assert pp.quantiles[metric] == [value] * 5  # every quantile is the nominal value, to the bit
        assert pp.nominal[metric] == value
    assert direct["bound_ratio_max"] is not None and direct["peak_thrust"] is not None
    assert pp.quantiles["min_altitude"] == [None] * 5 and direct["min_altitude"] is None  # no take-off in 0.5 s
    assert (pp.violation.k, pp.violation.n, pp.violation.low) == (0, 3, 0.0)
    assert pp.violation.high == pytest.approx(Z95**2 / (3 + Z95**2))  # 0.5615
    pd_summary = summarize(rows, "PDController", [])
    assert pd_summary.violation is None and pd_summary.completed == 3
    text = report.read_text()
    assert "| mrac-pp | 3 | 1.000 | 0.000 [0.000, 0.561] (0/3) | completed: 3 |" in text
    assert "| PDController | 3 | 1.000 | no bound | completed: 3 |" in text
    assert {p.name for p in figures} == {"envelopes.png", "ecdf.png"}  # no sampled parameter: no sensitivity


def test_the_report_of_a_campaign_with_a_seed_and_a_diverged_law(tmp_path: Path) -> None:
    """A seed parameter (the turbulence study's wind.seed) has no rank correlation: the report leaves it out of the
    Spearman table (it raised KeyError); a diverged law's bound ratio of 1e275 or inf is counted, not drawn (a log
    axis up to it ticked past the largest double: OverflowError)."""
    text = SPEC.replace('laws = ["mrac-pp", "mrac", "PDController"]', 'laws = ["mrac", "PDController"]')
    text = text.replace(
        "[parameters.",
        'disturbances = { wind = "dryden" }\n\n[parameters."wind.seed"]\ndistribution = "seed"\n\n[parameters.',
        1,
    )
    report, paths = write_report(_loop_campaign(tmp_path, text).out)
    body = report.read_text()
    assert "| law | plant.C_la | plant.m |" in body and "wind.seed" not in body.split("Which uncertainty")[1]
    assert "sensitivity_mrac.png" in {p.name for p in paths}
    rows = pd.read_parquet(tmp_path / "out" / RESULTS)
    from cosim.campaign import figures

    mrac = rows[rows["law"] == "mrac"].copy()
    mrac.loc[mrac.index[1], "bound_ratio_max"] = 6.0e274  # what the V.A turbulence study's classical runs reached
    mrac.loc[mrac.index[2], "bound_ratio_max"] = float("inf")
    out = figures.sensitivity_figure(mrac, "mrac", ["plant.C_la"], tmp_path / "s.png", "t")
    assert out is not None and out.stat().st_size > 0
