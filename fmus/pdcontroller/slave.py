"""pythonfmu adapter of the PD controller: a thin map of FMI onto :mod:`.pd`."""

from __future__ import annotations

import operator

from ..common.controller_ports import PLANT_STATE, REFERENCE_SIGNALS
from ..common.slave import PortSlave
from .pd import PDGains, PDOutputs, pd_control
from .ports import GAIN_NAMES, PORTS

_PLANT = operator.itemgetter(*PLANT_STATE)
_REFERENCE = operator.itemgetter(*REFERENCE_SIGNALS)


class PDController(PortSlave):
    """Plain PD position and attitude controller with the ports of MRACController; stateless, direct feedthrough."""

    description = "Plain PD position and attitude controller of the quad-biplane (the MRAC controller's ports)"
    PORTS = PORTS

    def setup(self) -> None:
        self.gains = PDGains(**{name: float(self.values[name]) for name in GAIN_NAMES})  # type: ignore[arg-type]

    def model_state(self) -> None:
        return None  # stateless: every attribute is built from the parameters

    def evaluate(self) -> None:
        v = self.values
        out = pd_control(_PLANT(v), _REFERENCE(v), self.gains)
        v.update(zip(PDOutputs._fields, out, strict=True))
