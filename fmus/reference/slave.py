"""pythonfmu adapter of the reference trajectory: a thin map of FMI onto :class:`.core.ReferenceCore`."""

from __future__ import annotations

import numpy as np

from ..common.slave import PortSlave
from .ports import OUTPUTS, PORTS
from .trajectories import core, reference_core

_OUTPUT_NAMES = tuple(p.name for p in OUTPUTS if p.kind == "Real")  # x_user ... az_user: the core's layout


class Reference(PortSlave):
    """User-defined reference trajectory (65), (67) or a CSV table (trajectory = 'csv', trajectory_file); outputs are
    functions of time only."""

    description = "Reference trajectories (65) and (67) of Marshall, Carter, L'Afflitto, or a CSV table"
    PORTS = PORTS

    def setup(self) -> None:
        search = [self.resources] if self.resources else []
        values = self.values
        self.core = reference_core(str(values["trajectory"]), str(values["trajectory_file"]), search)
        self.out = np.zeros(len(core.OUTPUTS))
        self.core.bind(self.out)
        self.time = self.start_time

    def evaluate(self) -> None:
        self.core.bound_outputs(self.time)
        self.values.update(zip(_OUTPUT_NAMES, self.out.tolist(), strict=True))

    def advance(self, t: float, h: float) -> None:
        self.time = t + h

    def model_state(self) -> float:
        return self.time

    def set_model_state(self, state: object) -> None:
        self.time = float(state)  # type: ignore[arg-type]
