"""The benchmark's cases: what each one runs, on the same system, FMUs, step and horizon.

One zero-argument callable per case (:func:`case_runners`), shared by the suite (:mod:`.suite`, in process) and
by the child of an isolated run (:mod:`.isolate`), so that neither imports the other.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..core.master import simulate
from ..core.system import System
from ..interop import engines
from ..loop.inprocess import InProcessMaster
from . import peers
from .floor import run_bare, run_floor
from .peers import Outcome, outcome

PEERS = ("fmpy.ssp", "libcosim", "ecos")
CASES = ("bare", "floor", "inprocess", "master-gs", "master-jacobi", *PEERS)
COUPLING = {"master-gs": "gauss-seidel", "master-jacobi": "jacobi"}
WHAT = {
    "bare": "the floor's units stepped by a hand-written loop: the models' own code, no kernel, no FMI",
    "floor": "the models' own code as kernel units (Gauss-Seidel, no adapter, no FMI)",
    "inprocess": "the FMUs' slave classes on the kernel, in process (Gauss-Seidel, no FMI)",
    "master-gs": "cosim.core.master on the FMUs, Gauss-Seidel",
    "master-jacobi": "cosim.core.master on the FMUs, Jacobi (propagated initial inputs)",
    "fmpy.ssp": "fmpy.ssp.simulate_ssp on the SSP (Jacobi, every connected input 0.0 at the first step)",
    "libcosim": "libcosimpy on the SSP: simulate_until, time-series observer on every output (Jacobi)",
    "ecos": "ecospy on the SSP: step(n), CSV writer on every output (Jacobi)",
}


def case_runners(system: System, fmu_dir: Path, ssp: Path, stop: float, h: float, tmp: Path) -> dict[str, Callable]:
    """One zero-argument callable per case, returning its :class:`Outcome`."""

    def inprocess() -> Outcome:
        with InProcessMaster(system) as kernel:
            return outcome(kernel.run(stop, h))

    return {
        "bare": lambda: outcome(run_bare(system, stop, h)),
        "floor": lambda: outcome(run_floor(system, stop, h)),
        "inprocess": inprocess,
        "master-gs": lambda: outcome(simulate(system, fmu_dir, stop, h, coupling="gauss-seidel")),
        "master-jacobi": lambda: outcome(simulate(system, fmu_dir, stop, h, coupling="jacobi")),
        "fmpy.ssp": lambda: outcome(engines.run_fmpy(ssp, stop, h)),
        "libcosim": lambda: peers.libcosim(ssp, stop, h),
        "ecos": lambda: peers.ecos(ssp, stop, h, tmp / "ecos.csv"),
    }
