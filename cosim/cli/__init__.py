"""The ``tailsitter`` command line: build the FMUs, simulate, compare laws, validate, export.

Every error meant for the user (:class:`~cosim.core.errors.TailsitterError`, or a :class:`BuildError` such as
no C compiler) is printed as one line (``tailsitter: error: ...``) with exit status 2, never as a traceback;
``simulate`` exits 0 when its run completed (or an FMU ended it), 3 when the run stopped early (its cause on
stderr, its results kept), 130 on Ctrl-C. Any other exception is a bug: its traceback, then one line asking
for a report, with exit status 70 (EX_SOFTWARE of sysexits.h).
"""

from __future__ import annotations

import os

# OpenBLAS's thread pool and pythonfmu's interpreter thread race at process exit ("corrupted
# double-linked list", about 1 run in 10 measured); the models' matrices are tiny, so one thread.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import traceback  # noqa: E402
from collections.abc import Sequence  # noqa: E402

from fmus.packaging.build import BuildError  # noqa: E402
from fmus.packaging.catalog import CATALOG  # noqa: E402

from ..core.errors import TailsitterError  # noqa: E402
from . import commands as c  # noqa: E402
from .options import (  # noqa: E402
    OneLineParser,
    add_loop_options,
    add_run_options,
    file_path,
    fmu_file,
    folder,
    non_negative,
    out_folder,
    positive_seconds,
    run_count,
    system_source,
)

#: The models ``build --only`` takes (fmus.packaging.CATALOG).
MODELS = tuple(s.model_identifier for s in CATALOG)


def parser() -> argparse.ArgumentParser:
    """The parser of every subcommand."""
    top = OneLineParser(prog="tailsitter", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True, parser_class=OneLineParser)

    p = sub.add_parser("build", help="build every FMU into a folder and validate it")
    p.add_argument("--out", default="dist", type=out_folder, help="destination folder (default: dist)")
    p.add_argument("--only", nargs="*", choices=MODELS, metavar="MODEL", help=f"models to build: {', '.join(MODELS)}")
    p.add_argument(
        "--embed-python",
        action="store_true",
        help="make the Linux binaries load libpython, its home and packages themselves (for C/C++ hosts)",
    )
    p.add_argument(
        "--no-status-shim",
        action="store_true",
        help="build without the C status shim when no C compiler is available (README: The FMUs says what is lost)",
    )
    p.set_defaults(func=c.cmd_build)

    p = sub.add_parser("simulate", help="co-simulate a scenario or a system of FMUs")
    p.add_argument("--scenario", default=None, help="paper scenario: state-tracking (Sec V.A) or output-tracking (V.B)")
    p.add_argument(
        "--system",
        default=None,
        type=system_source,
        help="built-in system (closed-loop, open-loop) or a JSON system file",
    )
    p.add_argument("--law", default=None, help="adaptive law of the controller (mrac, mrac-pp, ...)")
    p.add_argument("--build", action="store_true", help="rebuild the FMUs first")
    add_run_options(p, out="results")
    p.set_defaults(func=c.cmd_simulate)

    p = sub.add_parser("compare", help="run every law of a scenario and compare them with the paper")
    p.add_argument("--scenario", default="state-tracking", help="state-tracking (Sec V.A) or output-tracking (V.B)")
    p.add_argument("--laws", nargs="*", help="laws to compare (default: the scenario's)")
    p.add_argument(
        "--sampled-data",
        action="store_true",
        help="run at the scenario's autopilot step (state-tracking: 5 ms, a 200 Hz sampled-data autopilot) "
        "instead of its converged compare step (docs/step-convergence.md)",
    )
    add_run_options(p, out="results/compare")
    p.set_defaults(func=c.cmd_compare)

    p = sub.add_parser("export-ssp", help="export the loop as an SSP 1.0 archive (SSD, FMUs, .ssv parameters)")
    add_loop_options(p, "stop time of the default experiment [s] (default: the scenario's)")
    p.add_argument("--out", required=True, type=file_path, help="the archive to write (system.ssp)")
    p.set_defaults(func=c.cmd_export_ssp)

    p = sub.add_parser("engines", help="run the SSP in fmpy.ssp, libcosim and ecos and compare with the master")
    add_loop_options(p, "stop time [s] (default: the scenario's; keep it short)")
    p.add_argument("--engines", nargs="*", default=["fmpy", "libcosim", "ecos"], help="engines to run")
    p.add_argument("--ssp", type=file_path, default=None, help="also keep the exported archive here")
    p.add_argument("--tolerance", type=non_negative, default=1e-9, help="largest relative difference (default: 1e-9)")
    p.add_argument(
        "--couplings", type=positive_seconds, default=None, metavar="STOP", help="also compare Jacobi with GS"
    )
    p.set_defaults(func=c.cmd_engines)

    p = sub.add_parser("validate", help="fmpy validate, fmutool -check and a run of each FMU alone, as a table")
    p.add_argument("--fmus", default="dist", type=folder, help="folder of the FMUs (default: dist)")
    p.add_argument("fmu", nargs="*", type=fmu_file, help="FMU files (default: every .fmu in --fmus)")
    p.add_argument(
        "--stop-time", type=positive_seconds, default=0.1, help="horizon of the run alone [s] (default: 0.1)"
    )
    p.set_defaults(func=c.cmd_validate)

    p = sub.add_parser("container", help="the whole loop as one FMI 2.0 co-simulation FMU (fmucontainer)")
    add_loop_options(p, "unused (the container runs as long as its host asks)")
    p.add_argument("--out", default="loop.fmu", type=file_path, help="the FMU to write (default: loop.fmu)")
    p.set_defaults(func=c.cmd_container)

    p = sub.add_parser("host-env", help="the environment a C/C++ FMI host needs for these FMUs, or run one in it")
    p.add_argument("--no-preload", action="store_true", help="no LD_PRELOAD (FMUs built with --embed-python)")
    p.add_argument("command", nargs=argparse.REMAINDER, help="-- TOOL ARGS: run TOOL with that environment")
    p.set_defaults(func=c.cmd_host_env)

    p = sub.add_parser("bench", help="benchmark the master against the models alone and fmpy.ssp, libcosim, ecos")
    p.add_argument(
        "--fmus", default=None, type=folder, help="folder of built FMUs (default: build this work tree's FMUs)"
    )
    p.add_argument("--json", default="bench.json", type=file_path, help="JSON file to write (default: bench.json)")
    p.add_argument("--runs", type=run_count, default=5, help="timed runs per case, interleaved (default: 5)")
    p.add_argument("--stop-time", type=positive_seconds, default=None, help="horizon of the timed runs (default: 50 s)")
    p.add_argument("--no-scaling", action="store_true", help="skip the 10/50/200 s scaling and peak-RSS runs")
    p.set_defaults(func=c.cmd_bench)

    from ..campaign.cli import add_parsers as add_campaign_parsers

    add_campaign_parsers(sub)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    """Run one subcommand; the exit status (argparse's usage errors exit 2 through SystemExit)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    args.argv = argv[1:]
    try:
        return int(args.func(args))
    except (TailsitterError, BuildError) as exc:  # BuildError: no C compiler, an FMU that does not validate
        print(f"tailsitter: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tailsitter: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (| head): not an error of ours, nothing to say
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python would fail again flushing stdout at exit
        return EXIT_PIPE
    except Exception:  # noqa: BLE001 - a bug: shown whole, never as if the user had erred
        traceback.print_exc()
        print(bug_line(), file=sys.stderr)
        return EXIT_BUG


#: Exit status when stdout's reader closed it (a shell's 128 + SIGPIPE).
EXIT_PIPE = 141
#: Exit status of an unexpected exception (EX_SOFTWARE, sysexits.h): not 2, which says the input was wrong.
EXIT_BUG = 70


def bug_line() -> str:
    """The last line after the traceback of an unexpected exception: it is a bug to report, with the version."""
    from ..provenance import project_version

    return (
        f"tailsitter: internal error: this is a bug in tailsitter-mrac {project_version()}; please report it "
        "with the command and the traceback above"
    )


def _one_line(exc: BaseException) -> str:
    """The message of an exception on one line (a model's message may hold newlines)."""
    return " | ".join(line.strip() for line in str(exc).splitlines() if line.strip()) or type(exc).__name__


def entry() -> None:
    """The ``tailsitter`` command: exit with :func:`main`'s code.

    A normal exit: the status shim (fmus/packaging/python_lifetime.c) releases pythonfmu's interpreter owner
    once, before pythonfmu's own destructors would release it twice (the old exit-time abort).
    """
    sys.exit(main())


__all__ = ["entry", "main", "parser"]
