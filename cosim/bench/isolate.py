"""One timed run per child process, so that every case of the benchmark starts from the same process state.

In one process the cases leave traces in each other: libcosim and ecos load their own copies of the FMUs'
binaries, pythonfmu adds each instance's resources to ``sys.path`` and keeps them. Measured here (2026-12-16,
two trials of 3 runs each way, 5 s of V.A at 5 ms): after one libcosim run in the same process the master's
step took 251 and 156 us longer than before it, the in-process engine's -24 and +98 us. A user runs one engine
per process, so the benchmark does too: :func:`isolated_runners` gives, per case, a callable that starts
``python -m cosim.bench.isolate`` for that case, which rebuilds the loop, times the one run as
:func:`cosim.bench.suite.time_cases` would (:func:`~cosim.bench.peers.timed`: end to end: load, instantiate,
initialize, step, record, free) and prints its :class:`~cosim.bench.peers.Outcome` as JSON, with the wall time
measured inside the child (the interpreter's start and the imports are not in it).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

from .. import runner
from .cases import case_runners
from .peers import Outcome, timed

#: The loops the benchmark times, by key: :func:`cosim.runner.prepare` arguments (stop time: the run's default).
LOOPS: dict[str, dict] = {
    "V.A": {"scenario": "state-tracking", "law": "mrac-pp"},
    "PD": {"system": "closed-loop", "controller": "PDController", "step": 0.005},
}
#: The PD loop's horizon when none is given (it has no scenario to take one from) [s].
PD_STOP = 50.0


def loop_run(key: str, stop_time: float | None = None) -> runner.Run:
    """The prepared run of one benchmark loop (:data:`LOOPS`)."""
    if key not in LOOPS:
        raise ValueError(f"loop {key!r} is not one of {', '.join(LOOPS)}")
    stop = stop_time if stop_time is not None or key != "PD" else PD_STOP
    return runner.prepare(**LOOPS[key], stop_time=stop)


def child_case(key: str, case: str, stop: float, fmu_dir: Path, ssp: Path, tmp: Path) -> dict:
    """In the child: one timed run of ``case`` on loop ``key``; its outcome and wall time."""
    run = loop_run(key, stop)
    runners = case_runners(run.system, fmu_dir, ssp, run.stop_time, run.step, tmp)
    return asdict(timed(runners[case]))


def isolated_runners(
    key: str, cases: tuple[str, ...], stop: float, fmu_dir: Path, ssp: Path, tmp: Path
) -> dict[str, Callable[[], Outcome]]:
    """Per case, a callable that times one run of it in a fresh child process (:func:`child_case`)."""

    def one(case: str) -> Outcome:
        cmd = [sys.executable, "-m", "cosim.bench.isolate", key, case, repr(stop), str(fmu_dir), str(ssp), str(tmp)]
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        lines = proc.stdout.strip().splitlines()
        if proc.returncode != 0 or not lines:
            tail = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
            return Outcome(False, 0.0, f"the child process failed: {tail[:200]}")
        return Outcome(**json.loads(lines[-1]))

    return {case: (lambda case=case: one(case)) for case in cases}


def main(argv: list[str] | None = None) -> int:
    """``python -m cosim.bench.isolate KEY CASE STOP FMU_DIR SSP TMP``: one timed run, its outcome as JSON."""
    key, case, stop, fmu_dir, ssp, tmp = list(sys.argv[1:] if argv is None else argv)
    print(json.dumps(child_case(key, case, float(stop), Path(fmu_dir), Path(ssp), Path(tmp))))
    return 0


if __name__ == "__main__":  # pragma: no cover - run as the child
    sys.exit(main())
