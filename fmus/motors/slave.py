"""pythonfmu adapter of the motors: a thin map of FMI onto :mod:`.lag`."""

from __future__ import annotations

from pythonfmu.enums import Fmi2Status

from ..common.slave import PortSlave
from .lag import STEP_MEAN, Motor, MotorSpec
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
        self._step_warned = False

    def evaluate(self) -> None:
        v = self.values
        for name, motor in zip(PAIRS, self.motors, strict=True):
            v[name] = motor.output(float(v[f"{name}_cmd"]))  # type: ignore[arg-type]

    def advance(self, t: float, h: float) -> None:
        v = self.values
        used = self.motors[0].h  # the step length the 'step-mean' output of t was computed for
        changed = used is not None and abs(h - used) > 1e-9 * used  # hosts' clocks vary h by ulps (libcosim: ns)
        if self.motors[0].spec.output == STEP_MEAN and changed and not self._step_warned:
            self._step_warned = True  # once per instance: the flag canHandleVariableCommunicationStepSize is false
            self.log(
                f"Motors: t = {t:g} s: a step of {h:g} s after one of {used:g} s: output = 'step-mean' gave the mean "
                f"over {used:g} s (it needs a fixed communication step); output = 'state' is exact for any step",
                Fmi2Status.warning,
            )
        for name, motor in zip(PAIRS, self.motors, strict=True):
            motor.step(float(v[f"{name}_cmd"]), h)  # type: ignore[arg-type]
