"""pythonfmu adapter of the motors: a thin map of FMI onto :mod:`.lag`."""

from __future__ import annotations

from ..common.slave import PortSlave
from .lag import Motor, MotorSpec
from .ports import PAIRS, PORTS


class Motors(PortSlave):
    """Saturation, rate limit and first-order lag of both propeller pairs; identity by default."""

    description = "Motors between the allocator and the plant: thrust saturation, rate limit, first-order lag"
    PORTS = PORTS

    def setup(self) -> None:
        v = self.values
        spec = MotorSpec(
            tau=float(v["tau"]),  # type: ignore[arg-type]
            T_min=float(v["T_min"]),  # type: ignore[arg-type]
            T_max=float(v["T_max"]),  # type: ignore[arg-type]
            T_dot_max=float(v["T_dot_max"]),  # type: ignore[arg-type]
            output=str(v["output"]),
        )
        self.motors = tuple(Motor(spec) for _ in PAIRS)

    def evaluate(self) -> None:
        v = self.values
        for name, motor in zip(PAIRS, self.motors, strict=True):
            v[name] = motor.output(float(v[f"{name}_cmd"]))  # type: ignore[arg-type]

    def advance(self, t: float, h: float) -> None:
        v = self.values
        for name, motor in zip(PAIRS, self.motors, strict=True):
            motor.step(float(v[f"{name}_cmd"]), h)  # type: ignore[arg-type]
