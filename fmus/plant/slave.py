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
        #: The wind of the last step (before the first: the inputs at initialization). The diagnostic
        #: outputs use it, so that no output depends on the current input (no direct feedthrough).
        self.wind = (float(v["w_x"]), float(v["w_z"]))  # type: ignore[arg-type]

    def evaluate(self) -> None:
        v = self.values
        v.update(zip(STATE_NAMES, self.state.tolist(), strict=True))
        v.update(zip(Aero._fields, aero(self.state, self.params, self.wind), strict=True))

    def advance(self, t: float, h: float) -> None:
        v = self.values
        self.wind = w = (float(v["w_x"]), float(v["w_z"]))  # type: ignore[arg-type]
        if self.direct:  # diagnostic: commanded forces applied as given (see the actuation parameter)
            forces = (float(v["F_X"]), float(v["F_Z"]), float(v["M_y"]))  # type: ignore[arg-type]
            self.state = step_forces(self.state, *forces, self.params, h, self.h_max, w)
            return
        self.state = step(self.state, float(v["T_upper"]), float(v["T_lower"]), self.params, h, self.h_max, w)  # type: ignore[arg-type]

    def model_state(self) -> list[float]:
        return [*self.state.tolist(), *self.wind]

    def set_model_state(self, state: object) -> None:
        *x, w_x, w_z = state  # type: ignore[misc]
        self.state = np.array(x, dtype=float)
        self.wind = (float(w_x), float(w_z))
