"""The recorded table of a run and its CSV stream: the outputs a :class:`~.selection.Selection` names.

The kernel hands the Recorder every communication point: the row of every output is checked by the stop rules
there, whatever is recorded. The recorded columns of the kept rows (t_0, every ``every``-th point and the last
row, :mod:`.selection`) go into the table (the Real outputs in a float64 table, the others in an object table)
and, as the run goes, to ``results.csv``; while the rows thin, the ``every_step`` columns are also kept at every
point, in memory (:attr:`Results.every_step`). A write that fails (a full disk, a file made read-only, a folder
that went away) ends the stream, never the table: the file is cut back to its last whole row and closed, and
the run ends with a ``write-failed`` cause naming the file, its Results holding every row recorded.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path

import numpy as np

from .results import CsvStream, Results
from .selection import Selection
from .stepper import Stepper
from .stops import StopCause, StopRules

_ALL = slice(None)


class Recorder:
    """The rows of one run, checked by its stop rules, kept as ``selection`` says and streamed to CSV.

    Args:
        seq: The units in evaluation order (their output buffers are read at each :meth:`record`).
        columns: Every output column (``unit.output``); real_columns: the Real ones, in that order.
        types: The FMI type of each column that is not Real.
        times: The communication points (point ``k`` is at ``times[k]``).
        rules: The stop rules each point is checked against.
        stream: The CSV file written as the run goes, or None.
        selection: The recorded columns and rows (None: every output at every point).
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
        selection: Selection | None = None,
    ) -> None:
        sel = selection or Selection(tuple(columns))
        self.selection, self.times, self.rules = sel, times, rules
        self.columns = list(sel.columns)
        self.types = {c: types[c] for c in self.columns if c in types}
        self.real_columns = [c for c in self.columns if c not in types]
        self._every = sel.every
        real_index = {c: i for i, c in enumerate(real_columns)}
        # The row of every Real output at the current point: each unit's buffer copied into its view of it.
        self._row = np.empty(len(real_columns))
        self._fills: list[Callable[[], None]] = []
        col = 0
        for unit in seq:
            width = len(unit.out_vars["Real"])
            if width:
                self._fills.append(partial(self._row[col : col + width].__setitem__, _ALL, unit.out["Real"]))
            col += width
        # the kept rows: the whole row when every Real output is recorded, else the recorded columns of it
        self._whole = self.real_columns == list(real_columns)
        capacity = sel.rows(len(times) - 1)
        self.real = np.empty((capacity, len(self.real_columns)))
        self._real_pick = np.array([real_index[c] for c in self.real_columns], dtype=np.intp)
        # Values that are not Real, in column order: (the unit's buffer of that kind, index in it).
        sources = {}
        for unit in seq:
            index = {v.name: i for vs in unit.out_vars.values() for i, v in enumerate(vs)}
            for v in unit.outputs:
                if v.kind != "Real":
                    sources[f"{unit.name}.{v.name}"] = (unit.out[v.kind], index[v.name])
        self._others = [sources[c] for c in self.columns if c in types]
        self._orow: list[object] = [None] * len(self._others)
        self.other = np.empty((capacity, len(self._others)), dtype=object) if self._others else None
        self._order = _column_sources(self.columns, self.types) if self._others else None
        self._kept = np.zeros(capacity, dtype=np.intp)  # the point of each kept row
        self.rows = 0  # rows kept
        self._dense_pick = np.array([real_index[c] for c in sel.every_step], dtype=np.intp)
        self.dense = np.empty((len(times), len(sel.every_step))) if sel.every > 1 else None
        units = {f"{u.name}.{v.name}": v.unit for u in seq for v in u.outputs}
        descriptions = {f"{u.name}.{v.name}": v.description for u in seq for v in u.outputs}
        self.units = {c: units[c] for c in self.columns}
        self.descriptions = {c: descriptions[c] for c in self.columns}
        self._dense_meta = ({c: units[c] for c in sel.every_step}, {c: descriptions[c] for c in sel.every_step})
        self.sink = (
            CsvStream(stream, self.columns, self.units, self.descriptions, self.types) if stream is not None else None
        )
        self._check = rules.check
        self.last = -1  # the last point recorded
        self._streamed = 0  # rows handed to the sink

    def record(self, k: int) -> StopCause | None:
        """Record the units' outputs at point ``k`` (kept if ``k`` is a multiple of ``every``); the rule it breaks."""
        self.last = k
        row = self._row
        for fill in self._fills:
            fill()
        if self._others:
            for j, (values, i) in enumerate(self._others):
                self._orow[j] = values[i]
        if self.dense is not None:
            self.dense[k] = row[self._dense_pick]
        if k % self._every == 0:
            self._keep(k, row)
        return self._check(row, self.times[k])

    def _keep(self, k: int, row: np.ndarray) -> None:
        i = self.rows
        self.real[i] = row if self._whole else row[self._real_pick]
        if self.other is not None:
            self.other[i] = self._orow
        self._kept[i] = k
        self.rows = i + 1

    def finish(self) -> None:
        """Keep the last point recorded as the last row if it is not one already (the end of a run is always kept)."""
        if self.last >= 0 and (self.rows == 0 or self._kept[self.rows - 1] != self.last):
            self._keep(self.last, self._row)

    def flush(self) -> StopCause | None:
        """Hand the rows kept since the last call to the stream; the ``write-failed`` cause if a write failed."""
        sink = self.sink
        if sink is None:
            return None
        times, kept, real, other, order = self.times, self._kept, self.real, self.other, self._order
        try:
            for i in range(self._streamed, self.rows):
                if order is None:
                    sink.append(times[kept[i]], real[i])
                else:
                    sink.append(times[kept[i]], [real[i, j] if is_real else other[i, j] for is_real, j in order])  # type: ignore[index]
                self._streamed = i + 1
        except OSError as exc:
            return self._failed(exc)
        return None

    def close(self) -> StopCause | None:
        """Keep the last row, write the rows not written yet and close the stream (closed whatever happens); the
        cause if a write fails."""
        self.finish()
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
        t = float(self.times[max(self.last, 0)])
        kept = f"rows up to t = {self.times[self._kept[sink.rows - 1]]:.6g} s" if sink.rows else "no row"
        reason = exc.strerror or str(exc)
        held = "every step" if self._every == 1 else "every row recorded"
        msg = f"write-failed: {sink.path}: {reason} at t = {t:.6g} s (the results hold {held}; the file {kept})"
        return StopCause("write-failed", msg, t, detail=f"{sink.path}: {reason}")

    def results(self, cause: StopCause, wall_time: float | None) -> Results:
        """The rows kept up to the last recorded point as :class:`Results`, ended by ``cause``."""
        self.finish()
        n = self.rows
        real_index = {c: i for i, c in enumerate(self.real_columns)}
        other_index = {c: i for i, c in enumerate(c for c in self.columns if c in self.types)}
        columns: dict[str, np.ndarray] = {}
        for c in self.columns:
            if c in real_index:
                columns[c] = self.real[:n, real_index[c]].copy()
            else:
                columns[c] = _typed(self.other[:n, other_index[c]], self.types[c])  # type: ignore[index]
        every_step = None
        if self.dense is not None:
            points = self.last + 1
            dense = {c: self.dense[:points, j].copy() for j, c in enumerate(self.selection.every_step)}
            every_step = Results(
                self.times[:points].copy(), dense, *self._dense_meta, cause.completed, str(cause), wall_time, cause
            )
        return Results(
            self.times[self._kept[:n]],
            columns,
            dict(self.units),
            dict(self.descriptions),
            cause.completed,
            str(cause),
            wall_time,
            cause,
            dict(self.types),
            every_step,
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
