"""pythonfmu adapter of the PD controller: a thin map of FMI onto :mod:`.pd`."""

from __future__ import annotations

import operator

from ..common.slave import PortSlave
from .pd import PDGains, PDOutputs, pd_control
from .ports import GAIN_NAMES, PORTS

_PLANT = operator.itemgetter("x", "z", "vx", "vz", "theta", "q")
_REFERENCE = operator.itemgetter("x_user", "z_user", "vx_user", "vz_user", "ax_user", "az_user")


class PDController(PortSlave):
    """Plain PD position and attitude controller with the ports of MRACController; stateless, direct feedthrough."""

    description = "Plain PD position and attitude controller of the quad-biplane (the MRAC controller's ports)"
    PORTS = PORTS

    def setup(self) -> None:
        self.gains = PDGains(**{name: float(self.values[name]) for name in GAIN_NAMES})  # type: ignore[arg-type]

    def evaluate(self) -> None:
        v = self.values
        out = pd_control(_PLANT(v), _REFERENCE(v), self.gains)
        v.update(zip(PDOutputs._fields, out, strict=True))
