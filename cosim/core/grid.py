"""The time grid of a run: communication points t_0 < t_1 < ... < t_n = stop time.

Every step has the length ``h`` except, when the stop time is not a whole number of steps, the last one,
which is shorter and ends exactly at the stop time. A stop time within 1e-9 (relative) of a whole number
of steps is that whole number: t_k = t_0 + k h for every k, as a host adding nothing but k h would have it.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import SystemDescriptionError

#: Most communication points a run may have (the recorded table is preallocated: 8 bytes a value).
MAX_POINTS = 50_000_000


class TimeGrid:
    """Communication points and step lengths from ``start`` to ``stop`` with step ``h``.

    Attributes:
        times: The n + 1 communication points [s].
        n: Number of steps.
        h: The nominal step [s].
        last_step: Length of the last step [s] (``h`` unless the stop time is not a whole number of steps).
    """

    def __init__(self, start: float, stop: float, h: float) -> None:
        for name, value in (("start time", start), ("stop time", stop), ("step", h)):
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise SystemDescriptionError(f"{name} = {value!r} must be a finite number of seconds")
        if not h > 0:
            raise SystemDescriptionError(f"step = {h!r} must be a positive number of seconds")
        if not stop > start:
            raise SystemDescriptionError(f"stop time {stop!r} must be after the start time {start!r}")
        span = (stop - start) / h
        if span > MAX_POINTS:
            raise SystemDescriptionError(
                f"{stop - start:g} s with a step of {h:g} s are {span:.3g} steps: more than {MAX_POINTS:g}; "
                "take a larger step or a shorter run"
            )
        whole = int(round(span))
        if whole >= 1 and abs(start + whole * h - stop) <= 1e-9 * max(1.0, abs(stop)):
            self.n = whole
            self.times = start + h * np.arange(whole + 1)
            self.last_step = h
        else:
            full = int(math.floor(span))
            self.n = full + 1
            self.times = np.append(start + h * np.arange(full + 1), stop)
            self.last_step = float(stop - self.times[full])
        self.h = float(h)

    def step(self, k: int) -> float:
        """Length of step k (from t_k to t_k+1)."""
        return self.last_step if k == self.n - 1 else self.h
