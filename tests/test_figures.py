"""Figure writers on synthetic runs: valid PNGs, early stops marked, missing columns skipped."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.text import Text

from cosim.core.results import Results
from cosim.paper import axis_limits, figures
from cosim.paper.metrics import OUTPUT_ERROR_COLUMNS, STATE_ERROR_COLUMNS
from cosim.paper.plotting import CLIP_NOTE, Panel, Series, stop_note, time_figure

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def synthetic(t_end: float, completed: bool = True, stop_reason: str = "completed", n: int = 400) -> Results:
    """A run with every column the figures use, loosely shaped like trajectory (65)."""
    t = np.linspace(0.0, t_end, n)
    x_user = np.clip(4.9 * (t - 2.5), 0.0, 110.0)
    z_user = np.where(t < 5.0, -0.4 * t, np.where(t < 42.0, -2.0, np.minimum(0.0, -2.0 + 2.0 * (t - 42.0) / 3.0)))
    x = x_user + 0.5 * np.sin(t)
    z = z_user + 0.1 * np.cos(3 * t)
    theta = math.pi / 2 - 0.6 * (x_user > 0) * (x_user < 110) + 0.02 * np.sin(5 * t)
    cols = {
        "plant.x": x,
        "plant.z": z,
        "plant.vx": np.gradient(x, t),
        "plant.vz": np.gradient(z, t),
        "plant.theta": theta,
        "plant.q": np.gradient(theta, t),
        "plant.alpha": 0.1 * np.sin(t),
        "plant.gamma": theta - 0.1 * np.sin(t),
        "plant.L": 5.0 * np.sin(t) ** 2,
        "plant.D": 1.0 + np.cos(t) ** 2,
        "plant.M_a": 0.01 * np.sin(t),
        "reference.x_user": x_user,
        "reference.z_user": z_user,
        "controller.F_X": 3.0 * np.cos(t),
        "controller.F_Z": 19.62 + np.sin(t),
        "controller.M_y": 0.1 * np.sin(2 * t),
        "controller.theta_cmd": theta + 0.01,
        "controller.u_outer_1": np.cos(t),
        "controller.u_outer_2": -19.62 + np.sin(t),
        "controller.u_inner": 0.05 * np.sin(t),
        "controller.eMe": 1e-3 + 50.0 * np.sin(t / 3) ** 2,
        "controller.eMe_bound": np.full_like(t, 100.0003),
        "controller.eMe_inner": 1e-4 + 1e-4 * np.sin(t) ** 2,
        "controller.eMe_outer": 1e-3 + 50.0 * np.sin(t / 3) ** 2,
        "controller.L_hat": 4.0 * np.sin(t) ** 2,
        "controller.D_hat": 0.8 + np.cos(t) ** 2,
        "controller.M_hat": 0.0 * t,
        "allocator.T_upper": 10.0 + np.sin(t),
        "allocator.T_lower": 10.0 - np.sin(t),
        "allocator.T_hat": np.full_like(t, 19.62),
    }
    for c in STATE_ERROR_COLUMNS + OUTPUT_ERROR_COLUMNS:
        cols[c] = 0.1 * np.sin(t)
    if not completed:
        cols["plant.z"][-5:] = np.array([1e3, 1e6, np.inf, np.nan, -np.inf])  # diverging end
    units = {"plant.x": "m", "controller.M_y": "N.m"}
    return Results(t, cols, units=units, completed=completed, stop_reason=stop_reason)


@pytest.fixture(scope="module")
def runs() -> dict[str, Results]:
    return {
        "MRAC": synthetic(12.0, completed=False, stop_reason="plant state not finite"),
        "MRAC-PP": synthetic(50.0),
    }


def assert_png(path) -> None:
    assert path is not None and path.exists()
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 5000  # something was drawn


def test_no_pyplot():
    code = "import sys, cosim.paper.figures; assert 'matplotlib.pyplot' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_diverging_run_does_not_squash_the_axes(runs):
    fig = time_figure(runs, figures.trajectory_panels(), "t")
    lo, hi = fig.axes[1].get_ylim()  # altitude: the stopped run reaches -1e6 m in its last samples
    assert -5.0 < lo < 0.0 < 2.0 < hi < 5.0
    assert any(t.get_text() == CLIP_NOTE for t in fig.axes[1].texts)
    assert not fig.axes[0].texts  # x stays within limits: no clipping, no note


def test_state_tracking_figures(runs, tmp_path):
    paths = figures.write_state_tracking_figures(runs, tmp_path, split_bounds=(0.017**2, 100.0))
    names = [p.name for p in paths]
    assert names == [
        "fig06_trajectory.png",
        "fig07_path.png",
        "fig08_pitch.png",
        "fig09_weighted_error.png",
        "fig10_inputs.png",
    ]
    for p in paths:
        assert_png(p)


def test_output_tracking_figures(runs, tmp_path):
    paths = figures.write_output_tracking_figures(runs, tmp_path / "vb")
    assert [p.name[:5] for p in paths] == ["fig11", "fig12", "fig13", "fig14", "fig15", "fig16"]
    for p in paths:
        assert_png(p)


def test_single_results_accepted(runs, tmp_path):
    assert_png(figures.trajectory(runs["MRAC-PP"], tmp_path / "one.png"))


def test_early_stop_is_marked(runs):
    fig = time_figure(runs, figures.trajectory_panels(), "t")
    title = fig.get_suptitle()
    assert "MRAC stopped at t = 12.000 s: plant state not finite" in title
    assert "MRAC-PP stopped" not in title
    ax = fig.axes[0]
    vlines = [line for line in ax.get_lines() if np.allclose(line.get_xdata(), 12.0)]
    assert vlines, "no vertical line at the stop time"
    # the stopped run is drawn up to its end
    mrac_x = next(line for line in ax.get_lines() if line.get_label() == "MRAC: x")
    assert mrac_x.get_xdata()[-1] == pytest.approx(12.0)
    assert stop_note("MRAC-PP", runs["MRAC-PP"]) is None


def test_missing_panels_are_skipped(runs, tmp_path):
    keep = {"plant.x", "plant.z", "reference.x_user", "controller.eMe", "controller.eMe_bound", "controller.M_y"}
    sparse = {
        label: Results(
            r.time, {k: v for k, v in r.columns.items() if k in keep}, r.units, {}, r.completed, r.stop_reason
        )
        for label, r in runs.items()
    }
    fig = time_figure(sparse, figures.weighted_error_panels(), "t")
    assert len(fig.axes) == 1  # no inner/outer panels
    assert len(time_figure(runs, figures.weighted_error_panels(), "t").axes) == 3
    paths = figures.write_state_tracking_figures(sparse, tmp_path)
    names = {p.name for p in paths}
    assert "fig08_pitch.png" not in names  # no theta, no theta_cmd
    assert {"fig06_trajectory.png", "fig07_path.png", "fig09_weighted_error.png", "fig10_inputs.png"} <= names
    for p in paths:
        assert_png(p)
    assert not (tmp_path / "fig08_pitch.png").exists()
    assert figures.write_output_tracking_figures({"empty": Results(np.arange(3.0), {})}, tmp_path / "e") == []
    assert figures.write_state_tracking_figures({}, tmp_path / "none") == []


def test_units_from_results_in_labels(runs):
    fig = time_figure(runs, [Panel((Series("controller.M_y", "M_y"),), "M_y", "?")], "t")
    assert fig.axes[0].get_ylabel() == "M_y [N.m]"


def test_zoom_start_on_landing(runs):
    # x_user reaches within 10 % of its 110 m travel at 4.9 (t - 2.5) = 99, t = 22.7 s
    assert figures.zoom_start(runs) == pytest.approx(22.7, abs=0.2)


def test_last_seconds(runs, tmp_path):
    cols = ["plant.z", "plant.theta", "controller.eMe", "no.such_column"]
    fig = figures.last_seconds_figure(runs["MRAC"], 2.0, cols)
    assert len(fig.axes) == 3
    xs = fig.axes[0].get_lines()[0].get_xdata()
    assert xs[0] >= 10.0 - 1e-9 and xs[-1] == pytest.approx(12.0)
    assert_png(figures.last_seconds(runs["MRAC"], 2.0, cols, tmp_path / "end.png"))
    assert figures.last_seconds(runs["MRAC"], 2.0, ["no.such_column"], tmp_path / "x.png") is None


# --- Axis limits: completed runs and the approach of stopped runs, not their blow-up ----------------


def one_column(t: np.ndarray, y: np.ndarray, completed: bool = True, column: str = "controller.u_inner") -> Results:
    reason = "completed" if completed else "plant state not finite"
    return Results(t, {column: y}, units={column: "N.m"}, completed=completed, stop_reason=reason)


def u_inner_panel() -> Panel:
    return Panel((Series("controller.u_inner", "u_inner"),), "u_inner", "N.m")


def leave_markers(ax) -> list:
    return [line for line in ax.get_lines() if line.get_marker() in ("^", "v")]


@pytest.fixture(scope="module")
def mrac_like() -> dict[str, Results]:
    """Classical MRAC's u_inner of Sec. V.A in miniature: an oscillation growing to +-300 N m, then 9.5e8
    in the last step (stop at 0.42 s); MRAC-PP completes 50 s within +-0.5 N m."""
    t_stop = np.arange(0.0, 0.42 + 1e-9, 0.005)
    y_stop = 0.5 * np.sin(40 * t_stop) * np.exp(np.maximum(t_stop - 0.2, 0.0) * 30.0)
    y_stop[-1] = 9.5e8
    t_pp = np.arange(0.0, 50.0, 0.005)
    return {
        "MRAC": one_column(t_stop, y_stop, completed=False),
        "MRAC-PP": one_column(t_pp, 0.5 * np.sin(t_pp) * np.cos(7 * t_pp)),
    }


def test_completed_run_sets_the_range_not_the_stopped_one(mrac_like):
    fig = time_figure(mrac_like, [u_inner_panel()], "t")
    lo, hi = fig.axes[0].get_ylim()
    pp = mrac_like["MRAC-PP"].columns["controller.u_inner"]
    mrac = mrac_like["MRAC"].columns["controller.u_inner"]
    assert lo <= pp.min() and pp.max() <= hi  # the completed run in full
    assert np.abs(mrac).max() > 100.0 * hi  # the stopped run's blow-up is left out ...
    # ... and may widen the axis by at most one span of the completed run on each side (+ margin)
    assert hi - lo <= 3.0 * (pp.max() - pp.min()) * 1.1
    assert any(t.get_text() == CLIP_NOTE for t in fig.axes[0].texts)


def test_leave_marker_at_the_first_sample_off_the_axis(mrac_like):
    ax = time_figure(mrac_like, [u_inner_panel()], "t").axes[0]
    lo, hi = ax.get_ylim()
    r = mrac_like["MRAC"]
    y = r.columns["controller.u_inner"]
    first = int(np.flatnonzero((y > hi) | (y < lo))[0])
    (marker,) = leave_markers(ax)
    assert marker.get_xdata()[0] == pytest.approx(r.time[first])
    assert marker.get_ydata()[0] == pytest.approx(hi if y[first] > hi else lo)
    assert marker.get_marker() == ("^" if y[first] > hi else "v")
    assert 0.2 < r.time[first] < 0.42  # on the growing oscillation, before the stop
    notes = [t.get_text() for t in ax.texts]
    assert any(f"MRAC leaves the axis at t = {r.time[first]:.3f} s" in n for n in notes)


def test_leave_marker_at_a_known_jump():
    t = np.arange(0.0, 8.0 + 1e-9, 0.01)
    y = np.where(t < 7.0, np.sin(t), -1e6)
    y[-1] = np.nan
    runs = {"MRAC": one_column(t, y, completed=False), "MRAC-PP": one_column(t, np.cos(t))}
    ax = time_figure(runs, [u_inner_panel()], "t").axes[0]
    lo, hi = ax.get_ylim()
    assert -1.2 < lo < -1.0 and 1.0 < hi < 1.2  # sin and cos: [-1, 1] and the margin
    (marker,) = leave_markers(ax)
    assert marker.get_marker() == "v" and marker.get_xdata()[0] == pytest.approx(7.0)
    assert marker.get_ydata()[0] == pytest.approx(lo)
    assert any("MRAC leaves the axis at t = 7.000 s" in n.get_text() for n in ax.texts)


def test_no_marker_when_a_stopped_run_stays_on_the_axis(runs):
    ax = time_figure(runs, figures.trajectory_panels(), "t").axes[0]  # x: the stopped run stays in range
    assert not leave_markers(ax)


def test_no_completed_run_the_longest_sets_the_range():
    """Literal preset of Sec. V.A: MRAC stops at 0.03 s after a jump to 2.5e4, MRAC-PP at 1.21 s."""
    t_m = np.arange(0.0, 0.03 + 1e-9, 0.005)
    y_m = np.array([0.0, -1.0, 3.0, -40.0, 2.5e4, -3e6, 1e9])
    t_p = np.arange(0.0, 1.21 + 1e-9, 0.005)
    y_p = 3.0 * np.sin(12 * t_p)
    y_p[-3:] = [-60.0, 800.0, 1.5e4]  # its own final blow-up
    runs = {"MRAC": one_column(t_m, y_m, completed=False), "MRAC-PP": one_column(t_p, y_p, completed=False)}
    ax = time_figure(runs, [u_inner_panel()], "t").axes[0]
    lo, hi = ax.get_ylim()
    assert lo <= -3.0 * 0.999 and 3.0 * 0.999 <= hi < 30.0
    times = sorted(float(m.get_xdata()[0]) for m in leave_markers(ax))
    assert times == pytest.approx([float(t_m[3]), float(t_p[-3])])  # MRAC at -40 N m, MRAC-PP at its jump


def test_last_seconds_scale_to_the_approach_not_the_final_step():
    """Output tracking: the thrust ripples about 10 N, the last step reaches 1e4 N."""
    t = np.arange(0.0, 11.51 + 1e-9, 0.001)
    thrust = 10.0 + 0.5 * np.sin(30 * t)
    thrust[-1] = 1e4
    r = Results(t, {"allocator.T_upper": thrust}, {"allocator.T_upper": "N"}, completed=False, stop_reason="x")
    ax = figures.last_seconds_figure({"MRAC-PP": r}, 3.0, ["allocator.T_upper"]).axes[0]
    lo, hi = ax.get_ylim()
    assert lo <= 9.5 and 10.5 <= hi < 12.0
    (marker,) = leave_markers(ax)
    assert marker.get_xdata()[0] == pytest.approx(11.51)


def test_log_panel_spans_at_most_max_decades():
    t = np.linspace(0.0, 10.0, 1000)
    e = np.minimum(1e-18 * np.exp(20 * t), 1.0)  # from 1e-18 at the start to 1
    runs = {"MRAC-PP": Results(t, {"controller.eMe": e, "controller.eMe_bound": np.full_like(t, 100.0)})}
    lo, hi = time_figure(runs, figures.weighted_error_panels(), "t").axes[0].get_ylim()
    assert hi >= 100.0
    assert math.log10(hi / lo) <= axis_limits.MAX_DECADES * (1 + 2 * axis_limits.MARGIN) + 1e-9


def test_path_figure_scales_to_the_approach(runs):
    fig = figures.path_figure(runs, "t", zoom_from=None)
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    assert -1.0 < lo < 0.0 and 2.0 < hi < 3.0  # the stopped run's altitude reaches 1e6 m
    assert "MRAC leaves the axis at t = " in ax.get_title() and CLIP_NOTE in ax.get_title()


# --- Layout: titles, notes and legends inside the figure, legends off the curves ------------------


LONG_REASON = (
    "controller refused the step at t = 11.51 s: MRACController: t = 11.51 s: h_e = -12.0791 <= 0 "
    "(e~^T M~ e~ = 47.0791 >= kappa^2 = 35): the error left the constraint set (32), where the adaptive "
    "laws (39), (40) are undefined; " + "and a long FMU log line " * 8
)


@pytest.fixture(scope="module")
def long_stops() -> dict[str, Results]:
    a = synthetic(12.0, completed=False, stop_reason=LONG_REASON)
    b = synthetic(0.42, completed=False, stop_reason="plant refused the step at t = 0.42 s: math domain error")
    return {"MRAC-PP-OUTPUT": a, "MRAC-OUTPUT": b, "MRAC-PP": synthetic(50.0)}


def assert_inside(fig) -> None:
    """Every text of the figure (titles, labels, notes, legends, tick labels) lies inside it; no legend
    overlaps an axes (so none covers a curve)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox

    def inside(e, what) -> None:
        assert box.x0 - 1 <= e.x0 and e.x1 <= box.x1 + 1 and box.y0 - 1 <= e.y0 and e.y1 <= box.y1 + 1, what

    ticks = {id(t) for ax in fig.axes for axis in (ax.xaxis, ax.yaxis) for t in axis.get_ticklabels(which="both")}
    texts = [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip() and id(t) not in ticks]
    assert len(texts) > 5
    for t in texts:
        inside(t.get_window_extent(renderer), t.get_text())
    for ax in fig.axes:  # the drawn tick labels included
        inside(ax.get_tightbbox(renderer), ax.get_ylabel())
    legends = [a.get_legend() for a in fig.axes if a.get_legend()] + list(fig.legends)
    for leg in legends:
        e = leg.get_window_extent(renderer)
        inside(e, "legend")
        for ax in fig.axes:
            assert not e.overlaps(ax.get_window_extent(renderer)), "a legend covers the curves"


def test_long_stop_reasons_stay_inside_the_figure(long_stops):
    fig = time_figure(long_stops, figures.weighted_error_panels(), figures._title(14, "Weighted error"))
    title = fig.get_suptitle()
    assert title.startswith("Paper Fig. 14")
    assert "the adaptive laws (39), (40) are undefined" in " ".join(title.split())  # the full reason
    assert_inside(fig)


def test_path_and_last_seconds_stay_inside_the_figure(long_stops):
    assert_inside(figures.path_figure(long_stops, figures._title(12, "Path")))
    cols = ["plant.z", "plant.theta", "controller.theta_cmd", "controller.eMe", "controller.F_X", "controller.F_Z"]
    fig = figures.last_seconds_figure({"MRAC-PP-OUTPUT": long_stops["MRAC-PP-OUTPUT"]}, 3.0, cols)
    assert len(fig.axes) == 6
    assert_inside(fig)


def test_approach_length():
    n = 1000
    t = np.linspace(0.0, 10.0, n)
    assert axis_limits.approach_length(3.0 * t) == n  # a ramp has no blow-up
    assert axis_limits.approach_length(np.sin(5 * t)) == n  # nor an oscillation
    assert axis_limits.approach_length(np.exp(0.3 * t)) == n  # nor a slow exponential
    jump = np.sin(t)
    jump[-2:] = [1e4, 1e9]
    assert axis_limits.approach_length(jump) == n - 2  # the final steps are dropped, nothing more
    nonfinite = np.sin(t)
    nonfinite[700] = np.nan
    assert axis_limits.approach_length(nonfinite) == 700  # up to the first non-finite sample
    tiny = 1e-42 * 10.0 ** np.arange(40.0)  # x10 per sample: no scale of its own
    assert axis_limits.approach_length(tiny) >= 40 - max(2, math.floor(axis_limits.BLOWUP_TOTAL * 40))


def test_a_constant_with_rounding_noise_does_not_leave_the_axis():
    t = np.arange(0.0, 0.035 + 1e-9, 0.001)
    f_z = np.where(np.arange(t.size) % 2 == 0, 19.62, 19.619999999999997)  # a constant as recorded
    r = Results(t, {"controller.F_Z": f_z}, {"controller.F_Z": "N"}, completed=False, stop_reason="x")
    ax = figures.last_seconds_figure({"MRAC": r}, 3.0, ["controller.F_Z"]).axes[0]
    lo, hi = ax.get_ylim()
    assert lo < 19.0 and hi > 20.0 and not leave_markers(ax)
