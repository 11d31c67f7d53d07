"""The time grid of a run and when it must stop (a non-finite value, a user limit, the ground, SIGINT).

Shared by both masters.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import SystemDescriptionError

#: Altitude -z [m] above which the vehicle counts as airborne for ``stop_on_ground`` (as the metrics).
TAKEOFF_ALTITUDE = 0.1
ALTITUDE_COLUMN = "plant.z"


def step_count(start_time: float, stop_time: float, step: float) -> int:
    """Number of communication steps from ``start_time`` to ``stop_time``; a one-line error if they do not fit."""
    if not (step > 0 and math.isfinite(step)):
        raise SystemDescriptionError(f"step = {step!r} must be a positive number of seconds")
    if not stop_time > start_time:
        raise SystemDescriptionError(f"stop time {stop_time!r} must be after the start time {start_time!r}")
    n = int(round((stop_time - start_time) / step))
    if abs(start_time + n * step - stop_time) > 1e-9 * max(1.0, abs(stop_time)):
        raise SystemDescriptionError(f"stop time {stop_time} is not a whole number of steps of {step}")
    return n


class StopRules:
    """Checks each recorded row; :meth:`check` returns why the run must stop, or None.

    Args:
        columns: Names of the recorded columns, in row order.
        max_abs: Column -> limit on its absolute value.
        stop_on_ground: Stop when ``plant.z`` > 0 (below the ground, Z down) after take-off
            (the first row with -z >= :data:`TAKEOFF_ALTITUDE`).
    """

    def __init__(self, columns: list[str], max_abs: dict[str, float] | None = None, stop_on_ground: bool = False):
        unknown = [c for c in (max_abs or {}) if c not in columns]
        if unknown:
            raise SystemDescriptionError(f"limit on unknown column(s) {', '.join(unknown)}")
        if stop_on_ground and ALTITUDE_COLUMN not in columns:
            raise SystemDescriptionError(f"--stop-on-ground needs a recorded {ALTITUDE_COLUMN}")
        self.columns = columns
        self.limits = [(columns.index(c), c, float(v)) for c, v in (max_abs or {}).items()]
        self.z = columns.index(ALTITUDE_COLUMN) if stop_on_ground else None
        self.airborne = False

    def check(self, row: np.ndarray, t: float) -> str | None:
        if not np.all(np.isfinite(row)):
            bad = self.columns[int(np.flatnonzero(~np.isfinite(row))[0])]
            return f"non-finite value of {bad} at t = {t:.6g} s"
        for i, name, lim in self.limits:
            if abs(row[i]) > lim:
                return f"|{name}| = {abs(row[i]):.6g} exceeded the limit {lim:g} at t = {t:.6g} s"
        if self.z is not None:
            z = row[self.z]
            if self.airborne and z > 0.0:
                return f"hit the ground: {ALTITUDE_COLUMN} = {z:.6g} m > 0 after take-off, at t = {t:.6g} s"
            self.airborne = self.airborne or -z >= TAKEOFF_ALTITUDE
        return None


def catch_sigint(flag: list[bool]) -> object:
    """Turn SIGINT into a flag checked between steps (so it never lands inside an FMU's Python code)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGINT, lambda signum, frame: flag.append(True))


def restore_sigint(previous: object) -> None:
    """Put back the SIGINT handler :func:`catch_sigint` replaced."""
    import signal

    if previous is not None:
        signal.signal(signal.SIGINT, previous)  # type: ignore[arg-type]
