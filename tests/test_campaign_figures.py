"""Facts about the campaign figures on synthetic tables: what the envelopes draw and fit, the ECDFs' groups, and
log-axis tick labels that do not run into each other (their bounding boxes from the Agg renderer)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import LineCollection

from cosim.campaign.figures import ENVELOPE, build_ecdf, build_envelopes, build_sensitivity
from cosim.campaign.sampling import NOMINAL_ID
from cosim.campaign.ticks import log_tick_values, tick_label

GRID = np.round(np.arange(0.0, 2.0 + 1e-9, 0.1), 10)


def _traj(sample_id: int, law: str, stop: float, scale: float) -> pd.DataFrame:
    t = GRID[GRID <= stop + 1e-9]
    y = scale * t**3
    cols = {c: y for c in ("x", "z", "theta", "vx", "vz", "theta_cmd", "eMe", "eMe_bound")}
    return pd.DataFrame({"sample_id": sample_id, "law": law, "time": t, **cols, "x_user": t, "z_user": -t})


def _envelope_tables() -> tuple[pd.DataFrame, pd.DataFrame]:
    """Law A: 6 of 8 samples stop at 0.2 s (values below 0.01), 2 fly to 2 s (up to 8 and 16); law B: every run
    stops before the grid's second point (only t = 0 recorded)."""
    parts, rows = [], []
    for i in range(8):
        stop = 2.0 if i >= 6 else 0.2
        parts.append(_traj(i, "A", stop, 1.0 + (i - 6) if i >= 6 else 1.0))
        rows.append({"sample_id": i, "law": "A", "completed": stop == 2.0})
        parts.append(_traj(i, "B", 0.0, 1.0))
        rows.append({"sample_id": i, "law": "B", "completed": False})
    parts.append(_traj(NOMINAL_ID, "A", 2.0, 0.5))
    rows.append({"sample_id": NOMINAL_ID, "law": "A", "completed": True})
    return pd.concat(parts, ignore_index=True), pd.DataFrame(rows)


def test_envelopes_draw_every_run_and_fit_the_runs_that_fly_on() -> None:
    """The y range fitted the first 0.18 s (0.9 of the first stop) and the two runs that flew on were never drawn."""
    traj, rows = _envelope_tables()
    fig = build_envelopes(traj, ["A", "B"], "t", rows)
    axes = np.array(fig.axes[: 2 * len(ENVELOPE)]).reshape(len(ENVELOPE), 2)
    for i, (col, _, scale, _) in enumerate(ENVELOPE):
        ax = axes[i, 0]
        (lines,) = [c for c in ax.collections if isinstance(c, LineCollection)]
        segments = lines.get_segments()
        assert len(segments) == 8  # every sample with trajectory points
        assert sorted(len(s) for s in segments) == [3] * 6 + [21] * 2
        lo, hi = ax.get_ylim()
        drawn = np.concatenate([s[:, 1] for s in segments] + [line.get_ydata() for line in ax.get_lines()])
        drawn = drawn[np.isfinite(drawn)]
        assert lo <= drawn.min() and drawn.max() <= hi, (col, (lo, hi), (drawn.min(), drawn.max()))
        assert max(abs(lo), abs(hi)) >= 2.0 * abs(scale) * 8.0 * 0.99  # the survivor's 16 is on the axis
        ax_b = axes[i, 1]
        texts = [t.get_text() for t in ax_b.texts]
        assert (
            "no path to draw: every run of B stopped\nbefore t = 0.1 s, the trajectory's first point after 0" in texts
        )
        assert "0/8 fly to the end" in texts
        assert "no path to draw" not in " ".join(t.get_text() for t in ax.texts)
    assert axes[0, 0].get_title() == "A (8 samples)" and axes[0, 1].get_title() == "B (8 samples)"


def _ecdf_rows() -> pd.DataFrame:
    """Law A completes 16 runs whose metrics span less than a decade (peak thrust 21.2-22 N, where the labels
    of matplotlib's minor ticks, 2.12x10^1, 2.14x10^1, ..., ran together), law B stops 16 runs with diverged
    metrics; a nominal run each."""
    rng = np.random.default_rng(1)
    rows = []
    for i in range(16):
        u = rng.random()
        rows.append(
            {
                "sample_id": i,
                "law": "A",
                "completed": True,
                "bound_ratio_max": 0.006 + 0.09 * u,
                "L2_position": 0.2 + u,
                "Linf_position": 0.27 + u,
                "min_altitude": 0.1 + 0.004 * u,
                "peak_thrust": 21.2 + 0.8 * u,
                "L2_error": 0.35 + 1.2 * u,
            }
        )
        rows.append({**rows[-1], "law": "B", "completed": False, "peak_thrust": 1e9 * (1 + u), "L2_error": 1e4 * u})
    rows.append({**rows[0], "sample_id": NOMINAL_ID})
    rows.append({**rows[1], "sample_id": NOMINAL_ID})
    return pd.DataFrame(rows)


def _label_overlaps(renderer, axis) -> tuple[list[str], list[tuple[str, str]]]:  # noqa: ANN001
    """The visible tick labels of ``axis`` (inside the axes) and the pairs whose bounding boxes overlap, once the
    figure is drawn with ``renderer``."""
    box = axis.axes.get_window_extent(renderer)
    shown = []
    for t in axis.get_ticklabels(which="both"):
        if not (t.get_visible() and t.get_text()):
            continue
        b = t.get_window_extent(renderer)
        centre = (b.x0 + b.x1) / 2 if axis.axis_name == "x" else (b.y0 + b.y1) / 2
        lo, hi = (box.x0, box.x1) if axis.axis_name == "x" else (box.y0, box.y1)
        if lo - 1 <= centre <= hi + 1:
            shown.append((t.get_text(), b))
    pairs = [(a, c) for i, (a, ba) in enumerate(shown) for c, bc in shown[i + 1 :] if ba.overlaps(bc)]
    return [s for s, _ in shown], pairs


def test_ecdf_log_axis_labels_do_not_overlap_and_the_groups_stay_apart() -> None:
    fig = build_ecdf(_ecdf_rows(), ["A", "B"], "t")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    log_axes = [ax for ax in fig.axes if ax.get_visible() and ax.get_xscale() == "log"]
    assert len(log_axes) == 4
    for ax in log_axes:
        labels, overlaps = _label_overlaps(renderer, ax.xaxis)
        assert len(labels) >= 2 and overlaps == [], (ax.get_xlabel(), labels, overlaps)
    thrust = next(ax for ax in fig.axes if ax.get_xlabel().startswith("peak thrust"))
    assert _label_overlaps(renderer, thrust.xaxis)[0] == ["21.2", "21.4", "21.6", "21.8", "22"]
    _, legend = thrust.get_legend_handles_labels()
    assert legend == ["A, completed (n = 16)", "B, stopped (n = 16, 16 beyond the axis)"]
    assert [line.get_linestyle() for line in thrust.get_lines() if line.get_label().startswith(("A,", "B,"))] == [
        "-",
        "--",
    ]


def test_sensitivity_log_axis_labels_do_not_overlap() -> None:
    rows = _ecdf_rows().assign(**{"plant.m": np.linspace(1.0, 3.0, 34), "bound_violated": False})
    fig = build_sensitivity(rows, "A", ["plant.m"], "t")
    fig.canvas.draw()
    labels, overlaps = _label_overlaps(fig.canvas.get_renderer(), fig.axes[0].yaxis)
    assert labels == ["0.01", "0.1", "1"] and overlaps == []  # the bound (1) on the axis


@pytest.mark.parametrize(
    ("lo", "hi"),
    [(15.0, 95.0), (20.6, 31.7), (0.27, 1.3), (0.9, 1.1), (6e-3, 1.2), (1e-3, 1e5), (1e-10, 1e90), (1e-300, 1e300)],
)
def test_log_ticks_are_few_inside_and_readable(lo: float, hi: float) -> None:
    ticks = log_tick_values(lo, hi)
    assert 2 <= len(ticks) <= 6 and all(lo <= t <= hi for t in ticks) and ticks == sorted(set(ticks))
    labels = [tick_label(t) for t in ticks]
    assert len(set(labels)) == len(labels) and all(len(s) <= 20 for s in labels)


def test_tick_labels() -> None:
    assert [tick_label(v) for v in (0.001, 0.05, 22.5, 1000.0, 1e4, 2e6, 1e-10)] == [
        "0.001",
        "0.05",
        "22.5",
        "1000",
        "$10^{4}$",
        r"$2\times10^{6}$",
        "$10^{-10}$",
    ]
    assert math.isclose(float(tick_label(0.6000000000000001)), 0.6)
    assert tick_label(0.001, plain=False) == "$10^{-3}$" and tick_label(2e4, plain=True) == "2e+04"
