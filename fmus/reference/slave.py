"""pythonfmu adapter of the reference trajectory: a thin map of FMI onto :mod:`.trajectories`."""

from __future__ import annotations

from ..common.slave import PortSlave
from .ports import OUTPUTS, PORTS
from .trajectories import make_trajectory

_OUTPUT_NAMES = tuple(p.name for p in OUTPUTS)  # x_user, z_user, vx_user, vz_user, ax_user, az_user: Sample order


class Reference(PortSlave):
    """User-defined reference trajectory (65), (67) or a CSV table (trajectory = 'csv', trajectory_file); outputs are
    functions of time only."""

    description = "Reference trajectories (65) and (67) of Marshall, Carter, L'Afflitto, or a CSV table"
    PORTS = PORTS

    def setup(self) -> None:
        search = [self.resources] if self.resources else []
        values = self.values
        self.trajectory = make_trajectory(str(values["trajectory"]), str(values["trajectory_file"]), search)
        self.time = self.start_time

    def evaluate(self) -> None:
        self.values.update(zip(_OUTPUT_NAMES, map(float, self.trajectory(self.time)), strict=True))

    def advance(self, t: float, h: float) -> None:
        self.time = t + h

    def model_state(self) -> float:
        return self.time

    def set_model_state(self, state: object) -> None:
        self.time = float(state)  # type: ignore[arg-type]
