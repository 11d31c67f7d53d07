"""FMI interface of the ``Reference`` FMU (declared once, read by the slave and the build)."""

from __future__ import annotations

from ..common.ports import Port, real_output, string_parameter
from .trajectories import STATE_TRACKING

_TIME_ONLY = ()  # functions of time only: no direct feedthrough (the FMU has no inputs)

OUTPUTS: tuple[Port, ...] = (
    real_output("x_user", "m", "Reference position x_A,user along inertial X ((65) or (67))", _TIME_ONLY),
    real_output("z_user", "m", "Reference position z_A,user along inertial Z, down ((65) or (67))", _TIME_ONLY),
    real_output("vx_user", "m/s", "Time derivative of x_user (piecewise; impulses at jumps ignored)", _TIME_ONLY),
    real_output("vz_user", "m/s", "Time derivative of z_user (piecewise; impulses at jumps ignored)", _TIME_ONLY),
    real_output("ax_user", "m/s2", "Second time derivative of x_user (piecewise; impulses ignored)", _TIME_ONLY),
    real_output("az_user", "m/s2", "Second time derivative of z_user (piecewise; impulses ignored)", _TIME_ONLY),
)

PARAMETERS: tuple[Port, ...] = (
    string_parameter(
        "trajectory",
        "'state-tracking' ((65) as printed), 'state-tracking-continuous' (x_user = min(4.9 (t - 2.5), 110): "
        "a reading of (65)), 'state-tracking-c1' (the continuous reading with its corners blended: C1, as Sec "
        "IV.B asks), 'output-tracking' ((67) as printed), or the path of a CSV file with columns "
        "time, x_user, z_user [, vx_user, vz_user, ax_user, az_user]: an absolute path, or a path inside the "
        "FMU's resources folder (never looked up in the host's working directory)",
        STATE_TRACKING,
    ),
)

PORTS: tuple[Port, ...] = OUTPUTS + PARAMETERS
