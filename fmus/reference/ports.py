"""FMI interface of the ``Reference`` FMU (declared once, read by the slave and the build)."""

from __future__ import annotations

from ..common.ports import Port, choice_parameter, real_output, string_parameter
from .trajectories import CSV, OUTPUT_TRACKING, STATE_TRACKING, STATE_TRACKING_C1, STATE_TRACKING_CONTINUOUS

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
    choice_parameter(
        "trajectory",
        "The user-defined trajectory x_A,user(t), z_A,user(t): one of the paper's, or a CSV table (trajectory_file)",
        STATE_TRACKING,
        {
            STATE_TRACKING: "(65) as printed (Sec V.A).",
            STATE_TRACKING_CONTINUOUS: "A reading of (65): x_user = min(4.9 (t - 2.5), 110), z_user as (65).",
            STATE_TRACKING_C1: "The continuous reading of (65) with its corners blended: C1, as Sec IV.B asks.",
            OUTPUT_TRACKING: "(67) as printed (Sec V.B).",
            CSV: "The table of the CSV file trajectory_file.",
        },
    ),
    string_parameter(
        "trajectory_file",
        "CSV file of the trajectory, read if trajectory = 'csv' (and refused otherwise): columns time, x_user, "
        "z_user [, vx_user, vz_user, ax_user, az_user]; an absolute path, or a path inside the FMU's resources "
        "folder (never looked up in the host's working directory)",
        "",
    ),
)

PORTS: tuple[Port, ...] = OUTPUTS + PARAMETERS
