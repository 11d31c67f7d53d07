"""pythonfmu adapter of the thrust allocator: a thin map of FMI onto :mod:`.allocation`."""

from __future__ import annotations

import operator

from ..common.slave import PortSlave
from .allocation import allocate
from .ports import INPUTS, PORTS

_INPUTS = operator.itemgetter(*(p.name for p in INPUTS))  # F_X, F_Z, M_y, theta_cmd, theta: allocate()'s order


class ThrustAllocator(PortSlave):
    """Thrust realization (62)-(64); stateless, direct feedthrough from every input."""

    description = "Quad-biplane thrust realization (62)-(64), Marshall, Carter, L'Afflitto"
    PORTS = PORTS

    def setup(self) -> None:
        v = self.values
        self.l = float(v["l"])  # type: ignore[arg-type]
        self.theta_max = float(v["theta_max"])  # type: ignore[arg-type]
        self.large_error_thrust = str(v["large_error_thrust"])

    def model_state(self) -> None:
        return None  # stateless: every attribute is built from the parameters

    def evaluate(self) -> None:
        v = self.values
        t_u, t_l, t_hat, case = allocate(*_INPUTS(v), self.l, self.theta_max, self.large_error_thrust)
        v["T_upper"], v["T_lower"], v["T_hat"], v["case_63"] = t_u, t_l, t_hat, float(case)
