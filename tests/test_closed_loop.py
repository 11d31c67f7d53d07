"""The whole Sec V.A loop (reference, controller, allocator, plant) through FMI and in-process."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.core.master import Master, simulate
from cosim.loop.inprocess import InProcessMaster
from cosim.loop.systems import closed_loop

HOLDING = {"controller.law": "mrac-pp", "controller.K_hat0_scale": 1.0}


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_closed_loop_through_fmi_equals_in_process_to_the_bit(fmu_dir: Path, coupling: str) -> None:
    system = closed_loop().with_parameters(HOLDING)
    fmi = simulate(system, fmu_dir, 2.4, 0.01, coupling=coupling)  # before the jump of (65) at 2.5 s
    direct = InProcessMaster(system, coupling).run(2.4, 0.01)
    assert (fmi.completed, fmi.stop_reason) == (direct.completed, direct.stop_reason)
    if coupling == "gauss-seidel":
        assert fmi.completed and abs(fmi["plant.z"][-1]) > 0.5  # it climbed along (65)
    else:  # one step of delay per feedthrough link: this loop leaves its constraint set (measured: 0.51 s)
        assert not fmi.completed and "left the constraint set" in fmi.stop_reason
    for name in fmi.columns:
        np.testing.assert_array_equal(fmi[name], direct[name], err_msg=name)


def test_closed_loop_order_is_reference_plant_controller_allocator(fmu_dir: Path) -> None:
    with Master(closed_loop(), fmu_dir) as m:
        order = m.order
    assert order.index("controller") > order.index("plant")
    assert order.index("controller") > order.index("reference")
    assert order.index("allocator") > order.index("controller")


def test_a_barrier_exit_stops_the_run_with_the_controllers_own_message(fmu_dir: Path) -> None:
    """Literal Sec V.A with MRAC-PP leaves its constraint set early; the master says when and why."""
    r = simulate(closed_loop().with_parameters({"controller.law": "mrac-pp"}), fmu_dir, 10.0, 0.01)
    assert not r.completed
    assert "controller refused the step" in r.stop_reason
    assert "left the constraint set (21)" in r.stop_reason
    assert 0.5 < r.time[-1] < 10.0
    assert np.all(np.isfinite(r["plant.z"]))  # the results up to the stop are kept
