#!/usr/bin/env python3
"""The numbers of docs/campaign-va.md that ``tailsitter campaign-report`` does not print.

Reads a campaign folder's ``results.parquet`` (read only: nothing is written) and prints, for one law
(``mrac-pp`` by default), as Markdown:

- the mass-bin table: per bin of the plant's true mass ``plant.m``, the samples and how many of them did not
  keep the bound (violated it, or the run stopped before its end), with the same rule as the report
  (:func:`cosim.campaign.stats.kept_bound`); bins are half-open ``[low, high)``, the last one closed;
- the counts below the first split mass and at or above the second (the narrative's two sentences);
- the range of max e^T M e / bound over the runs that kept the bound, and the nominal run's value.

    .venv/bin/python scripts/campaign_mass_bins.py /work/study/campaign-va
    .venv/bin/python scripts/campaign_mass_bins.py results/campaign-va --law mrac-pp --edges 1.8 1.9 2.0 2.2
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.campaign.sampling import NOMINAL_ID
from cosim.campaign.stats import kept_bound

#: The bins of docs/campaign-va.md [kg] (the controller assumes m = 2 kg; the plant's m is 2 kg +-10 %).
EDGES = (1.80, 1.90, 1.95, 1.98, 2.00, 2.10, 2.20)
#: The narrative's split: "lighter than 1.95 kg" and "at 2 kg or heavier".
SPLIT = (1.95, 2.00)


def kept(rows: pd.DataFrame) -> np.ndarray:
    """Per row: True if the run kept its bound (completed, never violated); rows without a bound are refused."""
    k = kept_bound(rows["completed"].tolist(), [None if pd.isna(v) else v for v in rows["bound_violated"]])
    if np.isnan(k).any():
        raise SystemExit("error: law has no bound (bound_violated is empty): choose --law mrac-pp or mrac")
    return k.astype(bool)


def mass_bins(rows: pd.DataFrame, edges: Sequence[float]) -> list[tuple[float, float, int, int]]:
    """(low, high, samples, not kept) per bin of ``plant.m``: [low, high), the last bin [low, high]."""
    m = rows["plant.m"].to_numpy()
    ok = kept(rows)
    out = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        inside = (m >= lo) & ((m <= hi) if i == len(edges) - 2 else (m < hi))
        out.append((lo, hi, int(inside.sum()), int((inside & ~ok).sum())))
    return out


def render(rows: pd.DataFrame, nominal: pd.DataFrame, law: str, edges: Sequence[float]) -> str:
    """The Markdown of the mass-bin table, the split counts and the kept runs' bound ratios."""
    ok = kept(rows)
    m = rows["plant.m"].to_numpy()
    lines = [f"law {law}: {len(rows)} samples, {int((~ok).sum())} did not keep the bound", ""]
    lines += ["| true m [kg] (controller: 2 kg) | samples | bound violated or run stopped |", "|---|---|---|"]
    lines += [f"| {lo:.2f}-{hi:.2f} | {n} | {bad} |" for lo, hi, n, bad in mass_bins(rows, edges)]
    outside = int(((m < edges[0]) | (m > edges[-1])).sum())
    if outside:
        lines.append(f"({outside} sample(s) outside the bins)")
    light, heavy = m < SPLIT[0], m >= SPLIT[1]
    lines += [
        "",
        f"m < {SPLIT[0]:g} kg: {int((light & ~ok).sum())} of {int(light.sum())} did not keep the bound",
        f"m >= {SPLIT[1]:g} kg: {int((heavy & ~ok).sum())} of {int(heavy.sum())} did not keep the bound",
    ]
    kept_ratio = rows.loc[ok, "bound_ratio_max"]
    if len(kept_ratio):
        lines.append(
            f"max e^T M e / bound of the {len(kept_ratio)} runs that kept it: {kept_ratio.min():.4g} to "
            f"{kept_ratio.max():.4g} (median {kept_ratio.median():.4g})"
        )
    if len(nominal):
        lines.append(f"nominal run: {nominal['bound_ratio_max'].iloc[0]:.4g}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="the campaign folder (it holds results.parquet)")
    ap.add_argument("--law", default="mrac-pp", help="the law to tabulate (default mrac-pp)")
    ap.add_argument("--edges", type=float, nargs="+", default=list(EDGES), help="bin edges of plant.m [kg]")
    args = ap.parse_args(argv)
    path = args.dir / "results.parquet"
    if not path.exists():
        print(f"error: {path} does not exist: run `tailsitter campaign` first", file=sys.stderr)
        return 2
    if len(args.edges) < 2 or any(b <= a for a, b in zip(args.edges[:-1], args.edges[1:], strict=True)):
        print("error: --edges must be at least two increasing masses", file=sys.stderr)
        return 2
    table = pd.read_parquet(path)
    if args.law not in set(table["law"]):
        print(f"error: --law {args.law} is not in {path} (laws: {sorted(set(table['law']))})", file=sys.stderr)
        return 2
    of_law = table[table["law"] == args.law]
    rows, nominal = of_law[of_law["sample_id"] != NOMINAL_ID], of_law[of_law["sample_id"] == NOMINAL_ID]
    print(render(rows, nominal, args.law, args.edges))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
