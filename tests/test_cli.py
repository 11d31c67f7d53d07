"""The command line: results on disk with units, one-line errors without tracebacks."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import EXIT_BUG, commands, main
from cosim.core.results import Results
from cosim.provenance import project_version


def tailsitter(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=600
    )


def test_simulate_open_loop_writes_results_with_units(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "res"
    p = tailsitter(
        "simulate",
        "--fmus",
        str(fmu_dir),
        "--stop-time",
        "2",
        "--step",
        "0.05",
        "--set",
        "plant.T_upper=0",
        "--set",
        "plant.T_lower=0",
        "--set",
        "plant.rho=0",
        "--out",
        str(out),
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    r = Results.read_csv(out / "results.csv")
    with open(out / "results.csv") as f:
        header = next(csv.reader(f))
    assert header[0] == "time" and "plant.z" in header and "plant.theta" in header
    np.testing.assert_allclose(r["plant.z"], 9.81 * r.time**2 / 2, atol=1e-10)
    assert r.units["plant.z"] == "m" and r.units["plant.vz"] == "m/s" and r.units["plant.M_a"] == "N.m"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] is True and metrics["final_time"] == 2.0


def _assert_one_line_error(p: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert lines[0].startswith("tailsitter: error: ")
    assert "Traceback" not in p.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_system_file_with_missing_port_fails_in_one_line(fmu_dir: Path, tmp_path: Path) -> None:
    system = tmp_path / "bad.json"
    system.write_text(
        json.dumps(
            {
                "components": {"plant": "QuadBiplane", "allocator": "ThrustAllocator"},
                "connections": [["allocator.T_upper", "plant.T_middle"]],
            }
        )
    )
    p = tailsitter("simulate", "--system", str(system), "--fmus", str(fmu_dir), "--out", "r", cwd=tmp_path)
    _assert_one_line_error(p, "plant", "T_middle")


def test_bad_values_fail_in_one_line(fmu_dir: Path, tmp_path: Path) -> None:
    base = ("simulate", "--fmus", str(fmu_dir), "--out", "r", "--stop-time", "0.1")
    _assert_one_line_error(tailsitter(*base, "--set", "plant.mass=2", cwd=tmp_path), "mass")
    _assert_one_line_error(tailsitter(*base, "--set", "plant.m=-1", cwd=tmp_path), "m = -1", "range")
    _assert_one_line_error(tailsitter(*base, "--set", "plant.m", cwd=tmp_path), "NAME=VALUE")
    _assert_one_line_error(tailsitter(*base, "--system", "nowhere.json", cwd=tmp_path), "nowhere.json")


def test_a_stop_time_off_the_step_grid_ends_with_a_shorter_last_step(fmu_dir: Path, tmp_path: Path) -> None:
    """0.1 s with a 0.03 s step: 0, 0.03, 0.06, 0.09, then a last step of 0.01 s to 0.1 s (issue #11)."""
    p = tailsitter(
        "simulate", "--fmus", str(fmu_dir), "--out", "r", "--stop-time", "0.1", "--step", "0.03", cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    r = Results.read_csv(tmp_path / "r" / "results.csv")
    np.testing.assert_allclose(r.time, [0.0, 0.03, 0.06, 0.09, 0.1], rtol=0, atol=1e-15)
    assert r.time[-1] == 0.1


def test_a_run_that_stops_early_exits_3_with_its_cause_and_keeps_its_results(fmu_dir: Path, tmp_path: Path) -> None:
    """Scripts tell a stopped run from a completed one: exit 3, the cause on stderr, the rows so far on disk."""
    args = ("simulate", "--fmus", str(fmu_dir), "--out", "r", "--stop-time", "2", "--step", "0.01")
    p = tailsitter(
        *args, "--set", "plant.T_upper=0", "--set", "plant.T_lower=0", "--max-abs", "plant.z=0.5", cwd=tmp_path
    )
    assert p.returncode == 3, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "|plant.z| = " in lines[0] and "exceeded the limit 0.5" in lines[0], p.stderr
    r = Results.read_csv(tmp_path / "r" / "results.csv")
    assert 0.3 < r.time[-1] < 0.33 and r["plant.z"][-1] > 0.5 >= r["plant.z"][-2]  # z = g t^2 / 2 crosses 0.5 m
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert metrics["completed"] is False and metrics["final_time"] == r.time[-1]


# ------------------------------------------------------------------ a bug is not a user error (issue #23)
@pytest.mark.parametrize("error", [KeyError("missing"), ValueError("bad state"), OSError(5, "I/O error")])
def test_a_bug_inside_a_command_keeps_its_traceback_and_asks_for_a_report(
    error: Exception, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """KeyError, ValueError and OSError used to be printed as a one-line "error", exit 2: a bug hidden as input."""

    def buggy(args: object) -> int:
        raise error

    monkeypatch.setattr(commands, "cmd_simulate", buggy)
    assert main(["simulate", "--scenario", "state-tracking", "--dry-run"]) == EXIT_BUG == 70
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0] == "Traceback (most recent call last):"
    assert lines[-2] == f"{type(error).__name__}: {error}" and "in buggy" in "\n".join(lines)
    assert lines[-1] == (
        f"tailsitter: internal error: this is a bug in tailsitter-mrac {project_version()}; please report it "
        "with the command and the traceback above"
    )
    assert not any(line.startswith("tailsitter: error:") for line in lines)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("plant.m=abc", "plant.m is Real"),
        ("plant.m", "--set 'plant.m': expected NAME=VALUE, e.g. --set plant.m=2.5"),
        ("plnt.m=1", "--set plnt.m: no component 'plnt'"),
    ],
)
def test_a_bad_set_is_still_one_line_with_exit_2(value: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["simulate", "--scenario", "state-tracking", "--engine", "inprocess", "--dry-run", "--set", value]
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tailsitter: error: ") and message in lines[0], lines


def test_a_relative_csv_trajectory_is_the_users_file_through_the_fmu(fmu_dir: Path, tmp_path: Path) -> None:
    """--set reference.trajectory=csv --set reference.trajectory_file=rel.csv reads the file in the user's working
    directory (made absolute by the CLI, since the FMU itself never looks in the host's working directory); a
    missing one, or a file given as the trajectory's item, is one line that says what to type."""
    (tmp_path / "rel.csv").write_text("time,x_user,z_user\n0,0,0\n1,2,-3\n")
    args = ["simulate", "--scenario", "state-tracking", "--law", "mrac-pp", "--stop-time", "0.05", "--fmus"]
    args += [str(fmu_dir), "--set", "reference.trajectory=csv", "--set"]
    p = tailsitter(*args, "reference.trajectory_file=rel.csv", "--out", "o", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    with open(tmp_path / "o" / "results.csv") as f:
        last = list(csv.DictReader(f))[-1]
    assert float(last["reference.x_user"]) == pytest.approx(2.0 * float(last["time"]), rel=1e-12)
    p = tailsitter(*args, "reference.trajectory_file=missing.csv", "--out", "o2", cwd=tmp_path)
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0
    assert "--set reference.trajectory_file=missing.csv: no such file in the working directory" in p.stderr
    p = tailsitter(*args, "reference.trajectory=rel.csv", "--out", "o3", cwd=tmp_path)
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0
    assert p.stderr.strip().endswith(
        "trajectory is one of state-tracking, state-tracking-continuous, state-tracking-c1, output-tracking, csv; a "
        "CSV file is --set reference.trajectory=csv --set reference.trajectory_file=rel.csv"
    ), p.stderr
