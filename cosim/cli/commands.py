"""The handlers of the ``tailsitter`` subcommands (the parser is in :mod:`cosim.cli`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..core.errors import TailsitterError
from .options import assignments, disturbances, limits, recording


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
    from .. import runner

    return runner.prepare(
        scenario=scenario,
        system=args.system,
        law=args.law,
        preset=args.preset,
        controller=args.controller,
        sets=assignments(args.set, "--set", "plant.m=2.5"),
        stop_time=args.stop_time,
        step=args.step,
        without=tuple(args.without),
        diagnostic=getattr(args, "diagnostic", None),
        disturbances=disturbances(args),
        recording=recording(args),
    )


def _build_all(out: Path, names: list[str] | None, status_shim: bool = True) -> list[Path]:
    from fmus.packaging import BuildError, build_all

    try:
        return build_all(out, names, status_shim=status_shim)
    except BuildError as exc:  # one line (no C compiler, a model description fmpy rejects)
        raise TailsitterError(str(exc)) from None


def cmd_build(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if args.no_status_shim:
        from fmus.packaging.shim import WITHOUT_SHIM

        print(f"tailsitter build: --no-status-shim: on linux64 {WITHOUT_SHIM}", file=sys.stderr)
    paths = _build_all(out, args.only or None, status_shim=not args.no_status_shim)
    if args.embed_python:
        from ..interop.hostenv import embed_python

        for p in paths:
            embed_python(p)
    from fmus.packaging.native import describe, shipped

    for p in paths:
        note = "  (libpython, its home and packages embedded)" if args.embed_python else ""
        hot = describe(shipped(p))  # what the FMU holds: its hot modules compiled for which Pythons, or why not
        print(
            f"{p}  {p.stat().st_size / 1024:.0f} KiB  fmpy validate: No problems found{note}{'  ' + hot if hot else ''}"
        )
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from .. import runner

    run = _prepare(args, args.scenario)
    fmu_dir = Path(args.fmus)
    max_abs = limits(args.max_abs)
    if args.dry_run:
        print(runner.check(run, fmu_dir, args.coupling, max_abs, args.engine, args.stop_on_ground))
        return 0
    if args.engine == "fmu":
        _build_missing(run.system, fmu_dir, allow_stale=args.allow_stale, force=args.build)
    out = Path(args.out)
    summary, results = runner.execute(
        run,
        fmu_dir,
        out,
        coupling=args.coupling,
        limits=max_abs,
        progress=_progress_bar,
        engine=args.engine,
        stop_on_ground=args.stop_on_ground,
        allow_stale=args.allow_stale,
    )
    print(summary)
    return _exit_status(results.stop, out)


#: Exit status of ``simulate``: completed (or ended by an FMU itself), bad input, stopped early, SIGINT.
EXIT_COMPLETED, EXIT_USAGE, EXIT_STOPPED, EXIT_INTERRUPTED = 0, 2, 3, 130


def _exit_status(stop, out: Path) -> int:  # noqa: ANN001 - a StopCause
    """0 for a normal end; 3 for a run that stopped early, 130 for SIGINT, each with a line on stderr."""
    if stop.completed:
        return EXIT_COMPLETED
    print(f"tailsitter: {stop}; the results and metrics so far are in {out}/", file=sys.stderr)
    return EXIT_INTERRUPTED if stop.kind == "interrupted" else EXIT_STOPPED


def cmd_compare(args: argparse.Namespace) -> int:
    from .. import compare, runner
    from .. import paper as scenarios

    sc = scenarios.get(args.scenario)
    sets = assignments(args.set, "--set", "plant.m=2.5")
    if args.sampled_data and args.step is not None:
        raise TailsitterError("--sampled-data sets the step: drop --step, or drop --sampled-data")
    step = args.step if args.step is not None else (sc.step if args.sampled_data else sc.converged_step)
    runs = {
        law: runner.prepare(
            scenario=sc.name,
            law=law,
            preset=args.preset,
            sets=sets,
            stop_time=args.stop_time,
            step=step,
            without=tuple(args.without),
            controller=args.controller,
            diagnostic=args.diagnostic,
            disturbances=disturbances(args),
            recording=recording(args),
        )
        for law in (args.laws or sc.laws)
    }
    fmu_dir = Path(args.fmus)
    max_abs = limits(args.max_abs)
    if args.dry_run:
        for run in runs.values():
            print(runner.check(run, fmu_dir, args.coupling, max_abs, args.engine, args.stop_on_ground))
        return 0
    system = next(iter(runs.values())).system
    if args.engine == "fmu":
        _build_missing(system, fmu_dir, allow_stale=args.allow_stale)
    out = Path(args.out)
    compare.begin(out, runs)
    provenance = runner.write_provenance(out, system, fmu_dir, args.engine, args.allow_stale)
    records, results, refused, stop = _run_laws(args, runs, fmu_dir, max_abs, out)
    print(compare.report(runs, results, out, provenance, records))
    if stop is not None:
        print(f"tailsitter: {stop}; the comparison of the runs so far is in {out}/", file=sys.stderr)
        return EXIT_INTERRUPTED
    if refused:
        each = "; ".join(f"{law} refused: {msg}" for law, msg in refused.items())
        raise TailsitterError(f"{each}; the other laws' results and the comparison are in {out}/")
    return 0


def _run_laws(args: argparse.Namespace, runs: dict, fmu_dir: Path, max_abs: dict, out: Path):  # noqa: ANN202
    """Run each law of ``compare``, its folder written as its run ends: (records, results, refused, SIGINT's stop).

    A law refused (at initialization, or its system) is recorded with its message and the others run; SIGINT (a flag
    from the first run to the last, so that it never lands inside a model's code) ends the run under way, kept
    as its partial results, and the laws after it are recorded as not run.
    """
    from .. import compare, runner
    from ..core.results import ResultsWriteError
    from ..core.stops import catch_sigint, restore_sigint

    records: dict[str, dict] = {}
    results = {}
    refused: dict[str, str] = {}
    stop = None
    caught: list[bool] = []
    previous = catch_sigint(caught)
    try:
        for law, run in runs.items():
            if stop is not None or caught:
                records[law] = compare.not_run(run, "not run: the command was interrupted (SIGINT) before it")
                stop = stop or "interrupted by SIGINT between two runs"
                continue
            print(f"running {run.label} ...", file=sys.stderr)
            stream = compare.law_dir(out, law) / "results.csv"
            try:
                res = runner.simulate(
                    run, fmu_dir, args.coupling, max_abs, _progress_bar, args.engine, stream, args.stop_on_ground
                )
            except ResultsWriteError:
                raise  # the folder cannot be written: the laws before are whole on disk, the next would fail too
            except TailsitterError as exc:
                refused[law] = " | ".join(line.strip() for line in str(exc).splitlines() if line.strip())
                records[law] = compare.refused_law(out, law, run, refused[law])
                print(f"tailsitter: {law} refused (its message at the end); the other laws still run", file=sys.stderr)
                continue
            results[law] = res
            records[law] = compare.finish_law(out, law, run, res)
            if res.stop is not None and res.stop.kind == "interrupted":
                stop = str(res.stop)
    finally:
        restore_sigint(previous)  # a second Ctrl-C while the report is written ends the command at once
    if caught and stop is None:  # after the last run's last step: every run is whole, the command still stops
        stop = "interrupted by SIGINT after the last run"
    return records, results, refused, stop


def _prepare_loop(args: argparse.Namespace):  # noqa: ANN202 - returns a runner.Run
    """The run of the commands that take a whole loop (export-ssp, engines, container)."""

    scenario = args.scenario if (args.scenario or args.system) else "state-tracking"
    run = _prepare(args, scenario)
    _build_missing(run.system, Path(args.fmus), allow_stale=args.allow_stale)
    return run


def cmd_export_ssp(args: argparse.Namespace) -> int:
    from ..interop.ssp import export_ssp

    run = _prepare_loop(args)
    path = export_ssp(run.system, Path(args.fmus), Path(args.out), run.stop_time, run.step)
    print(
        f"{path}: {run.label}, {len(run.system.components)} components, stop {run.stop_time:g} s, step {run.step:g} s"
    )
    return 0


def cmd_engines(args: argparse.Namespace) -> int:
    from ..interop.crosscheck import compare_couplings, compare_engines, engines_table

    run = _prepare_loop(args)
    rows = compare_engines(run.system, Path(args.fmus), run.stop_time, run.step, tuple(args.engines), args.ssp)
    print(f"{run.label}, {run.stop_time:g} s, step {run.step:g} s")
    print(engines_table(rows, args.tolerance))
    if args.couplings:
        print(compare_couplings(run.system, Path(args.fmus), args.couplings, run.step))
    return 0 if all(r.agrees(args.tolerance) for r in rows) else 1


def cmd_validate(args: argparse.Namespace) -> int:
    from ..interop.validate import table, validate_fmus

    fmu_dir = Path(args.fmus)
    paths = [Path(f) for f in args.fmu] if args.fmu else sorted(fmu_dir.glob("*.fmu"))
    if not paths:
        raise TailsitterError(f"no FMU in {fmu_dir} (run `tailsitter build --out {fmu_dir}`)")
    results = validate_fmus(paths, args.stop_time)
    print(table(results))
    return 0 if all(r.ok for r in results) else 1


def cmd_container(args: argparse.Namespace) -> int:
    from ..interop.container import build_container

    run = _prepare_loop(args)
    path = build_container(run.system, Path(args.fmus), Path(args.out), run.step)
    print(f"{path}: {run.label} as one FMU, step {run.step:g} s (Jacobi coupling); try: fmpy simulate {path}")
    return 0


def cmd_host_env(args: argparse.Namespace) -> int:
    import os

    from ..interop.hostenv import host_environment, shell_lines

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
    from ..bench.suite import run_cli

    return run_cli(args, "tailsitter bench " + " ".join(args.argv))


def _build_missing(system, fmu_dir: Path, allow_stale: bool = False, force: bool = False) -> None:  # noqa: ANN001
    """Build the project FMUs the system names in ``fmu_dir`` that are missing or stale (all of them if ``force``).

    A stale FMU (its build hash is not the installed sources') would run other code than ``--engine
    inprocess`` does: it is rebuilt, one line on stderr each, unless ``allow_stale`` (the results say so).
    A file without a build hash is not this project's FMU and is left as it is.
    """
    from ..provenance import builds_needed

    missing, stale = builds_needed(fmu_dir, system.components.values(), force=force, allow_stale=allow_stale)
    if missing or stale:
        _build_all(fmu_dir, missing + stale)
