"""Fixed-step integration of an ODE over one communication step."""

from __future__ import annotations

import math
from collections.abc import Callable
from itertools import repeat
from operator import add, mul

import numpy as np

Derivative = Callable[[float, np.ndarray], np.ndarray]


def substeps(h: float, h_max: float) -> int:
    """Number of equal substeps of at most ``h_max`` that cover a step ``h`` (at least 1)."""
    if h_max <= 0.0:
        raise ValueError(f"maximum internal step h_max = {h_max!r} must be > 0")
    return max(1, math.ceil(h / h_max - 1e-9))


class FloatDerivative:
    """A right-hand side given on floats, ``floats(t, x_1, ..., x_n) -> (dx_1, ..., dx_n)``.

    Called as ``f(t, x)`` it returns an array, like any :data:`Derivative`; :func:`rk4` integrates it on
    Python floats instead of small arrays (the same arithmetic entry by entry, so the same numbers to the
    bit, without the cost of a dozen tiny numpy operations per stage).
    """

    def __init__(self, floats: Callable[..., tuple[float, ...]]) -> None:
        self.floats = floats

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        return np.array(self.floats(t, *(float(v) for v in x)))


def _rk4_floats(f: Callable[..., tuple[float, ...]], t: float, x: list[float], n: int, dt: float) -> np.ndarray:
    """:func:`rk4`'s loop on floats: x + (dt/2) k1, ..., x + (dt/6) (k1 + 2 k2 + 2 k3 + k4), entry by entry."""
    half, sixth = 0.5 * dt, dt / 6.0
    halves, fulls = repeat(half), repeat(dt)
    for i in range(n):
        ti = t + i * dt
        k1 = f(ti, *x)
        k2 = f(ti + half, *map(add, x, map(mul, halves, k1)))
        k3 = f(ti + half, *map(add, x, map(mul, halves, k2)))
        k4 = f(ti + dt, *map(add, x, map(mul, fulls, k3)))
        x = [a + sixth * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True)]
    return np.array(x)


def rk4(f: Derivative, t: float, x: np.ndarray, h: float, h_max: float) -> np.ndarray:
    """Integrate ``x' = f(t, x)`` from ``t`` to ``t + h`` with classical Runge-Kutta 4.

    The step is split into ``substeps(h, h_max)`` equal substeps, so the result
    does not depend on how a host chooses its communication step beyond the
    RK4 truncation error of substeps no larger than ``h_max``. A
    :class:`FloatDerivative` is integrated on floats (same numbers, faster).
    """
    n = substeps(h, h_max)
    dt = h / n
    if type(f) is FloatDerivative:
        return _rk4_floats(f.floats, t, np.asarray(x, dtype=float).tolist(), n, dt)
    x = np.asarray(x, dtype=float)
    for i in range(n):
        ti = t + i * dt
        k1 = f(ti, x)
        k2 = f(ti + 0.5 * dt, x + 0.5 * dt * k1)
        k3 = f(ti + 0.5 * dt, x + 0.5 * dt * k2)
        k4 = f(ti + dt, x + dt * k3)
        x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
