"""Plotting helpers for :mod:`cosim.paper.figures`: panels of time series for several labelled runs.

Figures are built as :class:`matplotlib.figure.Figure` objects on an Agg canvas, without pyplot,
so nothing here touches matplotlib's global state or needs a display.

Conventions: run ``i`` is drawn in colour ``C<i>``; several signals of one run in one panel differ
by line style; reference signals (shared by the runs) are drawn once, in black, from the run that
lasted longest. A run that did not complete gets a dotted vertical line at its last time in every
panel and a "<label> stopped at t = ... s: <reason>" line, wrapped to the figure's width, under the
title. A panel none of whose columns was recorded by any run is left out; a figure with no panel
left is not written. Legends sit outside the axes, on the right, so they never cover a curve.

Axis limits (:mod:`.axis_limits`): every panel fits the references, the completed runs and the
approach of each stopped run, not its final blow-up; where a stopped run then leaves the axis, a
triangle in its colour marks the time on the edge it crosses, and above the panel (outside the
curves) a note in its colour says "<label> leaves the axis at t = ... s", under :data:`CLIP_NOTE`.
Titles start with the paper's figure number; end-of-run figures of more than five panels use two
columns.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..core.results import Results
from . import axis_limits

Runs = Mapping[str, Results]

DEG = 180.0 / math.pi
REFERENCE_COLOR = "k"
#: Longest stop reason shown in full; longer ones (an FMU's whole log) are cut with "...".
_REASON_CHARS = 400
#: Font size of the figure title and stop notes [pt].
TITLE_POINTS = 11.0
#: Average width of a character of the title font, in font sizes (DejaVu Sans: 0.55-0.64).
_CHAR_EM = 0.62
CLIP_NOTE = "axis fitted to the completed runs and to the approach of the stopped ones, not their blow-up"


@dataclass(frozen=True)
class Series:
    """One signal of a panel.

    Attributes:
        column: Results column (``"<component>.<port>"``).
        label: Legend text (prefixed by the run label unless ``reference``).
        style: Matplotlib line style.
        scale: Factor applied before plotting (-1 for altitude from z, :data:`DEG` for angles).
        reference: Draw once, in black, from the longest run that has the column.
    """

    column: str
    label: str
    style: str = "-"
    scale: float = 1.0
    reference: bool = False


@dataclass(frozen=True)
class Panel:
    """One axes: its signals, y label, unit, log scale, constant lines ``(value, label)`` and whether
    a legend is wanted (one is drawn anyway for several runs).

    The unit shown is the one the runs recorded for the first series (when its scale is 1), else
    ``unit``.
    """

    series: tuple[Series, ...]
    ylabel: str
    unit: str = ""
    log: bool = False
    hlines: tuple[tuple[float, str], ...] = ()
    legend: bool = True


def as_runs(runs: Results | Runs) -> dict[str, Results]:
    """Accept one Results (labelled ``"run"``) or a label -> Results mapping; drop empty runs."""
    if isinstance(runs, Results):
        runs = {"run": runs}
    return {label: r for label, r in runs.items() if np.asarray(r.time).size > 0}


def finite(y: np.ndarray) -> np.ndarray:
    """A float copy of ``y`` with non-finite values replaced by NaN (matplotlib leaves gaps)."""
    y = np.asarray(y, dtype=float)
    return np.where(np.isfinite(y), y, np.nan)


def stop_note(label: str, results: Results) -> str | None:
    """``"<label> stopped at t = ... s: <reason>"`` for a run that did not complete, else None."""
    if results.completed:
        return None
    reason = " ".join(str(results.stop_reason).split())
    if len(reason) > _REASON_CHARS:
        reason = reason[: _REASON_CHARS - 3] + "..."
    return f"{label} stopped at t = {float(results.time[-1]):.3f} s: {reason}"


def wrap_chars(width_in: float, points: float = TITLE_POINTS) -> int:
    """Characters of a line of text ``points`` high that fit, with a margin, in ``width_in`` inches."""
    return max(30, int((width_in - 0.5) * 72.0 / (points * _CHAR_EM)))


def title_with_stops(title: str, runs: Runs, width_in: float = 9.0) -> str:
    """The figure title, then one note per run that stopped early, each wrapped to ``width_in`` inches."""
    chars = wrap_chars(width_in)
    lines = textwrap.wrap(title, chars)
    for label, r in runs.items():
        if note := stop_note(label, r):
            lines += textwrap.wrap(note, chars, subsequent_indent="  ")
    return "\n".join(lines)


def set_title(fig: Figure, title: str, runs: Runs) -> None:
    """The wrapped title and stop notes of ``fig`` as its suptitle."""
    fig.suptitle(title_with_stops(title, runs, fig.get_figwidth()), fontsize=TITLE_POINTS)


def mark_stops(ax, runs: Runs) -> None:
    """A dotted vertical line, in the run's colour, at the last time of each run that stopped early."""
    for i, (_label, r) in enumerate(runs.items()):
        if not r.completed:
            ax.axvline(float(r.time[-1]), color=f"C{i % 10}", ls=":", lw=1.2)


#: The text glyph of each leave-the-axis marker.
_GLYPHS = {"^": "\u25b2", "v": "\u25bc", "<": "\u25c0", ">": "\u25b6"}


def leave_label(label: str, t: float, marker: str = "^") -> str:
    """The note of a leave-the-axis ``marker`` (``^ v < >``): its triangle, the run and the time."""
    return f"{_GLYPHS[marker]} {label} leaves the axis at t = {t:.3f} s"


def mark_leave(ax, x: float, y: float, marker: str, color: str) -> None:
    """A triangle ``marker`` at (x, y) on the axes' edge, drawn over the frame, in the run's ``color``."""
    ax.plot([x], [y], ls="none", marker=marker, ms=10, color=color, mec="k", mew=0.6, clip_on=False, zorder=6)


def note_clipped(ax, leaves: Sequence[tuple[str, str]] = ()) -> None:
    """Above ``ax``, right-aligned: the ``(text, colour)`` leave notes, and above them :data:`CLIP_NOTE`.

    They sit outside the axes, one line each, so they neither cover a curve nor each other.
    """
    lines = [(text, color, "small") for text, color in leaves] + [(CLIP_NOTE, "0.3", "x-small")]
    for k, (text, color, size) in enumerate(lines):
        ax.annotate(
            text,
            (1.0, 1.0),
            xycoords="axes fraction",
            xytext=(0.0, 6.0 + 11.0 * k),
            textcoords="offset points",
            fontsize=size,
            ha="right",
            va="bottom",
            color=color,
        )


def legend_outside(ax) -> None:
    """The legend of ``ax`` to its right, outside the curves."""
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def longest_with(runs: Runs, column: str) -> Results | None:
    """The run that has ``column`` and lasts longest (None if none has it)."""
    have = [r for r in runs.values() if column in r.columns]
    return max(have, key=lambda r: float(r.time[-1])) if have else None


def panel_available(panel: Panel, runs: Runs) -> bool:
    """True if any run recorded any column of the panel."""
    return any(s.column in r.columns for s in panel.series for r in runs.values())


def window(results: Results, t_from: float | None) -> np.ndarray:
    """Boolean mask of the samples at or after ``t_from`` (all samples if None)."""
    t = np.asarray(results.time, dtype=float)
    return np.ones(t.size, bool) if t_from is None else t >= t_from


def lead_run(runs: Runs) -> int | None:
    """Index of the run whose approach sets the axes when no run completed (the longest); None otherwise."""
    if not runs or any(r.completed for r in runs.values()):
        return None
    ends = [float(r.time[-1]) for r in runs.values()]
    return ends.index(max(ends))


@dataclass
class Curve:
    """One drawn signal of one run (``run`` is None for a reference): its times and values, unclipped."""

    run: int | None
    label: str
    completed: bool
    t: np.ndarray
    y: np.ndarray


def draw_panel(ax, panel: Panel, runs: Runs, t_from: Mapping[str, float] | None = None) -> None:
    """Draw the panel's signals of every run on ``ax`` (``t_from``: per-run start of the window)."""
    t_from = t_from or {}
    curves: list[Curve] = []
    for s in panel.series:
        if s.reference:
            r = longest_with(runs, s.column)
            if r is None:
                continue
            m = window(r, min(t_from.values()) if t_from else None)
            y = np.asarray(r.columns[s.column][m], dtype=float) * s.scale
            ax.plot(r.time[m], finite(y), color=REFERENCE_COLOR, ls=s.style, lw=1.0, label=s.label)
            curves.append(Curve(None, "", True, r.time[m], y))
            continue
        for i, (label, r) in enumerate(runs.items()):
            if s.column not in r.columns:
                continue
            m = window(r, t_from.get(label))
            y = np.asarray(r.columns[s.column][m], dtype=float) * s.scale
            ax.plot(r.time[m], finite(y), color=f"C{i % 10}", ls=s.style, lw=1.2, label=f"{label}: {s.label}")
            curves.append(Curve(i, label, r.completed, r.time[m], y))
    basis = [c.y for c in curves if c.completed]
    for value, text in panel.hlines:
        ax.axhline(value, color="0.4", ls="-.", lw=1.0, label=text)
        basis.append(np.array([value], float))
    log = panel.log and any(np.any(np.nan_to_num(c.y) > 0) for c in curves)
    if log:
        ax.set_yscale("log")
    stopped = [c for c in curves if not c.completed]
    lead = [k for k, c in enumerate(stopped) if c.run == lead_run(runs)]
    limits = axis_limits.fit(axis_limits.kept_values(basis, [c.y for c in stopped], lead, log), log)
    if limits is not None:
        ax.set_ylim(*limits)
        mark_leaves(ax, stopped, limits, log)
    mark_stops(ax, runs)
    unit = panel.unit
    first = panel.series[0]
    if first.scale == 1.0:
        unit = next((r.units[first.column] for r in runs.values() if r.units.get(first.column)), unit)
    ax.set_ylabel(f"{panel.ylabel} [{unit}]" if unit else panel.ylabel)
    ax.grid(True, alpha=0.3)
    if len(runs) > 1 or (panel.legend and len(ax.get_legend_handles_labels()[1]) > 1):
        legend_outside(ax)


def mark_leaves(ax, stopped: Sequence[Curve], limits: axis_limits.Limits, log: bool) -> None:
    """Mark, once per run, the first time one of its curves leaves ``limits``; note the clipping."""
    first: dict[int, tuple[float, int, str]] = {}
    for c in stopped:
        out = axis_limits.leave_index(c.y, limits, log)
        if out is not None and c.run is not None:
            t = float(c.t[out[0]])
            if c.run not in first or t < first[c.run][0]:
                first[c.run] = (t, out[1], c.label)
    notes = []
    for run, (t, side, label) in sorted(first.items()):
        edge, marker = (limits[1], "^") if side > 0 else (limits[0], "v")
        mark_leave(ax, t, edge, marker, f"C{run % 10}")
        notes.append((leave_label(label, t, marker), f"C{run % 10}"))
    if first:
        note_clipped(ax, notes)


def draw_path(ax, runs: Runs, ref: Results | None, t_from: float | None) -> list[str]:
    """Altitude against x from ``t_from`` on; returns a note per stopped run that leaves the axes.

    The limits fit the reference, the completed runs, the ground and the approach of the stopped
    runs (:mod:`.axis_limits`, on x and altitude alike).
    """
    basis: dict[str, list[np.ndarray]] = {"x": [np.zeros(0)], "y": [np.zeros(1)]}
    if ref is not None and "reference.z_user" in ref.columns:
        m = window(ref, t_from)
        xr, ar = finite(ref.columns["reference.x_user"][m]), -finite(ref.columns["reference.z_user"][m])
        ax.plot(xr, ar, color=REFERENCE_COLOR, ls="--", lw=1.0, label="reference path")
        basis["x"].append(xr)
        basis["y"].append(ar)
    stopped = []
    for i, (label, r) in enumerate(runs.items()):
        m = window(r, t_from)
        if not m.any():
            continue
        x = np.asarray(r.columns["plant.x"][m], dtype=float)
        alt = -np.asarray(r.columns["plant.z"][m], dtype=float)
        ax.plot(finite(x), finite(alt), color=f"C{i % 10}", lw=1.2, label=label)
        if r.completed:
            basis["x"].append(x)
            basis["y"].append(alt)
        else:
            ax.plot(finite(x)[-1:], finite(alt)[-1:], "x", color=f"C{i % 10}", ms=9, label=f"{label}: stop")
            stopped.append((i, label, r.time[m], x, alt))
    ax.axhline(0.0, color="0.5", lw=0.8, label="ground (altitude 0)")
    for i, _label, _t, x, alt in stopped:
        if i == lead_run(runs):  # no run completed: the longest one's approach sets the axes
            a = axis_limits.approach_mask(x, None) & axis_limits.approach_mask(alt, None)
            basis["x"].append(x[a])
            basis["y"].append(alt[a])
    bx, by = axis_limits.band(basis["x"]), axis_limits.band(basis["y"])
    kept = {key: list(v) for key, v in basis.items()}
    for i, _label, _t, x, alt in stopped:
        if i != lead_run(runs):
            a = axis_limits.approach_mask(x, bx) & axis_limits.approach_mask(alt, by)
            kept["x"].append(x[a])
            kept["y"].append(alt[a])
    lx, ly = axis_limits.fit(kept["x"]), axis_limits.fit(kept["y"])
    if lx is None or ly is None:
        return []
    ax.set_xlim(*lx)
    ax.set_ylim(*ly)
    notes = []
    for i, label, t, x, alt in stopped:
        exits = [
            (o[0], k, o[1]) for k, (v, lim) in enumerate(((x, lx), (alt, ly))) if (o := axis_limits.leave_index(v, lim))
        ]
        if not exits:
            continue
        j, axis, side = min(exits)
        xe, ye = float(np.clip(x[j], *lx)), float(np.clip(alt[j], *ly))
        marker = (("<", ">"), ("v", "^"))[axis][side > 0]
        mark_leave(ax, xe, ye, marker, f"C{i % 10}")
        notes.append(leave_label(label, float(t[j]), marker))
    return notes


def new_figure(nrows: int, width: float = 11.0, row_height: float = 2.6) -> Figure:
    """A Figure on an Agg canvas (no pyplot)."""
    fig = Figure(figsize=(width, 1.4 + row_height * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def time_figure(
    runs: Results | Runs,
    panels: Sequence[Panel],
    title: str,
    t_from: Mapping[str, float] | None = None,
    ncols: int = 1,
) -> Figure | None:
    """Panels of signals against time, in ``ncols`` columns with a shared time axis; None if no panel has data.

    Panels fill the columns top to bottom, left column first.
    """
    runs = as_runs(runs)
    panels = [p for p in panels if panel_available(p, runs)]
    if not runs or not panels:
        return None
    ncols = max(1, min(ncols, len(panels)))
    nrows = math.ceil(len(panels) / ncols)
    fig = new_figure(nrows, width=11.0 if ncols == 1 else 7.5 * ncols, row_height=2.6 if nrows <= 3 else 2.1)
    grid = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    axes = [grid[k % nrows, k // nrows] for k in range(nrows * ncols)]
    for ax, panel in zip(axes, panels, strict=False):
        draw_panel(ax, panel, runs, t_from)
    for ax in axes[len(panels) :]:
        fig.delaxes(ax)
    for col in range(ncols):
        bottom = axes[min(len(panels), (col + 1) * nrows) - 1]
        bottom.xaxis.set_tick_params(labelbottom=True)
        bottom.set_xlabel("time t [s]")
    set_title(fig, title, runs)
    return fig


def save(fig: Figure | None, path: Path | str) -> Path | None:
    """Write ``fig`` as PNG to ``path`` (creating its folder); None (nothing written) if fig is None."""
    if fig is None:
        return None
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=100)
    return path
