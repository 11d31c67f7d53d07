"""``tailsitter campaign-report DIR``: the campaign's statistics per law as Markdown, and its figures.

Per law: the probability that the bound is violated with Wilson's 95 % interval (:mod:`.stats`), the
fraction completed, the stop categories, quantiles of the metrics next to the nominal run's values, and
Spearman's rank correlation of the bound ratio with each sampled parameter (which uncertainty breaks it).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from . import figures
from .distributions import Distribution
from .kernel import TailsitterError
from .sampling import NOMINAL_ID
from .spec import CampaignSpec, load_spec
from .stats import QUANTILE_METRICS, QUANTILES, Violation, quantiles, spearman, strongest_pair, violation
from .store import RESULTS, TRAJECTORIES, CampaignStore

REPORT = "report.md"


@dataclass
class LawSummary:
    """The statistics of one law over the samples (the nominal run apart)."""

    law: str
    n: int
    completed: int
    violation: Violation | None
    stops: dict[str, int]
    quantiles: dict[str, list[float | None]]
    nominal: dict[str, object]
    spearman: dict[str, tuple[float | None, float | None]]
    #: The sampled values of the continuous parameters, by name, in sample order.
    samples: dict[str, list[float]]


def load_tables(out: Path) -> tuple[CampaignSpec, pd.DataFrame, pd.DataFrame]:
    """The spec, rows and trajectories of a campaign folder, consolidated afresh from its ``tasks/``.

    Always from the task files: a report on a campaign still running (or killed) sees every task done so far.
    """
    out = Path(out)
    if not (out / "spec.toml").exists():
        raise TailsitterError(f"{out} is not a campaign folder (no spec.toml): run `tailsitter campaign` first")
    spec = load_spec(out / "spec.toml")
    CampaignStore(out, spec).consolidate()
    return spec, pd.read_parquet(out / RESULTS), pd.read_parquet(out / TRAJECTORIES)


def summarize(rows: pd.DataFrame, law: str, parameters: list[str]) -> LawSummary:
    """:class:`LawSummary` of one law."""
    runs = rows[(rows["law"] == law) & (rows["sample_id"] != NOMINAL_ID)]
    nominal_rows = rows[(rows["law"] == law) & (rows["sample_id"] == NOMINAL_ID)]
    violated = [None if pd.isna(v) else bool(v) for v in runs["bound_violated"]]
    return LawSummary(
        law=law,
        n=len(runs),
        completed=int(runs["completed"].sum()),
        violation=violation(runs["completed"].tolist(), violated) if len(runs) else None,
        stops={str(k): int(v) for k, v in runs["stop_category"].value_counts().sort_index().items()},
        quantiles={m: quantiles(runs[m].tolist()) for m in QUANTILE_METRICS},
        nominal=nominal_rows.iloc[0].to_dict() if len(nominal_rows) else {},
        spearman={p: spearman(runs[p].tolist(), runs["bound_ratio_max"].tolist()) for p in parameters},
        samples={p: runs[p].tolist() for p in parameters},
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


def render(spec: CampaignSpec, summaries: list[LawSummary], figure_paths: list[Path], missing: int) -> str:
    """The Markdown report."""
    lines = [f"# Campaign: {spec.scenario} ({spec.preset}), {spec.samples} samples per law", ""]
    horizon = f"{spec.stop_time:g} s" if spec.stop_time else "the scenario's horizon"
    lines.append(f"Sampler `{spec.sampler}`, seed {spec.seed}, {horizon}, laws: {', '.join(spec.laws)}.")
    if spec.parameters:
        lines.append("Sampled: " + "; ".join(_describe(p.name, p.distribution) for p in spec.parameters) + ".")
    if spec.sets:
        lines.append("Fixed: " + ", ".join(f"{k} = {v}" for k, v in spec.sets.items()) + ".")
    if missing:
        lines += ["", f"**Incomplete: {missing} task(s) missing** (`tailsitter campaign SPEC --out DIR --resume`)."]
    lines += ["", "## The bound", ""]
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
    lines += ["", "## Metrics", "", "Quantiles over the samples; `nominal` is the nominal vehicle's run.", ""]
    for metric in QUANTILE_METRICS:
        body = [[s.law, *(_f(q) for q in s.quantiles[metric]), _f(s.nominal.get(metric))] for s in summaries]
        lines += [f"**{metric}**", ""]
        lines += _table(["law", *(f"q{int(100 * q)}" for q in QUANTILES), "nominal"], body) + [""]
    if spec.parameters:
        lines += ["## Which uncertainty breaks the bound", ""]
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


def write_report(out: Path) -> tuple[Path, list[Path]]:
    """Write ``report.md`` and ``figures/*.png`` into a campaign folder; return their paths."""
    out = Path(out)
    spec, rows, traj = load_tables(out)
    names = [p.name for p in spec.parameters if p.distribution.continuous]
    laws = [law for law in spec.laws if (rows["law"] == law).any()]
    summaries = [summarize(rows, law, names) for law in laws]
    expected = len(spec.laws) * (spec.samples + (1 if spec.nominal else 0))
    done = int(rows.loc[rows["sample_id"] != NOMINAL_ID, "sample_id"].nunique())
    count = f"{spec.samples} samples" if done >= spec.samples else f"{done} of {spec.samples} samples (incomplete)"
    title = f"{spec.scenario} ({spec.preset}): {count}, {spec.sampler}, seed {spec.seed}"
    fig_dir = out / "figures"
    paths = [
        figures.envelope_figure(traj, laws, fig_dir / "envelopes.png", f"Path envelopes, {title}"),
        figures.ecdf_figure(rows, laws, fig_dir / "ecdf.png", f"ECDFs, {title}"),
    ]
    for law in laws:
        paths.append(figures.sensitivity_figure(rows, law, names, fig_dir / f"sensitivity_{law}.png", title))
    written = [p for p in paths if p is not None]
    report = out / REPORT
    report.write_text(render(spec, summaries, written, max(0, expected - len(rows))) + "\n")
    return report, written
