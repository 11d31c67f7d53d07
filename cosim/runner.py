"""Prepare and execute one run: scenario or system, parameters, results on disk."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from . import paper as scenarios
from .core.errors import TailsitterError
from .core.grid import TimeGrid
from .core.kernel import Kernel
from .core.master import Master
from .core.results import Results
from .core.selection import Recording, interval_steps
from .core.system import System, fmu_filename, fmu_path, read_recording
from .loop.disturbances import Disturbances
from .loop.systems import BUILTIN, NO_DISTURBANCES, closed_loop, load, with_disturbances
from .paper import metrics as _m
from .paper.columns import FIGURE_COLUMNS, METRIC_COLUMNS
from .paper.scenario import title_note

DEFAULT_OPEN_LOOP_STOP = 10.0
DEFAULT_OPEN_LOOP_STEP = 0.01
#: What the plot of the end of a stopped run shows.
LAST_SECONDS_COLUMNS = (
    "plant.z",
    "plant.theta",
    "controller.theta_cmd",
    "controller.eMe",
    "controller.F_X",
    "controller.F_Z",
    "controller.M_y",
    "allocator.T_upper",
    "allocator.T_lower",
    "controller.K_norm",
)


@dataclass
class Run:
    """Everything needed to execute one co-simulation."""

    label: str
    system: System
    stop_time: float
    step: float
    scenario: scenarios.Scenario | None = None
    law: str | None = None
    preset: str | None = None
    deviations: tuple[scenarios.Deviation, ...] = field(default=())
    diagnostic: scenarios.Diagnostic | None = None
    disturbances: Disturbances = NO_DISTURBANCES
    #: The user's recording (``--output-interval``, ``--record``, a system file's ``"recording"``); None: all.
    recording: Recording | None = None


def coerce(value: str) -> float | str:
    """A ``--set`` value as the run gives it to the system: a number where it reads as one, else the text."""
    try:
        return float(value)
    except ValueError:
        return value


def prepare(
    scenario: str | None = None,
    system: str | None = None,
    law: str | None = None,
    preset: str | None = None,
    controller: str | None = None,
    sets: dict[str, str] | None = None,
    stop_time: float | None = None,
    step: float | None = None,
    without: tuple[str, ...] = (),
    diagnostic: str | None = None,
    disturbances: Disturbances = NO_DISTURBANCES,
    recording: Recording | None = None,
) -> Run:
    """Resolve the command-line choices into a :class:`Run`.

    With a scenario, the closed loop runs with the scenario's parameters for
    the preset and law; without one, the system (default ``open-loop``) runs
    with its own parameters. ``sets`` come last and win. ``diagnostic`` names one of the scenario's
    :class:`~cosim.paper.scenario.Diagnostic` (a labelled non-vehicle run: its system and values on top of the preset).
    ``disturbances`` wires the optional components of docs/design.md section 10 into the system, with their
    presets (before ``sets``).
    ``recording`` (the options) wins, key by key, over the ``"recording"`` of a system file (:func:`recording_for`).
    """
    sets = {k: _user_path(k, coerce(v)) for k, v in (sets or {}).items()}
    if scenario is not None:
        sc = scenarios.get(scenario)
        law = law or sc.laws[-1]
        preset = preset or "reproduction"
        diag = sc.diagnostic(diagnostic) if diagnostic else None
        if diag is not None and system:
            raise TailsitterError(f"--diagnostic {diag.name} brings its own system ({diag.system}); drop --system")
        sys_ = load(diag.system) if diag else (load(system) if system else closed_loop())
        params = sc.parameters(preset, law, without)
        if diag is not None:
            params.update(diag.value)
        deviations = sc.active_deviations(preset, without)
        label = f"{sc.name} {law} ({preset}{''.join(' -' + w for w in without)})"
        if diag is not None:
            label += f" [diagnostic: {diag.name}]"
        sys_ = sys_.with_parameters({k: v for k, v in params.items() if k.split(".")[0] in sys_.components})
        sys_ = with_disturbances(sys_, disturbances)
        stop = sc.stop_time if stop_time is None else stop_time
        h = sc.step if step is None else step
        run = Run(label, sys_, stop, h, sc, law, preset, deviations, diag, disturbances)
    else:
        if law or preset or without or diagnostic:
            raise TailsitterError("--law, --preset, --without and --diagnostic need --scenario")
        sys_ = with_disturbances(load(system or "open-loop"), disturbances)
        stop = DEFAULT_OPEN_LOOP_STOP if stop_time is None else stop_time
        h = DEFAULT_OPEN_LOOP_STEP if step is None else step
        run = Run(sys_.name, sys_, stop, h, disturbances=disturbances)
    if controller is not None:
        run.system = replace_controller(run.system, controller)
        if run.scenario is not None:
            run.law = None  # the scenario's law was the MRAC controller's
            run.label = f"{run.scenario.name} with {controller} ({run.preset})"
    if disturbances.components:
        run.label += f" + {disturbances.label()}"
    run.system = run.system.with_parameters(sets)
    in_file = read_recording(system) if system and system not in BUILTIN else None  # as load() reads it
    run.recording = recording.over(in_file) if recording is not None else in_file
    if run.recording is not None and run.recording.interval is not None:  # before any FMU is built
        interval_steps(run.recording.interval, run.step, run.recording.interval_name)
    return run


def recording_for(run: Run) -> Recording | None:
    """What a run records: the user's recording with the columns its metrics (every step) and figures need.

    None (the user chose nothing) records every output at every step. Otherwise the columns of
    :data:`METRIC_COLUMNS` (and, for a scenario, :data:`FIGURE_COLUMNS` and :data:`LAST_SECONDS_COLUMNS`) are
    recorded whatever the patterns, and the metric columns are also kept at every step in memory while the rows
    thin, so that metrics.json is the unthinned run's to the bit and only results.csv thins.
    """
    if run.recording is None:
        return None
    figures = (*FIGURE_COLUMNS, *LAST_SECONDS_COLUMNS) if run.scenario is not None else ()
    return run.recording.needing(keep=(*METRIC_COLUMNS, *figures), every_step=METRIC_COLUMNS)


def _user_path(key: str, value: object) -> object:
    """A ``--set`` trajectory file given relative to the user's working directory, made absolute.

    The Reference FMU flies a CSV table with ``trajectory = csv`` and resolves a relative ``trajectory_file`` in
    its own resources folder only (never the host's working directory), so the CLI, which knows where its user
    stands, turns ``--set reference.trajectory_file=my.csv`` into that file's absolute path, and refuses one that
    does not exist. ``--set reference.trajectory=my.csv`` (a file where an item name goes) says how to give it.
    """
    if not isinstance(value, str):
        return value
    if key.endswith(".trajectory") and value.lower().endswith(".csv"):
        from fmus.reference.trajectories import ITEMS as TRAJECTORIES

        component = key.removesuffix(".trajectory")
        raise TailsitterError(
            f"--set {key}={value}: trajectory is one of {', '.join(TRAJECTORIES)}; a CSV file is "
            f"--set {key}=csv --set {component}.trajectory_file={value}"
        )
    if not (key.endswith(".trajectory_file") and value):
        return value
    path = Path(value)
    if path.is_absolute():
        return value
    if not path.is_file():
        raise TailsitterError(f"--set {key}={value}: no such file in the working directory {Path.cwd()}")
    return str(path.resolve())


def replace_controller(system: System, controller: str) -> System:
    """``system`` with another controller FMU, keeping only the controller parameters it declares.

    A scenario sets the MRAC controller's parameters (law, gains, barrier); a project FMU keeps those its ports
    declare (e.g. PDController's m, I_y), any other FMU none of them.
    """
    from fmus.packaging.catalog import CATALOG

    fmu = fmu_filename(controller)
    ports = {f"{s.model_identifier}.fmu": s for s in CATALOG}.get(Path(fmu).name)
    declared = {p.name for p in ports.ports()} if ports is not None else set()
    swapped = system.with_component("controller", fmu)
    swapped.parameters["controller"] = {
        k: v for k, v in swapped.parameters.get("controller", {}).items() if k in declared
    }
    return swapped


ENGINES = ("fmu", "inprocess")


def make_kernel(system: System, fmu_dir: Path, coupling: str = "gauss-seidel", engine: str = "fmu") -> Kernel:
    """The kernel of a system on an engine: ``"fmu"`` (the built FMUs through FMI) or ``"inprocess"``.

    ``"inprocess"`` runs the same slave classes called directly, no FMI: the same numbers to the bit,
    faster (:mod:`cosim.loop.inprocess`); it refuses an FMU in ``fmu_dir`` that is not a build of them.
    """
    if engine not in ENGINES:
        raise TailsitterError(f"engine {engine!r} is not one of {', '.join(ENGINES)}")
    if engine == "fmu":
        return Master(system, fmu_dir, coupling)
    from .loop.inprocess import InProcessMaster

    return InProcessMaster(system, coupling, fmu_dir=Path(fmu_dir))


def run_limits(run: Run, limits: dict[str, float] | None) -> dict[str, float]:
    """The runaway limits of a run: the scenario's (for the components the system has), then the user's."""
    scenario = {
        k: v
        for k, v in (run.scenario.limits if run.scenario else {}).items()
        if k.split(".")[0] in run.system.components
    }
    return {**scenario, **(limits or {})}


def check(
    run: Run,
    fmu_dir: Path,
    coupling: str = "gauss-seidel",
    limits: dict[str, float] | None = None,
    engine: str = "fmu",
    stop_on_ground: bool = False,
) -> str:
    """Everything :func:`simulate` would check, without running: a one-line summary, or a TailsitterError.

    The system is loaded on its engine (model descriptions read, connections, types and parameter values
    checked), the time grid and the stop rules are built, and every unit is initialized (so a model refuses
    its parameters here, as it would at the start of the run) and freed.
    """
    grid = TimeGrid(0.0, run.stop_time, run.step)
    with make_kernel(run.system, fmu_dir, coupling, engine) as kernel:
        kernel.stop_rules(run_limits(run, limits), stop_on_ground)
        chosen = kernel.selection(recording_for(run), grid)
        kernel.initialize(0.0, run.stop_time)
    rows = f", a row every {chosen.every} steps and the last" if chosen.every > 1 else ""
    return (
        f"{run.label}: {len(run.system.components)} components, {len(chosen.columns)} recorded columns{rows}, "
        f"{grid.n} steps of {run.step:g} s to {run.stop_time:g} s on the {engine} engine ({coupling}): ready"
    )


def simulate(
    run: Run,
    fmu_dir: Path,
    coupling: str = "gauss-seidel",
    limits: dict[str, float] | None = None,
    progress: Callable[[int], Callable[[int, int], None]] | None = None,
    engine: str = "fmu",
    stream: Path | None = None,
    stop_on_ground: bool = False,
) -> Results:
    """Execute a run on an engine (:func:`make_kernel`) and return its results (streamed to ``stream``)."""
    grid = TimeGrid(0.0, run.stop_time, run.step)
    callback = progress(grid.n) if progress is not None else None
    try:
        with make_kernel(run.system, fmu_dir, coupling, engine) as kernel:
            return kernel.run(
                run.stop_time,
                run.step,
                max_abs=run_limits(run, limits),
                progress=callback,
                stream=stream,
                stop_on_ground=stop_on_ground,
                recording=recording_for(run),
            )
    finally:
        if callback is not None and hasattr(callback, "close"):
            callback.close()


def run_metrics(run: Run, results: Results) -> dict:
    """metrics.json content: the metrics, the run's settings and its deviations.

    Computed at every step (:meth:`Results.at_every_step`) whatever results.csv keeps: an output interval leaves the
    numbers as they are, to the bit.
    """
    every = results.at_every_step()
    columns = _m.error_columns(run.law, every)
    metrics = _m.compute_metrics(every, columns, step=run.step, wall_time_s=results.wall_time_s)
    metrics["run"] = {
        "label": run.label,
        "scenario": run.scenario.name if run.scenario else None,
        "law": run.law,
        "preset": run.preset,
        "stop_time": run.stop_time,
        "deviations": [d.name for d in run.deviations],
        "diagnostic": run.diagnostic.name if run.diagnostic else None,
    }
    if run.disturbances.components:  # only when on: with all off, metrics.json is what it always was
        metrics["run"]["disturbances"] = run.disturbances.to_json()
    if run.recording is not None:  # likewise: only what the user chose, never the numbers
        metrics["run"]["recording"] = run.recording.to_json()
    return metrics


def figure_note(run: Run) -> str:
    """What a scenario run's figure titles say it is when not the paper's continuous-time system: an ``extended``
    run (:func:`~cosim.paper.scenario.title_note`), a sampled-data step
    (:meth:`~cosim.paper.scenario.Scenario.step_note`)."""
    notes = (title_note(run.preset), run.scenario.step_note(run.step) if run.scenario else "")
    return ", ".join(n for n in notes if n)


def scenario_figures(scenario: scenarios.Scenario, runs: dict[str, Results], out: Path, note: str = "") -> list[Path]:
    """The scenario's figures of the paper for labelled runs, and the last seconds of each run that stopped.

    The end of a stopped run goes to ``last_seconds.png`` (one run) or ``last_seconds_<label>.png``. ``note``
    goes into every paper figure's title: what the runs are when not the paper's continuous-time system (an
    ``extended`` run, :func:`~cosim.paper.scenario.title_note`; a sampled-data step,
    :meth:`~cosim.paper.scenario.Scenario.step_note`).
    """
    from .paper import figures as figs

    if scenario.figures == "state-tracking":
        paths = figs.write_state_tracking_figures(runs, out, note=note)
    else:
        paths = figs.write_output_tracking_figures(runs, out, note=note)
    for label, res in runs.items():
        if res.completed:
            continue
        name = "last_seconds.png" if len(runs) == 1 else f"last_seconds_{label.lower()}.png"
        columns = [c for c in LAST_SECONDS_COLUMNS if c in res]
        path = figs.last_seconds({label: res}, 3.0, columns, out / name)
        if path is not None:
            paths.append(path)
    return paths


def write_provenance(out: Path, system: System, fmu_dir: Path, engine: str = "fmu", allow_stale: bool = False) -> dict:
    """Create ``out`` and write its provenance.json: what makes the results (:func:`cosim.provenance.run_record`).

    Written before the run, so that a run that is refused, fails or is killed still says what it ran.
    """
    from .provenance import run_record

    files = {name: fmu_path(entry, fmu_dir).absolute() for name, entry in system.components.items()}
    record = run_record(files, engine, stale_allowed=allow_stale)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "provenance.json").write_text(json.dumps(record, indent=2) + "\n")
    except OSError as exc:  # the results folder the user named cannot be written: before any work is done
        raise TailsitterError(f"--out {out}: cannot write the results folder ({exc.strerror or exc})") from None
    return record


def stale_note(record: dict) -> str:
    """What a summary says of the stale FMUs a run used (``--allow-stale``, or named outside ``--fmus``), or ``""``."""
    stale = record.get("stale_fmus") or []
    if not stale:
        return ""
    each = ", ".join(
        f"{s['component']} {Path(s['fmu']).name} (built {s['built']}, sources {s['sources']})" for s in stale
    )
    return f"STALE FMUs run as built{' (--allow-stale)' if record.get('stale_fmus_allowed') else ''}: {each}"


def execute(
    run: Run,
    fmu_dir: Path,
    out: Path,
    coupling: str = "gauss-seidel",
    limits: dict[str, float] | None = None,
    progress: Callable[[int], Callable[[int, int], None]] | None = None,
    engine: str = "fmu",
    stop_on_ground: bool = False,
    allow_stale: bool = False,
) -> tuple[str, Results]:
    """Run, write provenance.json (first), results.csv (as the run goes), units.csv, metrics.json and the figures.

    Returns a summary line and the results. ``allow_stale`` labels a run whose FMUs may be stale builds.
    """
    record = write_provenance(out, run.system, fmu_dir, engine, allow_stale)
    results = simulate(
        run, fmu_dir, coupling, limits, progress, engine, stream=out / "results.csv", stop_on_ground=stop_on_ground
    )
    metrics = run_metrics(run, results)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    figures = (
        scenario_figures(run.scenario, {run.law or run.label: results}, out, figure_note(run)) if run.scenario else []
    )
    end = "completed" if results.completed else f"stopped: {results.stop_reason}"
    parts = [f"{run.label}: {end}; t_end = {results.time[-1]:g} s; wall {results.wall_time_s:.2f} s"]
    for key in ("L2_error", "Linf_error", "bound_ratio_max"):
        if metrics.get(key) is not None:
            parts.append(f"{key} = {metrics[key]:.4g}")
    if stale_note(record):
        parts.append(stale_note(record))
    parts.append(f"results in {out}/ ({len(figures)} figures)")
    return "; ".join(parts), results
