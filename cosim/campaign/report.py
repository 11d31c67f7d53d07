"""``tailsitter campaign-report DIR``: the campaign's statistics per law as Markdown, and its figures.

Per law: the probability that the bound is violated with Wilson's 95 % interval (:mod:`.stats`), the
fraction completed, the stop categories, quantiles of the metrics next to the nominal run's values (the runs
that completed apart from those that stopped: a stopped run's metrics are over a shorter flight), and
Spearman's rank correlation of the bound ratio with each sampled parameter (which uncertainty breaks it).
A table says which values the nominal run flew. An unfinished folder gets the same report, every table and
figure labelled "N of M tasks (incomplete)", and no ``results.parquet`` (:mod:`.tables`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from . import figures
from .distributions import Distribution
from .imports import TailsitterError
from .sampling import NOMINAL_ID, nominal_values
from .spec import CampaignSpec
from .stats import QUANTILE_METRICS, QUANTILES, Violation, quantiles, spearman, strongest_pair, violation
from .tables import CampaignTables, load_tables
from .validate import validate_spec

REPORT = "report.md"


@dataclass
class LawSummary:
    """The statistics of one law over the samples (the nominal run apart)."""

    law: str
    n: int
    completed: int
    violation: Violation | None
    stops: dict[str, int]
    #: Quantiles of each metric over the runs that completed (:data:`.stats.QUANTILES`).
    quantiles: dict[str, list[float | None]]
    nominal: dict[str, object]
    spearman: dict[str, tuple[float | None, float | None]]
    #: The sampled values of the continuous parameters, by name, in sample order.
    samples: dict[str, list[float]]
    #: Quantiles of each metric over the runs that stopped early (over their own, shorter, flights).
    stopped_quantiles: dict[str, list[float | None]]
    #: Per metric: how many runs that completed, and how many that stopped, have a finite value.
    counts: dict[str, tuple[int, int]]
    #: Final times of the runs that completed, and of those that stopped early (their flights' lengths).
    flights: tuple[list[float], list[float]]


def _finite(values: pd.Series) -> int:
    return int(pd.to_numeric(values, errors="coerce").replace([float("inf"), -float("inf")], float("nan")).count())


def _times(runs: pd.DataFrame) -> list[float]:
    return [float(t) for t in runs["final_time"].dropna()]


def summarize(rows: pd.DataFrame, law: str, parameters: list[str]) -> LawSummary:
    """:class:`LawSummary` of one law."""
    runs = rows[(rows["law"] == law) & (rows["sample_id"] != NOMINAL_ID)]
    nominal_rows = rows[(rows["law"] == law) & (rows["sample_id"] == NOMINAL_ID)]
    violated = [None if pd.isna(v) else bool(v) for v in runs["bound_violated"]]
    done = runs["completed"].astype(bool)
    whole, stopped = runs[done], runs[~done]
    return LawSummary(
        law=law,
        n=len(runs),
        completed=int(done.sum()),
        violation=violation(runs["completed"].tolist(), violated) if len(runs) else None,
        stops={str(k): int(v) for k, v in runs["stop_category"].value_counts().sort_index().items()},
        quantiles={m: quantiles(whole[m].tolist()) for m in QUANTILE_METRICS},
        nominal=nominal_rows.iloc[0].to_dict() if len(nominal_rows) else {},
        spearman={p: spearman(runs[p].tolist(), runs["bound_ratio_max"].tolist()) for p in parameters},
        samples={p: runs[p].tolist() for p in parameters},
        stopped_quantiles={m: quantiles(stopped[m].tolist()) for m in QUANTILE_METRICS},
        counts={m: (_finite(whole[m]), _finite(stopped[m])) for m in QUANTILE_METRICS},
        flights=(_times(whole), _times(stopped)),
    )


def _f(x: object, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and pd.isna(x)):
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return f"{x:.{digits}g}" if isinstance(x, int | float) else str(x)


def _table(header: list[str], lines: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return out + ["| " + " | ".join(c.replace("|", "/") for c in line) + " |" for line in lines]


def _span(times: list[float]) -> str:
    if not times:
        return "-"
    lo, hi = min(times), max(times)
    return f"{lo:.3g} s" if lo == hi else f"{lo:.3g}-{hi:.3g} s"


def _nominal_lines(spec: CampaignSpec, rows: pd.DataFrame, model: dict[str, float | int] | None) -> list[str]:
    """The table of the values the nominal run flew (read from its rows), with the rule and the model's value."""
    lines = ["## The nominal run", ""]
    if not spec.nominal:
        return [*lines, "No nominal run (`nominal = false`).", ""]
    lines += [
        "Each law's nominal run flies every sampled parameter at the centre of its distribution (the midpoint of a "
        "uniform range, the geometric midpoint of a log-uniform one, the mean of a normal; times the model's value "
        "if relative) and a seed at the model's own value; `nominal run` is what its rows hold.",
        "",
    ]
    nominal = rows[rows["sample_id"] == NOMINAL_ID]
    centres = nominal_values(spec, model or {})
    body = []
    for p in spec.parameters:
        d = p.distribution
        value = nominal[p.name].iloc[0] if len(nominal) else None
        base = None if model is None else model.get(p.name)
        known = base is not None or (d.continuous and d.scale == "absolute")
        flown = "not run yet" if value is None else _f(value)
        if value is not None and known and d.continuous:
            lo, hi = d.support(float(base or 0.0))
            if not lo <= float(value) <= hi:
                flown += f" (**outside** the sampled [{lo:.4g}, {hi:.4g}])"
        rule = d.centre_rule() + (" x the model's value" if d.continuous and d.scale == "relative" else "")
        centre = _f(centres[p.name]) if known else "-"
        body.append([p.name, _describe(p.name, d).removeprefix(p.name + " "), _f(base), rule, centre, flown])
    if not body:
        return [*lines, "No sampled parameter: the nominal run is the scenario's vehicle.", ""]
    header = ["parameter", "distribution", "model's value", "centre taken as", "centre", "nominal run"]
    return [*lines, *_table(header, body), ""]


def _metric_lines(summaries: list[LawSummary], metric: str) -> list[str]:
    """The quantile table of one metric: per law, a row of the runs that completed and one of those that stopped."""
    body = []
    for s in summaries:
        nominal_done = bool(s.nominal.get("completed")) if s.nominal else None
        for k, (group, is_done) in enumerate((("completed", True), ("stopped", False))):
            q = s.quantiles[metric] if is_done else s.stopped_quantiles[metric]
            flight = _span(s.flights[k])
            nominal = _f(s.nominal.get(metric)) if nominal_done is is_done else "-"
            body.append([s.law, group, str(s.counts[metric][k]), flight, *(_f(x) for x in q), nominal])
    header = ["law", "runs", "n", "flight", *(f"q{int(100 * q)}" for q in QUANTILES), "nominal"]
    return [f"**{metric}**", "", *_table(header, body), ""]


def render(
    tables: CampaignTables,
    summaries: list[LawSummary],
    figure_paths: list[Path],
    model: dict[str, float | int] | None = None,
) -> str:
    """The Markdown report; ``model`` is the model's value of each sampled parameter (None: not known)."""
    spec = tables.spec
    tag = "" if tables.complete else f" - {tables.label}"  # on every heading of statistics
    lines = [f"# Campaign: {spec.scenario} ({spec.preset}), {spec.samples} samples per law{tag}", ""]
    horizon = f"{spec.stop_time:g} s" if spec.stop_time else "the scenario's horizon"
    lines.append(f"Sampler `{spec.sampler}`, seed {spec.seed}, {horizon}, laws: {', '.join(spec.laws)}.")
    if spec.parameters:
        lines.append("Sampled: " + "; ".join(_describe(p.name, p.distribution) for p in spec.parameters) + ".")
    if spec.sets:
        lines.append("Fixed: " + ", ".join(f"{k} = {v}" for k, v in spec.sets.items()) + ".")
    if not tables.complete:
        lines += [
            "",
            f"**Incomplete: {tables.done} of {tables.total} tasks done** "
            "(`tailsitter campaign SPEC --out DIR --resume` runs the rest): every table and figure here is of "
            f"those {tables.done} tasks only.",
        ]
    for note in tables.notes:
        lines += ["", f"Note: {note}."]
    lines += ["", *_nominal_lines(spec, tables.rows, model)]
    lines += [f"## The bound{tag}", ""]
    lines.append(
        "A run keeps its bound if it reached its stop time with e^T M e below the bound at every point; "
        "P(violation) = 1 - P(kept), with Wilson's score interval at 95 %. A controller without e^T M e has none."
    )
    lines.append("")
    body = []
    for s in summaries:
        v = s.violation
        p = "no bound" if v is None else f"{v.p:.3f} [{v.low:.3f}, {v.high:.3f}] ({v.k}/{v.n})"
        stops = ", ".join(f"{k}: {n}" for k, n in s.stops.items())
        body.append([s.law, str(s.n), f"{s.completed / s.n:.3f}" if s.n else "-", p, stops])
    lines += _table(["law", "samples", "completed", "P(violation) [95 % Wilson]", "stops"], body)
    lines += [
        "",
        f"## Metrics{tag}",
        "",
        "Quantiles over the samples, the runs that completed apart from those that stopped early (a stopped run's "
        "metrics are over its own, shorter, flight); n: the runs with a value; `nominal` is the nominal vehicle's "
        "run, in the row of its kind.",
        "",
    ]
    for metric in QUANTILE_METRICS:
        lines += _metric_lines(summaries, metric)
    if spec.parameters:
        lines += [f"## Which uncertainty breaks the bound{tag}", ""]
        lines.append("Spearman's rank correlation of max e^T M e / bound with each sampled parameter (p-value).")
        lines.append("")
        names = list(summaries[0].spearman) if summaries else []  # what summarize() ranked: no seed has a rank
        body = [
            [s.law, *(_f(r, 2) + ("" if pv is None else f" ({pv:.2g})") for r, pv in (s.spearman[n] for n in names))]
            for s in summaries
            if s.violation is not None
        ]
        lines += _table(["law", *names], body) + [""]
        pair = strongest_pair(summaries[0].samples) if summaries else None  # every law runs the same samples
        if pair is not None:
            a, b, rho = pair
            verdict = "they cannot be told apart here" if abs(rho) > 0.3 else "the design keeps them apart"
            lines += [
                f"Design check: the most correlated pair of sampled parameters is {a} and {b} "
                f"(Spearman {rho:+.2f}): {verdict}.",
                "",
            ]
    if figure_paths:
        lines += ["## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in figure_paths] + [""]
    return "\n".join(lines)


def _describe(name: str, d: Distribution) -> str:
    if d.kind == "seed":
        return f"{name} seed per sample"
    parts = [f"{k} {getattr(d, k):g}" for k in ("low", "high", "mean", "sd") if getattr(d, k) is not None]
    return f"{name} {d.kind} ({d.scale}: {', '.join(parts)})"


def _model_values(spec: CampaignSpec) -> dict[str, float | int] | None:
    """The model's value of each sampled parameter under the installed code; None if the spec no longer validates."""
    try:
        return validate_spec(spec)
    except TailsitterError:
        return None


def write_report(out: Path) -> tuple[Path, list[Path]]:
    """Write ``report.md`` and ``figures/*.png`` into a campaign folder; return their paths."""
    out = Path(out)
    tables = load_tables(out)
    spec, rows, traj = tables.spec, tables.rows, tables.traj
    names = [p.name for p in spec.parameters if p.distribution.continuous]
    laws = [law for law in spec.laws if (rows["law"] == law).any()]
    summaries = [summarize(rows, law, names) for law in laws]
    count = f"{spec.samples} samples" if tables.complete else tables.label
    title = f"{spec.scenario} ({spec.preset}): {count}, {spec.sampler}, seed {spec.seed}"
    fig_dir = out / "figures"
    paths = [
        figures.envelope_figure(traj, laws, fig_dir / "envelopes.png", f"Path envelopes, {title}", rows),
        figures.ecdf_figure(rows, laws, fig_dir / "ecdf.png", f"ECDFs, {title}"),
    ]
    for law in laws:
        paths.append(figures.sensitivity_figure(rows, law, names, fig_dir / f"sensitivity_{law}.png", title))
    written = [p for p in paths if p is not None]
    report = out / REPORT
    report.write_text(render(tables, summaries, written, _model_values(spec)) + "\n")
    return report, written
