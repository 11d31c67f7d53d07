"""pythonfmu adapter of the wind: a thin map of FMI onto :mod:`.field`."""

from __future__ import annotations

from dataclasses import fields

from ..common.slave import PortSlave
from .field import WindField, WindSpec
from .ports import PORTS

_SPEC_NAMES = tuple(f.name for f in fields(WindSpec))


class Wind(PortSlave):
    """Steady wind, 1-cosine gust and Dryden turbulence; no inputs, outputs sampled at the communication points."""

    description = "Wind for the tail-sitter loop: steady, 1-cosine gust (MIL-F-8785C) and Dryden turbulence"
    PORTS = PORTS

    def setup(self) -> None:
        v = self.values
        spec = WindSpec(**{name: v[name] for name in _SPEC_NAMES})  # type: ignore[arg-type]
        self.field = WindField(spec)
        self.time = self.start_time
        s = self.field.scales
        v["sigma_u"], v["sigma_w"], v["L_u"], v["L_w"] = s.sigma_u, s.sigma_w, s.L_u, s.L_w

    def evaluate(self) -> None:
        w = self.field.sample(self.time)
        v = self.values
        v["w_x"], v["w_z"], v["u_g"], v["w_g"] = w.w_x, w.w_z, w.u_g, w.w_g

    def advance(self, t: float, h: float) -> None:
        self.field.step(h)
        self.time = t + h
