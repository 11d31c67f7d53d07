"""The ``tailsitter`` command line: build the FMUs, simulate, compare laws, validate, export.

Every error meant for the user is printed as one line (``tailsitter: error: ...``)
with a non-zero exit code, never as a traceback.
"""

from __future__ import annotations

import os

# OpenBLAS's thread pool and pythonfmu's interpreter thread race at process exit ("corrupted
# double-linked list", about 1 run in 10 measured); the models' matrices are tiny, so one thread.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from pathlib import Path  # noqa: E402

from .errors import TailsitterError  # noqa: E402
from .master import INTERRUPTED  # noqa: E402


def _parse_assignments(items: Sequence[str], flag: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise TailsitterError(f"{flag} {item!r}: expected NAME=VALUE, e.g. {flag} plant.m=2.5")
        out[key.strip()] = value.strip()
    return out


def _progress_bar(n: int):  # noqa: ANN202 - returns a callback
    """A tqdm bar on stderr that appears only on runs longer than a second."""
    from tqdm import tqdm

    bar = tqdm(total=n, unit="step", delay=1.0, mininterval=0.5, file=sys.stderr, leave=False)
    chunk = max(1, n // 200)

    def update(k: int, total: int) -> None:
        if k % chunk == 0 or k == total:
            bar.update(k - bar.n)
            if k == total:
                bar.close()

    update.close = bar.close  # type: ignore[attr-defined]
    return update


def _prepare(args: argparse.Namespace, scenario: str | None):  # noqa: ANN202 - a runner.Run
    """The run the options of ``simulate`` / ``engines`` describe."""
    from . import runner

    return runner.prepare(
        scenario=scenario,
        system=args.system,
        law=args.law,
        preset=args.preset,
        controller=args.controller,
        sets=_parse_assignments(args.set, "--set"),
        stop_time=args.stop_time,
        step=args.step,
        without=tuple(args.without),
        diagnostic=getattr(args, "diagnostic", None),
    )


def cmd_build(args: argparse.Namespace) -> int:
    from fmus.packaging import build_all

    out = Path(args.out)
    paths = build_all(out, args.only or None)
    if args.embed_python:
        from .hostenv import embed_python

        for p in paths:
            embed_python(p)
    for p in paths:
        note = "  (libpython, its home and packages embedded)" if args.embed_python else ""
        print(f"{p}  {p.stat().st_size / 1024:.0f} KiB  fmpy validate: No problems found{note}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from . import runner

    run = _prepare(args, args.scenario)
    fmu_dir = Path(args.fmus)
    if args.build or not runner.fmus_present(run.system, fmu_dir):
        _build_missing(run.system, fmu_dir)
    limits = {k: float(v) for k, v in _parse_assignments(args.max_abs, "--max-abs").items()}
    out = Path(args.out)
    summary, results = runner.execute(
        run,
        fmu_dir,
        out,
        coupling=args.coupling,
        limits=limits,
        progress=_progress_bar,
        engine=args.engine,
        stop_on_ground=args.stop_on_ground,
    )
    print(summary)
    if results.stop_reason.startswith(INTERRUPTED):
        print(f"tailsitter: {results.stop_reason}; results and metrics so far are in {out}/", file=sys.stderr)
        return 130
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from . import compare, runner, scenarios

    sc = scenarios.get(args.scenario)
    sets = _parse_assignments(args.set, "--set")
    runs = {
        law: runner.prepare(
            scenario=sc.name,
            law=law,
            preset=args.preset,
            sets=sets,
            stop_time=args.stop_time,
            step=args.step,
            without=tuple(args.without),
            controller=args.controller,
            diagnostic=args.diagnostic,
        )
        for law in (args.laws or sc.laws)
    }
    fmu_dir = Path(args.fmus)
    if args.engine == "fmu":
        _build_missing(next(iter(runs.values())).system, fmu_dir)
    limits = {k: float(v) for k, v in _parse_assignments(args.max_abs, "--max-abs").items()}
    results = {}
    for law, run in runs.items():
        print(f"running {run.label} ...", file=sys.stderr)
        results[law] = runner.simulate(
            run, fmu_dir, args.coupling, limits, _progress_bar, args.engine, stop_on_ground=args.stop_on_ground
        )
    print(compare.report(runs, results, Path(args.out)))
    return 0


def _prepare_loop(args: argparse.Namespace):  # noqa: ANN202 - returns a runner.Run
    """The run of the commands that take a whole loop (export-ssp, engines, container)."""

    scenario = args.scenario if (args.scenario or args.system) else "state-tracking"
    run = _prepare(args, scenario)
    _build_missing(run.system, Path(args.fmus))
    return run


def cmd_export_ssp(args: argparse.Namespace) -> int:
    from .ssp import export_ssp

    run = _prepare_loop(args)
    path = export_ssp(run.system, Path(args.fmus), Path(args.out), run.stop_time, run.step)
    print(
        f"{path}: {run.label}, {len(run.system.components)} components, stop {run.stop_time:g} s, step {run.step:g} s"
    )
    return 0


def cmd_engines(args: argparse.Namespace) -> int:
    from .crosscheck import compare_couplings, compare_engines, engines_table

    run = _prepare_loop(args)
    rows = compare_engines(run.system, Path(args.fmus), run.stop_time, run.step, tuple(args.engines), args.ssp)
    print(f"{run.label}, {run.stop_time:g} s, step {run.step:g} s")
    print(engines_table(rows, args.tolerance))
    if args.couplings:
        print(compare_couplings(run.system, Path(args.fmus), args.couplings, run.step))
    return 0 if all(r.agrees(args.tolerance) for r in rows) else 1


def cmd_validate(args: argparse.Namespace) -> int:
    from .validate import table, validate_fmus

    fmu_dir = Path(args.fmus)
    paths = [Path(f) for f in args.fmu] if args.fmu else sorted(fmu_dir.glob("*.fmu"))
    if not paths:
        raise TailsitterError(f"no FMU in {fmu_dir} (run `tailsitter build --out {fmu_dir}`)")
    results = validate_fmus(paths, args.stop_time)
    print(table(results))
    return 0 if all(r.ok for r in results) else 1


def cmd_container(args: argparse.Namespace) -> int:
    from .container import build_container

    run = _prepare_loop(args)
    path = build_container(run.system, Path(args.fmus), Path(args.out), run.step)
    print(f"{path}: {run.label} as one FMU, step {run.step:g} s (Jacobi coupling); try: fmpy simulate {path}")
    return 0


def cmd_host_env(args: argparse.Namespace) -> int:
    import os

    from .hostenv import host_environment, shell_lines

    env = host_environment(preload=not args.no_preload)
    command = list(args.command)
    if command and command[0] == "--":
        command = command[1:]
    if not command:
        print("\n".join(shell_lines(env)))
        return 0
    os.execvpe(command[0], command, {**os.environ, **env})
    return 0  # pragma: no cover - execvpe does not return


def cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_cli

    return run_cli(args, "tailsitter bench " + " ".join(args.argv))


def _add_loop_options(p: argparse.ArgumentParser, stop_help: str) -> None:
    p.add_argument("--scenario", default=None, help="paper scenario (default: state-tracking unless --system)")
    p.add_argument("--system", default=None, help="built-in system (closed-loop, open-loop) or a JSON system file")
    p.add_argument("--law", default=None, help="adaptive law of the controller (mrac, mrac-pp, ...)")
    p.add_argument(
        "--preset",
        default=None,
        help="literal, reproduction or extended (this project's extension; default: reproduction)",
    )
    p.add_argument("--without", action="append", default=[], metavar="DEVIATION", help="revert one deviation")
    p.add_argument("--controller", default=None, help="replace the controller component by this FMU")
    p.add_argument("--fmus", default="dist", help="folder of the FMUs (default: dist; built if missing)")
    p.add_argument("--stop-time", type=float, default=None, help=stop_help)
    p.add_argument("--step", type=float, default=None, help="communication step [s]")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set a parameter: plant.m=2.5")


def _build_missing(system, fmu_dir: Path) -> None:  # noqa: ANN001
    from fmus.packaging import CATALOG, build_all

    known = {f"{s.model_identifier}.fmu": s.model_identifier for s in CATALOG}
    wanted = [known[f] for f in system.components.values() if f in known and not (fmu_dir / f).exists()]
    if wanted:
        print(f"building {', '.join(wanted)} into {fmu_dir}", file=sys.stderr)
        build_all(fmu_dir, wanted)


def _run_options(p: argparse.ArgumentParser, out: str) -> None:
    """The options every running command shares."""
    p.add_argument(
        "--preset",
        default=None,
        help="literal, reproduction or extended (this project's extension; default: reproduction)",
    )
    p.add_argument("--without", action="append", default=[], metavar="DEVIATION", help="revert one deviation")
    p.add_argument("--diagnostic", default=None, help="a labelled non-vehicle run of the scenario: ideal-actuation")
    p.add_argument("--controller", default=None, help="replace the controller component by this FMU")
    p.add_argument("--fmus", default="dist", help="folder of the FMUs (default: dist; built if missing)")
    p.add_argument("--stop-time", type=float, default=None, help="stop time [s]")
    p.add_argument("--step", type=float, default=None, help="communication step [s]")
    p.add_argument("--coupling", default="gauss-seidel", choices=["gauss-seidel", "jacobi"])
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set a parameter: plant.m=2.5")
    p.add_argument("--max-abs", action="append", default=[], metavar="COLUMN=LIMIT", help="stop if |column| > limit")
    p.add_argument("--stop-on-ground", action="store_true", help="stop when plant.z > 0 after take-off")
    p.add_argument("--engine", default="fmu", choices=["fmu", "inprocess"], help="FMUs through FMI, or in-process")
    p.add_argument("--out", default=out, help=f"results folder (default: {out})")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tailsitter", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="build every FMU into a folder and validate it")
    p.add_argument("--out", default="dist", help="destination folder (default: dist)")
    p.add_argument("--only", nargs="*", help="model identifiers to build (default: all)")
    p.add_argument(
        "--embed-python",
        action="store_true",
        help="make the Linux binaries load libpython, its home and packages themselves (for C/C++ hosts)",
    )
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("simulate", help="co-simulate a scenario or a system of FMUs")
    p.add_argument("--scenario", default=None, help="paper scenario: state-tracking (Sec V.A) or output-tracking (V.B)")
    p.add_argument("--system", default=None, help="built-in system (closed-loop, open-loop) or a JSON system file")
    p.add_argument("--law", default=None, help="adaptive law of the controller (mrac, mrac-pp, ...)")
    p.add_argument("--build", action="store_true", help="rebuild the FMUs first")
    _run_options(p, out="results")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="run every law of a scenario and compare them with the paper")
    p.add_argument("--scenario", default="state-tracking", help="state-tracking (Sec V.A) or output-tracking (V.B)")
    p.add_argument("--laws", nargs="*", help="laws to compare (default: the scenario's)")
    _run_options(p, out="results/compare")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("export-ssp", help="export the loop as an SSP 1.0 archive (SSD, FMUs, .ssv parameters)")
    _add_loop_options(p, "stop time of the default experiment [s] (default: the scenario's)")
    p.add_argument("--out", required=True, help="the archive to write (system.ssp)")
    p.set_defaults(func=cmd_export_ssp)

    p = sub.add_parser("engines", help="run the SSP in fmpy.ssp, libcosim and ecos and compare with the master")
    _add_loop_options(p, "stop time [s] (default: the scenario's; keep it short)")
    p.add_argument("--engines", nargs="*", default=["fmpy", "libcosim", "ecos"], help="engines to run")
    p.add_argument("--ssp", type=Path, default=None, help="also keep the exported archive here")
    p.add_argument("--tolerance", type=float, default=1e-9, help="largest relative difference (default: 1e-9)")
    p.add_argument("--couplings", type=float, default=None, metavar="STOP", help="also compare Jacobi with GS")
    p.set_defaults(func=cmd_engines)

    p = sub.add_parser("validate", help="fmpy validate, fmutool -check and a run of each FMU alone, as a table")
    p.add_argument("--fmus", default="dist", help="folder of the FMUs (default: dist)")
    p.add_argument("fmu", nargs="*", help="FMU files (default: every .fmu in --fmus)")
    p.add_argument("--stop-time", type=float, default=0.1, help="horizon of the run alone [s] (default: 0.1)")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("container", help="the whole loop as one FMI 2.0 co-simulation FMU (fmucontainer)")
    _add_loop_options(p, "unused (the container runs as long as its host asks)")
    p.add_argument("--out", default="loop.fmu", help="the FMU to write (default: loop.fmu)")
    p.set_defaults(func=cmd_container)

    p = sub.add_parser("host-env", help="the environment a C/C++ FMI host needs for these FMUs, or run one in it")
    p.add_argument("--no-preload", action="store_true", help="no LD_PRELOAD (FMUs built with --embed-python)")
    p.add_argument("command", nargs=argparse.REMAINDER, help="-- TOOL ARGS: run TOOL with that environment")
    p.set_defaults(func=cmd_host_env)

    p = sub.add_parser("bench", help="benchmark the master against the models alone and fmpy.ssp, libcosim, ecos")
    p.add_argument("--fmus", default=None, help="folder of built FMUs (default: build this work tree's FMUs)")
    p.add_argument("--json", default="bench.json", help="JSON file to write (default: bench.json)")
    p.add_argument("--runs", type=int, default=5, help="timed runs per case, interleaved (default: 5)")
    p.add_argument("--stop-time", type=float, default=None, help="horizon of the timed runs (default: 50 s)")
    p.add_argument("--no-scaling", action="store_true", help="skip the 10/50/200 s scaling and peak-RSS runs")
    p.set_defaults(func=cmd_bench)

    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv[1:]
    try:
        return int(args.func(args))
    except TailsitterError as exc:
        print(f"tailsitter: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tailsitter: interrupted", file=sys.stderr)
        return 130
    except (OSError, ValueError, KeyError) as exc:
        print(f"tailsitter: error: {exc}", file=sys.stderr)
        return 2


def entry() -> None:
    """The ``tailsitter`` command: :func:`main`, then leave the process with ``os._exit``.

    pythonfmu 0.7.0's binary finalizes its embedded interpreter from a C++ destructor at process exit,
    after an atexit handler has freed what it reads (cosim/hostenv.py, item 5); a process that has loaded
    the FMUs then sometimes aborts ("corrupted double-linked list") after all its work is done and its
    files are closed. Leaving with ``_exit`` skips those destructors; the exit code is main()'s.
    """
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
