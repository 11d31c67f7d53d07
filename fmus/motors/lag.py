"""Motor model between the allocator and the plant: thrust saturation, rate limit and first-order lag.

Pure maths, no FMI. For each propeller pair, the realized thrust ``T`` follows the command ``c``
held over each communication step ``[t_k, t_k + h]`` (zero-order hold, as the master delivers it)::

    c_sat = min(max(c, T_min), T_max)                          (saturation)
    dT/dt = min(max((c_sat - T) / tau, -rate), rate)           (lag with time constant tau, rate limit)
    tau = 0: T moves towards c_sat at the rate limit and stays there (jumps if the rate is unlimited)

Solved exactly over the step (:func:`lag_step`): while ``|c_sat - T| > rate tau`` the thrust moves
linearly at ``+-rate``; from then on it is the exponential ``c_sat - (c_sat - T_s) exp(-(t - t_s) / tau)``.
``T`` moves monotonically towards ``c_sat``, so it stays in ``[T_min, T_max]``.

The output at ``t_k`` (parameter ``output``):

- ``"step-mean"`` (default): the mean thrust over the step that starts at ``t_k``,
  ``(1/h) int_{t_k}^{t_k + h} T dt``, with the command ``c_k`` of ``t_k`` acting through the lag:
  the plant, which holds its input over the step, receives the exact impulse of the thrust. It
  depends on ``c_k`` (direct feedthrough) and reduces to ``c_sat`` when ``tau = 0`` with no rate
  limit. The step length is that of the previous step (the master's fixed step); at ``t_0`` the
  output is ``c_sat`` whatever the step.
- ``"state"``: the thrust ``T(t_k)`` itself (the right limit ``T(t_k+)``, which is ``c_sat(t_k)``
  when ``tau = 0`` with no rate limit): a sampled lag whose output reacts to ``c_k`` one step later.

At ``t_0`` the motors are in equilibrium with the first command: ``T(t_0) = c_sat(t_0)``.
With the defaults (``tau = 0``, no limits) the output is the command, bit for bit.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

#: Value of T_max, -T_min and rate meaning "no limit" (the largest double; FMI has no infinite start values).
UNLIMITED = sys.float_info.max

STEP_MEAN = "step-mean"
STATE = "state"
OUTPUTS = (STEP_MEAN, STATE)


@dataclass(frozen=True)
class MotorSpec:
    """Lag time constant [s], thrust range [N], rate limit [N/s] and output definition of each propeller pair."""

    tau: float = 0.0
    T_min: float = -UNLIMITED
    T_max: float = UNLIMITED
    T_dot_max: float = UNLIMITED
    output: str = STEP_MEAN

    def __post_init__(self) -> None:
        if not self.tau >= 0.0:
            raise ValueError(f"tau = {self.tau!r} must be >= 0")
        if not self.T_min <= self.T_max:
            raise ValueError(f"T_min = {self.T_min!r} must not exceed T_max = {self.T_max!r}")
        if not self.T_dot_max > 0.0:
            raise ValueError(f"T_dot_max = {self.T_dot_max!r} must be > 0")
        if self.output not in OUTPUTS:
            raise ValueError(f"output = {self.output!r} is not one of {OUTPUTS}")


def saturate(c: float, T_min: float, T_max: float) -> float:
    """The command limited to ``[T_min, T_max]`` (``c`` itself, bit for bit, inside the range)."""
    return T_min if c < T_min else T_max if c > T_max else c


def lag_step(T0: float, c: float, tau: float, rate: float, h: float) -> tuple[float, float]:
    """``(T(h), mean of T over [0, h])`` from ``T(0) = T0`` with the (saturated) command ``c`` held.

    ``rate`` is the rate limit [N/s] (``math.inf``: none), ``tau`` the time constant [s] (0: no lag).
    """
    e0 = c - T0
    if e0 == 0.0 or (tau == 0.0 and rate == math.inf):  # at the command, or no dynamics at all
        return c, c
    s = math.copysign(1.0, e0)
    linear = rate * tau if tau > 0.0 else 0.0  # |c - T| above which the rate limit binds
    t1 = (abs(e0) - linear) / rate if abs(e0) > linear else 0.0  # end of the rate-limited part (0 if rate = inf)
    if t1 >= h:  # rate-limited over the whole step
        return T0 + s * rate * h, T0 + 0.5 * s * rate * h
    if t1 == 0.0:  # no rate-limited part
        if tau == 0.0:
            return c, c
        decay = math.expm1(-h / tau)  # exp(-h / tau) - 1
        return c - e0 * (1.0 + decay), c + e0 * (tau / h) * decay
    # rate-limited over [0, t1], then exponential (or at the command, if tau = 0) over [t1, h]
    h2 = h - t1
    area = T0 * t1 + 0.5 * s * rate * t1 * t1
    if tau == 0.0:
        return c, (area + c * h2) / h
    es = s * rate * tau  # c - T(t1)
    decay = math.expm1(-h2 / tau)
    return c - es * (1.0 + decay), (area + c * h2 + es * tau * decay) / h


class Motor:
    """One propeller pair: the realized thrust and its output at the communication points."""

    def __init__(self, spec: MotorSpec) -> None:
        self.spec = spec
        self._rate = math.inf if spec.T_dot_max >= UNLIMITED else spec.T_dot_max
        self.T: float | None = None  # T(t_k); None until the first step (T(t_0) = c_sat(t_0))
        self.h: float | None = None  # length of the previous step

    def output(self, c: float) -> float:
        """The output at the current point ``t_k`` for the command ``c`` of ``t_k``."""
        sp = self.spec
        c_sat = saturate(c, sp.T_min, sp.T_max)
        if self.T is None:
            return c_sat
        if sp.output == STATE:
            if sp.tau == 0.0 and self._rate == math.inf:
                return c_sat
            return self.T
        return lag_step(self.T, c_sat, sp.tau, self._rate, self.h)[1]  # type: ignore[arg-type]

    def step(self, c: float, h: float) -> None:
        """Move ``T`` from ``t_k`` to ``t_k + h`` with the command ``c`` held."""
        sp = self.spec
        c_sat = saturate(c, sp.T_min, sp.T_max)
        T0 = c_sat if self.T is None else self.T
        self.T = lag_step(T0, c_sat, sp.tau, self._rate, h)[0]
        self.h = h
