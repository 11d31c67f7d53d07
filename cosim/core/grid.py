"""The time grid of a run: communication points t_0 < t_1 < ... < t_n = stop time.

Every step has the length ``h`` except, when the stop time is not a whole number of steps, the last one,
which is shorter and ends exactly at the stop time. A stop time within 1e-9 (relative) of a whole number
of steps is that whole number: t_k = t_0 + k h for every k, as a host adding nothing but k h would have it.

Clocks (``clock``): ``float`` (default) is that arithmetic, every step exactly ``h``. ``nanoseconds`` is
libcosim's (``cosim/time.hpp``): t_0 and h in whole nanoseconds, t_k = (t_0 + k h) [ns] / 1e9
rounded once, and the step handed to the units t_k+1 - t_k, so that t_k + h_k = t_k+1 holds exactly and h_k
varies by a few ulps from step to step. ``sum`` is fmpy.ssp's and ecos's: t_k+1 = t_k + h added up in
floating point (250 steps of 0.01 s end at 2.4999999999999907 s), every step h. A host on one of these clocks
and this kernel on the same give its units the same arguments to the bit.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import SystemDescriptionError

#: The clocks of the grid (module text).
CLOCKS = ("float", "nanoseconds", "sum")

#: Most values a run may preallocate (8 bytes each, 400 MB): the grid's times, the recorded table (rows x columns
#: recorded) and the columns kept at every step besides (:func:`check_cells`). The grid alone is one column.
MAX_CELLS = 50_000_000


class TimeGrid:
    """Communication points and step lengths from ``start`` to ``stop`` with step ``h``.

    Attributes:
        times: The n + 1 communication points [s].
        n: Number of steps.
        h: The nominal step [s].
        last_step: Length of the last step [s] (``h`` unless the stop time is not a whole number of steps).
        plain: The steps before this index are all exactly ``h`` (only the others need :meth:`step`).
    """

    def __init__(self, start: float, stop: float, h: float, clock: str = "float") -> None:
        for name, value in (("start time", start), ("stop time", stop), ("step", h)):
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise SystemDescriptionError(f"{name} = {value!r} must be a finite number of seconds")
        if not h > 0:
            raise SystemDescriptionError(f"step = {h!r} must be a positive number of seconds")
        if clock not in CLOCKS:
            raise SystemDescriptionError(f"clock = {clock!r}: must be one of {', '.join(CLOCKS)}")
        if not stop > start:
            raise SystemDescriptionError(f"stop time {stop!r} must be after the start time {start!r}")
        span = (stop - start) / h
        if span + 1 > MAX_CELLS:
            raise SystemDescriptionError(
                f"{stop - start:g} s with a step of {h:g} s are {span:.3g} steps: more than {MAX_CELLS:g} values of "
                "time alone; take a larger step or a shorter run"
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
        self._steps: np.ndarray | None = None
        if clock == "nanoseconds":
            # whole nanoseconds, as cosim/interop/engines.py hands libcosim its step (round(h * 1e9))
            start_ns, h_ns = round(start * 1e9), round(h * 1e9)
            if h_ns < 1:
                raise SystemDescriptionError(f"step = {h!r} s is below one nanosecond, libcosim's clock tick")
            whole = self.last_step == self.h  # then every step is h_ns, the last one too: 2.01 s ends on 2.01 s
            end = start_ns + self.n * h_ns if whole else round(stop * 1e9)
            ticks = [start_ns + k * h_ns for k in range(self.n)] + [end]
            self.times = np.array([t / 1_000_000_000 for t in ticks])  # int / int: rounded once
            self._steps = np.diff(self.times)
            self.last_step = float(self._steps[-1])
        elif clock == "sum":
            t, times = float(start), [float(start)]
            for _ in range(self.n - 1):
                t += self.h
                times.append(t)
            times.append(t + self.last_step if self.last_step == self.h else float(stop))
            self.times = np.array(times)
        self.plain = 0 if self._steps is not None else self.n - 1

    def step(self, k: int) -> float:
        """Length of step k (from t_k to t_k+1)."""
        if self._steps is not None:
            return float(self._steps[k])
        return self.last_step if k == self.n - 1 else self.h


def check_cells(grid: TimeGrid, rows: int, columns: int, every_step: int = 0, fewer: str = "") -> int:
    """The values a run preallocates: the grid's n + 1 times, ``rows`` x ``columns`` recorded and ``every_step``
    columns at every point; a one-line error if more than :data:`MAX_CELLS` (``fewer`` names what thins them)."""
    points = grid.n + 1
    cells = points + rows * columns + points * every_step
    if cells > MAX_CELLS:
        besides = f" and {every_step} at every step" if every_step else ""
        raise SystemDescriptionError(
            f"{grid.times[-1] - grid.times[0]:g} s with a step of {grid.h:g} s record {rows} rows of {columns} "
            f"columns{besides}: {cells:.3g} values, more than {MAX_CELLS:g}; take a larger step or a shorter run, "
            f"or record fewer rows or columns{f' ({fewer})' if fewer else ''}"
        )
    return cells
