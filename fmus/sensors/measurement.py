"""Sensor model between the plant and the controller: bias, white Gaussian noise, a delay of whole steps.

Pure maths, no FMI. Each channel ``i`` (x, z, vx, vz, theta, q) is measured at the communication
points ``t_j`` and delivered ``d`` steps later::

    m_i(t_j) = y_i(t_j) + b_i + sigma_i n_i(j)          (the measurement taken at t_j)
    out_i(t_k) = m_i(t_{k-d})        for k >= d
               = m_i(t_0)            for k <  d          (the first measurement, until the delay line fills)

with ``y`` the true value (the input), ``b`` the bias, ``sigma`` the standard deviation of the noise
and ``n_i(j)`` independent standard normal numbers: six per communication point (in channel order),
drawn from the stream of ``seed`` whenever a channel has noise, so a channel's noise does not depend
on the noise of the others. The noise at ``t_k`` is drawn once: the output does not change when
the input is set again at the same point. With ``b = sigma = 0`` and ``d = 0`` the output is the
input, bit for bit (nothing is added).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from ..common.seeded import SENSORS, NormalStream

CHANNELS = ("x", "z", "vx", "vz", "theta", "q")

#: Longest delay accepted [communication steps].
DELAY_MAX = 100_000


@dataclass(frozen=True)
class SensorSpec:
    """Per-channel noise standard deviations and biases (in :data:`CHANNELS` order), delay and seed."""

    sigma: tuple[float, ...] = (0.0,) * len(CHANNELS)
    bias: tuple[float, ...] = (0.0,) * len(CHANNELS)
    delay_steps: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        n = len(CHANNELS)
        if len(self.sigma) != n or len(self.bias) != n:
            raise ValueError(f"sigma and bias need {n} values, one per channel {CHANNELS}")
        for name, s in zip(CHANNELS, self.sigma, strict=True):
            if not s >= 0.0:
                raise ValueError(f"noise_{name} = {s!r} must be >= 0")
        if not 0 <= self.delay_steps <= DELAY_MAX:
            raise ValueError(f"delay_steps = {self.delay_steps!r} is outside its valid range [0, {DELAY_MAX}]")


class SensorModel:
    """Measurements of the six channels at the communication points (see the module docstring).

    ``output(y)`` is the output at the current point for the true values ``y`` at that point;
    ``step(y)`` records the measurement of ``y`` and moves to the next point.
    """

    def __init__(self, spec: SensorSpec) -> None:
        self.spec = spec
        self.noise = NormalStream(spec.seed, SENSORS) if any(s > 0.0 for s in spec.sigma) else None
        self._n = self.noise.take(len(CHANNELS)) if self.noise is not None else None
        self._line: deque[tuple[float, ...]] = deque(maxlen=max(spec.delay_steps, 1))

    def measure(self, y: Sequence[float]) -> tuple[float, ...]:
        """The measurement ``m(t_k)`` of the true values ``y`` at the current point (bias and noise added)."""
        out = []
        n = self._n
        for i, (value, b, s) in enumerate(zip(y, self.spec.bias, self.spec.sigma, strict=True)):
            if b != 0.0:
                value = value + b
            if s != 0.0:
                value = value + s * n[i]  # type: ignore[index]
            out.append(value)
        return tuple(out)

    def output(self, y: Sequence[float]) -> tuple[float, ...]:
        """The output at the current point ``t_k``: ``m(t_{k-d})``, or ``m(t_0)`` while ``k < d``."""
        if self.spec.delay_steps > 0 and self._line:
            return self._line[0]
        return self.measure(y)

    def step(self, y: Sequence[float]) -> None:
        """Record the measurement of ``y`` (the true values at the current point) and move to the next point."""
        if self.spec.delay_steps > 0:
            self._line.append(self.measure(y))
        if self.noise is not None:
            self._n = self.noise.take(len(CHANNELS))
