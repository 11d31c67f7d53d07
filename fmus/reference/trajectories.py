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

import bisect
import csv
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np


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
T_SATURATION_CONTINUOUS = 2.5 + 110.0 / 4.9


def _sample(x: float, z: float, vx: float, vz: float) -> Sample:
    """A piecewise-linear sample (zero accelerations); ``+ 0.0`` turns ``-0.0`` (e.g. ``-0.4 * 0``) into 0."""
    return Sample(x + 0.0, z + 0.0, vx + 0.0, vz + 0.0, 0.0, 0.0)


def _z_state_tracking(t: float) -> tuple[float, float]:
    """``(z_user, d z_user / dt)`` of (65)."""
    if t < 0.0:
        return 0.0, 0.0
    if t < 5.0:
        return -0.4 * t, -0.4
    if t < 42.0:
        return -2.0, 0.0
    if t < 45.0:
        return -2.0 + 2.0 * (t - 42.0) / 3.0, 2.0 / 3.0
    return 0.0, 0.0


def state_tracking(t: float) -> Sample:
    """Reference trajectory (65) as printed (jumps of ``x_user`` at t = 2.5 s and 25 s)."""
    if 2.5 <= t < 25.0:
        x, vx = 4.9 * t, 4.9
    elif t >= 25.0:
        x, vx = 110.0, 0.0
    else:
        x, vx = 0.0, 0.0
    z, vz = _z_state_tracking(t)
    return _sample(x, z, vx, vz)


def state_tracking_continuous(t: float) -> Sample:
    """Continuous reading of (65): ``x_user = min(4.9 (t - 2.5), 110)`` for t >= 2.5 s, 0 before; z as (65)."""
    if t < 2.5:
        x, vx = 0.0, 0.0
    else:
        ramp = 4.9 * (t - 2.5)
        x, vx = (ramp, 4.9) if ramp < 110.0 else (110.0, 0.0)
    z, vz = _z_state_tracking(t)
    return _sample(x, z, vx, vz)


#: Blend durations of :func:`state_tracking_c1` [s]: the x corners last as long as the repeated
#: branch [2.5, 5) of (65); the z corners last 1 s.
BLEND_X = 2.5
BLEND_Z = 1.0


@lru_cache(maxsize=32)
def _polyline(knots: tuple[tuple[float, float], ...]) -> tuple[list[float], list[float], list[float]]:
    """Knot times, values and the slope of each segment (0 before the first and after the last knot)."""
    ts = [k[0] for k in knots]
    ys = [k[1] for k in knots]
    slopes = [0.0] + [(ys[i + 1] - ys[i]) / (ts[i + 1] - ts[i]) for i in range(len(ts) - 1)] + [0.0]
    return ts, ys, slopes


def blended_polyline(t: float, knots: Sequence[tuple[float, float]], blend: float) -> tuple[float, float, float]:
    """``(y, dy/dt, d2y/dt2)`` of the polyline through ``knots`` with its corners rounded.

    The polyline is constant before the first and after the last knot. Each
    corner at ``t_i > 0`` is replaced, on ``[t_i - blend/2, t_i + blend/2]``, by
    the parabola tangent to both segments (constant acceleration equal to the
    change of slope divided by ``blend``); a corner at ``t = 0`` is kept, since
    the trajectory starts there. The result is continuously differentiable.
    """
    ts, ys, slopes = _polyline(tuple(knots))
    for i, tc in enumerate(ts):
        s = t - (tc - blend / 2.0)
        if tc > 0.0 and 0.0 <= s < blend:
            acc = (slopes[i + 1] - slopes[i]) / blend
            y0 = ys[i] - slopes[i] * blend / 2.0
            return y0 + slopes[i] * s + 0.5 * acc * s * s, slopes[i] + acc * s, acc
    k = bisect.bisect_right(ts, t)
    if k == 0:
        return ys[0], 0.0, 0.0
    if k == len(ts):
        return ys[-1], 0.0, 0.0
    return ys[k - 1] + slopes[k] * (t - ts[k - 1]), slopes[k], 0.0


def state_tracking_c1(t: float) -> Sample:
    """Continuously differentiable reading of (65), for Sec IV.B's requirement on user trajectories.

    The continuous reading (:func:`state_tracking_continuous`: x from 0 at 2.5 s
    to 110 m at 24.949 s at 4.9 m/s; z down to -2 m at 5 s, held, back to 0 over
    [42, 45] s) with its corners rounded by :func:`blended_polyline`: x corners
    over :data:`BLEND_X` = 2.5 s (+-1.96 m/s2; x starts moving at 1.25 s), z
    corners over :data:`BLEND_Z` = 1 s. The corner of z at t = 0 is kept.
    """
    if t < 0.0:
        return Sample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    x, vx, ax = blended_polyline(t, ((2.5, 0.0), (T_SATURATION_CONTINUOUS, 110.0)), BLEND_X)
    z, vz, az = blended_polyline(t, ((0.0, 0.0), (5.0, -2.0), (42.0, -2.0), (45.0, 0.0)), BLEND_Z)
    return Sample(x + 0.0, z + 0.0, vx + 0.0, vz + 0.0, ax + 0.0, az + 0.0)


def output_tracking(t: float) -> Sample:
    """Reference trajectory (67) as printed (steps of ``z_user`` at t = 10 s and of ``x_user`` at t = 30 s)."""
    if t < 30.0:
        x, vx = 0.0, 0.0
    elif t < 32.0:
        x, vx = 13.0, 0.0
    elif t < 52.0:
        x, vx = 13.0 + 10.0 * (t - 32.0), 10.0
    else:
        x, vx = 213.0, 0.0
    if t < 10.0:
        z, vz = 0.0, 0.0
    elif t < 72.0:
        z, vz = -4.0, 0.0
    elif t < 82.0:
        z, vz = -4.0 + 0.4 * (t - 72.0), 0.4
    else:
        z, vz = 0.0, 0.0
    return _sample(x, z, vx, vz)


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
    """

    time: tuple[float, ...]
    x: tuple[float, ...]
    z: tuple[float, ...]
    extra: tuple[tuple[str, tuple[float, ...]], ...] = ()

    def __call__(self, t: float) -> Sample:
        times = self.time
        x = float(np.interp(t, times, self.x))
        z = float(np.interp(t, times, self.z))
        i = bisect.bisect_right(times, t) - 1
        if 0 <= i < len(times) - 1:
            dt = times[i + 1] - times[i]
            vx = (self.x[i + 1] - self.x[i]) / dt
            vz = (self.z[i + 1] - self.z[i]) / dt
        else:
            vx = vz = 0.0
        out = {"vx_user": vx, "vz_user": vz, "ax_user": 0.0, "az_user": 0.0}
        for name, column in self.extra:
            out[name] = float(np.interp(t, times, column))
        return Sample(x, z, out["vx_user"], out["vz_user"], out["ax_user"], out["az_user"])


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
