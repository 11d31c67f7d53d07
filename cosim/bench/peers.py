"""The peer engines the benchmark times on the exported SSP: libcosim and ecos, each in its own loop.

(fmpy.ssp runs through :func:`cosim.interop.engines.run_fmpy`.) Each returns how the run ended as an
:class:`Outcome`; neither reports a refused step, so a run counts as completed only if it reached the stop
time with every output finite.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..core.results import Results
from ..interop import engines


@dataclass
class Outcome:
    """How one timed run ended."""

    completed: bool
    t_end: float
    reason: str
    #: The stepping loop's own wall time, where the engine measures it (our kernel: after initialization,
    #: before the results are assembled); None for the peers, which are timed end to end only.
    loop_s: float | None = None
    #: The run's wall time end to end when measured elsewhere (a child process: :mod:`cosim.bench.isolate`).
    wall_s: float | None = None


def timed(run: Callable[[], Outcome]) -> Outcome:
    """One timed run: ``gc.collect()``, then ``run()`` end to end; an engine that raises is reported, not hidden.

    The wall time goes into the outcome's ``wall_s`` unless the run measured its own (a child process).
    """
    gc.collect()
    t0 = time.perf_counter()
    try:
        res = run()
    except Exception as exc:  # noqa: BLE001 - an engine that cannot run is reported, not hidden
        res = Outcome(False, 0.0, f"{type(exc).__name__}: {exc}")
    if res.wall_s is None:
        res.wall_s = time.perf_counter() - t0
    return res


def outcome(res: Results, start: float = 0.0) -> Outcome:
    t_end = float(res.time[-1]) if len(res.time) else start
    return Outcome(res.completed, t_end, res.stop_reason, res.wall_time_s)


def libcosim(path: Path, stop: float, h: float) -> Outcome:
    """libcosim's own loop over the whole horizon, every Real output in its buffered time-series observer.

    libcosim knows no Enumeration (it aborts the process on one in a parameter set): it runs a copy of the
    archive whose Enumerations are declared as the Integers they are (:func:`engines.integer_archive`).
    """
    with engines.integer_archive(path) as archive:
        return _libcosim(Path(archive), stop, h)


def _libcosim(path: Path, stop: float, h: float) -> Outcome:
    import math

    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    info = engines.read_ssp(path)
    n = int(round(stop / h))
    ex = CosimExecution.from_ssp_file(str(Path(path).resolve()), step_size=int(round(h * 1e9)))
    obs = CosimObserver.create_time_series(buffer_size=n + 2)
    ex.add_observer(obs)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = []
    for comp, outs in info.components.items():
        by_name = {v.name.decode(): v.reference for v in ex.slave_variables(index[comp])}
        for o in outs:
            refs.append((index[comp], by_name[o]))
            obs.start_time_series(index[comp], by_name[o], CosimVariableType.REAL)
    ok = ex.simulate_until(int(round(stop * 1e9)))
    t_end = ex.status().current_time * 1e-9
    last = [obs.time_series_real_samples(i, r, from_step=n, sample_count=1)[2] for i, r in refs]
    finite = all(v and math.isfinite(v[0]) for v in last)
    completed = ok and finite and abs(t_end - stop) < 1e-9
    return Outcome(completed, t_end, "completed" if completed else f"ok={ok}, finite={finite} at {t_end:g} s")


def ecos(path: Path, stop: float, h: float, csv: Path) -> Outcome:
    """ecos's own loop (n steps in one call), every Real output in its CSV writer (Enumerations as Integers)."""
    with engines.integer_archive(path) as archive:
        return _ecos(Path(archive), stop, h, csv)


def _ecos(path: Path, stop: float, h: float, csv: Path) -> Outcome:
    import math

    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.lib import EcosLib

    EcosLib.set_log_level("warn")
    info = engines.read_ssp(path)
    ids = [f"{c}::{o}" for c, outs in info.components.items() for o in outs]
    sim = EcosSimulation(step_size=h, ssp_path=str(Path(path).resolve()))
    try:
        sim.add_csv_writer(str(csv), identifiers=ids)
        if not sim.init(0.0, info.parameter_set):
            return Outcome(False, 0.0, "ecos failed to initialize")
        sim.step(int(round(stop / h)))
        t_end = sim.get_time()
        finite = all(math.isfinite(sim.get_real(i)) for i in ids)  # ecos ignores refused steps: check the values
        sim.terminate()
    finally:
        sim.free()
    completed = finite and abs(t_end - stop) < 1e-6
    return Outcome(completed, t_end, "completed" if completed else f"non-finite output at {t_end:g} s")
