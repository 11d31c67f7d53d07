"""pythonfmu adapter of the PD controller: a thin map of FMI onto :mod:`.pd`."""

from __future__ import annotations

from ..common.controller_ports import PLANT_STATE as _PLANT
from ..common.controller_ports import REFERENCE_SIGNALS as _REFERENCE
from ..common.slave import PortSlave
from .pd import PDGains, pd_control
from .ports import GAIN_NAMES, OUTPUTS, PORTS

_OUTPUTS = tuple(p.name for p in OUTPUTS)  # the fields of PDOutputs, in port order


class PDController(PortSlave):
    """Plain PD position and attitude controller with the ports of MRACController; stateless, direct feedthrough."""

    description = "Plain PD position and attitude controller of the quad-biplane (the MRAC controller's ports)"
    PORTS = PORTS

    def setup(self) -> None:
        self.gains = PDGains(**{name: float(self.values[name]) for name in GAIN_NAMES})  # type: ignore[arg-type]

    def evaluate(self) -> None:
        v = self.values
        plant = tuple(float(v[n]) for n in _PLANT)  # type: ignore[arg-type]
        reference = tuple(float(v[n]) for n in _REFERENCE)  # type: ignore[arg-type]
        out = pd_control(plant, reference, self.gains)  # type: ignore[arg-type]
        for name in _OUTPUTS:
            v[name] = getattr(out, name)
