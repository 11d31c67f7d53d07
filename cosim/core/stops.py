"""Why a run ended (a structured :class:`StopCause`), the rules checked at every communication point, SIGINT.

The kernel stops a run at the first communication point where a recorded Real value is not finite, a
user limit ``|column| <= limit`` is exceeded, a :class:`Ground` rule fires, a unit refuses a call, a unit asks to
end the simulation, the CSV stream cannot be written, or SIGINT arrives; the results up to that point are kept.
``str(cause)`` is the one-line reason shown to users. The rules name no model: a ground rule (which column is an
altitude, what take-off is) is handed in by the layer that knows the model (:data:`cosim.loop.systems.GROUND`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import SystemDescriptionError

_isfinite, _count_nonzero = np.isfinite, np.count_nonzero


@dataclass(frozen=True)
class Ground:
    """Stop once ``column`` (an altitude positive down, the Z of a north-east-down frame) is above 0 after take-off.

    Take-off is the first row with -``column`` >= ``takeoff`` [the column's unit]; before it, resting on the ground
    at 0 does not stop the run.
    """

    column: str
    takeoff: float


#: What ended a run: reached the stop time; a unit asked to end (fmi2Terminated); a unit refused its step;
#: a unit refused another call (fmi2Get*/fmi2Set*); a non-finite value; a user limit; the ground; SIGINT;
#: the CSV stream could not be written.
KINDS = (
    "completed",
    "terminated",
    "refused",
    "call-failed",
    "non-finite",
    "limit",
    "ground",
    "interrupted",
    "write-failed",
)


@dataclass(frozen=True)
class StopCause:
    """Why a run ended, and where.

    Attributes:
        kind: One of :data:`KINDS`.
        message: The one-line reason (``str(cause)``).
        time: Communication point it refers to [s] (None for a completed run).
        component: The unit involved, if any.
        variable: The variable (column) involved, if any.
        call: The FMI call refused (``fmi2DoStep``, ``fmi2GetReal``...), if any.
        status: The status that call returned (2 discard, 3 error, 4 fatal), if any.
        detail: The unit's own message, if it gave one.
        value: The value that broke a rule, if any.
        limit: The limit it broke, if any.
    """

    kind: str
    message: str
    time: float | None = None
    component: str | None = None
    variable: str | None = None
    call: str | None = None
    status: int | None = None
    detail: str = ""
    value: float | None = None
    limit: float | None = None

    @property
    def completed(self) -> bool:
        """True for a normal end: the stop time, or a unit's own request to end (fmi2Terminated)."""
        return self.kind in ("completed", "terminated")

    def __str__(self) -> str:
        return self.message

    def as_dict(self) -> dict[str, object]:
        """The cause as plain JSON values."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


COMPLETED = StopCause("completed", "completed")


class StopRules:
    """Checks each recorded row of Real values; :meth:`check` returns why the run must stop, or None.

    Args:
        columns: Names of the recorded Real columns, in row order.
        max_abs: Column -> limit on its absolute value.
        ground: The ground rule to apply, or None (or False).
        components: Names of the system's components, to tell a misspelled component from a missing column.

    Per row: one ``isfinite`` into a buffer kept for the run and a count of it (no warning, unlike arithmetic on an
    infinity); only a row that fails is searched for the column to name. Without limits or ground rule, nothing more.
    """

    def __init__(
        self,
        columns: list[str],
        max_abs: dict[str, float] | None = None,
        ground: Ground | bool | None = None,
        components: list[str] | None = None,
    ) -> None:
        for name, limit in (max_abs or {}).items():
            if name not in columns:
                comp = name.partition(".")[0]
                if components is not None and comp not in components:
                    raise SystemDescriptionError(
                        f"limit on {name}: no component {comp!r} in the system (components: {', '.join(components)})"
                    )
                close = [c for c in columns if c.startswith(comp + ".")]
                hint = f"; {comp} records {', '.join(c.partition('.')[2] for c in close[:12])}" if close else ""
                raise SystemDescriptionError(f"limit on {name}: no recorded Real column {name!r}{hint}")
            if not (isinstance(limit, (int, float)) and limit >= 0 and limit == limit):
                raise SystemDescriptionError(f"limit on {name} = {limit!r}: the limit must be a number >= 0")
        if ground is True:
            raise SystemDescriptionError(
                "--stop-on-ground: the rules are given no ground rule (Kernel.stop_rules has it)"
            )
        ground = ground or None  # False: none
        if ground is not None and not isinstance(ground, Ground):
            raise SystemDescriptionError(f"ground rule {ground!r}: not a Ground (column, take-off altitude)")
        if ground is not None and ground.column not in columns:
            raise SystemDescriptionError(f"--stop-on-ground needs a recorded {ground.column}")
        self.columns = columns
        self.limits = [(columns.index(c), c, float(v)) for c, v in (max_abs or {}).items()]
        self.ground = ground.column if ground is not None else None
        self.takeoff = ground.takeoff if ground is not None else 0.0
        self.z = columns.index(ground.column) if ground is not None else None
        self.airborne = False
        self._finite = np.empty(len(columns), dtype=bool)
        self._width = len(columns)
        self._plain = not self.limits and self.z is None

    def check(self, row: np.ndarray, t: float) -> StopCause | None:
        """The cause to stop at this row (time ``t``), or None."""
        if _count_nonzero(_isfinite(row, out=self._finite)) != self._width:
            return self._non_finite(row, t)
        if self._plain:
            return None
        for i, name, lim in self.limits:
            if abs(row[i]) > lim:
                msg = f"|{name}| = {abs(row[i]):.6g} exceeded the limit {lim:g} at t = {t:.6g} s"
                return StopCause("limit", msg, t, _component(name), name, value=float(row[i]), limit=lim)
        if self.z is not None:
            z = row[self.z]
            if self.airborne and z > 0.0:
                msg = f"hit the ground: {self.ground} = {z:.6g} m > 0 after take-off, at t = {t:.6g} s"
                return StopCause("ground", msg, t, _component(self.ground), self.ground, value=float(z), limit=0.0)
            self.airborne = self.airborne or -z >= self.takeoff
        return None

    def _non_finite(self, row: np.ndarray, t: float) -> StopCause:
        bad = self.columns[int(np.flatnonzero(~np.isfinite(row))[0])]
        value = float(row[self.columns.index(bad)])
        return StopCause(
            "non-finite", f"non-finite value of {bad} at t = {t:.6g} s", t, _component(bad), bad, value=value
        )


def _component(column: str | None) -> str | None:
    return column.partition(".")[0] if column else None


class _SigintFlag:
    """A SIGINT handler that appends to its flag, and to the flags of the catchers it is nested in."""

    def __init__(self, flag: list[bool], outer: object) -> None:
        self.flag, self.outer = flag, outer if isinstance(outer, _SigintFlag) else None

    def __call__(self, signum: int, frame: object) -> None:
        catcher: _SigintFlag | None = self
        while catcher is not None:
            catcher.flag.append(True)
            catcher = catcher.outer

    def caught(self) -> bool:
        """Has a SIGINT arrived while this catcher or one it is nested in was on?"""
        return bool(self.flag) or (self.outer is not None and self.outer.caught())


def catch_sigint(flag: list[bool]) -> object:
    """Turn SIGINT into a flag checked between steps (so it never lands inside an FMU's Python code).

    Catchers nest: a SIGINT reaches the flag of every catcher on, and one caught by an outer catcher before an
    inner one is on is already in the inner one's flag (a command running several runs stops the next one at
    once). Returns the handler replaced, for :func:`restore_sigint` (None off the main thread: nothing caught).
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    previous = signal.getsignal(signal.SIGINT)
    handler = _SigintFlag(flag, previous)
    if handler.outer is not None and handler.outer.caught():
        flag.append(True)
    signal.signal(signal.SIGINT, handler)
    return previous


def restore_sigint(previous: object) -> None:
    """Put back the SIGINT handler :func:`catch_sigint` replaced."""
    import signal

    if previous is not None:
        signal.signal(signal.SIGINT, previous)  # type: ignore[arg-type]
