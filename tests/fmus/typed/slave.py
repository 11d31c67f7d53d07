"""The ``Typed`` test FMU: values of every FMI 2.0 type through the project's adapter, and injected failures.

From ``fail_at`` on, ``fail`` makes one call fail as a real model's would: ``doStep`` refuses the step,
``getReal`` cannot compute its outputs, ``setReal`` refuses an input, ``nan`` makes ``y`` non-finite. Each
logs its reason at error level (the status shim then returns fmi2Error; in process, the kernel sees the same).
"""

from __future__ import annotations

from pythonfmu.enums import Fmi2Status

from ..common.slave import PortSlave
from .ports import PORTS


class Typed(PortSlave):
    """An input and an output of every type; y = k u + t."""

    description = "Test model: every FMI 2.0 variable type, and failures on demand"
    PORTS = PORTS
    time = 0.0  # before setup (outputs read in initialization mode)
    count = 0

    def setup(self) -> None:
        self.time = self.start_time
        self.count = 0

    def _failing(self, call: str) -> bool:
        v = self.values
        if v["fail"] == call and self.time >= float(v["fail_at"]):  # type: ignore[arg-type]
            self.log(f"Typed: {call} fails at t = {self.time:g} s (fail = {call!r})", Fmi2Status.error)
            return True
        return False

    def evaluate(self) -> None:
        v = self.values
        nan = v["fail"] == "nan" and self.time >= float(v["fail_at"])  # type: ignore[arg-type]
        v["y"] = float("nan") if nan else float(v["k"]) * float(v["u"]) + self.time  # type: ignore[arg-type]
        v["clock"] = self.time
        v["count"] = self.count
        v["n_out"] = 2 * int(v["n_in"])  # type: ignore[arg-type]
        v["even"] = self.count % 2 == 0
        v["b_out"] = not bool(v["b_in"])
        v["label"] = f"{v['s_in']}:{self.count}"
        v["mode_out"] = int(v["mode_in"]) if int(v["mode_in"]) > 1 else int(v["mode"])  # type: ignore[arg-type]

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failing("doStep"):
            return False
        return super().do_step(current_time, step_size)

    def advance(self, t: float, h: float) -> None:
        self.time = t + h
        self.count += 1

    def get_real(self, vrs: list[int]) -> list[float]:
        if self._failing("getReal"):
            return [0.0] * len(vrs)
        return super().get_real(vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if self._failing("setReal"):
            return
        super().set_real(vrs, values)
