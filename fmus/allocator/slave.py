"""pythonfmu adapter of the thrust allocator: a thin map of FMI onto :class:`.core.AllocatorCore`."""

from __future__ import annotations

import operator

import numpy as np

from ..common.slave import PortSlave
from .allocation import allocator, core
from .ports import INPUTS, OUTPUTS, PORTS

_INPUTS = operator.itemgetter(*(p.name for p in INPUTS if p.kind == "Real"))  # F_X, F_Z, M_y, theta_cmd, theta
_OUTPUT_NAMES = tuple(p.name for p in OUTPUTS if p.kind == "Real")  # T_upper, T_lower, T_hat, case_63


class ThrustAllocator(PortSlave):
    """Thrust realization (62)-(64); stateless, direct feedthrough from every input."""

    description = "Quad-biplane thrust realization (62)-(64), Marshall, Carter, L'Afflitto"
    PORTS = PORTS

    def setup(self) -> None:
        v = self.values
        self.core = allocator(float(v["l"]), float(v["theta_max"]), str(v["large_error_thrust"]))  # type: ignore[arg-type]
        self.inp = np.zeros(len(core.INPUTS))
        self.out = np.zeros(len(core.OUTPUTS))
        self.core.bind(self.inp, self.out)

    def model_state(self) -> None:
        return None  # stateless: every attribute is built from the parameters

    def evaluate(self) -> None:
        self.inp[:] = _INPUTS(self.values)
        self.core.bound_outputs()
        self.values.update(zip(_OUTPUT_NAMES, self.out.tolist(), strict=True))
