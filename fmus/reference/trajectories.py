"""User-defined reference trajectories x_A,user(t), z_A,user(t) and their derivatives. Pure maths, no FMI.

Every trajectory is a callable ``t -> Sample(x, z, vx, vz, ax, az)`` (SI units:
m, m/s, m/s2; Z points down, so altitude is ``-z``).

- ``"state-tracking"``: (65) of Sec V.A as printed. ``x_user = 4.9 t`` on
  ``[2.5, 25)`` jumps from 0 to 12.25 m at ``t = 2.5`` s and from 122.5 to
  110 m at ``t = 25`` s (docs/design.md section 5.11).
- ``"state-tracking-continuous"``: a reading of (65), not the paper:
  ``x_user = min(4.9 (t - 2.5), 110)`` for ``t >= 2.5`` (0 before), which
  reaches 110 m at ``t = 2.5 + 110/4.9 = 24.949 s``; ``z_user`` as (65).
- ``"state-tracking-c1"``: a reading of (65), not the paper: the continuous
  reading with every change of slope replaced by a parabolic blend, so that
  the trajectory is continuously differentiable as Sec IV.B requires of a
  user-defined trajectory (:func:`state_tracking_c1`).
- ``"output-tracking"``: (67) of Sec V.B as printed, with its steps at
  ``t = 10`` s (``z_user``: 0 -> -4 m) and ``t = 30`` s (``x_user``: 0 -> 13 m).
- ``"csv"``: the table of a CSV file (:func:`load_csv`): columns ``time, x_user, z_user``, linear
  interpolation; the file (the FMU's ``trajectory_file``) an absolute path as given, a relative one inside
  the FMU's resources folder only (:func:`resolve_csv`).

Derivatives of the analytic trajectories are the exact piecewise derivatives:
on each half-open interval ``[t_i, t_i+1)`` of the printed cases, so at a
breakpoint the derivative of the segment that starts there is returned
(right derivative). The Dirac impulses of the velocity at the jumps and of the
acceleration at the kinks are ignored; all three printed trajectories are
piecewise linear, so their accelerations are identically 0. The paper defines
the trajectories for ``t >= t0 = 0``; for ``t < 0`` they are held at their
``t = 0`` value with zero derivatives.
"""

from __future__ import annotations

import csv
import math
import os
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple

from ..common import native

core = native.load(__package__, "core")


class Sample(NamedTuple):
    """Reference position, velocity and acceleration at one time."""

    x: float  #: x_A,user [m]
    z: float  #: z_A,user [m] (down)
    vx: float  #: d x_A,user / dt [m/s]
    vz: float  #: d z_A,user / dt [m/s]
    ax: float  #: d2 x_A,user / dt2 [m/s2]
    az: float  #: d2 z_A,user / dt2 [m/s2]


Trajectory = Callable[[float], Sample]

STATE_TRACKING = "state-tracking"
STATE_TRACKING_CONTINUOUS = "state-tracking-continuous"
STATE_TRACKING_C1 = "state-tracking-c1"
OUTPUT_TRACKING = "output-tracking"
NAMES = (STATE_TRACKING, STATE_TRACKING_CONTINUOUS, STATE_TRACKING_C1, OUTPUT_TRACKING)
#: The trajectory read from a file (the FMU's ``trajectory_file``).
CSV = "csv"
#: Every value of the FMU's ``trajectory``: the items of its Enumeration, in order.
ITEMS = (*NAMES, CSV)

CSV_REQUIRED = ("time", "x_user", "z_user")
CSV_OPTIONAL = ("vx_user", "vz_user", "ax_user", "az_user")

#: Time at which the continuous reading of (65) reaches 110 m.
T_SATURATION_CONTINUOUS = core.T_SATURATION_CONTINUOUS
#: Blend durations of :func:`state_tracking_c1` [s]: the x corners last as long as the repeated
#: branch [2.5, 5) of (65); the z corners last 1 s.
BLEND_X = core.BLEND_X
BLEND_Z = core.BLEND_Z
#: The kind of :class:`.core.ReferenceCore` of each item of the FMU's ``trajectory``.
KINDS = {
    STATE_TRACKING: core.STATE_TRACKING,
    STATE_TRACKING_CONTINUOUS: core.STATE_TRACKING_CONTINUOUS,
    STATE_TRACKING_C1: core.STATE_TRACKING_C1,
    OUTPUT_TRACKING: core.OUTPUT_TRACKING,
    CSV: core.CSV,
}
_EMPTY = array("d")
_SAMPLE_ZERO = (0.0,) * len(core.OUTPUTS)


def _sampled(trajectory: core.ReferenceCore, t: float) -> Sample:
    out = array("d", _SAMPLE_ZERO)
    trajectory.outputs(t, out)
    return Sample(*out)


def state_tracking(t: float) -> Sample:
    """Reference trajectory (65) as printed (jumps of ``x_user`` at t = 2.5 s and 25 s)."""
    return _sampled(_STATE_TRACKING, t)


def state_tracking_continuous(t: float) -> Sample:
    """Continuous reading of (65): ``x_user = min(4.9 (t - 2.5), 110)`` for t >= 2.5 s, 0 before; z as (65)."""
    return _sampled(_STATE_TRACKING_CONTINUOUS, t)


@lru_cache(maxsize=32)
def _polyline(knots: tuple[tuple[float, float], ...], blend: float) -> array:
    """The table of :func:`.core.blended` (knots, values and the slope of each segment)."""
    return array("d", core.polyline_table(knots, blend))


def blended_polyline(t: float, knots: Sequence[tuple[float, float]], blend: float) -> tuple[float, float, float]:
    """``(y, dy/dt, d2y/dt2)`` of the polyline through ``knots`` with its corners rounded (:func:`.core.blended`).

    The polyline is constant before the first and after the last knot. Each
    corner at ``t_i > 0`` is replaced, on ``[t_i - blend/2, t_i + blend/2]``, by
    the parabola tangent to both segments (constant acceleration equal to the
    change of slope divided by ``blend``); a corner at ``t = 0`` is kept, since
    the trajectory starts there. The result is continuously differentiable.
    """
    out = array("d", _SAMPLE_ZERO)
    core.blended(t, _polyline(tuple(knots), float(blend)), 0, out, 0)
    return out[0], out[2], out[4]


def state_tracking_c1(t: float) -> Sample:
    """Continuously differentiable reading of (65), for Sec IV.B's requirement on user trajectories.

    The continuous reading (:func:`state_tracking_continuous`: x from 0 at 2.5 s
    to 110 m at 24.949 s at 4.9 m/s; z down to -2 m at 5 s, held, back to 0 over
    [42, 45] s) with its corners rounded by :func:`blended_polyline`: x corners
    over :data:`BLEND_X` = 2.5 s (+-1.96 m/s2; x starts moving at 1.25 s), z
    corners over :data:`BLEND_Z` = 1 s. The corner of z at t = 0 is kept.
    """
    return _sampled(_STATE_TRACKING_C1, t)


def output_tracking(t: float) -> Sample:
    """Reference trajectory (67) as printed (steps of ``z_user`` at t = 10 s and of ``x_user`` at t = 30 s)."""
    return _sampled(_OUTPUT_TRACKING, t)


def analytic_core(name: str) -> core.ReferenceCore:
    """A new :class:`.core.ReferenceCore` of the analytic trajectory ``name`` (one of :data:`NAMES`)."""
    kind = KINDS[name]
    return core.ReferenceCore(kind, array("d", core.c1_table()) if kind == core.STATE_TRACKING_C1 else _EMPTY)


_STATE_TRACKING = analytic_core(STATE_TRACKING)
_STATE_TRACKING_CONTINUOUS = analytic_core(STATE_TRACKING_CONTINUOUS)
_STATE_TRACKING_C1 = analytic_core(STATE_TRACKING_C1)
_OUTPUT_TRACKING = analytic_core(OUTPUT_TRACKING)


ANALYTIC: dict[str, Trajectory] = {
    STATE_TRACKING: state_tracking,
    STATE_TRACKING_CONTINUOUS: state_tracking_continuous,
    STATE_TRACKING_C1: state_tracking_c1,
    OUTPUT_TRACKING: output_tracking,
}


@dataclass(frozen=True)
class CsvTrajectory:
    """A tabulated trajectory: linear interpolation in ``time``, held constant outside its range.

    Velocities are the slope of the segment ``[t_i, t_i+1)`` that contains ``t``
    (0 outside the table and at its last time) and accelerations are 0, unless
    the table has the columns ``vx_user``, ``vz_user``, ``ax_user``, ``az_user``:
    each of those present is interpolated (and held outside the range) instead.
    Interpolation is ``numpy.interp``'s, computed by :class:`.core.ReferenceCore` on :attr:`table`.
    """

    time: tuple[float, ...]
    x: tuple[float, ...]
    z: tuple[float, ...]
    extra: tuple[tuple[str, tuple[float, ...]], ...] = ()
    #: The flat table of :func:`.core.csv_table`.
    table: array = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "table", array("d", core.csv_table(self.time, self.x, self.z, dict(self.extra))))
        object.__setattr__(self, "_core", core.ReferenceCore(core.CSV, self.table))

    def __call__(self, t: float) -> Sample:
        return _sampled(self._core, t)  # type: ignore[attr-defined]


def _columns_found(header: Sequence[str]) -> str:
    """The header's known column names, and how many others: never the other cells' text (see :func:`load_csv`)."""
    known = [name for name in header if name in CSV_REQUIRED + CSV_OPTIONAL]
    others = len(header) - len(known)
    parts = [", ".join(known)] if known else []
    if others:
        parts.append(f"{others} other column{'s' if others > 1 else ''}")
    return " and ".join(parts) if parts else "no column"


def load_csv(path: str | os.PathLike[str]) -> CsvTrajectory:
    """Read a trajectory table: a header row, then rows of numbers; columns in any order.

    Required columns ``time`` [s] (strictly increasing), ``x_user``, ``z_user`` [m];
    optional ``vx_user``, ``vz_user`` [m/s], ``ax_user``, ``az_user`` [m/s2];
    other columns are ignored. Raises ValueError (one line) on any problem,
    OSError if the file cannot be read. A message names rows, counts and the
    known column names only, never the text of a cell: the path is the host's
    input, so the file may be anyone's, and the message reaches the host's log.
    """
    with open(path, newline="", encoding="utf-8-sig") as f:
        rows = [row for row in csv.reader(f) if row and any(cell.strip() for cell in row)]
    if not rows:
        raise ValueError("the CSV file is empty")
    header = [cell.strip() for cell in rows[0]]
    if len(set(header)) != len(header):
        twice = sorted({n for n in header if header.count(n) > 1 and n in CSV_REQUIRED + CSV_OPTIONAL})
        raise ValueError(
            f"the CSV header names column {', '.join(twice)} twice" if twice else "the CSV header names a column twice"
        )
    missing = [name for name in CSV_REQUIRED if name not in header]
    if missing:
        raise ValueError(f"the CSV file has no column {', '.join(missing)} (found {_columns_found(header)})")
    data = rows[1:]
    if not data:
        raise ValueError("the CSV file has a header but no data row")
    wanted = [name for name in CSV_REQUIRED + CSV_OPTIONAL if name in header]
    columns: dict[str, list[float]] = {name: [] for name in wanted}
    for lineno, row in enumerate(data, start=2):
        if len(row) != len(header):
            raise ValueError(f"CSV row {lineno} has {len(row)} fields, the header has {len(header)}")
        for name in wanted:
            try:
                value = float(row[header.index(name)])
            except ValueError:
                raise ValueError(f"CSV row {lineno}, column {name}: not a number") from None
            if not math.isfinite(value):
                raise ValueError(f"CSV row {lineno}, column {name}: not finite")
            columns[name].append(value)
    time = columns["time"]
    for k in range(1, len(time)):
        if not time[k] > time[k - 1]:
            raise ValueError(f"CSV time is not strictly increasing at row {k + 2} (not after row {k + 1})")
    extra = tuple((name, tuple(columns[name])) for name in CSV_OPTIONAL if name in columns)
    return CsvTrajectory(tuple(time), tuple(columns["x_user"]), tuple(columns["z_user"]), extra)


def _allowed() -> str:
    return (
        f"allowed: a CSV file with columns {', '.join(CSV_REQUIRED)}: an absolute path, "
        "or a path relative to the FMU's resources folder"
    )


def resolve_csv(file: str, search_dirs: Sequence[str | os.PathLike[str]] = ()) -> str:
    """The file ``trajectory_file`` names: an absolute path as given; a relative one in ``search_dirs`` only.

    The FMU passes its resources folder, the one folder FMI 2.0 gives an FMU (fmi2Instantiate's
    ``fmuResourceLocation``, sec 2.1.5). A relative path is never resolved against the host's working
    directory: the same FMU and parameters then read the same file in every host (fmpy, a C host, a
    campaign's worker), and a name typed for one folder cannot pick up another folder's file. A relative
    path whose file, symbolic links followed, is outside the folder it was looked up in (``../``) is
    refused. Raises ValueError (one line, naming ``trajectory_file``) if there is no such file.
    """
    if "\x00" in file:  # no file name holds one (os.path would raise a bare ValueError)
        raise ValueError(f"trajectory_file = {file!r} is not a file name (a NUL character); {_allowed()}")
    if os.path.isabs(file):
        if not os.path.isfile(file):
            raise ValueError(f"trajectory_file = {file!r} is not an existing file; {_allowed()}")
        return file
    roots = [os.path.realpath(os.fspath(d)) for d in search_dirs]
    if not roots:
        raise ValueError(
            f"trajectory_file = {file!r} is not an absolute path, and this instance has no resources folder to "
            f"look a relative path up in; {_allowed()}"
        )
    for root in roots:
        path = os.path.realpath(os.path.join(root, file))
        if os.path.commonpath([root, path]) != root:
            raise ValueError(
                f"trajectory_file = {file!r} leads out of the FMU's resources folder ({root}); {_allowed()}"
            )
        if os.path.isfile(path):
            return path
    raise ValueError(
        f"trajectory_file = {file!r} is not a file in the FMU's resources folder ({', '.join(roots)}; a relative "
        f"path is looked up there only, not in the working directory); {_allowed()}"
    )


def read_trajectory_file(file: str, search_dirs: Sequence[str | os.PathLike[str]] = ()) -> CsvTrajectory:
    """The table of the CSV file ``file`` (found by :func:`resolve_csv`); a one-line ValueError naming
    ``trajectory_file`` if it cannot be used."""
    path = resolve_csv(file, search_dirs)
    try:
        return load_csv(path)
    except UnicodeDecodeError:
        reason = "it is not UTF-8 text"
    except csv.Error:  # its messages are fixed texts; still, say what is wrong in our words
        reason = "it is not well-formed CSV (a NUL byte, an unclosed quote or an overlong field)"
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
    except ValueError as exc:
        reason = str(exc)
    raise ValueError(f"trajectory_file = {file!r}: cannot use it as a CSV trajectory: {reason}; {_allowed()}")


def make_trajectory(name: str, file: str = "", search_dirs: Sequence[str | os.PathLike[str]] = ()) -> Trajectory:
    """The trajectory ``name`` (one of :data:`ITEMS`): an analytic one, or for ``"csv"`` the table of ``file``.

    The FMU's two parameters, ``trajectory`` and ``trajectory_file``: the file is read for ``"csv"`` only, and
    refused with any other name rather than silently ignored (``search_dirs``: the FMU passes its resources
    folder). Raises ValueError with a one-line message naming the parameter, the value and what is allowed.
    """
    if name == CSV:
        if not file:
            raise ValueError(
                f"trajectory = {CSV!r} reads the CSV file trajectory_file, which is empty; give trajectory_file "
                f"({_allowed()})"
            )
        return read_trajectory_file(file, search_dirs)
    if name not in ANALYTIC:
        allowed = ", ".join(repr(n) for n in ITEMS)
        raise ValueError(f"trajectory = {name!r} is not one of {allowed}")
    if file:
        raise ValueError(
            f"trajectory_file = {file!r} is given, but trajectory = {name!r} reads no file; set trajectory = "
            f"{CSV!r} to fly the file, or leave trajectory_file empty"
        )
    return ANALYTIC[name]


def reference_core(name: str, file: str = "", search_dirs: Sequence[str | os.PathLike[str]] = ()) -> core.ReferenceCore:
    """A new :class:`.core.ReferenceCore` of the trajectory :func:`make_trajectory` makes (its refusals too)."""
    trajectory = make_trajectory(name, file, search_dirs)
    if isinstance(trajectory, CsvTrajectory):
        return core.ReferenceCore(core.CSV, trajectory.table)
    return analytic_core(name)
