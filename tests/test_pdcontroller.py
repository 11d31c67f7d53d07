"""The PD controller: same ports as MRACController, flies Sec V.A, and is swapped in by one word."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.core.master import simulate
from cosim.loop.inprocess import InProcessMaster
from cosim.loop.systems import closed_loop, load
from fmus.controller.ports import INPUTS as MRAC_INPUTS
from fmus.controller.ports import OUTPUTS as MRAC_OUTPUTS
from fmus.pdcontroller.pd import PDGains, pd_control
from fmus.pdcontroller.ports import INPUTS, OUTPUTS

HOVER = (0.0, 0.0, 0.0, 0.0, math.pi / 2, 0.0)
AT_REST = (0.0,) * 6


def test_inputs_are_those_of_the_mrac_controller_and_outputs_a_subset() -> None:
    assert [(p.name, p.unit, p.start, p.causality) for p in INPUTS] == [
        (p.name, p.unit, p.start, p.causality) for p in MRAC_INPUTS
    ]
    mrac = {p.name: p.unit for p in MRAC_OUTPUTS}
    assert {"F_X", "F_Z", "M_y", "theta_cmd"} <= {p.name for p in OUTPUTS}
    assert all(mrac.get(p.name) == p.unit for p in OUTPUTS)


def test_at_the_reference_it_commands_hover() -> None:
    g = PDGains()
    out = pd_control(HOVER, AT_REST, g)
    assert (out.F_X, out.F_Z, out.M_y) == (0.0, g.m * g.g, 0.0)
    assert out.theta_cmd == math.pi / 2


def test_limits_tilt_and_acceleration() -> None:
    g = PDGains()
    far = pd_control(HOVER, (100.0, -100.0, 0.0, 0.0, 0.0, 0.0), g)
    assert far.F_Z == pytest.approx(g.m * (g.g + g.a_max)) and far.F_X == pytest.approx(g.m * g.a_max)
    assert far.M_y < 0  # pitch towards the command (theta decreases to tilt forward)
    steep = PDGains(tilt_max=0.2)
    back = pd_control(HOVER, (-100.0, 0.0, 0.0, 0.0, 0.0, 0.0), steep)
    assert back.theta_cmd == pytest.approx(math.pi / 2 + steep.tilt_max)
    assert back.F_X == pytest.approx(-back.F_Z * math.tan(steep.tilt_max))
    with pytest.raises(ValueError, match="a_max"):
        PDGains(a_max=10.0)


def test_swapped_in_by_one_word_it_flies_sec_v_a(fmu_dir: Path, tmp_path: Path) -> None:
    """A system file whose controller is "PDController" instead of "MRACController" flies (65) for 50 s."""
    from cosim.core.system import to_json

    data = to_json(closed_loop())
    data["components"]["controller"] = "PDController"
    path = tmp_path / "pd_loop.json"
    path.write_text(json.dumps(data))
    r = simulate(load(path), fmu_dir, 50.0, 0.01)
    assert r.completed, r.stop_reason
    assert abs(r["plant.x"][-1] - 110.0) < 0.01 and abs(r["plant.z"][-1] - r["reference.z_user"][-1]) < 0.01
    assert np.max(np.abs(r["plant.theta"] - math.pi / 2)) < 0.55  # tilt_max = 0.5 rad plus the attitude error
    assert "controller.e_x" in r and "controller.eMe" not in r  # the master records what the FMU has


def test_fmi_equals_in_process_to_the_bit_both_couplings(fmu_dir: Path) -> None:
    system = closed_loop().with_component("controller", "PDController.fmu")
    for coupling in ("gauss-seidel", "jacobi"):
        fmi = simulate(system, fmu_dir, 3.0, 0.01, coupling=coupling)
        direct = InProcessMaster(system, coupling).run(3.0, 0.01)
        for name in fmi.columns:
            np.testing.assert_array_equal(fmi[name], direct[name], err_msg=name)


def test_cli_controller_option(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "pd"
    argv = ["simulate", "--system", "closed-loop", "--controller", "PDController", "--fmus", str(fmu_dir)]
    assert main([*argv, "--stop-time", "3", "--out", str(out)]) == 0
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert "controller.theta_cmd" in header and "controller.K_norm" not in header
