"""Sec V.B through the FMUs: what the default preset and the classical law do on (67), and why.

No preset found keeps e~^T M~ e~ < kappa^2 over 0-95 s through the thrust realization (62)-(64)
(docs/output-tracking.md); the reproduction preset is the best variant found and must stop cleanly when
its bound is left, holding it until then. The ideal-actuation diagnostic shows the adaptive law itself.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import scenario_run

from cosim import compare, runner
from cosim import paper as scenarios
from cosim.paper.metrics import compute_metrics

SCENARIO = scenarios.get("output-tracking")


@pytest.fixture(scope="module")
def pp_run(fmu_dir: Path):
    return scenario_run(fmu_dir, "output-tracking", "mrac-pp-output")  # reproduction preset, default step, through FMI


@pytest.fixture(scope="module")
def classical_run(fmu_dir: Path):
    run = runner.prepare(scenario="output-tracking", law="mrac-output")
    results = runner.simulate(run, fmu_dir)
    return run, results, compute_metrics(results, step=run.step)


def test_default_preset_holds_its_bound_until_it_stops_cleanly_at_the_climb(pp_run) -> None:
    run, r, m = pp_run
    assert run.preset == "reproduction" and run.step == SCENARIO.step == 0.001
    assert not r.completed
    assert "refused the step" in r.stop_reason and "constraint set (32)" in r.stop_reason
    t_stop = r.time[-1]
    assert 10.0 < t_stop < 13.0  # it hovers, climbs at t = 10 s, and leaves its bound during the climb
    eme, bound = r["controller.eMe"], r["controller.eMe_bound"]
    np.testing.assert_array_equal(bound, 35.0)
    assert np.all(eme[:-1] < bound[:-1])  # the bound held at every communication point before the stop ...
    assert eme[-1] >= bound[-1]  # ... and the point that stopped it is the one outside
    assert m["first_violation_time"] == pytest.approx(t_stop)
    assert np.max(-r["plant.z"]) > 0.9  # it was climbing towards z_user = -4 m
    assert np.all(np.isfinite(r["plant.z"]))  # the results up to the stop are kept


def test_classical_law_diverges_and_is_stopped_at_the_runaway_limit(classical_run) -> None:
    run, r, m = classical_run
    assert not r.completed
    assert "plant.q" in r.stop_reason and "exceeded the limit 50" in r.stop_reason
    assert r.time[-1] < 0.1
    assert m["bound_violated"] is True
    assert np.all(np.isfinite(r["plant.theta"]))


def test_compare_table_says_how_each_run_ended(pp_run, classical_run, tmp_path: Path) -> None:
    runs = {"mrac-output": classical_run[0], "mrac-pp-output": pp_run[0]}
    results = {"mrac-output": classical_run[1], "mrac-pp-output": pp_run[1]}
    text = compare.report(runs, results, tmp_path)
    assert f"mrac-pp-output: stopped at t = {pp_run[1].time[-1]:.4g} s" in text
    assert "over the whole 95 s of (67): **does NOT hold**" in text
    assert "could be completed on (67): **holds**" in text
    assert (tmp_path / "fig14_weighted_error.png").exists() and (tmp_path / "fig16_aero.png").exists()
    for d in SCENARIO.deviations:
        assert f"`{d.name}`" in text


def test_literal_preset_leaves_its_bound_within_a_fraction_of_a_second() -> None:
    run = runner.prepare(scenario="output-tracking", law="mrac-pp-output", preset="literal", stop_time=2.0)
    r = runner.simulate(run, Path("unused"), engine="inprocess")
    assert not r.completed and r.time[-1] < 0.2 and "constraint set (32)" in r.stop_reason


@pytest.mark.parametrize("deviation", [d.name for d in SCENARIO.deviations])
def test_each_deviation_reverted_alone_stops_the_flight_earlier(pp_run, deviation: str) -> None:
    """The ablation behind every deviation (in-process: the same numbers as the FMUs, faster)."""
    t_preset = pp_run[1].time[-1]
    run = runner.prepare(scenario="output-tracking", law="mrac-pp-output", without=(deviation,), stop_time=t_preset)
    r = runner.simulate(run, Path("unused"), engine="inprocess")
    assert not r.completed
    assert r.time[-1] < t_preset - 0.5, (deviation, r.time[-1], r.stop_reason)


@pytest.mark.long  # 95 000 steps, about 2 min: outside the 10 min suite (README, Tests)
def test_ideal_actuation_diagnostic_holds_the_bound_over_95_s() -> None:
    """With F_X, F_Z, M_y applied as forces (no (62)-(64)), MRAC-PP completes (67) well inside its bound."""
    run = runner.prepare(scenario="output-tracking", law="mrac-pp-output", diagnostic="ideal-actuation")
    assert "diagnostic: ideal-actuation" in run.label and "allocator" not in run.system.components
    r = runner.simulate(run, Path("unused"), engine="inprocess")
    m = compute_metrics(r, step=run.step)
    assert r.completed and r.time[-1] == pytest.approx(95.0)
    assert m["bound_violated"] is False and m["bound_ratio_max"] < 0.01
    assert abs(r["plant.x"][-1] - 213.0) < 1.0 and abs(r["plant.z"][-1]) < 0.1  # the end of (67)
