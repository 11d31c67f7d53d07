#!/usr/bin/env python3
"""Two campaigns of the same samples side by side, sample by sample (docs/campaign-va-turbulence.md).

``examples/campaign-va-turbulence.toml`` flies the same Sobol' vehicles as ``examples/campaign-va.toml`` with the
Wind FMU added, so every vehicle is flown twice: the comparison is paired. Reads each folder's
``results.parquet`` (read only), keeps the samples both have (a campaign still running has fewer), refuses the
pair if a shared sample's sampled plant parameters differ, and prints as Markdown:

- per law with a bound: the 2x2 table of kept / not kept (violated, or stopped before the end; the rule of
  :func:`cosim.campaign.stats.kept_bound`) in the first against the second campaign, and the exact McNemar
  p-value of the discordant pairs (:func:`cosim.campaign.stats.mcnemar_exact`);
- per law, for L2_position over the samples completed in both: the median of second / first, and the
  Wilcoxon signed-rank p-value of the paired differences.

    .venv/bin/python scripts/campaign_paired.py /work/study/campaign-va /work/study/campaign-va-turbulence
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from cosim.campaign.sampling import NOMINAL_ID
from cosim.campaign.stats import kept_bound, mcnemar_exact


def load(folder: Path) -> pd.DataFrame:
    """The sampled runs (nominal left out) of a campaign folder's results.parquet."""
    path = folder / "results.parquet"
    if not path.exists():
        raise SystemExit(f"error: {path} does not exist: run `tailsitter campaign` (or campaign-report) first")
    rows = pd.read_parquet(path)
    return rows[rows["sample_id"] != NOMINAL_ID]


def paired(first: pd.DataFrame, second: pd.DataFrame, law: str) -> pd.DataFrame:
    """The rows of ``law`` of both campaigns joined on sample_id (suffixes _1, _2); the samples must agree."""
    a, b = first[first["law"] == law], second[second["law"] == law]
    both = a.merge(b, on="sample_id", suffixes=("_1", "_2"))
    for name in (c for c in a.columns if c.startswith("plant.")):
        if name + "_2" in both and not np.array_equal(both[name + "_1"].to_numpy(), both[name + "_2"].to_numpy()):
            raise SystemExit(f"error: {name} differs between the campaigns for the same sample_id: not paired")
    return both


def kept(both: pd.DataFrame, k: str) -> np.ndarray:
    """Kept its bound (1.0), did not (0.0) or has no bound (nan), per pair, in campaign ``k`` ("1" or "2")."""
    violated = [None if pd.isna(v) else v for v in both[f"bound_violated_{k}"]]
    return kept_bound(both[f"completed_{k}"].tolist(), violated)


def render(first: pd.DataFrame, second: pd.DataFrame, names: Sequence[str]) -> str:
    """The Markdown tables of the module text."""
    laws = [law for law in dict.fromkeys(first["law"]) if law in set(second["law"])]
    lines = [f"first: {names[0]}; second: {names[1]}", ""]
    lines += ["| law | pairs | kept in both | kept in first only | kept in second only | kept in neither | McNemar p |"]
    lines += ["|---|---|---|---|---|---|---|"]
    position = ["", "| law | pairs completed in both | median L2_position second / first | Wilcoxon p |"]
    position += ["|---|---|---|---|"]
    for law in laws:
        both = paired(first, second, law)
        k1, k2 = kept(both, "1"), kept(both, "2")
        if not np.isnan(k1).any() and not np.isnan(k2).any():
            a, b = k1.astype(bool), k2.astype(bool)
            only1, only2 = int((a & ~b).sum()), int((~a & b).sum())
            lines.append(
                f"| {law} | {len(both)} | {int((a & b).sum())} | {only1} | {only2} | {int((~a & ~b).sum())} | "
                f"{mcnemar_exact(only1, only2):.2g} |"
            )
        done = both["completed_1"].to_numpy(bool) & both["completed_2"].to_numpy(bool)
        x, y = both.loc[done, "L2_position_1"].to_numpy(float), both.loc[done, "L2_position_2"].to_numpy(float)
        if len(x) >= 2 and np.any(x != y):
            p = stats.wilcoxon(y, x).pvalue
            position.append(f"| {law} | {len(x)} | {np.median(y / x):.3f} | {p:.2g} |")
        else:
            position.append(f"| {law} | {len(x)} | - | - |")
    return "\n".join(lines + position)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("first", type=Path, help="campaign folder (e.g. the calm-air study)")
    ap.add_argument("second", type=Path, help="campaign folder of the same samples (e.g. in turbulence)")
    args = ap.parse_args(argv)
    try:
        print(render(load(args.first), load(args.second), (str(args.first), str(args.second))))
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
