"""Metrics against analytic signals built by hand as Results."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.core.results import Results
from cosim.paper.metrics import (
    OUTPUT_ERROR_COLUMNS,
    PAPER_NUMBERS,
    STATE_ERROR_COLUMNS,
    TAKEOFF_ALTITUDE,
    compute_metrics,
    detect_error_columns,
    infer_step,
    l2_norm,
    metrics_table,
    takeoff_index,
)

REQUIRED_KEYS = {
    "L2_error",
    "L2_rms_error",
    "Linf_error",
    "bound_ratio_max",
    "bound_violated",
    "first_violation_time",
    "min_altitude",
    "peak_thrust",
    "completed",
    "stop_reason",
    "wall_time_s",
    "step",
    "duration",
    "went_below_ground",
    "final_time",
    "bound_ratio_max_inner",
    "bound_ratio_max_outer",
}


def make(t: np.ndarray, completed: bool = True, stop_reason: str = "completed", **cols: np.ndarray) -> Results:
    """Results with every state-error column zero unless given (keys: ``e_x`` -> controller.e_x)."""
    columns = {c: np.zeros_like(t) for c in STATE_ERROR_COLUMNS}
    for key, v in cols.items():
        component = "controller" if key.startswith("e") else key.split("__")[0]
        name = key if key.startswith("e") else key.split("__")[1]
        columns[f"{component}.{name}"] = np.broadcast_to(np.asarray(v, float), t.shape).copy()
    return Results(t, columns, completed=completed, stop_reason=stop_reason)


def test_l2_of_sine_is_sqrt_pi():
    t = np.linspace(0.0, 2 * math.pi, 20001)
    m = compute_metrics(make(t, e_x=np.sin(t)))
    assert m["L2_error"] == pytest.approx(math.sqrt(math.pi), abs=1e-4)
    assert m["L2_rms_error"] == pytest.approx(math.sqrt(0.5), abs=1e-4)  # RMS of sin
    assert m["Linf_error"] == pytest.approx(1.0, abs=1e-6)
    assert m["duration"] == pytest.approx(2 * math.pi)
    assert m["step"] == pytest.approx(2 * math.pi / 20000)


def test_constant_error_vector_exact():
    t = np.linspace(0.0, 4.0, 41)
    r = make(t, e_theta=3.0, e_z=4.0)  # ||e|| = 5 everywhere
    m = compute_metrics(r)
    assert m["Linf_error"] == pytest.approx(5.0, rel=1e-12)
    assert m["L2_error"] == pytest.approx(5.0 * 2.0, rel=1e-12)  # sqrt(25 * 4)
    assert m["L2_rms_error"] == pytest.approx(5.0, rel=1e-12)


def test_linf_is_euclidean_norm_not_max_component():
    t = np.linspace(0.0, 1.0, 11)
    m = compute_metrics(make(t, e_x=1.0, e_z=1.0, e_vx=1.0, e_vz=1.0))
    assert m["Linf_error"] == pytest.approx(2.0)


def test_output_error_columns():
    t = np.linspace(0.0, 1.0, 101)
    cols = {c: np.full_like(t, 2.0) for c in OUTPUT_ERROR_COLUMNS}
    r = Results(t, cols)
    assert detect_error_columns(r) == OUTPUT_ERROR_COLUMNS
    m = compute_metrics(r, error_columns=OUTPUT_ERROR_COLUMNS)
    assert m["Linf_error"] == pytest.approx(6.0)  # sqrt(9 * 4)
    assert m["L2_error"] == pytest.approx(6.0)
    assert compute_metrics(r)["L2_error"] is None  # default (state) columns are absent


def test_bound_crossing_time_within_one_sample():
    t = np.linspace(0.0, 10.0, 1001)
    dt = t[1] - t[0]
    r = make(t, controller__eMe=0.5 * t, controller__eMe_bound=2.0)  # crosses at t = 4
    m = compute_metrics(r)
    assert m["bound_violated"] is True
    assert abs(m["first_violation_time"] - 4.0) <= dt + 1e-12
    assert m["first_violation_time"] >= 4.0 - 1e-12
    assert m["bound_ratio_max"] == pytest.approx(2.5)


def test_bound_respected():
    t = np.linspace(0.0, 10.0, 101)
    m = compute_metrics(make(t, controller__eMe=np.sin(t) ** 2, controller__eMe_bound=1.5))
    assert m["bound_violated"] is False
    assert m["first_violation_time"] is None
    assert m["bound_ratio_max"] == pytest.approx(1.0 / 1.5, rel=1e-3)


def test_split_bounds_from_columns_and_constants():
    t = np.linspace(0.0, 1.0, 11)
    r = make(t, controller__eMe_inner=0.5, controller__eMe_outer=3.0)
    m = compute_metrics(r)
    assert m["bound_ratio_max_inner"] is None and m["bound_ratio_max_outer"] is None
    m = compute_metrics(r, split_bounds=(0.25, 100.0))
    assert m["bound_ratio_max_inner"] == pytest.approx(2.0)
    assert m["bound_ratio_max_outer"] == pytest.approx(0.03)
    r.columns["controller.eMe_bound_inner"] = np.full_like(t, 1.0)
    assert compute_metrics(r, split_bounds=(0.25, 100.0))["bound_ratio_max_inner"] == pytest.approx(0.5)


def test_altitude_dip_below_ground_after_takeoff():
    t = np.linspace(0.0, 10.0, 1001)
    altitude = 2.0 * np.sin(2 * math.pi * t / 10.0)  # up to 2 m, then down to -2 m
    m = compute_metrics(make(t, plant__z=-altitude))
    assert m["went_below_ground"] is True
    assert m["min_altitude"] == pytest.approx(-2.0, abs=1e-3)
    assert m["min_altitude"] < 0
    assert m["takeoff_time"] == pytest.approx(t[takeoff_index(altitude)])


def test_ground_before_takeoff_does_not_count():
    t = np.linspace(0.0, 10.0, 101)
    altitude = np.where(t < 2.0, -0.05, 1.0)  # sits 5 cm "below" ground, then climbs
    m = compute_metrics(make(t, plant__z=-altitude))
    assert m["takeoff_time"] == pytest.approx(2.0)
    assert m["went_below_ground"] is False
    assert m["min_altitude"] == pytest.approx(1.0)


def test_takeoff_rule():
    alt = np.array([0.0, 0.05, 0.0999, 0.1, 0.3, -1.0])
    assert takeoff_index(alt) == 3  # first sample with -z >= 0.1 m
    assert TAKEOFF_ALTITUDE == 0.1
    assert takeoff_index(np.array([0.0, 0.09])) is None
    t = np.arange(4.0)
    m = compute_metrics(make(t, plant__z=np.array([0.0, -0.05, 0.0, 0.2])))  # never 0.1 m high
    m2 = compute_metrics(make(t, plant__z=np.array([0.0, -0.05, 0.0, 0.02])))
    assert m["min_altitude"] is None and m["went_below_ground"] is None and m["takeoff_time"] is None
    assert m2["min_altitude"] is None


def test_peak_thrust():
    t = np.linspace(0.0, 1.0, 11)
    m = compute_metrics(make(t, allocator__T_upper=5.0 + t, allocator__T_lower=10.0 - 2 * t))
    assert m["peak_thrust"] == pytest.approx(15.0)


def test_missing_columns_give_none():
    t = np.linspace(0.0, 1.0, 11)
    r = Results(t, {"controller.e_x": np.ones_like(t)}, completed=False, stop_reason="diverged")
    m = compute_metrics(r, wall_time_s=1.5)
    assert REQUIRED_KEYS <= set(m)
    for key in ("L2_error", "Linf_error", "bound_ratio_max", "bound_violated", "min_altitude", "peak_thrust"):
        assert m[key] is None, key
    assert m["completed"] is False and m["stop_reason"] == "diverged"
    assert m["wall_time_s"] == 1.5
    assert "plant.z" in m["missing_columns"] and "controller.e_theta" in m["missing_columns"]


def test_empty_and_single_sample():
    for t in (np.zeros(0), np.zeros(1)):
        r = make(t, controller__eMe=0.0, controller__eMe_bound=1.0, plant__z=0.0)
        m = compute_metrics(r)
        json.dumps(m, allow_nan=False)
        assert m["L2_rms_error"] is None


def test_step_given_and_inferred():
    t = np.arange(0.0, 1.0, 0.01)
    assert infer_step(t) == pytest.approx(0.01)
    assert compute_metrics(make(t), step=0.005)["step"] == 0.005


def test_json_serialisable_and_plain_types():
    t = np.linspace(0.0, 5.0, 51)
    e = np.sin(t)
    e[-1] = np.nan  # a diverging last sample
    r = make(
        t,
        e_x=e,
        controller__eMe=t,
        controller__eMe_bound=3.0,
        plant__z=-t,
        allocator__T_upper=np.full_like(t, np.nan),
        allocator__T_lower=t,
    )
    m = compute_metrics(r, wall_time_s=np.float64(0.25))
    json.dumps(m, allow_nan=False)
    for key, v in m.items():
        assert v is None or type(v) in (float, bool, str), (key, type(v))
    assert m["nonfinite_error_samples"] == 1.0
    assert m["peak_thrust"] is None
    assert m["Linf_error"] == pytest.approx(np.max(np.abs(np.sin(t[:-1]))))


def test_diverged_samples():
    t = np.linspace(0.0, 5.0, 51)
    z = -np.minimum(t, 2.0)
    z[-3:] = [5.0, 1e6, np.inf]  # falls through the ground, then the state blows up
    eme = np.full_like(t, np.nan)
    m = compute_metrics(make(t, plant__z=z, controller__eMe=eme, controller__eMe_bound=1.0))
    assert m["min_altitude"] == -1e6  # the finite minimum
    assert m["went_below_ground"] is True
    assert m["bound_violated"] is None and m["bound_ratio_max"] is None  # nothing to compare
    eme[-1] = np.inf
    m = compute_metrics(make(t, plant__z=z, controller__eMe=eme, controller__eMe_bound=1.0))
    assert m["bound_violated"] is True and m["first_violation_time"] == 5.0


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=50),
    st.floats(1e-3, 10.0),
)
def test_l2_bounds_hold(values, dt):
    """L2_rms <= Linf, and L2 = L2_rms * sqrt(duration), for any sampled signal."""
    t = np.arange(len(values)) * dt
    m = compute_metrics(make(t, e_x=np.array(values)))
    assert m["L2_rms_error"] <= m["Linf_error"] * (1 + 1e-9) + 1e-12
    assert m["L2_error"] == pytest.approx(m["L2_rms_error"] * math.sqrt(m["duration"]), rel=1e-9, abs=1e-12)
    assert l2_norm(t, np.abs(values)) == pytest.approx(m["L2_error"], rel=1e-12, abs=1e-12)


def test_metrics_table_with_paper_numbers():
    t = np.linspace(0.0, 4.0, 41)
    rows = {
        "MRAC": compute_metrics(make(t, e_theta=3.0, e_z=4.0)),
        "MRAC-PP": compute_metrics(make(t, completed=False, stop_reason="barrier | reached")),
    }
    paper = {k: PAPER_NUMBERS[k] for k in ("paper V.A MRAC", "paper V.A MRAC-PP")}
    text = metrics_table(rows, paper)
    lines = text.splitlines()
    header = lines[0]
    assert all(name in header for name in ("MRAC", "MRAC-PP", "paper V.A MRAC", "paper V.A MRAC-PP"))
    l2_row = next(line for line in lines if line.startswith("| L2_error "))
    assert "10" in l2_row and "2.15" in l2_row and "1.87" in l2_row
    linf_row = next(line for line in lines if line.startswith("| Linf_error "))
    assert "9.92" in linf_row and "5.11" in linf_row
    assert "barrier / reached" in text  # a pipe in a cell does not break the table
    table_lines = [line for line in lines if line.startswith("|")]
    assert len({line.count("|") for line in table_lines}) == 1
    assert "2.15" not in metrics_table(rows)


def test_paper_numbers():
    assert PAPER_NUMBERS["paper V.A MRAC"]["L2_error"] == 2.15
    assert PAPER_NUMBERS["paper V.A MRAC"]["Linf_error"] == 9.92
    assert PAPER_NUMBERS["paper V.A MRAC-PP"]["L2_error"] == 1.87
    assert PAPER_NUMBERS["paper V.A MRAC-PP"]["Linf_error"] == 5.11
    assert PAPER_NUMBERS["paper V.B MRAC-PP"]["L2_error"] == 2.15
    assert PAPER_NUMBERS["paper V.B MRAC-PP"]["Linf_error"] == 4.50
    assert all("Sec. V" in v["source"] for v in PAPER_NUMBERS.values())


def test_a_touchdown_overshoot_is_not_a_flight_into_the_ground():
    """Up to 2 m and back down to z = 1.3 mm (MRAC-PP's landing in Sec V.A): below z = 0, not in flight."""
    t = np.linspace(0.0, 10.0, 1001)
    altitude = 2.0 * np.sin(math.pi * t / 10.0) - 0.0013 * (t > 9.5)
    m = compute_metrics(make(t, plant__z=-altitude))
    assert m["went_below_ground"] is True and m["below_ground_in_flight"] is False
    assert m["depth_below_ground"] == pytest.approx(0.0013, abs=1e-9)  # at t = 10 s, where sin = 0
    dive = compute_metrics(make(t, plant__z=-(altitude - 0.5 * (t > 8))))  # 0.5 m into the ground
    assert dive["below_ground_in_flight"] is True and dive["depth_below_ground"] > 0.05


def test_the_below_ground_claim_is_decided_from_the_flights_that_exist():
    from cosim.compare import state_tracking_claims

    pp = {"completed": True, "below_ground_in_flight": False, "depth_below_ground": 0.0013, "min_altitude": -0.0013}
    diverged = {"completed": False, "final_time": 0.42, "below_ground_in_flight": False, "depth_below_ground": 0.0}
    crashed = {"completed": False, "final_time": 12.0, "below_ground_in_flight": True, "depth_below_ground": 3.0}
    claim = state_tracking_claims(diverged, pp)[4]
    assert claim.holds is False and "never below z = 0" in claim.evidence and "1.3 mm" in claim.evidence
    assert state_tracking_claims(crashed, pp)[4].holds is True
    assert state_tracking_claims(crashed, {**pp, "below_ground_in_flight": True})[4].holds is False


@pytest.mark.parametrize(("law", "dim"), [("mrac", 6), ("mrac-pp", 6), ("mrac-output", 9), ("mrac-pp-output", 9)])
def test_the_error_norm_has_the_dimension_of_its_theorem(law: str, dim: int):
    """e in R^6 for Thms II.1, III.1; e~ in R^9 for Thms II.2, III.2, although every law records both."""
    from cosim import runner

    t = np.linspace(0.0, 1.0, 11)
    extra = {f"controller.e_tilde[{i}]": np.full_like(t, 2.0) for i in range(1, 10)}
    r = make(t, e_x=np.ones_like(t))
    r.columns.update(extra)
    scenario = "output-tracking" if "output" in law else "state-tracking"
    m = runner.run_metrics(runner.prepare(scenario=scenario, law=law), r)
    assert m["error_dim"] == dim
    assert m["Linf_error"] == pytest.approx(6.0 if dim == 9 else 1.0)  # sqrt(9 * 2^2) or the one e_x = 1
