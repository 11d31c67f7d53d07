#!/usr/bin/env python3
"""The payload study's figure: max e^T M e / bound against the true mass, two presets on the same samples.

Reads the ``results.parquet`` of two campaigns of the same samples (examples/campaign-payload-reproduction.toml
and examples/campaign-payload.toml, or their ``-disturbed`` twins), read only, and draws one panel per campaign:
each sample's largest e^T M e over the bound against its true mass, kept (dot) or not (cross: violated, or the
run stopped first, :func:`cosim.campaign.stats.kept_bound`), with the count and Wilson's 95 % interval of
P(violation) in the title (:func:`cosim.campaign.stats.wilson_interval`).

    .venv/bin/python scripts/payload_mass_figure.py results/campaign-payload-reproduction \
        results/campaign-payload --out docs/figures/payload/campaign_mass.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from cosim.campaign.sampling import NOMINAL_ID  # noqa: E402
from cosim.campaign.stats import kept_bound, wilson_interval  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs=2, type=Path, help="two campaign folders of the same samples")
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
    p.add_argument("--title", default="Sec V.A with an unknown payload, MRAC-PP at 1 ms, still air")
    p.add_argument("--ymax", type=float, default=1e3, help="top of the axis; larger ratios are drawn on it as ^")
    args = p.parse_args(argv)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, folder in zip(axes, args.folders, strict=True):
        rows = pd.read_parquet(folder / "results.parquet")
        rows = rows[(rows["law"] == "mrac-pp") & (rows["sample_id"] != NOMINAL_ID)]
        kept = kept_bound(rows["completed"].tolist(), rows["bound_violated"].tolist()) == 1.0
        preset = (folder / "spec.toml").read_text().split('preset = "', 1)[1].split('"', 1)[0]
        lo, hi = wilson_interval(int((~kept).sum()), len(rows))
        ax.scatter(rows["plant.m"][kept], rows["bound_ratio_max"][kept], s=12, label="kept its bound")
        ratio = rows["bound_ratio_max"]
        over = ~kept & (ratio > args.ymax)
        lost = ~kept & ~over
        ax.scatter(rows["plant.m"][lost], ratio[lost], s=18, marker="x", color="tab:red", label="violated or stopped")
        if over.any():
            label = f"violated, ratio > {args.ymax:g} ({int(over.sum())}), drawn at {args.ymax:g}"
            ax.scatter(
                rows["plant.m"][over], [args.ymax] * int(over.sum()), s=24, marker="^", color="tab:red", label=label
            )
        ax.axhline(1.0, color="k", lw=1)
        ax.axvline(2.0, color="0.5", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_ylim(top=args.ymax * 1.5)
        ax.set_xlabel("true mass m [kg] (the controller's: 2 kg, dashed)")
        label = "this project's extension, not the paper" if preset == "payload" else "the paper's law"
        ax.set_title(
            f"preset {preset} ({label})\nP(violation) = {(~kept).sum()}/{len(rows)}, 95 % Wilson [{lo:.3f}, {hi:.3f}]",
            fontsize=10,
        )
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("max e^T M e / bound over the flight")
    axes[0].legend(loc="upper right", fontsize=8)
    fig.suptitle(args.title)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
