"""Sec V.A through the FMUs: the reproduction preset flies with MRAC-PP inside its bound; each deviation is needed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import scenario_run

from cosim import paper as scenarios
from cosim import runner
from cosim.paper.metrics import compute_metrics

SCENARIO = scenarios.get("state-tracking")


@pytest.fixture(scope="module")
def pp_run(fmu_dir: Path):
    return scenario_run(fmu_dir, "state-tracking", "mrac-pp")  # reproduction preset, default step, through FMI


@pytest.mark.slow
def test_reproduction_preset_flies_sec_va_with_mrac_pp_inside_its_bound(pp_run) -> None:
    run, r, m = pp_run
    assert run.preset == "reproduction" and run.step == SCENARIO.step
    assert r.completed and r.time[-1] == pytest.approx(50.0)
    assert m["bound_violated"] is False
    assert np.all(r["controller.eMe"] < r["controller.eMe_bound"])  # at every communication point
    assert m["bound_ratio_max"] < 0.5
    assert abs(r["plant.x"][-1] - 110.0) < 0.5 and abs(r["plant.z"][-1]) < 0.05  # landed at the end of (65)
    assert np.max(-r["plant.z"]) > 1.9  # it flew the 2 m plateau
    assert m["peak_thrust"] < 40.0  # the paper's remark on Fig 15: within a COTS thrust-to-weight of two


@pytest.mark.slow
def test_classical_mrac_under_the_preset_stops_cleanly_with_its_reason(fmu_dir: Path) -> None:
    run = runner.prepare(scenario="state-tracking", law="mrac")
    r = runner.simulate(run, fmu_dir)
    m = compute_metrics(r, step=run.step)
    assert not r.completed
    assert "non-finite" in r.stop_reason or "refused the step" in r.stop_reason
    assert m["bound_violated"] is True and m["first_violation_time"] < r.time[-1]
    assert np.all(np.isfinite(r["plant.z"][:-1]))  # the results up to the stop are kept


@pytest.mark.parametrize("deviation", [d.name for d in SCENARIO.deviations])
def test_each_deviation_reverted_alone_makes_mrac_pp_leave_its_bound(deviation: str) -> None:
    """The ablation behind every deviation of the preset (same numbers as the FMUs, in-process for speed)."""
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", without=(deviation,))
    r = runner.simulate(run, Path("unused"), engine="inprocess")
    assert not r.completed
    assert "left the constraint set" in r.stop_reason
    assert r.time[-1] < 10.0  # measured at 5 ms: 2.5 s (k-hat0), 2.8 s (k-g0), 6.1 s (q-transient), 2.7 s (c1)


@pytest.mark.parametrize("deviation", SCENARIO.deviations, ids=lambda d: d.name)
def test_each_deviation_has_its_literal_value_selectable(deviation: scenarios.Deviation, fmu_dir: Path) -> None:
    literal = SCENARIO.parameters("literal", "mrac-pp")
    reverted = SCENARIO.parameters("reproduction", "mrac-pp", without=(deviation.name,))
    reproduction = SCENARIO.parameters("reproduction", "mrac-pp")
    for key, value in deviation.literal.items():
        assert literal[key] == value and reverted[key] == value
    for key, value in deviation.value.items():
        assert reproduction[key] == value and value != deviation.literal[key]
    for other in SCENARIO.deviations:
        if other is not deviation:
            assert all(reverted[k] == v for k, v in other.value.items())
    # the FMUs accept the literal values
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", without=(deviation.name,), stop_time=0.05)
    assert runner.simulate(run, fmu_dir).completed


def test_literal_preset_is_the_paper_read_literally() -> None:
    values = SCENARIO.parameters("literal", "mrac-pp")
    assert values["reference.trajectory"] == "state-tracking"
    assert values["controller.K_hat0_scale"] == 0.0 and values["controller.K_g0_scale"] == 0.5
    assert SCENARIO.active_deviations("literal") == ()
    with pytest.raises(scenarios.TailsitterError, match="no deviation 'nope'"):
        SCENARIO.active_deviations("reproduction", ("nope",))
