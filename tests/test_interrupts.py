"""A long run killed with SIGKILL leaves a readable CSV; SIGINT leaves the CSV and the metrics so far."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.core.results import Results

STEP = 0.001


def _start(fmu_dir: Path, out: Path, engine: str) -> subprocess.Popen[str]:
    """A 5000 s hover, running until at least 1000 rows are in its results.csv."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim.cli", "simulate", "--fmus", str(fmu_dir), "--stop-time", "5000",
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
