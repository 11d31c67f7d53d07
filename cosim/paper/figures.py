"""The paper's figures (Sec. V, Fig. 6-16) from recorded runs, as PNG files.

Every function takes one :class:`~cosim.core.results.Results` or several labelled ones
(``{"MRAC": r1, "MRAC-PP": r2}``, overlaid in colours ``C0``, ``C1``, ...), writes one PNG and
returns its path, or None when none of its columns was recorded (nothing is written then).
Panels whose columns are missing are left out. Runs that stopped early are drawn up to their end,
marked by a dotted vertical line and a "stopped at t = ... s: <reason>" note under the title; every
axis fits the completed runs and the approach of the stopped ones, and a triangle marks where a
stopped run leaves it (:mod:`.plotting`, :mod:`.axis_limits`).

State tracking (Sec. V.A): :func:`trajectory` (Fig. 6), :func:`flight_path` (Fig. 7), :func:`pitch`
(Fig. 8), :func:`weighted_error` (Fig. 9), :func:`control_inputs` (Fig. 10); all five through
:func:`write_state_tracking_figures`. Output tracking (Sec. V.B): the same trajectory, path and
pitch plots as Fig. 11-13, :func:`weighted_error_output` (Fig. 14), :func:`control_inputs_output`
(Fig. 15), :func:`aerodynamics` (Fig. 16), through :func:`write_output_tracking_figures`.
:func:`last_seconds` shows the end of a run (how a diverging run fails).

Built on :class:`matplotlib.figure.Figure` with an Agg canvas; pyplot is never imported.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..core.results import Results
from .metrics import EME, EME_BOUND, EME_BOUND_INNER, EME_BOUND_OUTER, EME_INNER, EME_OUTER
from .plotting import (
    CLIP_NOTE,
    DEG,
    Panel,
    Runs,
    Series,
    as_runs,
    draw_path,
    finite,
    longest_with,
    new_figure,
    panel_available,
    save,
    set_title,
    time_figure,
)

RunsLike = Results | Runs


def _title(fig_no: int, what: str, note: str = "") -> str:
    """The title of the paper's Fig. ``fig_no``; ``note`` marks runs that are not the paper's continuous-time
    system: a preset of ours, or a sampled-data autopilot (:meth:`~cosim.paper.scenario.Scenario.step_note`)."""
    return f"Paper Fig. {fig_no}: {what}" if not note else f"Fig. {fig_no} as in the paper, {note}: {what}"


# --- Fig. 6 / 11: trajectory against time -----------------------------------------------------


def trajectory_panels() -> tuple[Panel, ...]:
    """x and altitude -z of the plant against the user-defined reference."""
    return (
        Panel(
            (Series("plant.x", "x"), Series("reference.x_user", "x_user (reference)", "--", reference=True)),
            "x",
            "m",
        ),
        Panel(
            (
                Series("plant.z", "altitude -z", scale=-1.0),
                Series("reference.z_user", "-z_user (reference)", "--", -1.0, reference=True),
            ),
            "altitude -z",
            "m",
        ),
    )


def trajectory(runs: RunsLike, path: Path | str, fig_no: int = 6, note: str = "") -> Path | None:
    """Fig. 6 (state tracking) or 11 (output tracking): x(t) and -z(t) with the reference."""
    return save(time_figure(runs, trajectory_panels(), _title(fig_no, "Trajectory and reference", note)), path)


# --- Fig. 7 / 12: path -------------------------------------------------------------------------


def zoom_start(runs: RunsLike) -> float | None:
    """Start time of the zoom on the end of forward flight and landing.

    The first time at which the reference x_user comes within 10 % of its total travel of its
    final value (for (65): t = 20.2 s; for (67): t = 49.9 s); without a reference, or if it does
    not travel 1 m, the last 30 % of the longest run.
    """
    runs = as_runs(runs)
    if not runs:
        return None
    ref = longest_with(runs, "reference.x_user")
    if ref is not None:
        xu = finite(ref.columns["reference.x_user"])
        ok = np.isfinite(xu)
        if ok.any():
            xf, x0 = xu[ok][-1], xu[ok][0]
            travel = float(np.nanmax(np.abs(xu - x0)))
            if travel >= 1.0:
                idx = np.flatnonzero(np.abs(xu - xf) <= 0.1 * travel)
                return float(ref.time[idx[0]])
    longest = max(runs.values(), key=lambda r: float(r.time[-1]))
    t0, tf = float(longest.time[0]), float(longest.time[-1])
    return t0 + 0.7 * (tf - t0)


def path_figure(runs: RunsLike, title: str, zoom_from: float | None = None) -> Figure | None:
    """Altitude against x with the reference path; right panel: the same from ``zoom_from`` on."""
    runs = as_runs(runs)
    runs = {k: r for k, r in runs.items() if "plant.x" in r.columns and "plant.z" in r.columns}
    if not runs:
        return None
    zoom_from = zoom_start(runs) if zoom_from is None else zoom_from
    fig = new_figure(1, width=13.0, row_height=4.5)
    axes = fig.subplots(1, 2)
    ref = longest_with(runs, "reference.x_user")
    legend: dict[str, object] = {}
    zoom_text = "zoom" if zoom_from is None else f"zoom: t >= {zoom_from:.1f} s (end of forward flight, landing)"
    for ax, t_from, text in zip(axes, (None, zoom_from), ("full path", zoom_text), strict=True):
        notes = draw_path(ax, runs, ref, t_from)
        ax.set_title("\n".join([text, f"({CLIP_NOTE})", *notes] if notes else [text]), fontsize="medium")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("altitude -z [m]")
        ax.grid(True, alpha=0.3)
        for handle, entry in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(entry, handle)
    fig.legend(
        list(legend.values()), list(legend), loc="outside lower center", ncols=min(6, len(legend)), fontsize="small"
    )
    set_title(fig, title, runs)
    return fig


def flight_path(
    runs: RunsLike, path: Path | str, fig_no: int = 7, zoom_from: float | None = None, note: str = ""
) -> Path | None:
    """Fig. 7 (state tracking) or 12 (output tracking): the path, with a zoom on the landing."""
    return save(path_figure(runs, _title(fig_no, "Path and reference path", note), zoom_from), path)


# --- Fig. 8 / 13: pitch ------------------------------------------------------------------------


def pitch(runs: RunsLike, path: Path | str, fig_no: int = 8, note: str = "") -> Path | None:
    """Fig. 8 or 13: pitch angle theta and command pitch angle theta_cmd (58), in degrees."""
    panel = Panel(
        (
            Series("plant.theta", "theta", scale=DEG),
            Series("controller.theta_cmd", "theta_cmd", "--", DEG),
        ),
        "pitch angle",
        "deg",
    )
    return save(time_figure(runs, [panel], _title(fig_no, "Pitch angle and command pitch angle", note)), path)


# --- Fig. 9 / 14: weighted error against its bound ---------------------------------------------


def weighted_error_panels(split_bounds: tuple[float, float] | None = None) -> tuple[Panel, ...]:
    """e^T M e against its bound; then the inner and outer parts when recorded (Fig. 9).

    The split bounds are the columns ``controller.eMe_bound_inner/outer`` when recorded, and the
    constants ``split_bounds = (kappa_inner^2, kappa_outer^2)`` when given.
    """

    def loop(which: str, value: str, bound: str, k: int) -> Panel:
        lines = ((split_bounds[k], f"kappa_{which}^2"),) if split_bounds else ()
        series = (Series(value, f"e_{which}^T M_{which} e_{which}"), Series(bound, f"{which} bound", "--"))
        return Panel(series, f"{which} loop", "1", log=True, hlines=lines)

    return (
        Panel((Series(EME, "e^T M e"), Series(EME_BOUND, "bound", "--")), "e^T M e", "1", log=True),
        loop("inner", EME_INNER, EME_BOUND_INNER, 0),
        loop("outer", EME_OUTER, EME_BOUND_OUTER, 1),
    )


def weighted_error(
    runs: RunsLike, path: Path | str, fig_no: int = 9, split_bounds: tuple[float, float] | None = None, note: str = ""
) -> Path | None:
    """Fig. 9: weighted norm of the tracking error and its bound (66), log scale."""
    panels = weighted_error_panels(split_bounds)
    return save(time_figure(runs, panels, _title(fig_no, "Weighted tracking error and its bound", note)), path)


def weighted_error_output(runs: RunsLike, path: Path | str, fig_no: int = 14, note: str = "") -> Path | None:
    """Fig. 14: e~^T M~ e~ against kappa^2 (68), log scale."""
    panel = Panel((Series(EME, "e~^T M~ e~"), Series(EME_BOUND, "kappa^2", "--")), "e~^T M~ e~", "1", log=True)
    return save(time_figure(runs, [panel], _title(fig_no, "Weighted augmented tracking error and kappa^2", note)), path)


# --- Fig. 10 / 15: control inputs; Fig. 16: aerodynamics ---------------------------------------


def _one(column: str, label: str, unit: str) -> Panel:
    return Panel((Series(column, label),), label, unit)


def _two(a: str, b: str, label_a: str, label_b: str, ylabel: str, unit: str) -> Panel:
    return Panel((Series(a, label_a), Series(b, label_b, "--")), ylabel, unit)


def control_inputs(runs: RunsLike, path: Path | str, fig_no: int = 10, note: str = "") -> Path | None:
    """Fig. 10: u_outer,1, u_outer,2, u_inner; then F_X, F_Z (55), M_y and the thrusts T_upper, T_lower."""
    panels = (
        _one("controller.u_outer_1", "u_outer,1", "N"),
        _one("controller.u_outer_2", "u_outer,2", "N"),
        _one("controller.u_inner", "u_inner", "N.m"),
        _two("controller.F_X", "controller.F_Z", "F_X", "F_Z", "thrust force", "N"),
        _one("controller.M_y", "M_y", "N.m"),
        _two("allocator.T_upper", "allocator.T_lower", "T_upper", "T_lower", "propeller thrust", "N"),
    )
    return save(time_figure(runs, panels, _title(fig_no, "Control inputs", note)), path)


def control_inputs_output(runs: RunsLike, path: Path | str, fig_no: int = 15, note: str = "") -> Path | None:
    """Fig. 15: u_outer,1, u_outer,2, u_inner, the thrust force T_hat (58) and its moment M_y (62)."""
    panels = (
        _one("controller.u_outer_1", "u_outer,1", "N"),
        _one("controller.u_outer_2", "u_outer,2", "N"),
        _one("controller.u_inner", "u_inner", "N.m"),
        _one("allocator.T_hat", "T_hat", "N"),
        _one("controller.M_y", "M_y", "N.m"),
    )
    return save(time_figure(runs, panels, _title(fig_no, "Control inputs, thrust and its moment", note)), path)


def aerodynamics(runs: RunsLike, path: Path | str, fig_no: int = 16, note: str = "") -> Path | None:
    """Fig. 16: lift L, drag D and aerodynamic moment M of the plant against the estimates."""
    panels = (
        _two("plant.L", "controller.L_hat", "L", "L_hat", "lift", "N"),
        _two("plant.D", "controller.D_hat", "D", "D_hat", "drag", "N"),
        _two("plant.M_a", "controller.M_hat", "M", "M_hat", "aerodynamic moment", "N.m"),
    )
    return save(time_figure(runs, panels, _title(fig_no, "Aerodynamic forces, moment and estimates", note)), path)


# --- End of a run ------------------------------------------------------------------------------


def _end_title(runs: Runs, seconds: float) -> str:
    """The title of an end-of-run figure: per run, "the last 3 s" or "the whole run (0.42 s)" if shorter."""
    parts = []
    for label, r in runs.items():
        duration = float(r.time[-1] - r.time[0])
        parts.append(
            f"{label}: the whole run ({duration:g} s)" if duration <= seconds else f"{label}: the last {seconds:g} s"
        )
    return "End of the run, " + "; ".join(parts)


def _end_panel(column: str) -> Panel:
    """The panel of one column at the end of a run; e^T M e on a log axis with its bound (66) or kappa^2 (68)."""
    if column == EME:
        label = "eMe, - - bound"
        return Panel((Series(EME, "eMe"), Series(EME_BOUND, "bound", "--")), label, log=True, legend=False)
    return Panel((Series(column, column.split(".", 1)[-1]),), column)


def last_seconds_figure(
    results: RunsLike, seconds: float, columns: Sequence[str], title: str | None = None
) -> Figure | None:
    """One panel per recorded column, over the last ``seconds`` of each run before it ended.

    Each panel fits the approach of a stopped run, not its last blow-up (:mod:`.axis_limits`); more
    than five panels are laid out in two columns. e^T M e is drawn on a log axis with its bound.
    """
    runs = as_runs(results)
    panels = [_end_panel(c) for c in columns]
    t_from = {label: float(r.time[-1]) - seconds for label, r in runs.items()}
    shown = sum(panel_available(p, runs) for p in panels)
    return time_figure(runs, panels, title or _end_title(runs, seconds), t_from, ncols=2 if shown > 5 else 1)


def last_seconds(
    results: RunsLike, seconds: float, columns: Sequence[str], path: Path | str, title: str | None = None
) -> Path | None:
    """Write :func:`last_seconds_figure` to ``path`` (None if no column was recorded)."""
    return save(last_seconds_figure(results, seconds, columns, title), path)


# --- Entry points ------------------------------------------------------------------------------


def _written(paths: Sequence[Path | None]) -> list[Path]:
    return [p for p in paths if p is not None]


def write_state_tracking_figures(
    runs: RunsLike, out_dir: Path | str, split_bounds: tuple[float, float] | None = None, note: str = ""
) -> list[Path]:
    """Fig. 6-10 (Sec. V.A) into ``out_dir`` as ``fig06_trajectory.png`` ... ``fig10_inputs.png`` (``note``
    appended to every title)."""
    d = Path(out_dir)
    return _written(
        [
            trajectory(runs, d / "fig06_trajectory.png", 6, note),
            flight_path(runs, d / "fig07_path.png", 7, note=note),
            pitch(runs, d / "fig08_pitch.png", 8, note),
            weighted_error(runs, d / "fig09_weighted_error.png", 9, split_bounds, note),
            control_inputs(runs, d / "fig10_inputs.png", 10, note),
        ]
    )


def write_output_tracking_figures(runs: RunsLike, out_dir: Path | str, note: str = "") -> list[Path]:
    """Fig. 11-16 (Sec. V.B) into ``out_dir`` as ``fig11_trajectory.png`` ... ``fig16_aero.png``; ``note`` in titles."""
    d = Path(out_dir)
    return _written(
        [
            trajectory(runs, d / "fig11_trajectory.png", 11, note=note),
            flight_path(runs, d / "fig12_path.png", 12, note=note),
            pitch(runs, d / "fig13_pitch.png", 13, note=note),
            weighted_error_output(runs, d / "fig14_weighted_error.png", 14, note=note),
            control_inputs_output(runs, d / "fig15_inputs.png", 15, note=note),
            aerodynamics(runs, d / "fig16_aero.png", 16, note=note),
        ]
    )


__all__ = [
    "aerodynamics",
    "control_inputs",
    "control_inputs_output",
    "last_seconds",
    "last_seconds_figure",
    "flight_path",
    "path_figure",
    "pitch",
    "trajectory",
    "weighted_error",
    "weighted_error_output",
    "write_output_tracking_figures",
    "write_state_tracking_figures",
    "zoom_start",
]
