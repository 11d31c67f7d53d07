"""Figures of a campaign: path envelopes, ECDFs of the metrics per law, the bound ratio against each parameter.

Inputs are pandas DataFrames: the rows of ``results.parquet`` and the long trajectories of
``trajectories.parquet`` (:mod:`.store`). The nominal runs (sample id -1) are drawn on top, never counted.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.ticker import MaxNLocator

from .kernel import DEG, new_figure, save
from .sampling import NOMINAL_ID
from .stats import ecdf, spearman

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


def _envelope(traj: pd.DataFrame, column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Time grid, 5 %, median and 95 % of ``column`` over the runs alive at each time, and how many are alive."""
    g = traj.groupby("time")[column]
    t = np.asarray(g.median().index, dtype=float)
    lo, med, hi = (np.asarray(g.quantile(q), dtype=float) for q in (BAND[0], 0.5, BAND[1]))
    return t, lo, med, hi, np.asarray(g.count(), dtype=float)


def envelope_figure(traj: pd.DataFrame, laws: Sequence[str], out: Path, title: str) -> Path | None:
    """Median and 5-95 % band of x, altitude and theta per law (columns), the nominal run and the reference.

    The band is drawn while at least half of the runs are still flying (quantiles of a few survivors would
    mislead); the y range covers the band while every run flies, the nominal run and the reference, so a
    runaway does not flatten the rest.
    """
    if traj.empty:
        return None
    horizon = float(traj["time"].max())
    fig = new_figure(len(ENVELOPE), width=4.2 * len(laws) + 1.0, row_height=2.5)
    axes = fig.subplots(len(ENVELOPE), len(laws), sharex=True, squeeze=False)
    for j, law in enumerate(laws):
        runs = traj[(traj["law"] == law) & (traj["sample_id"] != NOMINAL_ID)]
        nominal = traj[(traj["law"] == law) & (traj["sample_id"] == NOMINAL_ID)]
        ends = runs.groupby("sample_id")["time"].max()
        n_runs, n_end = len(ends), int((ends >= horizon).sum())
        # The y range: every signal up to the first stop of a sample or of the nominal run, less the last
        # 10 % before it (where a runaway grows without bound; cosim.plotting does the same for one run).
        stops = [*(ends[ends < horizon]), *([nominal["time"].max()] if len(nominal) else [])]
        t_cut = min([horizon, *(0.9 * t for t in stops if t < horizon)])
        for i, (col, label, scale, ref) in enumerate(ENVELOPE):
            ax = axes[i, j]
            kept: list[np.ndarray] = []
            if not runs.empty:
                t, lo, med, hi, alive = _envelope(runs, col)
                half = alive >= 0.5 * n_runs
                ax.fill_between(
                    t[half], scale * lo[half], scale * hi[half], color="C0", alpha=0.3, lw=0, label="5-95 %"
                )
                ax.plot(t[half], scale * med[half], color="C0", lw=1.5, label="median of the samples")
                kept += [scale * lo[t <= t_cut], scale * hi[t <= t_cut]]
                if n_end < n_runs:
                    ax.axvline(float(ends.min()), color="C3", ls=":", lw=1.2, label="first sample stops")
                    ax.text(
                        0.98,
                        0.04,
                        f"{n_end}/{n_runs} fly to the end",
                        transform=ax.transAxes,
                        ha="right",
                        fontsize="x-small",
                        color="C3",
                    )
            early = nominal[nominal["time"] <= t_cut]
            if not nominal.empty:
                ax.plot(nominal["time"], scale * nominal[col], color="k", lw=1.0, label="nominal vehicle")
                kept.append(scale * early[col].to_numpy(float))
            if ref is not None and not nominal.empty:
                ax.plot(nominal["time"], scale * nominal[ref], color="0.4", lw=0.8, ls="--", label="user reference")
                kept.append(scale * early[ref].to_numpy(float))
            _limits(ax, kept)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(label)
            if i == 0:
                ax.set_title(f"{law} ({n_runs} samples)", fontsize="medium")
            if i == len(ENVELOPE) - 1:
                ax.set_xlabel("time t [s]")
    handles: dict[str, object] = {}
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncols=len(handles), fontsize="small")
    fig.suptitle(title, fontsize="medium")
    return save(fig, out)


def _limits(ax, kept: list[np.ndarray]) -> None:  # noqa: ANN001
    """y limits covering the finite values of ``kept``, with a margin."""
    values = np.concatenate(kept) if kept else np.empty(0)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return
    lo, hi = float(values.min()), float(values.max())
    pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.1
    ax.set_ylim(lo - pad, hi + pad)


def _completed_span(values: pd.Series, log: bool) -> tuple[float, float] | None:
    """[min, max] of the finite (and, on a log axis, positive) values of the runs that completed; None if none."""
    v = values.to_numpy(dtype=float)
    v = v[np.isfinite(v) & ((v > 0) if log else True)]
    if v.size == 0:
        return None
    lo, hi = float(v.min()), float(v.max())
    if log and hi <= lo:
        lo, hi = lo / 2.0, hi * 2.0
    return lo, hi


def ecdf_figure(rows: pd.DataFrame, laws: Sequence[str], out: Path, title: str) -> Path | None:
    """ECDF of each metric, one line per law (nominal value as a marker on the line)."""
    samples = rows[rows["sample_id"] != NOMINAL_ID]
    metrics = [m for m in ECDF_METRICS if m[0] in rows and samples[m[0]].notna().any()]
    if not metrics:
        return None
    ncols = 2
    nrows = (len(metrics) + 1) // 2
    fig = new_figure(nrows, width=11.0, row_height=3.0)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    completed = samples["completed"].astype(bool) if "completed" in samples else pd.Series(True, samples.index)
    for ax, (col, label, log) in zip(axes, metrics, strict=False):
        span = _completed_span(samples.loc[completed, col], log)
        if span is not None and col == "bound_ratio_max":  # the bound itself stays on the axis
            span = (min(span[0], 1.0), max(span[1], 1.0))
        for i, law in enumerate(laws):
            x, f = ecdf(samples.loc[samples["law"] == law, col].tolist())
            if log:
                keep = x > 0
                x, f = x[keep], f[keep]
            if x.size == 0:
                continue
            text = f"{law} (n = {x.size}"
            if span is not None:
                beyond = int(np.count_nonzero((x < span[0]) | (x > span[1])))
                text += f", {beyond} beyond the axis" if beyond else ""
            x, f = np.concatenate([x[:1], x]), np.concatenate([[0.0], f])
            ax.step(x, f, where="post", color=f"C{i}", label=text + ")")
            nom = rows.loc[(rows["law"] == law) & (rows["sample_id"] == NOMINAL_ID), col].dropna()
            if len(nom) and (not log or nom.iloc[0] > 0):
                ax.axvline(float(nom.iloc[0]), color=f"C{i}", ls=":", lw=1)
        if col == "bound_ratio_max":
            ax.axvline(1.0, color="k", lw=1.2, label="bound (ratio 1)")
        if log:
            ax.set_xscale("log")
        if span is not None:  # the axis fits the completed runs; a diverged run's 1e100 would flatten them
            pad = (span[1] / span[0]) ** 0.08 if log else 0.08 * (span[1] - span[0]) or 0.1 * max(abs(span[1]), 1.0)
            ax.set_xlim(*((span[0] / pad, span[1] * pad) if log else (span[0] - pad, span[1] + pad)))
        ax.set_xlabel(label)
        ax.set_ylabel("fraction of samples <= x")
        ax.set_ylim(0, 1.02)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small", loc="lower right")
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    fig.suptitle(f"{title}\ndotted: the nominal run of each law", fontsize="medium")
    return save(fig, out)


#: Largest bound ratio the sensitivity panels draw (a log axis up to 1e275 ticks past the largest double).
SENSITIVITY_CAP = 1e100


def sensitivity_figure(rows: pd.DataFrame, law: str, parameters: Sequence[str], out: Path, title: str) -> Path | None:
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
        if shown.any() and np.min(y[shown]) > 0:
            ax.set_yscale("log")
        ax.set_ylabel("max e^T M e / bound", fontsize="small")
        ax.xaxis.set_major_locator(MaxNLocator(nbins=4))  # I_y's 0.0725, 0.0750, ... ran together at 6 ticks
        ax.tick_params(axis="x", labelsize="small")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="x-small", loc="best")
    for ax in axes[len(parameters) :]:
        ax.set_visible(False)
    fig.suptitle(f"{title}: {law}", fontsize="medium")
    return save(fig, out)
