"""The wind the vehicle flies in: steady wind + 1-cosine gust + Dryden turbulence. Pure maths, no FMI.

Inertial frame of the plant (X forward, Z down): ``w_z > 0`` blows downwards. The Dryden u
component is taken along X (horizontal; in the low-altitude model u lies along the mean wind, which
in this longitudinal model can only be along +-X, and the sign of a zero-mean Gaussian component is
immaterial), the w component along Z (down, as the body w axis of MIL-F-8785C)::

    w_x(t_k) = steady_x + gust_x(t_k) + u_g(t_k)
    w_z(t_k) = steady_z + gust_z(t_k) + w_g(t_k)

The turbulence filters depend on the airspeed through ``T = L / V``; ``V`` is a parameter (the
nominal airspeed), floored at ``V_min`` for hover: ``V_turb = max(V, V_min)``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..common.seeded import WIND, NormalStream
from .dryden import DrydenScales, DrydenTurbulence, low_altitude_scales
from .gust import RAMP, gust_velocity


@dataclass(frozen=True)
class WindSpec:
    """Parameters of the wind (SI units; see the FMU's README for their ranges and defaults)."""

    steady_x: float = 0.0
    steady_z: float = 0.0
    gust_amplitude: float = 0.0
    gust_direction: float = 0.0
    gust_start: float = 0.0
    gust_duration: float = 1.0
    gust_shape: str = RAMP
    W20: float = 0.0
    altitude: float = 2.0
    V: float = 5.0
    V_min: float = 1.0
    seed: int = 0

    @property
    def V_turb(self) -> float:
        """Airspeed the turbulence is flown through at [m/s]: ``max(V, V_min)``."""
        return max(self.V, self.V_min)


@dataclass(frozen=True)
class WindSample:
    """The wind at one communication point [m/s], with its turbulence part."""

    w_x: float
    w_z: float
    u_g: float
    w_g: float


class WindField:
    """Steady wind, gust and turbulence sampled at the communication points.

    ``sample(t)`` is the wind at the current communication point ``t``; ``step(h)`` moves the
    turbulence to the next one. Without turbulence (``W20 = 0``) nothing is drawn.
    """

    def __init__(self, spec: WindSpec) -> None:
        if not spec.V_min > 0.0:
            raise ValueError(f"V_min = {spec.V_min!r} must be > 0")
        self.spec = spec
        self.scales: DrydenScales = low_altitude_scales(spec.altitude, spec.W20)
        self.turbulence = (
            DrydenTurbulence(self.scales, spec.V_turb, NormalStream(spec.seed, WIND)) if spec.W20 > 0.0 else None
        )

    def sample(self, t: float) -> WindSample:
        """The wind at the communication point ``t`` [s]."""
        s = self.spec
        g_x, g_z = gust_velocity(t, s.gust_amplitude, s.gust_direction, s.gust_start, s.gust_duration, s.gust_shape)
        u_g, w_g = self.turbulence.value() if self.turbulence is not None else (0.0, 0.0)
        return WindSample(s.steady_x + g_x + u_g, s.steady_z + g_z + w_g, u_g, w_g)

    def step(self, h: float) -> None:
        """Advance the turbulence by one communication step ``h`` [s]."""
        if self.turbulence is not None:
            self.turbulence.step(h)
