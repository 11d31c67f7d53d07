"""The FMI 2.0 co-simulation master: a :class:`~cosim.core.system.System` of FMU files on the kernel.

:class:`Master` unpacks each FMU, loads it with fmpy (:class:`~cosim.core.fmi.FmiStepper`) and runs the
system on :class:`~cosim.core.kernel.Kernel` (coupling, initialization, stop rules, failures, recording:
see there). It knows nothing of this project's FMUs: any FMI 2.0 co-simulation FMU with any of the five
variable types runs.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from .fmi import FmiStepper
from .kernel import COUPLINGS, INITIALIZATIONS, INTERRUPTED, JACOBI_SAMPLES, Kernel
from .results import Results
from .system import System, fmu_path

__all__ = ["COUPLINGS", "INITIALIZATIONS", "INTERRUPTED", "JACOBI_SAMPLES", "Master", "simulate"]


class Master(Kernel):
    """Load a :class:`System` of FMUs, initialize it and run it with a fixed communication step.

    FMU paths are relative to ``fmu_dir`` (or absolute). Options as for :class:`~cosim.core.kernel.Kernel`.
    """

    def __init__(
        self,
        system: System,
        fmu_dir: Path | str = "dist",
        coupling: str = "gauss-seidel",
        initialization: str = "propagate",
        jacobi_sample: str = "after-step",
    ) -> None:
        self.system = system
        self._tmp = Path(tempfile.mkdtemp(prefix="tailsitter_master_"))
        units: dict[str, FmiStepper] = {}
        try:
            for name, fmu in system.components.items():
                units[name] = FmiStepper(name, fmu_path(fmu, fmu_dir), self._tmp)
            super().__init__(units, system.connections, system.parameters, coupling, initialization, jacobi_sample)
        except BaseException:
            shutil.rmtree(self._tmp, ignore_errors=True)
            raise

    @property
    def components(self) -> dict[str, FmiStepper]:
        """The FMU instances by component name."""
        return self.units  # type: ignore[return-value]

    def close(self) -> None:
        """Terminate and free every FMU and remove the unpacked files."""
        super().close()
        shutil.rmtree(self._tmp, ignore_errors=True)


def simulate(
    system: System,
    fmu_dir: Path | str,
    stop_time: float,
    step: float,
    coupling: str = "gauss-seidel",
    initialization: str = "propagate",
    jacobi_sample: str = "after-step",
    **kwargs: object,
) -> Results:
    """Load, run and close a system in one call (options as for :class:`Master` and :meth:`Master.run`)."""
    with Master(system, fmu_dir, coupling, initialization, jacobi_sample) as master:
        return master.run(stop_time, step, **kwargs)  # type: ignore[arg-type]
