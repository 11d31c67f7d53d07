"""pythonfmu adapter of the plant: a thin map of FMI onto :mod:`.dynamics`."""

from __future__ import annotations

import numpy as np

from ..common.slave import PortSlave
from .dynamics import STATE_NAMES, Aero, PlantParameters, aero, initial_state, step, step_forces
from .ports import INITIAL, PHYSICAL, PORTS


class QuadBiplane(PortSlave):
    """Longitudinal dynamics of the quad-biplane tail-sitter, eqs (42)-(53); no direct feedthrough."""

    description = "Quad-biplane tail-sitter longitudinal dynamics (42)-(53), Marshall, Carter, L'Afflitto"
    PORTS = PORTS

    def setup(self) -> None:
        v = self.values
        self.params = PlantParameters(**{name: float(v[name]) for name in PHYSICAL})  # type: ignore[arg-type]
        self.h_max = float(v["h_max"])  # type: ignore[arg-type]
        self.state: np.ndarray = initial_state(*(float(v[name]) for name in INITIAL))  # type: ignore[arg-type]
        self.direct = v["actuation"] == "direct-forces"

    def evaluate(self) -> None:
        v = self.values
        v.update(zip(STATE_NAMES, self.state.tolist(), strict=True))
        v.update(zip(Aero._fields, aero(self.state, self.params), strict=True))

    def advance(self, t: float, h: float) -> None:
        v = self.values
        if self.direct:  # diagnostic: commanded forces applied as given (see the actuation parameter)
            forces = (float(v["F_X"]), float(v["F_Z"]), float(v["M_y"]))  # type: ignore[arg-type]
            self.state = step_forces(self.state, *forces, self.params, h, self.h_max)
            return
        self.state = step(self.state, float(v["T_upper"]), float(v["T_lower"]), self.params, h, self.h_max)  # type: ignore[arg-type]

    def model_state(self) -> list[float]:
        return self.state.tolist()

    def set_model_state(self, state: object) -> None:
        self.state = np.array(state, dtype=float)
