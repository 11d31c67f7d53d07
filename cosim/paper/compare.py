"""Compare the laws of a scenario: metrics side by side, the paper's numbers and claims, the deviations."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..core.results import Results
from ..runner import Run, figure_note, run_metrics, scenario_figures, stale_note
from .metrics import PAPER_NUMBERS, TOUCHDOWN_TOLERANCE, metrics_table
from .scenario import Scenario

#: Sec V.A claims, each checked on the two state-tracking runs.
STATE_TRACKING_CLAIMS = (
    "MRAC-PP keeps e^T M e below its bound over the whole run",
    "MRAC-PP has a smaller L2 norm of the tracking error than classical MRAC",
    "MRAC-PP has a smaller L-infinity norm of the tracking error than classical MRAC",
    "classical MRAC violates the bound",
    "classical MRAC's altitude goes below z = 0 and MRAC-PP's does not",
)


#: Sec V.B claims, each checked on the two output-tracking runs.
OUTPUT_TRACKING_CLAIMS = (
    "MRAC-PP (Thm III.2) keeps e~^T M~ e~ below kappa^2 = 35 over the whole 95 s of (67)",
    "no simulation with the classical law (Thm II.2) could be completed on (67)",
    "the thrust does not exceed 40 N (Fig. 15)",
)


@dataclass
class Claim:
    """One claim of the paper and what the runs show."""

    text: str
    holds: bool | None
    evidence: str

    def line(self) -> str:
        verdict = {True: "holds", False: "does NOT hold", None: "undecided"}[self.holds]
        return f"- {self.text}: **{verdict}** ({self.evidence})"


def _fmt(x: object) -> str:
    return "n/a" if x is None else (f"{x:.4g}" if isinstance(x, float) else str(x))


def _values(values: dict) -> str:
    """``{"a[1]": 1, "a[2]": 1, "b": 2}`` -> ``a[1], a[2] = 1; b = 2``."""
    groups: dict[str, list[str]] = {}
    for key, value in values.items():
        groups.setdefault(repr(value), []).append(key)
    return "; ".join(f"{', '.join(keys)} = {value}" for value, keys in groups.items())


def _span(m: dict) -> str:
    return "completed" if m.get("completed") else f"stopped at t = {_fmt(m.get('final_time'))} s"


def state_tracking_claims(mrac: dict, pp: dict) -> list[Claim]:
    """Check the claims of Sec V.A on the metrics of a classical and a PP run."""
    claims = []
    pp_held = pp.get("bound_violated") is False and bool(pp.get("completed"))
    claims.append(
        Claim(
            STATE_TRACKING_CLAIMS[0],
            pp_held,
            f"MRAC-PP {_span(pp)}, max e^T M e / bound = {_fmt(pp.get('bound_ratio_max'))}",
        )
    )
    both = bool(mrac.get("completed")) and bool(pp.get("completed"))
    for key, text in (("L2_error", STATE_TRACKING_CLAIMS[1]), ("Linf_error", STATE_TRACKING_CLAIMS[2])):
        a, b = mrac.get(key), pp.get(key)
        holds = None if (a is None or b is None or not both) else b < a
        extra = "" if both else "; not comparable: a run did not complete"
        if key == "L2_error" and pp.get("L2_rms_error") is not None and mrac.get("L2_rms_error") is not None:
            extra = f", RMS {_fmt(pp['L2_rms_error'])} vs {_fmt(mrac['L2_rms_error'])}" + extra
        claims.append(Claim(text, holds, f"PP {_fmt(b)} vs classical {_fmt(a)}{extra}"))
    violated = mrac.get("bound_violated")
    claims.append(
        Claim(
            STATE_TRACKING_CLAIMS[3],
            None if violated is None else bool(violated),
            f"classical {_span(mrac)}, max ratio {_fmt(mrac.get('bound_ratio_max'))}, "
            f"first violation at {_fmt(mrac.get('first_violation_time'))} s",
        )
    )
    claims.append(_below_ground_claim(mrac, pp))
    return claims


def _below_ground_claim(mrac: dict, pp: dict) -> Claim:
    """Classical MRAC flies into the ground and MRAC-PP does not (in flight, beyond the touchdown tolerance).

    Decided from the runs that exist: a run that stopped is judged on the flight it made (a classical run
    that diverges in the air before any descent did not go below ground).
    """
    below_m, below_p = mrac.get("below_ground_in_flight"), pp.get("below_ground_in_flight")
    holds = None if below_m is None or below_p is None else bool(below_m) and not bool(below_p)
    tolerance = f"below -{TOUCHDOWN_TOLERANCE:g} m after take-off counts, a touchdown overshoot does not"

    def flight(m: dict, name: str) -> str:
        depth = m.get("depth_below_ground")
        deepest = "never below z = 0" if not depth else f"at most {depth * 1000:.3g} mm below z = 0"
        return f"{name} {_span(m)}, lowest altitude after take-off {_fmt(m.get('min_altitude'))} m ({deepest})"

    return Claim(STATE_TRACKING_CLAIMS[4], holds, f"{flight(mrac, 'classical')}; {flight(pp, 'PP')}; {tolerance}")


def output_tracking_claims(mrac: dict, pp: dict) -> list[Claim]:
    """Check the claims of Sec V.B on the metrics of a classical and a PP output-tracking run."""
    held_until = pp.get("first_violation_time") or pp.get("final_time")
    pp_held = bool(pp.get("completed")) and pp.get("bound_violated") is False
    claims = [
        Claim(
            OUTPUT_TRACKING_CLAIMS[0],
            pp_held,
            f"MRAC-PP {_span(pp)}; bound held until t = {_fmt(held_until)} s; {pp.get('stop_reason')}",
        )
    ]
    claims.append(
        Claim(
            OUTPUT_TRACKING_CLAIMS[1],
            not bool(mrac.get("completed")),
            f"classical {_span(mrac)}: {mrac.get('stop_reason')}",
        )
    )
    peak = pp.get("peak_thrust")
    claims.append(
        Claim(
            OUTPUT_TRACKING_CLAIMS[2],
            None if peak is None or not pp.get("completed") else peak <= 40.0,
            f"peak T_upper + T_lower of MRAC-PP {_fmt(peak)} N" + ("" if pp.get("completed") else " (run incomplete)"),
        )
    )
    return claims


def _step_line(scenario: Scenario, h: float) -> str:
    """What the step of the runs makes of them: the converged comparison, or a sampled-data autopilot."""
    converged = scenario.converged_step
    if scenario.step_note(h):
        return (
            f"**Sampled-data autopilot at {1.0 / h:.4g} Hz**: the controller samples and holds every {h * 1000:g} ms, "
            f"coarser than the scenario's compare step, {converged * 1000:g} ms (docs/step-convergence.md); its "
            "numbers are those of this sampled-data loop, not of the paper's continuous-time system."
        )
    return (
        f"Step {h * 1000:g} ms: at or below the scenario's compare step, {converged * 1000:g} ms, chosen from the "
        "step-convergence table (docs/step-convergence.md says which metrics agree there with a 10x smaller step "
        "within 1 % and which do not)."
    )


def paper_rows(section: str) -> dict[str, dict]:
    """The paper's numbers for a section (``V.A`` or ``V.B``), keyed as the metrics table expects."""
    return {k: v for k, v in PAPER_NUMBERS.items() if section in k}


def report(runs: dict[str, Run], results: dict[str, Results], out: Path, provenance: dict | None = None) -> str:
    """Write per-law results and metrics, the figures side by side, comparison.md and .json; return the text.

    ``provenance`` is the record written at the top of ``out`` before the runs (:func:`cosim.runner.write_provenance`):
    comparison.json points to it, and comparison.md says when the runs used stale FMUs.
    """
    out.mkdir(parents=True, exist_ok=True)
    metrics: dict[str, dict] = {}
    for law, res in results.items():
        law_dir = out / law
        law_dir.mkdir(parents=True, exist_ok=True)
        res.write_csv(law_dir / "results.csv")
        metrics[law] = run_metrics(runs[law], res)
        (law_dir / "metrics.json").write_text(json.dumps(metrics[law], indent=2) + "\n")
    any_run = next(iter(runs.values()))
    scenario = any_run.scenario
    assert scenario is not None
    figs = scenario_figures(scenario, {law.upper(): res for law, res in results.items()}, out, figure_note(any_run))
    title = f"# {scenario.name} (paper Sec. {scenario.section}), preset {any_run.preset}"
    if any_run.diagnostic is not None:
        title += f", diagnostic {any_run.diagnostic.name}"
    note = scenario.step_note(any_run.step)
    if note:
        title += f": {note}"
    lines = [title, ""]
    if any_run.preset == "extended" and scenario.extension_note:
        lines += [scenario.extension_note, ""]
    if any_run.diagnostic is not None:
        d = any_run.diagnostic
        lines += [f"**Diagnostic `{d.name}`, not a vehicle**: {d.summary}. {d.justification}", ""]
    lines.append(f"Communication step {any_run.step} s, stop time {any_run.stop_time} s.")
    if provenance is not None and stale_note(provenance):
        lines.append(f"**{stale_note(provenance)}** (provenance.json).")
    if any_run.disturbances.components:
        lines.append(f"Disturbances (DESIGN 10, docs/disturbances.md): {any_run.disturbances.label()}.")
    lines += ["", _step_line(scenario, any_run.step), ""]
    table_rows = {law.upper(): m for law, m in metrics.items()}
    lines.append(metrics_table(table_rows, paper_rows(scenario.section)))
    lines.append("")
    for law, m in metrics.items():
        lines.append(f"- {law}: {_span(m)}; {m.get('stop_reason')}")
    if scenario.figures == "state-tracking" and {"mrac", "mrac-pp"} <= set(metrics):
        lines += ["", "## The paper's claims", ""]
        lines += [c.line() for c in state_tracking_claims(metrics["mrac"], metrics["mrac-pp"])]
    if scenario.figures == "output-tracking" and {"mrac-output", "mrac-pp-output"} <= set(metrics):
        lines += ["", "## The paper's claims", ""]
        lines += [c.line() for c in output_tracking_claims(metrics["mrac-output"], metrics["mrac-pp-output"])]

    lines += ["", "## Deviations from the literal paper in this preset", ""]
    if any_run.deviations:
        for d in any_run.deviations:
            lines.append(
                f"- `{d.name}`: {d.summary}. Literal: {_values(d.literal)}; here: {_values(d.value)}. {d.justification}"
            )
    else:
        lines.append("- none: every reading at its literal value")
    lines += ["", f"Figures: {', '.join(p.name for p in figs)}"]
    text = "\n".join(lines) + "\n"
    (out / "comparison.md").write_text(text)
    (out / "comparison.json").write_text(
        json.dumps(
            {
                "metrics": metrics,
                "deviations": [d.name for d in any_run.deviations],
                "diagnostic": any_run.diagnostic.name if any_run.diagnostic else None,
                "provenance": "provenance.json" if provenance is not None else None,
            },
            indent=2,
        )
        + "\n"
    )
    return text
