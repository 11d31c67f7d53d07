"""The discrete "1-cosine" gust of MIL-F-8785C (1980) sec. 3.7. Pure maths, no FMI.

MIL-F-8785C gives the gust in the distance ``x`` flown into it, with the gust length ``d_m``
and amplitude ``v_m``::

    v(x) = 0                                  x < 0
         = (v_m / 2) (1 - cos(pi x / d_m))    0 <= x <= d_m
         = v_m                                x > d_m

Here it is written in time, with the build-up time ``t_m`` (a gust of length ``d_m`` flown
through at airspeed ``V`` has ``t_m = d_m / V``) and the start time ``t_0``:

- ``"ramp"``: the MIL-F-8785C shape above, ``x = t - t_0``, ``d_m = t_m``: builds up over ``t_m`` and holds.
- ``"pulse"``: the full 1-cosine, ``(v_m / 2) (1 - cos(pi (t - t_0) / t_m))`` on ``[t_0, t_0 + 2 t_m]``
  and 0 outside: up to ``v_m`` at ``t_0 + t_m`` and back to 0 (the shape of CS-25.341 with gust
  gradient ``t_m``).

Both are continuous with a continuous first derivative (zero at the ends).
"""

from __future__ import annotations

import math

RAMP = "ramp"
PULSE = "pulse"
SHAPES = (RAMP, PULSE)


def one_minus_cosine(t: float, start: float, duration: float, shape: str = RAMP) -> float:
    """Unit gust (0 to 1) at time ``t`` [s] for a gust starting at ``start`` with build-up time ``duration``."""
    if shape not in SHAPES:
        raise ValueError(f"gust shape {shape!r} is not one of {SHAPES}")
    if not duration > 0.0:
        raise ValueError(f"gust duration = {duration!r} must be > 0")
    tau = t - start
    if tau < 0.0:
        return 0.0
    if tau > duration and shape == RAMP:
        return 1.0
    if tau > 2.0 * duration:  # pulse only
        return 0.0
    return 0.5 * (1.0 - math.cos(math.pi * tau / duration))


def gust_velocity(
    t: float, amplitude: float, direction: float, start: float, duration: float, shape: str = RAMP
) -> tuple[float, float]:
    """Gust wind ``(w_x, w_z)`` [m/s] in the inertial frame (Z down) at time ``t``.

    Args:
        amplitude: ``v_m`` [m/s], >= 0.
        direction: Angle of the gust's velocity from +X towards +Z [rad]: 0 blows along +X, pi/2
            downwards, -pi/2 upwards.
        start, duration, shape: See :func:`one_minus_cosine`.
    """
    g = amplitude * one_minus_cosine(t, start, duration, shape)
    return g * math.cos(direction), g * math.sin(direction)
