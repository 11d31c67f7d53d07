"""A CSV trajectory travels inside the SSP archive (and the container): the receiving tool reads the same data."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import simulate_fmu

from cosim import runner
from cosim.interop import engines
from cosim.interop.bundle import pack_trajectories
from cosim.interop.ssp import export_ssp
from cosim.loop.systems import closed_loop

CSV = "time,x_user,z_user\n0,0,0\n1,3,-4\n2,6,-8\n"


def test_export_ssp_packs_the_csv_into_its_reference_fmu(fmu_dir: Path, tmp_path: Path) -> None:
    (tmp_path / "traj.csv").write_text(CSV)
    ssp = tmp_path / "loop.ssp"
    args = ["export-ssp", "--scenario", "state-tracking", "--fmus", str(fmu_dir), "--stop-time", "1", "--out"]
    p = subprocess.run(
        [sys.executable, "-m", "cosim.cli", *args, str(ssp)]
        + ["--set", "reference.trajectory=csv", "--set", "reference.trajectory_file=traj.csv"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    with zipfile.ZipFile(ssp) as z:
        ssv = z.read("resources/reference.ssv").decode()
        (member,) = [n for n in z.namelist() if n.endswith("Reference.fmu")]
        (tmp_path / "inner.fmu").write_bytes(z.read(member))
    assert '<ssv:Enumeration value="csv"' in ssv and '<ssv:String value="trajectories/traj.csv"' in ssv
    assert str(tmp_path) not in ssv  # no path of this machine
    with zipfile.ZipFile(tmp_path / "inner.fmu") as z:
        assert z.read("resources/trajectories/traj.csv").decode() == CSV
    # a third-party host (fmpy, from another working directory) reads the packed file
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = simulate_fmu(
        str(tmp_path / "inner.fmu"),
        stop_time=1.0,
        step_size=0.5,
        output_interval=0.5,
        start_values={"trajectory": 5, "trajectory_file": "trajectories/traj.csv"},  # item 5: csv
    )
    assert r["x_user"][-1] == pytest.approx(3.0) and r["z_user"][-1] == pytest.approx(-4.0)


def test_fmpy_ssp_flies_the_packed_csv_of_the_ssv(fmu_dir: Path, tmp_path: Path) -> None:
    """fmpy.ssp sets trajectory = csv (by item value) and the packed trajectory_file from the .ssv, and flies
    the table (the PD loop: MRAC leaves its constraint set at fmpy's zero-input start, tests/test_ssp.py)."""
    (tmp_path / "traj.csv").write_text(CSV)
    system = closed_loop().with_component("controller", "PDController.fmu")
    system = system.with_parameters(
        {"reference.trajectory": "csv", "reference.trajectory_file": str(tmp_path / "traj.csv")}
    )
    ssp = export_ssp(system, fmu_dir, tmp_path / "pd.ssp", 1.0, 0.01)
    flown = engines.run("fmpy", ssp)
    assert flown.completed, flown.stop_reason
    # at t = 1 s, as fmpy.ssp adds up t += h
    assert flown["reference.x_user"][-1] == pytest.approx(3.0, rel=1e-12)
    assert flown["reference.z_user"][-1] == pytest.approx(-4.0, rel=1e-12)


def test_a_missing_csv_is_one_error_and_named_trajectories_are_left_alone(fmu_dir: Path, tmp_path: Path) -> None:
    run = runner.prepare(scenario="state-tracking")
    same, notes = pack_trajectories(run.system, fmu_dir, tmp_path)
    assert same is run.system and notes == []  # the trajectory is a named one: nothing to pack
    missing = run.system.with_parameters(
        {"reference.trajectory": "csv", "reference.trajectory_file": str(tmp_path / "none.csv")}
    )
    with pytest.raises(Exception, match=r"^reference.trajectory_file = '.*none.csv': no such CSV file to pack$"):
        pack_trajectories(missing, fmu_dir, tmp_path)
