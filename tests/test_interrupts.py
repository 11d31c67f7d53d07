"""A long run killed with SIGKILL leaves a readable CSV; SIGINT leaves the CSV and the metrics so far."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.core.results import Results
from cosim.core.stops import catch_sigint, restore_sigint

STEP = 0.001


def _start(fmu_dir: Path, out: Path, engine: str) -> subprocess.Popen[str]:
    """A 3000 s hover (within the 5e7-cell recording guard), running until 1000 rows are in its results.csv."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim.cli", "simulate", "--fmus", str(fmu_dir), "--stop-time", "3000",
         "--step", str(STEP), "--out", str(out), "--engine", engine],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    _wait_for_rows(out / "results.csv", 1000, proc)
    return proc


#: Every engine streams its rows and handles SIGINT the same way (one kernel).
ENGINES = pytest.mark.parametrize("engine", ["fmu", "inprocess"])


def _wait_for_rows(csv_path: Path, rows: int, proc: subprocess.Popen[str], timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        if csv_path.exists() and csv_path.read_text().count("\n") > rows:
            return
        time.sleep(0.2)
    raise AssertionError(f"{csv_path} did not reach {rows} rows")


def _check_rows(r: Results) -> None:
    assert len(r.time) > 100
    np.testing.assert_allclose(np.diff(r.time), STEP, rtol=1e-6)
    assert np.all(np.abs(r["plant.z"]) < 1e-6)  # hovering on its start thrusts: the rows are real values


@ENGINES
def test_sigkill_leaves_a_readable_csv_of_every_flushed_step(fmu_dir: Path, tmp_path: Path, engine: str) -> None:
    out = tmp_path / "killed"
    proc = _start(fmu_dir, out, engine)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    r = Results.read_csv(out / "results.csv")
    _check_rows(r)
    assert r.units["plant.z"] == "m"


@ENGINES
def test_sigint_writes_csv_and_metrics_and_exits_non_zero(fmu_dir: Path, tmp_path: Path, engine: str) -> None:
    out = tmp_path / "interrupted"
    proc = _start(fmu_dir, out, engine)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    r = Results.read_csv(out / "results.csv")
    _check_rows(r)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] is False
    assert metrics["stop_reason"].startswith("interrupted by SIGINT")
    assert metrics["final_time"] == r.time[-1]


def _deliver_sigint() -> None:
    """Send SIGINT to this process and let Python run its handler (at the next bytecode boundaries)."""
    os.kill(os.getpid(), signal.SIGINT)
    for _ in range(1000):
        pass


def test_sigint_in_initialization_ends_the_run_at_its_start() -> None:
    """A Ctrl-C while the units initialize (a controller's design takes seconds) never lands in a model's code:
    the run ends at t_0 with its one row and the reason, the caller's handler back in place."""
    from cosim import runner

    before = signal.getsignal(signal.SIGINT)
    run = runner.prepare(system="open-loop", stop_time=1.0)
    with runner.make_kernel(run.system, Path("none"), engine="inprocess") as kernel:
        unit = kernel.units["plant"]
        leave = unit.exit_initialization

        def leave_with_sigint() -> None:
            _deliver_sigint()
            leave()

        unit.exit_initialization = leave_with_sigint  # type: ignore[method-assign]
        try:
            r = kernel.run(1.0, 0.01)
        except KeyboardInterrupt:  # not raised through pytest, which would end the session
            pytest.fail("SIGINT in initialization raised KeyboardInterrupt inside the model's call")
    assert r.stop.kind == "interrupted" and r.stop_reason == "interrupted by SIGINT at t = 0 s"
    assert list(r.time) == [0.0] and r["plant.z"][0] == 0.0
    assert signal.getsignal(signal.SIGINT) is before


def test_sigint_reaches_every_catcher_and_one_caught_before_a_catcher_is_in_its_flag() -> None:
    """Nested catchers (compare's around its runs, the kernel's in each): one SIGINT sets both flags, and one the
    outer caught between two runs is in the next run's flag from its start, so that run stops at once."""
    before = signal.getsignal(signal.SIGINT)
    outer: list[bool] = []
    replaced = catch_sigint(outer)
    try:
        first: list[bool] = []
        previous = catch_sigint(first)
        _deliver_sigint()
        restore_sigint(previous)
        assert first == [True] and outer == [True]
        second: list[bool] = []
        previous = catch_sigint(second)
        assert second == [True]  # caught by the outer catcher before this one was on
        restore_sigint(previous)
    finally:
        restore_sigint(replaced)
    assert signal.getsignal(signal.SIGINT) is before
