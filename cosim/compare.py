"""Compare the laws of a scenario: each run's folder as it ends, metrics side by side, the paper's numbers and
claims (:mod:`cosim.paper.claims`), the deviations.

A comparison folder ``out`` holds ``provenance.json`` (before any run); per law ``<law>/results.csv`` and
``units.csv``, streamed as its run goes, then ``<law>/metrics.json`` once it ends, with ``"complete": false``
for a run that did not reach its end, ``"cut_short"`` saying why when its end says nothing of its law (SIGINT, a
write failure, a limit of the command) and ``"refused"`` for a law refused at initialization (no results);
then the figures, ``comparison.md`` and, last, ``comparison.json``. Every JSON and markdown file is written
under a temporary name and renamed, and :func:`begin` removes an earlier comparison's, so a folder without
``comparison.json`` is one whose command did not finish, and a law folder without ``metrics.json`` one whose
run did not end.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .core.errors import TailsitterError
from .core.results import Results, ResultsWriteError
from .core.stops import StopCause
from .paper.claims import (
    OUTPUT_TRACKING_CLAIMS,
    STATE_TRACKING_CLAIMS,
    Claim,
    output_tracking_claims,
    span,
    state_tracking_claims,
)
from .paper.metrics import PAPER_NUMBERS, metrics_table
from .paper.scenario import Scenario
from .runner import Run, figure_note, run_metrics, scenario_figures, stale_note

__all__ = [
    "OUTPUT_TRACKING_CLAIMS",
    "STATE_TRACKING_CLAIMS",
    "Claim",
    "begin",
    "cut_short",
    "finish_law",
    "law_dir",
    "not_run",
    "output_tracking_claims",
    "refused_law",
    "report",
    "state_tracking_claims",
]

#: The files one comparison writes in a law's folder.
LAW_FILES = ("results.csv", "units.csv", "metrics.json")
#: The files a comparison writes at its top, last.
REPORT_FILES = ("comparison.md", "comparison.json")


def _values(values: dict) -> str:
    """``{"a[1]": 1, "a[2]": 1, "b": 2}`` -> ``a[1], a[2] = 1; b = 2``."""
    groups: dict[str, list[str]] = {}
    for key, value in values.items():
        groups.setdefault(repr(value), []).append(key)
    return "; ".join(f"{', '.join(keys)} = {value}" for value, keys in groups.items())


def write_atomic(path: Path, text: str) -> None:
    """Write ``path`` under a temporary name in its folder, then rename it: a reader sees all of it or none."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise ResultsWriteError(f"cannot write {path}: {exc.strerror or exc}") from None


def law_dir(out: Path, law: str) -> Path:
    """The folder of a law's run in ``out`` (a law's name is one path component, never a way out of ``out``)."""
    if not law or law != Path(law).name or law.startswith(".") or "\\" in law:
        raise TailsitterError(f"law {law!r}: a law's name must be a plain name, it names a folder in the comparison")
    return out / law


def begin(out: Path, laws: Iterable[str]) -> None:
    """Make ``out`` and remove what an earlier comparison left there: its report and these laws' files."""
    files = [out / name for name in REPORT_FILES] + [law_dir(out, law) / name for law in laws for name in LAW_FILES]
    try:
        out.mkdir(parents=True, exist_ok=True)
        for path in files:
            path.unlink(missing_ok=True)
    except OSError as exc:
        raise ResultsWriteError(f"--out {out}: cannot write the comparison folder ({exc.strerror or exc})") from None


def cut_short(run: Run, stop: StopCause) -> str | None:
    """Why a run's end says nothing of its law's flight, or None (it reached its end, or its flight ended it).

    SIGINT and a failed write are not the law's; a limit is, if it is one of the scenario's runaway limits, not
    if the command set it (``--max-abs``). A non-finite value, the ground and a refused step are the flight's.
    A run asked to end before the scenario's horizon (``--stop-time``) says nothing of the rest of the flight.
    """
    if stop.kind in ("interrupted", "write-failed"):
        return stop.message
    if run.scenario is not None and run.stop_time < run.scenario.stop_time:
        return f"ran to --stop-time {run.stop_time:g} s, before the scenario's {run.scenario.stop_time:g} s"
    if stop.kind == "limit":
        ours = run.scenario.limits if run.scenario is not None else {}
        if stop.variable not in ours or float(ours[stop.variable]) != stop.limit:
            limit = f"|{stop.variable}| <= {stop.limit:g}"
            return f"stopped by the command's limit {limit}, not a runaway limit of the scenario"
    return None


def law_record(run: Run, results: Results) -> dict:
    """metrics.json of a law's run: its metrics and settings, whether it reached its end, its stop cause."""
    assert results.stop is not None
    m = run_metrics(run, results)
    m.update(complete=bool(results.completed), cut_short=cut_short(run, results.stop), stop=results.stop.as_dict())
    return m


def finish_law(out: Path, law: str, run: Run, results: Results, streamed: bool = True) -> dict:
    """Write a law's metrics.json (and its results.csv unless the run ``streamed`` it); return the record."""
    folder = law_dir(out, law)
    folder.mkdir(parents=True, exist_ok=True)
    if not streamed:
        results.write_csv(folder / "results.csv")
    m = law_record(run, results)
    write_atomic(folder / "metrics.json", json.dumps(m, indent=2) + "\n")
    return m


def not_run(run: Run, why: str) -> dict:
    """The record of a law without results: ``why`` (``refused: ...``, ``not run: ...``)."""
    stop = StopCause("refused", why)
    m = run_metrics(run, Results(np.zeros(0), {}, completed=False, stop_reason=why, stop=stop))
    m.pop("missing_columns", None)
    m.update(complete=False, cut_short=why, stop=None)
    return m


def refused_law(out: Path, law: str, run: Run, message: str) -> dict:
    """Write the metrics.json of a law refused at initialization (its message, no results); return the record."""
    folder = law_dir(out, law)
    folder.mkdir(parents=True, exist_ok=True)
    m = not_run(run, f"refused: {message}")
    m["refused"] = message
    write_atomic(folder / "metrics.json", json.dumps(m, indent=2) + "\n")
    return m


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


def _law_line(law: str, m: dict) -> str:
    if m.get("refused") is not None:
        return f"- {law}: **refused**: {m['refused']}"
    if m.get("final_time") is None:
        return f"- {law}: **{m.get('cut_short')}**"
    line = f"- {law}: {span(m)}; {m.get('stop_reason')}"
    if m.get("cut_short"):
        line += f"; **partial results** in {law}/ (metrics.json: complete false): the claims on it are undecided"
    return line


def claims(scenario: Scenario, records: dict[str, dict]) -> list[Claim]:
    """The scenario's claims checked on the records of its laws (none if a law they compare is absent)."""
    if scenario.figures == "state-tracking" and {"mrac", "mrac-pp"} <= set(records):
        return state_tracking_claims(records["mrac"], records["mrac-pp"])
    if scenario.figures == "output-tracking" and {"mrac-output", "mrac-pp-output"} <= set(records):
        return output_tracking_claims(records["mrac-output"], records["mrac-pp-output"])
    return []


def report(
    runs: dict[str, Run],
    results: dict[str, Results],
    out: Path,
    provenance: dict | None = None,
    records: dict[str, dict] | None = None,
) -> str:
    """Write the figures side by side, comparison.md and comparison.json (last); return the markdown.

    ``records`` are the metrics.json records of the laws already written (:func:`finish_law`, :func:`refused_law`,
    :func:`not_run`); a law of ``results`` without one gets its folder here (results.csv, metrics.json).
    ``provenance`` is the record written at the top of ``out`` before the runs (:func:`cosim.runner.write_provenance`):
    comparison.json points to it, and comparison.md says when the runs used stale FMUs.
    """
    out.mkdir(parents=True, exist_ok=True)
    records = dict(records or {})
    for law, res in results.items():
        if law not in records:
            records[law] = finish_law(out, law, runs[law], res, streamed=False)
    metrics = {law: records[law] for law in runs if law in records}
    any_run = next(iter(runs.values()))
    scenario = any_run.scenario
    assert scenario is not None
    ran = {law.upper(): res for law, res in results.items() if len(res.time)}
    figs = scenario_figures(scenario, ran, out, figure_note(any_run)) if ran else []
    title = f"# {scenario.name} (paper Sec. {scenario.section}), preset {any_run.preset}"
    if any_run.diagnostic is not None:
        title += f", diagnostic {any_run.diagnostic.name}"
    note = scenario.step_note(any_run.step)
    if note:
        title += f": {note}"
    lines = [title, ""]
    cut = {law: m["cut_short"] for law, m in metrics.items() if m.get("cut_short")}
    if cut:
        each = "; ".join(f"{law} {why}" for law, why in cut.items())
        lines += [f"**Incomplete comparison**: {each}. A claim on these runs is undecided unless they show it.", ""]
    if any_run.preset == scenario.extension_name and scenario.extensions and scenario.extension_note:
        lines += [scenario.extension_note, ""]
    if any_run.diagnostic is not None:
        d = any_run.diagnostic
        lines += [f"**Diagnostic `{d.name}`, not a vehicle**: {d.summary}. {d.justification}", ""]
    lines.append(f"Communication step {any_run.step} s, stop time {any_run.stop_time} s.")
    if any_run.recording is not None:
        lines.append(f"Each law's results.csv: {any_run.recording.describe()} (metrics.json at every step).")
    if provenance is not None and stale_note(provenance):
        lines.append(f"**{stale_note(provenance)}** (provenance.json).")
    if any_run.disturbances.components:
        lines.append(f"Disturbances (docs/design.md section 10, docs/disturbances.md): {any_run.disturbances.label()}.")
    lines += ["", _step_line(scenario, any_run.step), ""]
    table_rows = {law.upper(): m for law, m in metrics.items()}
    lines.append(metrics_table(table_rows, paper_rows(scenario.section)))
    lines.append("")
    lines += [_law_line(law, m) for law, m in metrics.items()]
    checked = claims(scenario, metrics)
    if checked:
        lines += ["", "## The paper's claims", ""]
        lines += [c.line() for c in checked]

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
    write_atomic(out / "comparison.md", text)
    summary = {
        "metrics": metrics,
        "cut_short": cut,
        "claims": [c.as_dict() for c in checked],
        "deviations": [d.name for d in any_run.deviations],
        "diagnostic": any_run.diagnostic.name if any_run.diagnostic else None,
        "provenance": "provenance.json" if provenance is not None else None,
    }
    write_atomic(out / "comparison.json", json.dumps(summary, indent=2) + "\n")
    return text
