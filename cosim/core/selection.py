"""What a run records: its columns (patterns over ``<component>.<variable>``) and its rows (an output interval).

The simulation keeps its communication step h; only the recorded table thins. Rows: t_0, every communication
point t_k whose k is a multiple of DT / h (DT, the output interval, a positive multiple of h to within 1e-9
relative), and always the run's last row, wherever it ended (its stop time, a unit's end, a stop rule, a refused
step, SIGINT), so a stopped run keeps its final state. Columns: those matching one of the patterns (a name equal
to the pattern, or :func:`fnmatch.fnmatchcase` of it: ``plant.*``, ``controller.e_*``; ``e_tilde[1]`` is the name
itself, where fnmatch would read a character class) and every ``keep`` column the system has (what a scenario's
metrics and figures read). ``every_step`` columns (Real) are also kept at every communication point in memory
while the rows thin (:attr:`~cosim.core.results.Results.every_step`): what metrics integrate over time, so that
those of a thinned run are those of the full one, to the bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fnmatch import fnmatchcase

from .errors import SystemDescriptionError
from .keys import shown

#: Relative tolerance of "a multiple of the step" (as the time grid's whole number of steps).
MULTIPLE_TOLERANCE = 1e-9
#: Longest pattern accepted (a column name is ``<component>.<variable>``, a component name at most 64 characters).
MAX_PATTERN = 256


@dataclass(frozen=True)
class Recording:
    """The user's choice of rows and columns, and the columns a caller always needs (module docstring).

    Attributes:
        interval: The output interval DT [s], or None for every communication point.
        patterns: Patterns of the columns to record, or None for every output.
        keep: Columns recorded whatever the patterns, where the system has them.
        every_step: Columns kept at every communication point while the rows thin, where the system has them.
        interval_name, patterns_name: The option or key the values came from, named by error messages (the
            command line's by default; a system file's or a campaign spec's key when they come from one).
    """

    interval: float | None = None
    patterns: tuple[str, ...] | None = None
    keep: tuple[str, ...] = ()
    every_step: tuple[str, ...] = ()
    interval_name: str = "--output-interval"
    patterns_name: str = "--record"

    def over(self, base: Recording | None) -> Recording:
        """This recording where it says something (an interval, patterns), else ``base``'s (a system file's)."""
        if base is None:
            return self
        dt = self if self.interval is not None else base
        pt = self if self.patterns is not None else base
        keep = tuple(dict.fromkeys((*base.keep, *self.keep)))
        every = tuple(dict.fromkeys((*base.every_step, *self.every_step)))
        return Recording(dt.interval, pt.patterns, keep, every, dt.interval_name, pt.patterns_name)

    def to_json(self) -> dict[str, object]:
        """The user's choice as a system file's ``"recording"`` (None where it chose nothing)."""
        return {"output_interval": self.interval, "record": list(self.patterns) if self.patterns is not None else None}

    def describe(self) -> str:
        """The rows and columns the table keeps, in words (comparison.md: ``a row every 0.01 s and the last; ...``)."""
        rows = f"a row every {self.interval:g} s and the last" if self.interval is not None else "every step"
        if self.patterns is None:
            return f"{rows}; every column"
        return f"{rows}; the columns {', '.join(self.patterns)}, and those needed"

    def needing(self, keep: Sequence[str] = (), every_step: Sequence[str] = ()) -> Recording:
        """A copy that also keeps ``keep`` and ``every_step`` (the columns a caller's metrics and figures read)."""
        return Recording(
            self.interval,
            self.patterns,
            tuple(dict.fromkeys((*self.keep, *keep))),
            tuple(dict.fromkeys((*self.every_step, *every_step))),
            self.interval_name,
            self.patterns_name,
        )


@dataclass(frozen=True)
class Selection:
    """The recording resolved against a system's outputs and a step.

    Attributes:
        columns: The recorded columns, in the kernel's column order.
        every: A row is kept every ``every`` communication points (1: every one), and the last row.
        every_step: The Real columns kept at every communication point besides (empty when ``every`` is 1).
    """

    columns: tuple[str, ...]
    every: int = 1
    every_step: tuple[str, ...] = ()

    def rows(self, steps: int) -> int:
        """Most rows of a run of ``steps`` steps: t_0, the multiples of ``every`` and the last row."""
        return steps + 1 if self.every == 1 else steps // self.every + 2


def interval_steps(interval: float, step: float, name: str = "--output-interval") -> int:
    """DT / h as a whole number of steps >= 1; a one-line error naming ``name`` and the step if it is not one."""
    if isinstance(interval, bool) or not isinstance(interval, int | float) or not math.isfinite(interval):
        raise SystemDescriptionError(f"{name} = {shown(interval)}: must be a number of seconds > 0")
    every = round(interval / step) if interval > 0 else 0
    if every < 1 or abs(interval - every * step) > MULTIPLE_TOLERANCE * interval:
        raise SystemDescriptionError(
            f"{name} = {interval:g} s: must be a positive multiple of the step, {step:g} s "
            f"(to {MULTIPLE_TOLERANCE:g} relative), such as {step:g} or {10 * step:g} s"
        )
    return every


def check_patterns(patterns: object, name: str = "--record") -> tuple[str, ...]:
    """``patterns`` as a tuple of non-empty printable strings of at most :data:`MAX_PATTERN` characters."""
    if isinstance(patterns, str) or not isinstance(patterns, list | tuple):
        raise SystemDescriptionError(f'{name}: must be a list of patterns such as "plant.*", not {shown(patterns)}')
    for p in patterns:
        if not isinstance(p, str) or not p or not p.isprintable() or len(p) > MAX_PATTERN:
            raise SystemDescriptionError(
                f"{name} {shown(p)}: a pattern is a non-empty printable text of at most {MAX_PATTERN} characters "
                'over <component>.<variable>, such as "plant.*" or "controller.e_*"'
            )
    return tuple(patterns)


def select(recording: Recording | None, columns: Sequence[str], real_columns: Sequence[str], step: float) -> Selection:
    """The columns and rows ``recording`` asks of a system with these outputs at this step.

    A pattern that matches no output is refused (a misspelled component or variable would record nothing
    of what was meant), naming the option and the system's components.
    """
    if recording is None:
        return Selection(tuple(columns))
    every = 1 if recording.interval is None else interval_steps(recording.interval, step, recording.interval_name)
    if recording.patterns is None:
        chosen = set(columns)
    else:
        chosen = set()
        for p in check_patterns(recording.patterns, recording.patterns_name):
            hits = {c for c in columns if c == p or fnmatchcase(c, p)}
            if not hits:
                components = ", ".join(dict.fromkeys(c.partition(".")[0] for c in columns))
                raise SystemDescriptionError(
                    f"{recording.patterns_name} {shown(p)}: matches no output of the system (patterns are over "
                    f"<component>.<variable>, such as plant.* or controller.e_*; components: {components})"
                )
            chosen |= hits
    chosen |= set(recording.keep) & set(columns)
    dense = tuple(c for c in real_columns if c in set(recording.every_step)) if every > 1 else ()
    return Selection(tuple(c for c in columns if c in chosen), every, dense)
