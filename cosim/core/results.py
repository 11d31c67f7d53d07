"""Recorded co-simulation results: time series of the recorded outputs, with units and types; CSV as a run goes."""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import TailsitterError
from .stops import COMPLETED, StopCause

#: results.csv writes a Boolean as 1 / 0.
_BOOL_TEXT = {True: "1", False: "0"}


@dataclass
class Results:
    """Time series keyed by ``"<component>.<port>"``.

    Attributes:
        time: Communication points [s], shape (n,).
        columns: One array of shape (n,) per recorded output: float64 for Real, int64 for Integer and
            Enumeration, bool for Boolean, object (str) for String.
        units: Unit of each column (FMI notation; ``"s"`` for time).
        descriptions: Description of each column, from the FMU.
        completed: True if the run ended normally (its stop time, or a unit's request to end).
        stop_reason: Why the run ended (``"completed"`` or what stopped it): ``str(stop)``.
        wall_time_s: Wall-clock time of the stepping loop [s], if measured.
        stop: The structured cause (:class:`~cosim.core.stops.StopCause`).
        types: FMI type of each column that is not Real.
        every_step: When the rows were thinned (an output interval, :mod:`~cosim.core.selection`): the columns
            kept at every communication point (those the metrics integrate over time), up to the same end; None
            when every communication point is a row.
    """

    time: np.ndarray
    columns: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    descriptions: dict[str, str] = field(default_factory=dict)
    completed: bool = True
    stop_reason: str = "completed"
    wall_time_s: float | None = None
    stop: StopCause | None = None
    types: dict[str, str] = field(default_factory=dict)
    every_step: Results | None = None

    def __post_init__(self) -> None:
        if self.stop is None:
            self.stop = COMPLETED if self.completed else StopCause("refused", self.stop_reason)

    def __getitem__(self, key: str) -> np.ndarray:
        if key == "time":
            return self.time
        try:
            return self.columns[key]
        except KeyError:
            raise KeyError(f"no recorded column {key!r}; have: {', '.join(sorted(self.columns))}") from None

    def __contains__(self, key: str) -> bool:
        return key == "time" or key in self.columns

    def at_every_step(self) -> Results:
        """The results at every communication point: :attr:`every_step` if the rows were thinned, else these.

        What a metric integrated over time reads, so that a thinned run's metrics are the full run's, to the bit.
        """
        return self.every_step if self.every_step is not None else self

    def write_csv(self, path: Path) -> None:
        """Write ``results.csv`` (time and every column) and ``units.csv`` beside it."""
        names = list(self.columns)
        stream = CsvStream(path, names, self.units, self.descriptions, self.types)
        for k, t in enumerate(self.time):
            stream.append(float(t), [self.columns[n][k] for n in names])
        stream.close()

    @classmethod
    def read_csv(cls, path: Path) -> Results:
        """Read a ``results.csv`` written by :meth:`write_csv` (units and types from ``units.csv`` if present)."""
        path = Path(path)
        units: dict[str, str] = {}
        descriptions: dict[str, str] = {}
        types: dict[str, str] = {}
        units_path = path.with_name("units.csv")
        if units_path.exists():
            with open(units_path, newline="") as f:
                for row in csv.DictReader(f):
                    units[row["column"]] = row["unit"]
                    descriptions[row["column"]] = row["description"]
                    if row.get("type") and row["type"] != "Real":
                        types[row["column"]] = row["type"]
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader)
            rows = list(reader) if types else []
        if types:
            table = list(zip(*rows, strict=True)) if rows else [()] * len(header)
            columns = {n: _parse_column(v, types.get(n, "Real")) for n, v in zip(header, table, strict=True)}
        else:  # Reals only: numpy's reader, the fast path
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
            columns = {name: data[:, i] for i, name in enumerate(header)}
        time = columns.pop("time", np.zeros(0))
        for d in (units, descriptions):
            d.pop("time", None)
        return cls(time, columns, units, descriptions, types=types)


def _parse_column(values: tuple[str, ...], kind: str) -> np.ndarray:
    if kind in ("Integer", "Enumeration"):
        return np.array([int(v) for v in values], dtype=np.int64)
    if kind == "Boolean":
        return np.array([v == "1" for v in values], dtype=bool)
    if kind == "String":
        return np.array(values, dtype=object)
    return np.array([float(v) for v in values], dtype=np.float64)


class ResultsWriteError(TailsitterError):
    """A results file cannot be created or its header written (a full disk, a folder one cannot write)."""


class CsvStream:
    """``results.csv`` written as a run goes, flushed in chunks, with ``units.csv`` beside it.

    A run killed by any signal leaves a valid CSV of every flushed row: each flush writes whole lines
    only, unbuffered. Reals are written with ``repr`` so they read back to the bit; Booleans as 1 / 0;
    Strings quoted as CSV needs. A file that cannot be created or given its header is a
    :class:`ResultsWriteError` naming it; a row that cannot be written raises OSError, and :meth:`abandon`
    then cuts the file back to its last whole row and closes it.

    Attributes:
        path: The CSV file.
        rows: Rows of values in the file (whole lines written).
    """

    def __init__(
        self,
        path: Path,
        columns: list[str],
        units: dict[str, str],
        descriptions: dict[str, str],
        types: dict[str, str] | None = None,
        chunk: int = 200,
    ) -> None:
        path = self.path = Path(path)
        types = types or {}
        typed = bool(types)
        self.rows = 0
        self._size = 0  # bytes of whole lines in the file
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path.with_name("units.csv"), "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(["column", "unit", "description", *(["type"] if typed else [])])
                w.writerow(["time", "s", "communication point", *(["Real"] if typed else [])])
                for n in columns:
                    typ = [types.get(n, "Real")] if typed else []
                    w.writerow([n, units.get(n, ""), descriptions.get(n, ""), *typ])
            self._file = open(path, "wb", buffering=0)  # noqa: SIM115 - closed in close() or abandon()
        except OSError as exc:
            raise ResultsWriteError(f"cannot write {exc.filename or path}: {exc.strerror or exc}") from None
        header = io.StringIO()
        csv.writer(header).writerow(["time", *columns])
        try:
            self._write(header.getvalue())
        except OSError as exc:
            self.abandon()
            raise ResultsWriteError(f"cannot write {path}: {exc.strerror or exc}") from None
        self._lines: list[str] = []
        self._chunk = chunk
        self._formats = [_formatter(types.get(n, "Real")) for n in columns] if typed else None

    def append(self, t: float, row: np.ndarray | list) -> None:
        """Add one communication point (time and the row of values, in column order)."""
        if self._formats is None:
            self._lines.append(",".join([repr(float(t)), *(repr(float(v)) for v in row)]) + "\n")
        else:
            cells = [fmt(v) for fmt, v in zip(self._formats, row, strict=True)]
            self._lines.append(",".join([repr(float(t)), *cells]) + "\n")
        if len(self._lines) >= self._chunk:
            self.flush()

    def flush(self) -> None:
        """Write the rows appended since the last flush (whole lines)."""
        if self._lines:
            self._write("".join(self._lines))
            self.rows += len(self._lines)
            self._lines.clear()

    def _write(self, text: str) -> None:
        data = memoryview(text.encode("utf-8"))
        done = 0
        while done < len(data):
            done += self._file.write(data[done:]) or 0
        self._size += done

    def close(self) -> None:
        """Write the last rows and close the file (closed even if that write fails: the OSError is raised)."""
        if self._file.closed:
            return
        try:
            self.flush()
        except OSError:
            self.abandon()
            raise
        self._file.close()

    def abandon(self) -> None:
        """After a failed write: cut the file back to its last whole row, drop the rows not written, close it."""
        self._lines = []
        if self._file.closed:
            return
        try:
            os.ftruncate(self._file.fileno(), self._size)
        except OSError:
            pass  # a file that cannot be truncated keeps its partial last line
        self._file.close()


def _quote(value: object) -> str:
    text = str(value)
    if any(c in text for c in ',"\r\n') or text != text.strip():
        return '"' + text.replace('"', '""') + '"'
    return text


def _formatter(kind: str):  # noqa: ANN202 - a value -> text function
    if kind in ("Integer", "Enumeration"):
        return lambda v: str(int(v))
    if kind == "Boolean":
        return lambda v: _BOOL_TEXT[bool(v)]
    if kind == "String":
        return _quote
    return lambda v: repr(float(v))
