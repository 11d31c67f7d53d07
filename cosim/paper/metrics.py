"""Scalar metrics of a co-simulation run, and a side-by-side table of several runs.

Every function here is pure: it reads a :class:`~cosim.core.results.Results` (or plain arrays) and
returns numbers. :func:`compute_metrics` returns a flat dict whose values are only ``float``,
``bool``, ``str`` or ``None`` (no numpy types; NaN and infinities become ``None``), so it can be
written with :func:`json.dumps` as is.

Definitions (``e(t)`` is the tracking error vector made of ``error_columns``):

- ``L2_error`` = sqrt( integral_{t0}^{tf} ||e(t)||_2^2 dt ), trapezoidal rule over the recorded
  communication points. Unit: that of ``e`` times sqrt(s).
- ``L2_rms_error`` = sqrt( (1/(tf - t0)) integral ||e||^2 dt ) = ``L2_error / sqrt(duration)``,
  the root-mean-square of ||e||. The paper (Sec V) does not say how its "L2-norm" is normalized,
  so both are reported.
- ``Linf_error`` = max_t ||e(t)||_2: the Euclidean norm of the error vector at each communication
  point, maximised over time (not the max over components).
- Take-off: the first sample at which the altitude -z is >= :data:`TAKEOFF_ALTITUDE` (0.1 m).
  ``min_altitude`` (over the finite samples) and ``went_below_ground`` (any z > 0) consider samples
  from take-off on, so that resting on the ground at z = 0 before take-off does not count; both are
  None if the vehicle never took off. ``lowest_altitude`` is the minimum of -z over the whole run
  (the model has no ground: a sag below the start before take-off shows only there).
- Below ground as the paper means it (Sec V.A, Fig. 6: a vehicle that flies into the ground):
  ``below_ground_in_flight`` is True if, after take-off, the altitude goes below
  -:data:`TOUCHDOWN_TOLERANCE` (5 cm): the millimetres a landing at z = 0 overshoots are a touchdown,
  not a crash. ``depth_below_ground`` is the largest z > 0 after take-off (0 if none).
- Bound: ``bound_violated`` is True if e^T M e >= its bound at any communication point (an infinite
  e^T M e counts, NaN samples are not compared; None if no sample can be compared);
  ``first_violation_time`` is the time of the first such sample; ``bound_ratio_max`` is the max of
  e^T M e / bound over samples with a positive bound.

The error vector is mixed-unit (rad, rad/s, m, m/s for state tracking), as in the paper.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from fmus.controller.parameters import OUTPUT_LAWS

from ..core.results import Results
from ..loop.systems import TAKEOFF_ALTITUDE

#: Tracking error e = x_p - x_ref of the state-tracking laws (Thms II.1, III.1), in the paper's
#: order e = [e_inner, e_outer] = [theta, q, x, z, vx, vz].
STATE_ERROR_COLUMNS: tuple[str, ...] = tuple(
    f"controller.{n}" for n in ("e_theta", "e_q", "e_x", "e_z", "e_vx", "e_vz")
)
#: Augmented error e~ in R^9 of the output-tracking laws (Thms II.2, III.2).
OUTPUT_ERROR_COLUMNS: tuple[str, ...] = tuple(f"controller.e_tilde[{i}]" for i in range(1, 10))

#: How far below z = 0 [m] a landing may overshoot and still be a touchdown, not a flight into the ground.
TOUCHDOWN_TOLERANCE = 0.05

EME = "controller.eMe"
EME_BOUND = "controller.eMe_bound"
EME_INNER = "controller.eMe_inner"
EME_OUTER = "controller.eMe_outer"
#: Optional bounds of the split barrier (kappa_inner^2, kappa_outer^2); see ``split_bounds``.
EME_BOUND_INNER = "controller.eMe_bound_inner"
EME_BOUND_OUTER = "controller.eMe_bound_outer"
T_UPPER = "allocator.T_upper"
T_LOWER = "allocator.T_lower"

_PAPER_VA = "Marshall, Carter, L'Afflitto, Sec. V.A (text after Fig. 6-9)"
_PAPER_VB = "Marshall, Carter, L'Afflitto, Sec. V.B (text after Fig. 13-14)"
#: Numbers printed in the paper. Its normalization of the L2 norm is not stated: compare with both
#: ``L2_error`` and ``L2_rms_error``.
PAPER_NUMBERS: dict[str, dict[str, Any]] = {
    "paper V.A MRAC": {"L2_error": 2.15, "Linf_error": 9.92, "law": "Thm II.1 (classical)", "source": _PAPER_VA},
    "paper V.A MRAC-PP": {"L2_error": 1.87, "Linf_error": 5.11, "law": "Thm III.1", "source": _PAPER_VA},
    "paper V.B MRAC-PP": {"L2_error": 2.15, "Linf_error": 4.50, "law": "Thm III.2 (e~ in R^9)", "source": _PAPER_VB},
}

#: Rows of :func:`metrics_table` by default.
TABLE_KEYS: tuple[str, ...] = (
    "L2_error",
    "L2_rms_error",
    "Linf_error",
    "bound_ratio_max",
    "bound_ratio_max_inner",
    "bound_ratio_max_outer",
    "bound_violated",
    "first_violation_time",
    "min_altitude",
    "lowest_altitude",
    "went_below_ground",
    "below_ground_in_flight",
    "depth_below_ground",
    "peak_thrust",
    "completed",
    "final_time",
    "stop_reason",
    "step",
    "wall_time_s",
)


def _float(x: Any) -> float | None:
    """A plain float, or None for None, NaN and infinities."""
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def _column(results: Results, name: str) -> np.ndarray | None:
    return np.asarray(results.columns[name], dtype=float) if name in results.columns else None


def detect_error_columns(results: Results) -> tuple[str, ...]:
    """:data:`OUTPUT_ERROR_COLUMNS` if the run recorded e~, else :data:`STATE_ERROR_COLUMNS`."""
    if all(c in results.columns for c in OUTPUT_ERROR_COLUMNS):
        return OUTPUT_ERROR_COLUMNS
    return STATE_ERROR_COLUMNS


def error_columns(law: str | None, results: Results) -> tuple[str, ...]:
    """The tracking error of a law as its theorem defines it.

    e = x_p - x_ref in R^6 for the state-tracking laws (Thms II.1, III.1); e~ = [e_y,I; e] in R^9 for the
    output-tracking laws (Thms II.2, III.2), whose controller records it as ``e_tilde[1..9]`` (it records
    [0_3; e] there for the state laws, which is why the law, not the columns, decides). Without a law (a
    system of the user's), e~ if recorded, else e.
    """
    if law is None:
        return detect_error_columns(results)
    return OUTPUT_ERROR_COLUMNS if law in OUTPUT_LAWS else STATE_ERROR_COLUMNS


def error_norm(results: Results, error_columns: Sequence[str] = STATE_ERROR_COLUMNS) -> np.ndarray | None:
    """||e(t)||_2 at each communication point, or None if any error column is missing."""
    if not error_columns or any(c not in results.columns for c in error_columns):
        return None
    e = np.column_stack([np.asarray(results.columns[c], dtype=float) for c in error_columns])
    return np.sqrt(np.sum(e * e, axis=1))


def trapezoid(time: np.ndarray, values: np.ndarray) -> float:
    """Trapezoidal integral of ``values`` over ``time`` (0 for fewer than two samples)."""
    t = np.asarray(time, dtype=float)
    y = np.asarray(values, dtype=float)
    if t.size < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def l2_norm(time: np.ndarray, norm: np.ndarray) -> float:
    """sqrt( integral norm(t)^2 dt ), trapezoidal: the L2 norm of a signal given its pointwise norm."""
    n = np.asarray(norm, dtype=float)
    return math.sqrt(max(trapezoid(time, n * n), 0.0))


def infer_step(time: np.ndarray) -> float | None:
    """The communication step: the median spacing of ``time`` (None for fewer than two samples)."""
    t = np.asarray(time, dtype=float)
    return float(np.median(np.diff(t))) if t.size >= 2 else None


def takeoff_index(altitude: np.ndarray, threshold: float = TAKEOFF_ALTITUDE) -> int | None:
    """Index of the first sample with ``altitude >= threshold``, or None if there is none."""
    idx = np.flatnonzero(np.asarray(altitude, dtype=float) >= threshold)
    return int(idx[0]) if idx.size else None


def first_crossing(time: np.ndarray, value: np.ndarray, bound: np.ndarray) -> float | None:
    """Time of the first sample at which ``value >= bound``, or None if it never happens."""
    idx = np.flatnonzero(np.asarray(value, dtype=float) >= np.asarray(bound, dtype=float))
    return float(np.asarray(time)[idx[0]]) if idx.size else None


def _ratio_max(value: np.ndarray | None, bound: np.ndarray | float | None) -> float | None:
    """max of value / bound over the samples where the bound is positive and both are finite."""
    if value is None or bound is None:
        return None
    b = np.broadcast_to(np.asarray(bound, dtype=float), value.shape)
    ok = np.isfinite(value) & np.isfinite(b) & (b > 0)
    return float(np.max(value[ok] / b[ok])) if ok.any() else None


def _split_bound(results: Results, column: str, given: float | None) -> np.ndarray | float | None:
    if column in results.columns:
        return _column(results, column)
    return given


def compute_metrics(
    results: Results,
    error_columns: Sequence[str] = STATE_ERROR_COLUMNS,
    step: float | None = None,
    wall_time_s: float | None = None,
    split_bounds: tuple[float, float] | None = None,
) -> dict[str, float | bool | str | None]:
    """Metrics of one run (see the module docstring for the definitions).

    Args:
        results: The recorded run.
        error_columns: Columns making up e(t); :data:`OUTPUT_ERROR_COLUMNS` for output tracking.
        step: Communication step [s]; inferred from ``results.time`` (median spacing) if None.
        wall_time_s: Wall-clock time of the run, passed through.
        split_bounds: (kappa_inner^2, kappa_outer^2) for ``bound_ratio_max_inner/outer`` when the
            run does not record ``controller.eMe_bound_inner/outer`` (those columns win).

    Returns:
        A flat JSON-serialisable dict. A metric whose columns were not recorded is None; the
        names of such missing columns are listed in ``missing_columns`` (comma-separated, or None).
        Error metrics skip samples where ||e|| is not finite; their count is ``nonfinite_error_samples``.
    """
    t = np.asarray(results.time, dtype=float)
    n = t.size
    missing: list[str] = []
    out: dict[str, float | bool | str | None] = {}

    duration = float(t[-1] - t[0]) if n else None
    out["duration"] = _float(duration)
    out["final_time"] = _float(t[-1]) if n else None
    out["step"] = _float(step) if step is not None else infer_step(t)
    out["wall_time_s"] = _float(wall_time_s)
    out["completed"] = bool(results.completed)
    out["stop_reason"] = str(results.stop_reason)

    # Tracking error.
    out["error_dim"] = float(len(error_columns))
    norm = error_norm(results, error_columns)
    out["L2_error"] = out["L2_rms_error"] = out["Linf_error"] = out["nonfinite_error_samples"] = None
    if norm is None:
        missing += [c for c in error_columns if c not in results.columns]
    elif n:
        ok = np.isfinite(norm)
        out["nonfinite_error_samples"] = float(n - int(ok.sum()))
        if ok.any():
            l2 = l2_norm(t[ok], norm[ok])
            out["L2_error"] = _float(l2)
            out["L2_rms_error"] = _float(l2 / math.sqrt(duration)) if duration and duration > 0 else None
            out["Linf_error"] = _float(np.max(norm[ok]))

    # Prescribed-performance bound.
    eme, bound = _column(results, EME), _column(results, EME_BOUND)
    out["bound_ratio_max"] = out["bound_violated"] = out["first_violation_time"] = None
    if eme is None or bound is None:
        missing += [c for c in (EME, EME_BOUND) if c not in results.columns]
    elif n:
        out["bound_ratio_max"] = _float(_ratio_max(eme, bound))
        out["first_violation_time"] = first_crossing(t, eme, bound)
        comparable = bool(np.any(~np.isnan(eme) & ~np.isnan(bound)))
        out["bound_violated"] = (out["first_violation_time"] is not None) if comparable else None
    inner_b = _split_bound(results, EME_BOUND_INNER, split_bounds[0] if split_bounds else None)
    outer_b = _split_bound(results, EME_BOUND_OUTER, split_bounds[1] if split_bounds else None)
    out["bound_ratio_max_inner"] = _float(_ratio_max(_column(results, EME_INNER), inner_b)) if n else None
    out["bound_ratio_max_outer"] = _float(_ratio_max(_column(results, EME_OUTER), outer_b)) if n else None

    # Altitude.
    z = _column(results, "plant.z")
    out["takeoff_time"] = out["min_altitude"] = out["went_below_ground"] = out["lowest_altitude"] = None
    out["below_ground_in_flight"] = out["depth_below_ground"] = None
    if z is None:
        missing.append("plant.z")
    else:
        finite = -z[np.isfinite(z)]
        out["lowest_altitude"] = float(np.min(finite)) if finite.size else None
        k = takeoff_index(-z)
        if k is not None:
            after = -z[k:]
            out["takeoff_time"] = float(t[k])
            fin = after[np.isfinite(after)]
            out["min_altitude"] = float(np.min(fin)) if fin.size else None
            out["went_below_ground"] = bool(np.any(after < 0.0))
            out["below_ground_in_flight"] = bool(np.any(after < -TOUCHDOWN_TOLERANCE))
            out["depth_below_ground"] = float(max(0.0, -np.min(fin))) if fin.size else None

    # Thrust.
    tu, tl = _column(results, T_UPPER), _column(results, T_LOWER)
    out["peak_thrust"] = None
    if tu is None or tl is None:
        missing += [c for c in (T_UPPER, T_LOWER) if c not in results.columns]
    elif n:
        total = tu + tl
        total = total[np.isfinite(total)]
        out["peak_thrust"] = float(np.max(total)) if total.size else None

    out["missing_columns"] = ", ".join(missing) if missing else None
    return out


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | float):
        return f"{value:.4g}" if math.isfinite(value) else "-"
    return str(value).replace("|", "/").replace("\n", " ")


def metrics_table(
    rows: Mapping[str, Mapping[str, Any]],
    paper: Mapping[str, Mapping[str, Any]] | None = None,
    keys: Sequence[str] = TABLE_KEYS,
) -> str:
    """A markdown table: one row per metric, one column per run (then one per paper entry).

    Args:
        rows: Run label -> metrics dict (as returned by :func:`compute_metrics`).
        paper: Optional paper entries (e.g. :data:`PAPER_NUMBERS` or a subset), label -> metrics;
            metrics the paper does not give show as ``-``.
        keys: Metrics to show, in order.
    """
    columns = [(label, m) for label, m in rows.items()] + [(label, m) for label, m in (paper or {}).items()]
    table = [["metric"] + [_cell(label) for label, _ in columns]]
    table += [[key] + [_cell(m.get(key)) for _, m in columns] for key in keys]
    widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    lines = [line(table[0]), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    lines += [line(r) for r in table[1:]]
    if paper:
        lines.append("")
        lines.append("Paper L2 normalization is not stated: compare it with both L2_error and L2_rms_error.")
    return "\n".join(lines)
