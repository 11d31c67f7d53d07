"""The figures of docs/disturbances.md, from the series scripts/disturbance_study.py saved (seed 0 of each case)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

NAMES = {"mrac-pp": "MRAC-PP", "mrac": "classical MRAC", "pd": "PD"}


def _load(series: Path, controller: str, case: str) -> dict[str, np.ndarray] | None:
    path = series / f"{controller}_{case}.npz"
    if not path.exists():
        return None
    with np.load(path) as data:
        return {k.replace("__", "."): data[k] for k in data.files}


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _ratio(s: Mapping[str, np.ndarray]) -> np.ndarray:
    return s["controller.eMe"] / s["controller.eMe_bound"]


def bound_ratio(series: Path, out: Path, groups: Sequence[tuple[str, Sequence[str]]]) -> Path:
    """MRAC-PP's e^T M e / bound over time, one panel per group of cases (log scale; 1 is the bound)."""
    fig = Figure(figsize=(10, 3.2 * len(groups)))
    for i, (title, cases) in enumerate(groups):
        ax = fig.add_subplot(len(groups), 1, i + 1)
        for case in cases:
            s = _load(series, "mrac-pp", case)
            if s is not None:
                ax.semilogy(s["time"], np.maximum(_ratio(s), 1e-9), lw=0.8, label=case)
        ax.axhline(1.0, color="k", lw=1.0, ls="--", label="bound")
        ax.set_ylim(1e-6, 3.0)
        ax.set_ylabel("e^T M e / bound")
        ax.set_title(f"MRAC-PP, Sec V.A reproduction preset, h = 5 ms: {title}")
        ax.legend(fontsize=7, ncol=4, loc="lower right")
    ax.set_xlabel("t [s]")
    return _save(fig, out / "bound_ratio.png")


def wind(series: Path, out: Path, cases: Sequence[str]) -> Path:
    """The wind the plant felt (seed 0): w_x and w_z."""
    fig = Figure(figsize=(10, 5))
    for j, comp in enumerate(("w_x", "w_z")):
        ax = fig.add_subplot(2, 1, j + 1)
        for case in cases:
            s = _load(series, "pd", case)
            if s is not None and f"wind.{comp}" in s:
                ax.plot(s["time"], s[f"wind.{comp}"], lw=0.7, label=case)
        ax.set_ylabel(f"{comp} [m/s]" + (" (down > 0)" if comp == "w_z" else ""))
        ax.legend(fontsize=7, ncol=3)
    ax.set_xlabel("t [s]")
    fig.suptitle("Wind FMU, seed 0 (Dryden: MIL-F-8785C low altitude at 2 m, V = 5 m/s)")
    return _save(fig, out / "wind.png")


def flight(series: Path, out: Path, case: str, name: str, window: tuple[float, float] | None = None) -> Path:
    """Altitude and along-track error of the three controllers in one case, against the nominal flight."""
    fig = Figure(figsize=(10, 6))
    axes = [fig.add_subplot(2, 1, k + 1) for k in range(2)]
    for i, controller in enumerate(NAMES):
        for c, style in ((case, "-"), ("nominal", ":")):
            s = _load(series, controller, c)
            if s is None:
                continue
            label = f"{NAMES[controller]}, {c}"
            axes[0].plot(s["time"], -s["plant.z"], style, color=f"C{i}", lw=0.8, label=label)
            axes[1].plot(s["time"], s["plant.x"] - s["reference.x_user"], style, color=f"C{i}", lw=0.8, label=label)
    s = _load(series, "pd", "nominal")
    if s is not None:
        axes[0].plot(s["time"], -s["reference.z_user"], color="k", lw=0.6, label="user reference")
    axes[0].set_ylabel("altitude -z [m]")
    axes[1].set_ylabel("x - x_user [m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        if window:
            ax.set_xlim(*window)
        ax.legend(fontsize=7, ncol=2)
    axes[0].set_ylim(-0.5, 3.0)
    axes[1].set_ylim(-3.0, 3.0)
    fig.suptitle(f"Sec V.A in {case} (seed 0), solid; nominal, dotted")
    return _save(fig, out / f"flight_{name}.png")


def motors(series: Path, out: Path, cases: Sequence[str], t_max: Mapping[str, float]) -> Path:
    """Commanded and realized thrust of each pair under MRAC-PP with the motors in the loop."""
    fig = Figure(figsize=(10, 3.2 * len(cases)))
    for i, case in enumerate(cases):
        ax = fig.add_subplot(len(cases), 1, i + 1)
        s = _load(series, "mrac-pp", case)
        if s is None:
            continue
        for j, pair in enumerate(("T_upper", "T_lower")):
            ax.plot(s["time"], s[f"allocator.{pair}"], color=f"C{j}", lw=0.6, ls=":", label=f"{pair} commanded")
            ax.plot(s["time"], s[f"motors.{pair}"], color=f"C{j}", lw=0.8, label=f"{pair} realized")
        ax.axhline(t_max[case], color="k", lw=0.8, ls="--", label="T_max")
        ax.set_ylim(5.0, max(t_max[case], 14.0) + 1.0)
        ax.set_ylabel("thrust [N]")
        ax.set_title(f"MRAC-PP, {case}: 30 ms lag, T_max = {t_max[case]:g} N per pair")
        ax.legend(fontsize=7, ncol=5)
    ax.set_xlabel("t [s]")
    return _save(fig, out / "motors.png")


def mechanism(series: Path, out: Path, cases: Sequence[str], theta_max: float) -> Path:
    """MRAC-PP after the deceleration: pitch, pitch error against the allocator's theta_max, thrust, gains."""
    fig = Figure(figsize=(10, 10))
    axes = [fig.add_subplot(4, 1, k + 1) for k in range(4)]
    for i, case in enumerate(cases):
        s = _load(series, "mrac-pp", case)
        if s is None or "controller.theta_cmd" not in s:
            continue
        t, color = s["time"], f"C{i}"
        axes[0].plot(t, s["plant.theta"], color=color, lw=0.8, label=f"{case}: theta")
        axes[0].plot(t, s["controller.theta_cmd"], ":", color=color, lw=0.8, label=f"{case}: theta_cmd")
        axes[1].plot(t, s["controller.theta_cmd"] - s["plant.theta"], color=color, lw=0.7, label=case)
        axes[2].plot(t, s["allocator.T_upper"] + s["allocator.T_lower"], color=color, lw=0.6, label=case)
        axes[3].plot(t, s["controller.K_norm"], color=color, lw=0.8, label=case)
    for sign in (1.0, -1.0):
        axes[1].axhline(sign * theta_max, color="k", ls="--", lw=0.8)
    labels = ("theta [rad]", "theta_cmd - theta [rad]", "T_upper + T_lower [N]", "|K| (all gains)")
    for ax, label, lim in zip(axes, labels, ((0.0, 3.5), (-2.0, 2.0), (0.0, 40.0), (0.0, 60.0)), strict=True):
        ax.set_xlim(20.0, 36.0)
        ax.set_ylim(*lim)
        ax.set_ylabel(label)
        ax.legend(fontsize=7, ncol=3)
    axes[1].set_title("dashed: theta_max = 35 deg, beyond which (63), (64) cases 4/5 cut the thrust to |M_y| / l")
    axes[3].set_xlabel("t [s]")
    fig.suptitle("MRAC-PP at x = 110 m after the deceleration (seed 0)")
    return _save(fig, out / "mechanism.png")


def write_figures(series: Path, out: Path, presets: Mapping[str, Mapping[str, object]]) -> list[Path]:
    """Every figure of the page into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    wind_cases = ("nominal", "dryden-light", "dryden-moderate", "gust-down-3", "gust-down-6", "gust-up-3")
    wind_cases += ("gust-head-3",)
    other = ("nominal", "sensors-rtk", "sensors-0.2m", "sensors-1m", "motors-tw2", "motors-11N", "motors-10.5N")
    other += ("combined",)
    t_max = {"motors-tw2": float(presets["motors"]["T_max"]), "motors-11N": 11.0, "motors-10.5N": 10.5}  # type: ignore[arg-type]
    return [
        bound_ratio(series, out, (("wind, gusts, turbulence", wind_cases), ("sensors, motors, combined", other))),
        wind(series, out, ("dryden-light", "dryden-moderate", "gust-down-3", "gust-head-3")),
        flight(series, out, "dryden-moderate", "moderate"),
        flight(series, out, "gust-down-6", "gust", (8.0, 22.0)),
        flight(series, out, "sensors-0.2m", "sensors"),
        motors(series, out, ("motors-tw2", "motors-11N", "motors-10.5N"), t_max),
        mechanism(series, out, ("nominal", "dryden-moderate", "sensors-0.2m"), math.radians(35.0)),
    ]
