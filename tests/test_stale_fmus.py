"""An FMU built from other sources than the installed ones is rebuilt, run only when allowed, refused in process.

The stale FMU is a copy of the session's QuadBiplane.fmu whose modelDescription carries another build hash
(issue #22): the check reads that hash, so the copy is stale to it as an FMU of edited sources would be.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from cosim.core.errors import SystemDescriptionError, TailsitterError
from cosim.loop.inprocess import InProcessMaster
from cosim.loop.systems import open_loop
from cosim.provenance import fmu_build_hash, source_hashes

OLD = "0000000000"


def tailsitter(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def rebadge(src: Path, dst: Path, build: str | None) -> Path:
    """A copy of a project FMU whose description says ``build`` as its build hash (None: no build hash)."""
    new = b"" if build is None else f"(tailsitter-mrac build {build})".encode()
    old = f"(tailsitter-mrac build {fmu_build_hash(src)})".encode()
    dst.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as b:
        for item in a.infolist():
            data = a.read(item.filename)
            if item.filename == "modelDescription.xml":
                assert old in data
                data = data.replace(old, new)
            b.writestr(item, data)
    return dst


@pytest.fixture
def stale_dir(fmu_dir: Path, tmp_path: Path) -> Path:
    """A folder of every session FMU, its QuadBiplane.fmu stale (build hash OLD)."""
    folder = tmp_path / "stale"
    folder.mkdir()
    for fmu in fmu_dir.glob("*.fmu"):
        shutil.copy(fmu, folder / fmu.name)
    rebadge(fmu_dir / "QuadBiplane.fmu", folder / "QuadBiplane.fmu", OLD)
    assert fmu_build_hash(folder / "QuadBiplane.fmu") == OLD
    return folder


def test_simulate_rebuilds_a_stale_fmu_with_one_line_saying_so(stale_dir: Path, tmp_path: Path) -> None:
    sources = source_hashes()["QuadBiplane"]
    p = tailsitter("simulate", "--fmus", str(stale_dir), "--stop-time", "0.05", "--out", "r", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "QuadBiplane.fmu" in lines[0] and OLD in lines[0] and sources in lines[0], p.stderr
    assert fmu_build_hash(stale_dir / "QuadBiplane.fmu") == sources
    prov = json.loads((tmp_path / "r" / "provenance.json").read_text())
    assert prov["fmu_build_hashes"] == {"plant": sources}
    assert prov["stale_fmus"] == [] and prov["stale_fmus_allowed"] is False


def test_export_ssp_rebuilds_a_stale_fmu(stale_dir: Path, tmp_path: Path) -> None:
    p = tailsitter("export-ssp", "--system", "open-loop", "--fmus", str(stale_dir), "--out", "x.ssp", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "rebuilding stale" in p.stderr and OLD in p.stderr
    assert fmu_build_hash(stale_dir / "QuadBiplane.fmu") == source_hashes()["QuadBiplane"]


def test_allow_stale_runs_it_as_built_and_labels_the_results(stale_dir: Path, tmp_path: Path) -> None:
    sources = source_hashes()["QuadBiplane"]
    args = ("simulate", "--fmus", str(stale_dir), "--stop-time", "0.05", "--out", "r", "--allow-stale")
    p = tailsitter(*args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert fmu_build_hash(stale_dir / "QuadBiplane.fmu") == OLD  # not rebuilt
    assert "STALE" in p.stdout and OLD in p.stdout and "--allow-stale" in p.stdout
    prov = json.loads((tmp_path / "r" / "provenance.json").read_text())
    assert prov["stale_fmus_allowed"] is True
    assert prov["fmu_build_hashes"] == {"plant": OLD}
    assert prov["stale_fmus"] == [
        {
            "component": "plant",
            "fmu": str((stale_dir / "QuadBiplane.fmu").absolute()),
            "model": "QuadBiplane",
            "built": OLD,
            "sources": sources,
        }
    ]


def test_compare_with_allow_stale_says_so_in_its_report(stale_dir: Path, tmp_path: Path) -> None:
    args = ("compare", "--fmus", str(stale_dir), "--stop-time", "0.05", "--laws", "mrac-pp", "--allow-stale")
    p = tailsitter(*args, "--out", "c", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    report = (tmp_path / "c" / "comparison.md").read_text()
    assert "STALE FMUs run as built (--allow-stale): " in report and f"plant QuadBiplane.fmu (built {OLD}" in report
    prov = json.loads((tmp_path / "c" / "provenance.json").read_text())
    assert prov["stale_fmus_allowed"] is True and prov["fmu_build_hashes"]["plant"] == OLD
    assert json.loads((tmp_path / "c" / "comparison.json").read_text())["provenance"] == "provenance.json"


def test_inprocess_refuses_a_stale_fmu_a_system_names(stale_dir: Path, tmp_path: Path) -> None:
    fmu = stale_dir / "QuadBiplane.fmu"
    system = tmp_path / "sys.json"
    system.write_text(json.dumps({"components": {"plant": str(fmu)}, "connections": []}))
    p = tailsitter("simulate", "--engine", "inprocess", "--system", str(system), "--stop-time", "0.05", "--out", "r",
                   cwd=tmp_path)  # fmt: skip
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tailsitter: error: component plant: "), p.stderr
    assert str(fmu) in lines[0] and OLD in lines[0] and "--engine fmu" in lines[0] and "rebuild" in lines[0]
    assert not (tmp_path / "r" / "results.csv").exists()
    prov = json.loads((tmp_path / "r" / "provenance.json").read_text())  # the refused run says what it was asked
    assert prov["engine"] == "inprocess" and [s["component"] for s in prov["stale_fmus"]] == ["plant"]


def test_inprocess_runs_a_named_fmu_only_when_it_is_a_build_of_the_installed_sources(
    fmu_dir: Path, stale_dir: Path, tmp_path: Path
) -> None:
    loop = open_loop()
    assert InProcessMaster(loop, fmu_dir=fmu_dir).units["plant"].cls.__name__ == "QuadBiplane"  # fresh: runs
    assert InProcessMaster(loop, fmu_dir=tmp_path / "none").units["plant"].cls.__name__ == "QuadBiplane"  # no file
    with pytest.raises(TailsitterError, match=r"component plant: .*QuadBiplane.fmu is stale"):
        InProcessMaster(loop, fmu_dir=stale_dir)
    rebadge(fmu_dir / "QuadBiplane.fmu", tmp_path / "foreign" / "QuadBiplane.fmu", None)
    with pytest.raises(
        TailsitterError, match=r"component plant: .*QuadBiplane.fmu is not an FMU built by this project"
    ):
        InProcessMaster(loop, fmu_dir=tmp_path / "foreign")
    with pytest.raises(SystemDescriptionError, match=r"component plant: Plant.fmu is not an FMU of this project"):
        InProcessMaster(loop.with_component("plant", "Plant.fmu"), fmu_dir=fmu_dir)
