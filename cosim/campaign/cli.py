"""``tailsitter campaign`` and ``tailsitter campaign-report``: :func:`add_parsers` adds both to the CLI.

Nothing heavy is imported until a campaign command runs (the parsers are built for every ``tailsitter`` command).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .defaults import WORKER_TIMEOUT


def cmd_campaign(args: argparse.Namespace) -> int:
    from .execute import run_campaign
    from .spec import load_spec

    spec = load_spec(Path(args.spec))
    out = Path(args.out)
    try:
        summary = run_campaign(
            spec,
            Path(args.spec).read_text(),
            out,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            engine=args.engine,
            fmu_dir=Path(args.fmus),
            progress=not args.no_progress,
            allow_code_change=args.allow_code_change,
            worker_timeout=args.worker_timeout,
        )
    except KeyboardInterrupt:
        print(f"tailsitter: campaign interrupted; finished tasks are in {out}/tasks: add --resume", file=sys.stderr)
        return 130
    threaded = sorted(addr for addr, v in summary.worker_blas.items() if v != "1")
    if threaded:
        print(
            f"tailsitter: warning: OPENBLAS_NUM_THREADS is not 1 on worker(s) {', '.join(threaded)}: start them "
            "with OPENBLAS_NUM_THREADS=1 (README, Campaigns)",
            file=sys.stderr,
        )
    where = f"on {summary.workers} worker(s)" if summary.workers else "(nothing left to run)"
    rate = f", {60.0 * summary.ran / summary.wall_s:.1f} runs/min" if summary.ran and summary.wall_s > 0 else ""
    print(
        f"{out}: {summary.ran} run(s) {where} in {summary.wall_s:.1f} s{rate}; "
        f"{summary.skipped} already done; {summary.total} in all"
    )
    if summary.failed:
        for line in summary.failed[:10]:
            print(f"tailsitter: task failed: {line}", file=sys.stderr)
        print(f"tailsitter: {len(summary.failed)} task(s) failed; rerun with --resume to retry them", file=sys.stderr)
        return 1
    print(f"tables: {out}/results.parquet, {out}/trajectories.parquet; report: tailsitter campaign-report {out}")
    return 0


def cmd_campaign_report(args: argparse.Namespace) -> int:
    from .imports import TailsitterError
    from .report import write_report

    out = Path(args.dir)
    if not out.is_dir():
        raise TailsitterError(f"{out}: no such campaign folder")
    report, figures = write_report(out)
    print(f"{report} ({len(figures)} figures in {out}/figures)")
    return 0


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add ``campaign`` and ``campaign-report`` to the ``tailsitter`` subcommands."""
    p = sub.add_parser("campaign", help="run a Monte Carlo campaign (TOML spec) on Dask: one run per (sample, law)")
    p.add_argument("spec", help="the campaign spec (TOML; see README, Campaigns)")
    p.add_argument("--out", required=True, help="campaign folder (tasks/, results.parquet, trajectories.parquet)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, help="worker processes of a local cluster (default 1)")
    where.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="an existing Dask scheduler, tcp://host:port"
    )
    p.add_argument(
        "--worker-timeout",
        type=float,
        default=WORKER_TIMEOUT,
        metavar="SECONDS",
        help=f"stop when no worker has been connected for this long (default {WORKER_TIMEOUT:g}); --resume finishes",
    )
    p.add_argument("--resume", action="store_true", help="finish a killed or failed campaign: run only what is missing")
    p.add_argument(
        "--allow-code-change",
        action="store_true",
        help="with --resume: finish a campaign started under other code (each row records its code_digest)",
    )
    p.add_argument("--engine", default="inprocess", choices=["inprocess", "fmu"], help="in-process models or the FMUs")
    p.add_argument("--fmus", default="dist", help="folder of the FMUs for --engine fmu (built if missing)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_campaign)

    p = sub.add_parser("campaign-report", help="statistics and figures of a campaign folder (report.md, figures/)")
    p.add_argument("dir", help="the campaign folder (--out of tailsitter campaign)")
    p.set_defaults(func=cmd_campaign_report)
