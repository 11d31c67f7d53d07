"""pythonfmu adapter of the sensors: a thin map of FMI onto :mod:`.measurement`."""

from __future__ import annotations

from ..common.slave import PortSlave
from .measurement import CHANNELS, SensorModel, SensorSpec
from .ports import INPUT_NAMES, PORTS


class Sensors(PortSlave):
    """Bias, white noise and delay on the plant's outputs; identity by default, direct feedthrough per channel."""

    description = "Sensors between the plant and the controller: bias, seeded Gaussian noise, delay of whole steps"
    PORTS = PORTS

    def setup(self) -> None:
        v = self.values
        spec = SensorSpec(
            sigma=tuple(float(v[f"noise_{c}"]) for c in CHANNELS),  # type: ignore[arg-type]
            bias=tuple(float(v[f"bias_{c}"]) for c in CHANNELS),  # type: ignore[arg-type]
            delay_steps=int(v["delay_steps"]),  # type: ignore[arg-type]
            seed=int(v["seed"]),  # type: ignore[arg-type]
        )
        self.model = SensorModel(spec)

    def _true(self) -> tuple[float, ...]:
        v = self.values
        return tuple(v[name] for name in INPUT_NAMES)  # type: ignore[misc]

    def evaluate(self) -> None:
        v = self.values
        for name, value in zip(CHANNELS, self.model.output(self._true()), strict=True):
            v[name] = value

    def advance(self, t: float, h: float) -> None:
        self.model.step(self._true())
