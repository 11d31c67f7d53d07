"""The recorded table of a run and its CSV stream: every output at every communication point.

The kernel records one row per communication point (the Real outputs in a float64 table, the others in an
object table) and hands the new rows to ``results.csv`` as the run goes. A write that fails (a full disk, a
file made read-only, a folder that went away) ends the stream, never the table: the file is cut back to its
last whole row and closed, and the run ends with a ``write-failed`` cause naming the file, its Results
holding every step computed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .results import CsvStream, Results
from .stepper import Stepper
from .stops import StopCause, StopRules


class Recorder:
    """The rows of one run, checked by its stop rules and streamed to CSV.

    Args:
        seq: The units in evaluation order (their output buffers are read at each :meth:`record`).
        columns: Every recorded column (``unit.output``), Real columns: the Real ones, in that order.
        types: The FMI type of each column that is not Real.
        times: The communication points (row ``k`` is at ``times[k]``).
        rules: The stop rules each row is checked against.
        stream: The CSV file written as the run goes, or None.
    """

    def __init__(
        self,
        seq: Sequence[Stepper],
        columns: list[str],
        real_columns: list[str],
        types: dict[str, str],
        times: np.ndarray,
        rules: StopRules,
        stream: Path | None = None,
    ) -> None:
        self.columns, self.real_columns, self.types = columns, real_columns, types
        self.times, self.rules = times, rules
        rows = len(times)
        self.real = np.empty((rows, len(real_columns)))
        self._real_slices = []
        col = 0
        for unit in seq:
            width = len(unit.out_vars["Real"])
            self._real_slices.append((unit.out["Real"], slice(col, col + width)))
            col += width
        # Values that are not Real, in column order: (the unit's buffer of that kind, index in it).
        self._others = []
        for unit in seq:
            index = {v.name: i for vs in unit.out_vars.values() for i, v in enumerate(vs)}
            self._others += [(unit.out[v.kind], index[v.name]) for v in unit.outputs if v.kind != "Real"]
        self.other = np.empty((rows, len(self._others)), dtype=object) if self._others else None
        self._order = _column_sources(columns, types) if self._others else None
        self.units = {f"{u.name}.{v.name}": v.unit for u in seq for v in u.outputs}
        self.descriptions = {f"{u.name}.{v.name}": v.description for u in seq for v in u.outputs}
        self.sink = CsvStream(stream, columns, self.units, self.descriptions, types) if stream is not None else None
        self.last = 0  # the last recorded row
        self._streamed = 0  # rows handed to the sink

    def record(self, k: int) -> StopCause | None:
        """Record the units' outputs as row ``k``; the stop rule it breaks, or None."""
        self.last = k
        row = self.real[k]
        for values, sl in self._real_slices:
            row[sl] = values
        if self.other is not None:
            orow = self.other[k]
            for j, (values, i) in enumerate(self._others):
                orow[j] = values[i]
        return self.rules.check(row, self.times[k])

    def flush(self) -> StopCause | None:
        """Hand the rows recorded since the last call to the stream; the ``write-failed`` cause if a write failed."""
        sink = self.sink
        if sink is None:
            return None
        times, real, other, order = self.times, self.real, self.other, self._order
        try:
            for i in range(self._streamed, self.last + 1):
                if order is None:
                    sink.append(times[i], real[i])
                else:
                    sink.append(times[i], [real[i, j] if is_real else other[i, j] for is_real, j in order])  # type: ignore[index]
                self._streamed = i + 1
        except OSError as exc:
            return self._failed(exc)
        return None

    def close(self) -> StopCause | None:
        """Write the rows not written yet and close the stream (closed whatever happens); the cause if a write fails."""
        cause = self.flush()
        if self.sink is not None:
            try:
                self.sink.close()
            except OSError as exc:
                return self._failed(exc)
            self.sink = None
        return cause

    def _failed(self, exc: OSError) -> StopCause:
        sink, self.sink = self.sink, None
        assert sink is not None
        sink.abandon()
        t = float(self.times[self.last])
        kept = f"rows up to t = {self.times[sink.rows - 1]:.6g} s" if sink.rows else "no row"
        reason = exc.strerror or str(exc)
        msg = f"write-failed: {sink.path}: {reason} at t = {t:.6g} s (the results hold every step; the file {kept})"
        return StopCause("write-failed", msg, t, detail=f"{sink.path}: {reason}")

    def results(self, cause: StopCause, wall_time: float | None) -> Results:
        """The rows up to the last recorded one as :class:`Results`, ended by ``cause``."""
        n = self.last + 1
        real_index = {c: i for i, c in enumerate(self.real_columns)}
        other_index = {c: i for i, c in enumerate(c for c in self.columns if c in self.types)}
        columns: dict[str, np.ndarray] = {}
        for c in self.columns:
            if c in real_index:
                columns[c] = self.real[:n, real_index[c]].copy()
            else:
                columns[c] = _typed(self.other[:n, other_index[c]], self.types[c])  # type: ignore[index]
        return Results(
            self.times[:n].copy(),
            columns,
            self.units,
            self.descriptions,
            cause.completed,
            str(cause),
            wall_time,
            cause,
            dict(self.types),
        )


def after_write_failure(failure: StopCause | None, cause: StopCause | None) -> StopCause | None:
    """The cause of a run whose stream failed: the write failure, saying what had ended the run before it if any."""
    if failure is None:
        return cause
    if cause is None or cause.kind == "completed":
        return failure
    return StopCause(
        failure.kind, f"{failure.message}; the run had stopped: {cause.message}", failure.time, detail=failure.detail
    )


def _column_sources(columns: list[str], types: dict[str, str]) -> list[tuple[bool, int]]:
    """For each recorded column: (is it Real, its index in the Real or the other table)."""
    out, r, o = [], 0, 0
    for c in columns:
        if c in types:
            out.append((False, o))
            o += 1
        else:
            out.append((True, r))
            r += 1
    return out


def _typed(values: np.ndarray, kind: str) -> np.ndarray:
    if kind in ("Integer", "Enumeration"):
        return values.astype(np.int64)
    if kind == "Boolean":
        return values.astype(bool)
    return values.copy()
