"""Every results folder of simulate and compare says what made it, from before the run (issue #22)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

from cosim import runner
from cosim.provenance import ROOT, code_digest, source_hashes

PACKAGES = ("numpy", "scipy", "fmpy", "pythonfmu", "cvxpy", "clarabel", "dask")


def tailsitter(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def check_common(prov: dict) -> None:
    """The facts every provenance.json holds: commit, dirty flag, code digest, package versions."""
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    assert prov["commit"] == head.stdout.strip() and len(prov["commit"]) == 40
    assert isinstance(prov["dirty"], bool)
    assert prov["code_digest"] == code_digest.__wrapped__(ROOT)  # uncached: the tree's digest now
    for name in PACKAGES:
        assert prov["packages"][name] == metadata.version(name), name


def test_simulate_on_the_fmus_records_the_files_it_ran(fmu_dir: Path, tmp_path: Path) -> None:
    p = tailsitter("simulate", "--fmus", str(fmu_dir), "--stop-time", "0.05", "--out", "r", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    prov = json.loads((tmp_path / "r" / "provenance.json").read_text())
    check_common(prov)
    assert prov["engine"] == "fmu" and prov["fmus_from"] == "files"
    assert prov["components"] == {"plant": str(fmu_dir.absolute() / "QuadBiplane.fmu")}
    assert prov["fmu_build_hashes"] == {"plant": source_hashes()["QuadBiplane"]}
    assert prov["stale_fmus_allowed"] is False and prov["stale_fmus"] == []
    assert (tmp_path / "r" / "metrics.json").exists()


def test_an_inprocess_run_records_the_installed_sources(tmp_path: Path) -> None:
    run = runner.prepare(system="open-loop", stop_time=0.05)
    runner.execute(run, tmp_path / "none", tmp_path / "r", engine="inprocess")
    prov = json.loads((tmp_path / "r" / "provenance.json").read_text())
    check_common(prov)
    assert prov["engine"] == "inprocess" and prov["fmus_from"] == "installed sources"
    assert prov["fmu_build_hashes"] == source_hashes()


def test_compare_writes_it_once_at_its_top_level(tmp_path: Path) -> None:
    args = ("compare", "--engine", "inprocess", "--stop-time", "0.05", "--laws", "mrac", "mrac-pp", "--out", "c")
    p = tailsitter(*args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    check_common(json.loads((tmp_path / "c" / "provenance.json").read_text()))
    assert sorted(x.relative_to(tmp_path / "c").as_posix() for x in (tmp_path / "c").rglob("provenance.json")) == [
        "provenance.json"
    ]
    assert json.loads((tmp_path / "c" / "comparison.json").read_text())["provenance"] == "provenance.json"


def test_a_refused_run_has_its_provenance(fmu_dir: Path, tmp_path: Path) -> None:
    """The plant refuses m = -1 at initialization: exit 2, no results, and the folder says what was run."""
    p = tailsitter("simulate", "--fmus", str(fmu_dir), "--set", "plant.m=-1", "--out", "r", cwd=tmp_path)
    assert p.returncode == 2 and "m = -1" in p.stderr
    assert not (tmp_path / "r" / "metrics.json").exists()
    check_common(json.loads((tmp_path / "r" / "provenance.json").read_text()))


def test_a_killed_run_has_its_provenance(tmp_path: Path) -> None:
    out = tmp_path / "r"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim.cli", "simulate", "--engine", "inprocess", "--stop-time", "3000",
         "--step", "0.001", "--out", str(out)],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not ((out / "results.csv").exists() and (out / "results.csv").read_text().count("\n") > 10):
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.1)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=30)
    assert not (out / "metrics.json").exists()
    check_common(json.loads((out / "provenance.json").read_text()))
