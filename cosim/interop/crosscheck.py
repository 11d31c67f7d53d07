"""Cross-checks: the SSP archive in every engine against the master, and Jacobi against Gauss-Seidel.

:func:`compare_engines` exports a system as SSP, runs it in each third-party engine and the master
with the options that follow that engine's protocol (:data:`cosim.interop.engines.MASTER_OPTIONS`), and
reports the largest relative difference (:func:`cosim.interop.engines.max_relative_differences`).

:func:`compare_couplings` runs the master with both couplings and reports how far Jacobi's extra
step of delay per direct-feedthrough link moves the trajectory, and whether the prescribed
performance bound e^T M e < kappa^2 (``controller.eMe`` < ``controller.eMe_bound``) still holds.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.master import simulate
from ..core.results import Results
from ..core.system import System
from . import engines
from .ssp import export_ssp

#: The plant's states: the columns Jacobi and Gauss-Seidel are compared on.
STATES = ("plant.x", "plant.z", "plant.vx", "plant.vz", "plant.theta", "plant.q")


@dataclass
class EngineComparison:
    """One engine against the master run with the same protocol."""

    engine: str
    engine_result: Results
    master_result: Results
    differences: dict[str, float]

    @property
    def max_relative(self) -> float:
        return max(self.differences.values()) if self.differences else math.nan

    @property
    def worst(self) -> str:
        """The column of the largest difference; "-" if there is none, or every column is equal to the bit."""
        if not self.differences or self.max_relative == 0.0:
            return "-"
        return max(self.differences, key=self.differences.__getitem__)

    def agrees(self, tolerance: float) -> bool:
        """Same outcome (both complete, or both stop) and every common value within ``tolerance``."""
        same_end = self.engine_result.completed == self.master_result.completed
        return same_end and (not self.differences or self.max_relative <= tolerance)


def compare_engines(
    system: System,
    fmu_dir: Path | str,
    stop_time: float,
    step: float,
    names: tuple[str, ...] = engines.ENGINES,
    ssp: Path | None = None,
) -> list[EngineComparison]:
    """Export ``system`` (to ``ssp`` or a temporary file) and compare each engine with the master."""
    with tempfile.TemporaryDirectory(prefix="tailsitter_engines_") as tmp:
        path = export_ssp(system, fmu_dir, ssp or Path(tmp) / "system.ssp", stop_time, step)
        out = []
        for name in names:
            result = engines.run(name, path)
            master = simulate(system, fmu_dir, stop_time, step, **engines.MASTER_OPTIONS[name])
            out.append(EngineComparison(name, result, master, engines.max_relative_differences(result, master)))
    return out


def engines_table(rows: list[EngineComparison], tolerance: float) -> str:
    """One line per engine: outcome of both runs and the largest relative difference."""
    lines = [f"{'engine':<9} {'master options':<40} {'engine run':<24} {'master run':<24} max rel. diff   column"]
    for r in rows:
        opts = ", ".join(engines.MASTER_OPTIONS[r.engine].values())

        def outcome(res: Results) -> str:
            end = float(res.time[-1]) if len(res.time) else 0.0
            return f"completed {end:g} s" if res.completed else f"stopped at {end:g} s"

        diff = f"{r.max_relative:.3g}" if r.differences else "no common row"
        verdict = (
            ("identical" if r.differences and r.max_relative == 0.0 else "agree") if r.agrees(tolerance) else "DIFFER"
        )
        lines.append(
            f"{r.engine:<9} {opts:<40} {outcome(r.engine_result):<24} {outcome(r.master_result):<24} "
            f"{diff:<15} {r.worst}  {verdict}"
        )
    for r in rows:
        for res, who in ((r.engine_result, r.engine), (r.master_result, f"master ({r.engine} protocol)")):
            if not res.completed:
                lines.append(f"  {who}: {res.stop_reason}")
    return "\n".join(lines)


@dataclass
class CouplingRun:
    """One coupling's run, seen through the prescribed performance bound."""

    coupling: str
    result: Results

    @property
    def ratio(self) -> np.ndarray | None:
        r = self.result
        if "controller.eMe" not in r or "controller.eMe_bound" not in r:
            return None
        return r["controller.eMe"] / r["controller.eMe_bound"]

    def summary(self) -> str:
        r = self.result
        end = f"completed {r.time[-1]:g} s" if r.completed else f"stopped at t = {r.time[-1]:g} s: {r.stop_reason}"
        ratio = self.ratio
        if ratio is None:
            return f"{self.coupling}: {end}"
        inside = ratio < 1.0
        if np.all(inside):
            held = "held at every recorded point" if r.completed else "held at every recorded point before the stop"
            bound = f"e^T M e < kappa^2 {held} (max ratio {np.max(ratio):.3g})"
        else:
            first = int(np.argmin(inside))
            before = f"{np.max(ratio[:first]):.3g}" if first else "-"
            bound = f"e^T M e >= kappa^2 first recorded at t = {r.time[first]:g} s (max ratio before: {before})"
        return f"{self.coupling}: {end}; {bound}"


def compare_couplings(system: System, fmu_dir: Path | str, stop_time: float, step: float) -> str:
    """Run both couplings and report their differences on the plant's states and the bound."""
    runs = [CouplingRun(c, simulate(system, fmu_dir, stop_time, step, coupling=c)) for c in ("gauss-seidel", "jacobi")]
    gs, ja = runs[0].result, runs[1].result
    n = min(len(gs.time), len(ja.time))
    lines = [run.summary() for run in runs]
    lines.append(f"max |Gauss-Seidel - Jacobi| over the common {gs.time[n - 1]:g} s:")
    for col in STATES:
        if col in gs and col in ja:
            diff = np.abs(gs[col][:n] - ja[col][:n])
            peak = max(float(np.max(np.abs(gs[col][:n]))), 1e-12)
            k = int(np.argmax(diff))
            lines.append(
                f"  {col:<12} {diff[k]:.3g} {gs.units.get(col, '')} at t = {gs.time[k]:g} s "
                f"({diff[k] / peak:.3g} x its Gauss-Seidel peak)"
            )
    return "\n".join(lines)
