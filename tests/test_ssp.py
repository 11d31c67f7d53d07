"""The SSP archive: valid SSP 1.0, and the same trajectories in fmpy.ssp, libcosim, ecos and the master."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd

from cosim.cli import main
from cosim.core.master import simulate
from cosim.interop import engines
from cosim.interop.crosscheck import compare_engines
from cosim.interop.ssp import PARAMETER_SET, export_ssp
from cosim.loop.systems import closed_loop

#: The safe short comparison run: MRAC-PP with K_hat(t0) = K_nominal holds the weight. Under Jacobi
#: coupling this loop leaves its constraint set at 0.51 s (test_closed_loop.py), so the run stops at 0.5 s.
HOLDING = {"controller.law": "mrac-pp", "controller.K_hat0_scale": 1.0}
MRAC_STOP = 0.5
#: The PD loop runs past the jump of (65) at 2.5 s: fmpy.ssp and ecos add up t += h in floating point (250
#: steps of 0.01 s end at 2.4999999999999907 s), so the jump lands one step later in them than in libcosim
#: (integer nanoseconds); the master on each engine's clock (MASTER_OPTIONS) does the same.
PD_STOP = 3.0


@pytest.fixture(scope="module")
def mrac_ssp(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ssp") / "loop.ssp"
    return export_ssp(closed_loop().with_parameters(HOLDING), fmu_dir, out, MRAC_STOP, 0.01)


def test_the_archive_is_ssp_1_0_with_every_connection_fmu_parameter_and_the_experiment(mrac_ssp: Path) -> None:
    ssd = read_ssd(str(mrac_ssp))  # fmpy validates it against the SSP 1.0 schema
    got = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    want = {(c.src, c.src_port, c.dst, c.dst_port) for c in closed_loop().connections}
    assert got == want
    with zipfile.ZipFile(mrac_ssp) as zf:
        names = set(zf.namelist())
        assert {f"resources/{f}" for f in closed_loop().components.values()} <= names
        ssv = zf.read("resources/controller.ssv").decode()
    assert f'name="{PARAMETER_SET}"' in ssv and '<ssv:Enumeration value="mrac-pp"' in ssv and 'value="1.0"' in ssv
    info = engines.read_ssp(mrac_ssp)
    assert (info.start_time, info.stop_time, info.step) == (0.0, MRAC_STOP, 0.01)
    assert info.parameters == {"controller": {"law": ("Enumeration", "mrac-pp"), "K_hat0_scale": ("Real", "1.0")}}


def test_libcosim_and_ecos_equal_the_masters_jacobi(fmu_dir: Path, mrac_ssp: Path) -> None:
    """On the engine's own clock and protocol the master makes the same calls: the records agree to the bit.

    (On the master's default clock they do not: libcosim's steps differ from 0.01 s by ulps, and this loop,
    whose M_y reaches 413 N m at the 0.01 s step, amplifies that to 1e-9 in 0.5 s.)"""
    rows = compare_engines(closed_loop().with_parameters(HOLDING), fmu_dir, MRAC_STOP, 0.01, ("libcosim", "ecos"))
    for r in rows:
        assert r.engine_result.completed and r.master_result.completed, r.engine
        assert len(r.engine_result.time) == 50 and r.differences, r.engine
        assert r.max_relative == 0.0, (r.engine, r.worst, r.max_relative)
    gs = simulate(closed_loop().with_parameters(HOLDING), fmu_dir, MRAC_STOP, 0.01)
    ecos = rows[1].engine_result
    assert np.max(np.abs(gs["plant.z"][1:] - ecos["plant.z"])) > 1e-4  # and Gauss-Seidel is another trajectory


def test_fmpy_ssp_starts_from_zero_inputs_and_the_master_can_do_the_same(fmu_dir: Path, mrac_ssp: Path) -> None:
    """fmpy.ssp writes 0.0 to every connected input before the first step: theta = 0 kills MRAC-PP at once."""
    result = engines.run("fmpy", mrac_ssp)
    assert not result.completed and "fmi2DoStep failed" in result.stop_reason and len(result.time) == 0
    system = closed_loop().with_parameters(HOLDING)
    master = simulate(system, fmu_dir, MRAC_STOP, 0.01, **engines.MASTER_OPTIONS["fmpy"])
    assert not master.completed and "controller refused the step at t = 0.01 s" in master.stop_reason
    assert "left the constraint set" in master.stop_reason


def test_the_pd_loop_in_all_three_engines_equals_the_master(fmu_dir: Path, tmp_path: Path, capsys) -> None:  # noqa: ANN001
    """The PD controller swapped in by --controller: the archive and all three engines take it."""
    ssp = tmp_path / "pd.ssp"
    argv = ["engines", "--system", "closed-loop", "--controller", "PDController", "--fmus", str(fmu_dir)]
    assert main([*argv, "--stop-time", str(PD_STOP), "--ssp", str(ssp)]) == 0
    table = capsys.readouterr().out
    assert table.count("identical") == 3 and "DIFFER" not in table  # each engine on its own clock: to the bit
    with zipfile.ZipFile(ssp) as zf:
        assert 'source="resources/PDController.fmu"' in zf.read("SystemStructure.ssd").decode()
    system = closed_loop().with_component("controller", "PDController.fmu")
    for r in compare_engines(system, fmu_dir, PD_STOP, 0.01, engines.ENGINES):
        assert r.engine_result.completed and len(r.engine_result.time) == 300, r.engine
        assert r.max_relative == 0.0, (r.engine, r.worst, r.max_relative)


def test_sampling_after_the_exchange_changes_records_not_the_trajectory(fmu_dir: Path) -> None:
    system = closed_loop().with_parameters(HOLDING)
    a = simulate(system, fmu_dir, 0.3, 0.01, coupling="jacobi")
    b = simulate(system, fmu_dir, 0.3, 0.01, coupling="jacobi", jacobi_sample="after-exchange")
    for col in ("plant.x", "plant.z", "plant.theta", "plant.q"):
        np.testing.assert_array_equal(a[col], b[col])
    assert np.max(np.abs(a["controller.M_y"] - b["controller.M_y"])) > 0  # fed back one step later


def test_export_ssp_cli(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "system.ssp"
    argv = ["export-ssp", "--fmus", str(fmu_dir), "--preset", "literal", "--set", "controller.m=2.5"]
    assert main([*argv, "--out", str(out)]) == 0  # the scenario state-tracking (Sec V.A) by default
    info = engines.read_ssp(out)
    assert info.stop_time == 50.0 and info.parameters["reference"]["trajectory"] == ("Enumeration", "state-tracking")
    assert info.parameters["controller"]["m"] == ("Real", "2.5")
    assert main(["export-ssp", "--fmus", str(fmu_dir), "--set", "controller.nope=1", "--out", str(out)]) == 2
