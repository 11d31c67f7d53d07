"""FMI interface of the ``ThrustAllocator`` FMU (declared once, read by the slave and the build)."""

from __future__ import annotations

import math

from ..common.ports import Port, choice_parameter, real_input, real_output, real_parameter
from .allocation import FULL, MOMENT_ONLY

#: Largest theta_max accepted: theta_max must be < pi/2 so that cos(theta_cmd - theta) > 0 in (62).
THETA_MAX_HIGH = math.pi / 2 - 1e-12

INPUTS: tuple[Port, ...] = (
    real_input("F_X", "N", "Requested thrust force along inertial X (55)"),
    real_input("F_Z", "N", "Requested thrust force along inertial Z, positive pushes up (56)"),
    real_input("M_y", "N.m", "Requested moment of the thrust force (60)"),
    real_input("theta_cmd", "rad", "Command pitch angle (58)", math.pi / 2),
    real_input("theta", "rad", "Measured pitch angle (46)", math.pi / 2),
)

OUTPUTS: tuple[Port, ...] = (
    real_output("T_upper", "N", "Thrust of the upper propeller pair (63)"),
    real_output("T_lower", "N", "Thrust of the lower propeller pair (64)"),
    real_output("T_hat", "N", "Total thrust computed by (62)"),
    real_output("case_63", "1", "Row of (63)/(64) that applied: 1..5 (0 for non-finite inputs)"),
)

#: The thrusts the plant takes, (44), (45), (47).
THRUSTS: tuple[Port, ...] = OUTPUTS[:2]

PARAMETERS: tuple[Port, ...] = (
    real_parameter("l", "m", "Arm of each propeller pair about the centre of mass (47) (Table 1); (0, inf)", 0.5, 1e-9),
    real_parameter(
        "theta_max",
        "rad",
        "Attitude error threshold of (62)-(64) (Table 1: 35 deg); [0, pi/2)",
        math.radians(35.0),
        0.0,
        THETA_MAX_HIGH,
    ),
    choice_parameter(
        "large_error_thrust",
        "Thrust of cases 4, 5 of (63)/(64), where |theta_cmd - theta| > theta_max",
        MOMENT_ONLY,
        {
            MOMENT_ONLY: "The thrust realises |M_y|/l only, as (63)/(64) print it.",
            FULL: "The thrust keeps T_hat and adds |M_y| with the sign of the error (the text after (64)).",
        },
    ),
)

PORTS: tuple[Port, ...] = INPUTS + OUTPUTS + PARAMETERS
