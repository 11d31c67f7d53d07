"""pythonfmu adapter of the plant: a thin map of FMI onto :class:`.core.PlantCore` (built by :mod:`.dynamics`)."""

from __future__ import annotations

import operator

import numpy as np

from ..common.slave import PortSlave
from .dynamics import PlantParameters, core
from .ports import INITIAL, INPUTS, OUTPUTS, PHYSICAL, PORTS

_INPUTS = operator.itemgetter(*(p.name for p in INPUTS if p.kind == "Real"))  # the core's input layout
_OUTPUT_NAMES = tuple(p.name for p in OUTPUTS if p.kind == "Real")  # the core's output layout


class QuadBiplane(PortSlave):
    """Longitudinal dynamics of the quad-biplane tail-sitter, eqs (42)-(53); no direct feedthrough."""

    description = "Quad-biplane tail-sitter longitudinal dynamics (42)-(53), Marshall, Carter, L'Afflitto"
    PORTS = PORTS

    def setup(self) -> None:
        v = self.values
        params = PlantParameters(**{name: float(v[name]) for name in PHYSICAL})  # type: ignore[arg-type]
        state = [float(v[name]) for name in INITIAL]  # type: ignore[arg-type]
        direct = v["actuation"] == "direct-forces"  # diagnostic: commanded forces applied as given
        # The wind of the last step (before the first: the inputs at initialization) is held in the core: the
        # diagnostic outputs use it, so that no output depends on the current input (no direct feedthrough).
        wind = (float(v["w_x"]), float(v["w_z"]))  # type: ignore[arg-type]
        self.core = core.PlantCore(params.constants, float(v["h_max"]), direct, state, wind)  # type: ignore[arg-type]
        self.inp = np.zeros(len(core.INPUTS))
        self.out = np.zeros(len(core.OUTPUTS))
        self.core.bind(self.inp, self.out)

    def evaluate(self) -> None:
        self.core.bound_outputs()
        self.values.update(zip(_OUTPUT_NAMES, self.out.tolist(), strict=True))

    def advance(self, t: float, h: float) -> None:
        self.inp[:] = _INPUTS(self.values)
        self.core.bound_advance(h)

    def model_state(self) -> list[float]:
        return self.core.get_state()  # [x, z, vx, vz, theta, q, w_x, w_z]

    def set_model_state(self, state: object) -> None:
        self.core.set_state(state)
