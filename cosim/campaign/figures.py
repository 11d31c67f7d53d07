"""Figures of a campaign: path envelopes, ECDFs of the metrics per law, the bound ratio against each parameter.

Inputs are pandas DataFrames: the rows of ``results.parquet`` and the long trajectories of
``trajectories.parquet`` (:mod:`.store`). The nominal runs (sample id -1) are drawn on top, never counted.
Each figure has a ``build_*`` function returning the :class:`~matplotlib.figure.Figure` (what the tests
inspect) and a ``*_figure`` function writing it as PNG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..paper import axis_limits
from .imports import DEG, new_figure, save
from .sampling import NOMINAL_ID
from .stats import ecdf, spearman
from .ticks import set_log_ticks

#: Envelope panels: (trajectory column, axis label, scale, reference column).
ENVELOPE = (
    ("x", "x [m]", 1.0, "x_user"),
    ("z", "altitude -z [m]", -1.0, "z_user"),
    ("theta", "pitch theta [deg]", DEG, None),
)
#: ECDF panels: (row column, axis label, log x).
ECDF_METRICS = (
    ("bound_ratio_max", "max e^T M e / bound", True),
    ("L2_position", "L2 of (x - x_user, z - z_user) [m s^0.5]", False),
    ("Linf_position", "max |(x - x_user, z - z_user)| [m]", True),
    ("min_altitude", "min altitude after take-off [m]", False),
    ("peak_thrust", "peak thrust T_upper + T_lower [N]", True),
    ("L2_error", "L2 of e = x_p - x_ref (paper)", True),
)
BAND = (0.05, 0.95)
#: Largest value an axis is fitted to (a diverged run's 1e275 would tick past the largest double).
AXIS_CAP = 1e100
#: The two groups of runs whose metrics are not pooled: a stopped run's are over a shorter flight.
GROUPS = (("completed", True, "-"), ("stopped", False, "--"))


def _envelope(traj: pd.DataFrame, column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Time grid, 5 %, median and 95 % of ``column`` over the runs alive at each time, and how many are alive."""
    g = traj.groupby("time")[column]
    t = np.asarray(g.median().index, dtype=float)
    lo, med, hi = (np.asarray(g.quantile(q), dtype=float) for q in (BAND[0], 0.5, BAND[1]))
    return t, lo, med, hi, np.asarray(g.count(), dtype=float)


def _completed_ids(rows: pd.DataFrame | None, traj: pd.DataFrame, law: str, horizon: float) -> set[int]:
    """Sample ids (-1 the nominal run) of ``law`` that reached their stop time: from the rows, else from the
    trajectories (those that reach the latest time of any run)."""
    if rows is not None and "completed" in rows:
        mine = rows[(rows["law"] == law) & rows["completed"].astype(bool)]
        return {int(i) for i in mine["sample_id"]}
    ends = traj[traj["law"] == law].groupby("sample_id")["time"].max()
    return {int(i) for i, t in ends.items() if t >= horizon}


def _note(ax, text: str, x: float, y: float, **kw: object) -> None:  # noqa: ANN001
    ax.text(x, y, text, transform=ax.transAxes, color="C3", **kw)


def _envelope_panel(ax, mine: pd.DataFrame, done: set[int], col: str, scale: float, ref: str | None) -> None:  # noqa: ANN001
    """One panel of one law: every sample's path, the band and median, the nominal run, the reference, the y range."""
    samples = mine[mine["sample_id"] != NOMINAL_ID]
    runs = {int(k): g for k, g in samples.groupby("sample_id")}
    nominal = mine[mine["sample_id"] == NOMINAL_ID]
    paths = {k: (g["time"].to_numpy(float), scale * g[col].to_numpy(float)) for k, g in runs.items()}
    if paths:
        segments = [np.column_stack(p) for p in paths.values()]
        ax.add_collection(LineCollection(segments, colors="C0", alpha=0.35, lw=0.6, label="each sample"), autolim=False)
    if len(runs) >= 2:
        t, lo, med, hi, alive = _envelope(samples, col)
        half = alive >= 0.5 * len(runs)
        ax.fill_between(t[half], scale * lo[half], scale * hi[half], color="C0", alpha=0.25, lw=0, label="5-95 %")
        ax.plot(t[half], scale * med[half], color="C0", lw=1.5, label="median while half fly")
    n_end = sum(1 for k in runs if k in done)
    if n_end < len(runs):
        ax.axvline(min(float(t[-1]) for t, _ in paths.values()), color="C3", ls=":", lw=1.2, label="first sample stops")
        _note(ax, f"{n_end}/{len(runs)} fly to the end", 0.98, 0.04, ha="right", fontsize="x-small")
    basis = [y for k, (_, y) in paths.items() if k in done]
    stopped = [y for k, (_, y) in paths.items() if k not in done]
    if not nominal.empty:
        y = scale * nominal[col].to_numpy(float)
        ax.plot(nominal["time"], y, color="k", lw=1.0, label="nominal vehicle")
        (basis if NOMINAL_ID in done else stopped).append(y)
    # no run completed: the longest stopped one joins the basis (axis_limits.kept_values' lead)
    lead = [int(np.argmax([y.size for y in stopped]))] if stopped and not basis else []
    longest = max([*runs.values(), nominal], key=len)
    if ref is not None and len(longest):
        y = scale * longest[ref].to_numpy(float)
        ax.plot(longest["time"], y, color="0.4", lw=0.8, ls="--", label="user reference")
        basis.append(y)
    limits = axis_limits.fit(axis_limits.kept_values(basis, stopped, lead))
    if limits is not None:
        ax.set_ylim(*limits)


def build_envelopes(
    traj: pd.DataFrame, laws: Sequence[str], title: str, rows: pd.DataFrame | None = None
) -> Figure | None:
    """Every sample's path (thin lines), the median and 5-95 % band, the nominal run and the reference, per law.

    The band is drawn while at least half of the runs still fly (quantiles of a few survivors would mislead);
    the lines show every run to its end. The y range (:mod:`cosim.paper.axis_limits`) covers the reference and
    the runs that completed in full, and the approach of each stopped run, not its blow-up, so a runaway does
    not flatten the rest and the survivors of an early stop stay on the axis. A law none of whose runs has a
    second trajectory point says so in its panels. ``rows`` (``results.parquet``) tells which runs completed
    and how many samples there are; without it, the runs that reach the latest time completed.
    """
    if traj.empty:
        return None
    horizon = float(traj["time"].max())
    positive = traj.loc[traj["time"] > 0, "time"]
    first_point = float(positive.min()) if len(positive) else None
    fig = new_figure(len(ENVELOPE), width=4.2 * len(laws) + 1.0, row_height=2.5)
    axes = fig.subplots(len(ENVELOPE), len(laws), sharex=True, squeeze=False)
    for j, law in enumerate(laws):
        mine = traj[traj["law"] == law].sort_values(["sample_id", "time"])
        done = _completed_ids(rows, traj, law, horizon)
        if rows is not None:
            n_samples = int(((rows["law"] == law) & (rows["sample_id"] != NOMINAL_ID)).sum())
        else:
            n_samples = int(mine.loc[mine["sample_id"] != NOMINAL_ID, "sample_id"].nunique())
        blank = mine.empty or int(mine.groupby("sample_id").size().max()) < 2
        for i, (col, label, scale, ref) in enumerate(ENVELOPE):
            ax = axes[i, j]
            _envelope_panel(ax, mine, done, col, scale, ref)
            if blank:
                _note(ax, _blank_note(law, first_point), 0.5, 0.5, ha="center", va="center", fontsize="small")
            ax.set_xlim(0.0, horizon)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(label)
            if i == 0:
                ax.set_title(f"{law} ({n_samples} samples)", fontsize="medium")
            if i == len(ENVELOPE) - 1:
                ax.set_xlabel("time t [s]")
    handles: dict[str, object] = {}
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncols=len(handles), fontsize="small")
    fig.suptitle(title, fontsize="medium")
    return fig


def _blank_note(law: str, first_point: float | None) -> str:
    """What a column with no path says: every run of ``law`` stopped before its trajectory's second point."""
    if first_point is None:
        return f"no path to draw: every run of {law}\nstopped before its trajectory's first point"
    when = f"before t = {first_point:g} s, the trajectory's first point after 0"
    return f"no path to draw: every run of {law} stopped\n{when}"


def envelope_figure(
    traj: pd.DataFrame, laws: Sequence[str], out: Path, title: str, rows: pd.DataFrame | None = None
) -> Path | None:
    """:func:`build_envelopes` written to ``out`` (PNG); None if there is no trajectory."""
    return save(build_envelopes(traj, laws, title, rows), out)


def _span(values: np.ndarray, log: bool) -> tuple[float, float] | None:
    """[min, max] of the finite values up to :data:`AXIS_CAP` (positive ones on a log axis); None if none."""
    v = values[np.isfinite(values) & (np.abs(values) <= AXIS_CAP) & ((values > 0) if log else True)]
    if v.size == 0:
        return None
    lo, hi = float(v.min()), float(v.max())
    if log and hi <= lo:
        lo, hi = lo / 2.0, hi * 2.0
    return lo, hi


def _padded(span: tuple[float, float], log: bool) -> tuple[float, float]:
    lo, hi = span
    if log:
        pad = (hi / lo) ** 0.08
        return lo / pad, hi * pad
    pad = 0.08 * (hi - lo) or 0.1 * max(abs(hi), 1.0)
    return lo - pad, hi + pad


def build_ecdf(rows: pd.DataFrame, laws: Sequence[str], title: str) -> Figure | None:
    """ECDF of each metric per law, the runs that completed (solid) apart from those that stopped (dashed).

    A stopped run's metrics are over a shorter flight than a completed run's (its L2 over 0.3 s, not 2 s), so
    the two are never pooled; each line's label gives its n. The axis fits the completed runs (a diverged run's
    1e100 would flatten them; the runs beyond it are counted in the label), or every run if none completed.
    The nominal run of each law is a dotted vertical line.
    """
    samples = rows[rows["sample_id"] != NOMINAL_ID]
    metrics = [m for m in ECDF_METRICS if m[0] in rows and samples[m[0]].notna().any()]
    if not metrics:
        return None
    nrows = (len(metrics) + 1) // 2
    fig = new_figure(nrows, width=11.0, row_height=3.0)
    axes = fig.subplots(nrows, 2, squeeze=False).ravel()
    completed = samples["completed"].astype(bool) if "completed" in samples else pd.Series(True, samples.index)
    for ax, (col, label, log) in zip(axes, metrics, strict=False):
        values = samples[col].to_numpy(dtype=float)
        span = _span(values[completed.to_numpy()], log) or _span(values, log)
        if span is not None and col == "bound_ratio_max":  # the bound itself stays on the axis
            span = (min(span[0], 1.0), max(span[1], 1.0))
        for i, law in enumerate(laws):
            for group, is_completed, style in GROUPS:
                x, f = ecdf(samples.loc[(samples["law"] == law) & (completed == is_completed), col].tolist())
                if log:
                    keep = x > 0
                    x, f = x[keep], f[keep]
                if x.size == 0:
                    continue
                text = f"{law}, {group} (n = {x.size}"
                if span is not None:
                    beyond = int(np.count_nonzero((x < span[0]) | (x > span[1])))
                    text += f", {beyond} beyond the axis" if beyond else ""
                x, f = np.concatenate([x[:1], x]), np.concatenate([[0.0], f])
                ax.step(x, f, where="post", color=f"C{i}", ls=style, label=text + ")")
            nom = rows.loc[(rows["law"] == law) & (rows["sample_id"] == NOMINAL_ID), col].dropna()
            if len(nom) and (not log or nom.iloc[0] > 0):
                ax.axvline(float(nom.iloc[0]), color=f"C{i}", ls=":", lw=1)
        if col == "bound_ratio_max":
            ax.axvline(1.0, color="k", lw=1.2, label="bound (ratio 1)")
        if log:
            ax.set_xscale("log")
        if span is not None:
            lo, hi = _padded(span, log)
            if log:
                set_log_ticks(ax.xaxis, lo, hi)
            else:
                ax.set_xlim(lo, hi)
        if not log:
            ax.xaxis.set_major_locator(MaxNLocator(nbins=5))  # 0.05410, 0.05412, ... ran together at 7
        ax.set_xlabel(label)
        ax.set_ylabel("fraction of the line's n <= x")
        ax.set_ylim(0, 1.02)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small", loc="lower right")
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    note = "solid: runs that completed; dashed: runs that stopped early (metrics over a shorter flight)"
    fig.suptitle(f"{title}\n{note}; dotted: the nominal run of each law", fontsize="medium")
    return fig


def ecdf_figure(rows: pd.DataFrame, laws: Sequence[str], out: Path, title: str) -> Path | None:
    """:func:`build_ecdf` written to ``out`` (PNG); None if no metric has a value."""
    return save(build_ecdf(rows, laws, title), out)


#: Largest bound ratio the sensitivity panels draw (a log axis up to 1e275 ticks past the largest double).
SENSITIVITY_CAP = AXIS_CAP


def build_sensitivity(rows: pd.DataFrame, law: str, parameters: Sequence[str], title: str) -> Figure | None:
    """max e^T M e / bound against each sampled parameter for one law, with Spearman's rank correlation."""
    runs = rows[(rows["law"] == law) & (rows["sample_id"] != NOMINAL_ID)]
    if runs.empty or not parameters or runs["bound_ratio_max"].isna().all():
        return None
    ncols = min(3, len(parameters))
    nrows = (len(parameters) + ncols - 1) // ncols
    fig = new_figure(nrows, width=4.0 * ncols + 0.5, row_height=2.9)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    y = runs["bound_ratio_max"].to_numpy(float)
    kept = runs["completed"].to_numpy(bool) & (runs["bound_violated"] == False).to_numpy(bool)  # noqa: E712
    # a diverged run's ratio can be inf or 1e275, past what a log axis can tick: such runs are counted instead
    shown = np.isfinite(y) & (y <= SENSITIVITY_CAP)
    hidden = int((~shown & ~np.isnan(y)).sum())
    log = bool(shown.any() and np.min(y[shown]) > 0)
    span = _span(np.append(y[shown], 1.0), log) if shown.any() else None  # the bound's line stays on the axis
    for ax, name in zip(axes, parameters, strict=False):
        x = runs[name].to_numpy(float)
        ax.scatter(x[kept & shown], y[kept & shown], s=12, color="C0", label="kept its bound")
        ax.scatter(x[~kept & shown], y[~kept & shown], s=16, color="C3", marker="x", label="violated or stopped")
        ax.axhline(1.0, color="k", lw=1)
        rho, p = spearman(x, y)
        text = "Spearman rho n/a" if rho is None else f"Spearman rho = {rho:+.2f} (p = {p:.2g})"
        if hidden:
            text += f"; {hidden} above {SENSITIVITY_CAP:.0e} not shown"
        ax.set_title(f"{name}\n{text}", fontsize="small")
        if log and span is not None:
            ax.set_yscale("log")
            set_log_ticks(ax.yaxis, *_padded(span, log=True))
        ax.set_ylabel("max e^T M e / bound", fontsize="small")
        ax.xaxis.set_major_locator(MaxNLocator(nbins=4))  # I_y's 0.0725, 0.0750, ... ran together at 6 ticks
        ax.tick_params(axis="x", labelsize="small")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="x-small", loc="best")
    for ax in axes[len(parameters) :]:
        ax.set_visible(False)
    fig.suptitle(f"{title}: {law}", fontsize="medium")
    return fig


def sensitivity_figure(rows: pd.DataFrame, law: str, parameters: Sequence[str], out: Path, title: str) -> Path | None:
    """:func:`build_sensitivity` written to ``out`` (PNG); None if the law has no bound ratio to draw."""
    return save(build_sensitivity(rows, law, parameters, title), out)
