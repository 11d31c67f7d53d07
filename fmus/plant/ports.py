"""FMI interface of the ``QuadBiplane`` plant FMU (declared once, read by the slave and the build)."""

from __future__ import annotations

import math

from ..common.ports import Port, choice_parameter, real_input, real_output, real_parameter

#: Smallest value accepted for strictly positive quantities.
TINY = 1e-9

_HOVER_THRUST = 2.0 * 9.81 / 2.0  # m g / 2 with Table 1 values: the plant alone hovers

INPUTS: tuple[Port, ...] = (
    real_input("T_upper", "N", "Sum of the thrusts of the two upper propellers (44), (45), (47)", _HOVER_THRUST),
    real_input("T_lower", "N", "Sum of the thrusts of the two lower propellers (44), (45), (47)", _HOVER_THRUST),
    real_input("F_X", "N", "Diagnostic: horizontal force, used only if actuation = 'direct-forces'"),
    real_input("F_Z", "N", "Diagnostic: vertical force (> 0 up), used only if actuation = 'direct-forces'"),
    real_input("M_y", "N.m", "Diagnostic: pitch moment, used only if actuation = 'direct-forces'"),
    real_input("w_x", "m/s", "Wind along inertial X, held over the step: the aerodynamics use xdot - w_x"),
    real_input("w_z", "m/s", "Wind along inertial Z (down), held over the step: the aerodynamics use zdot - w_z"),
)

_STATE = ()  # outputs are functions of the state only: no direct feedthrough (the wind acts through the step)

OUTPUTS: tuple[Port, ...] = (
    real_output("x", "m", "Position x_A along the inertial X axis (forward) (42)", _STATE),
    real_output("z", "m", "Position z_A along the inertial Z axis (down; altitude is -z) (43)", _STATE),
    real_output("vx", "m/s", "Velocity x_A dot along X (42)", _STATE),
    real_output("vz", "m/s", "Velocity z_A dot along Z (down) (43)", _STATE),
    real_output("theta", "rad", "Pitch angle; pi/2 is hover with the thrust pointing up (46)", _STATE),
    real_output("q", "rad/s", "Pitch rate theta dot (46)", _STATE),
    real_output(
        "alpha", "rad", "Diagnostic: alpha = atan2(vz - w_z, vx - w_x) as defined after (45), 0 at rest", _STATE
    ),
    real_output("gamma", "rad", "Diagnostic: gamma = theta - alpha as defined after (45)", _STATE),
    real_output("L", "N", "Diagnostic: lift 0.5 rho |v|^2 S C_l(alpha), (52)", _STATE),
    real_output("D", "N", "Diagnostic: drag 0.5 rho |v|^2 S C_d(alpha), (51)", _STATE),
    real_output("M_a", "N.m", "Diagnostic: aerodynamic moment 0.5 rho |v|^2 S l C_m(alpha), (53)", _STATE),
)

PARAMETERS: tuple[Port, ...] = (
    real_parameter("m", "kg", "Mass (Table 1); (0, inf)", 2.0, TINY),
    real_parameter("I_y", "kg.m2", "Moment of inertia about y_body (46) (Table 1); (0, inf)", 0.08, TINY),
    real_parameter("l", "m", "Arm of each propeller pair about the centre of mass (47) (Table 1); (0, inf)", 0.5, TINY),
    real_parameter("rho", "kg/m3", "Air density (Table 1); [0, inf), 0 switches the aerodynamics off", 1.225, 0.0),
    real_parameter("S", "m2", "Wing planform area (Table 1); [0, inf)", 0.5, 0.0),
    real_parameter("g", "m/s2", "Gravitational acceleration (Sec V); [0, inf)", 9.81, 0.0),
    real_parameter("C_l0", "1", "Lift coefficient at alpha = 0, (52) (Table 1); [0, inf) as after (53)", 0.0, 0.0),
    real_parameter("C_la", "1/rad", "Lift coefficient slope in alpha, (52) (Table 1)", 0.07),
    real_parameter("C_d0", "1", "Drag coefficient at alpha = 0, (51) (Table 1); [0, inf)", 0.1, 0.0),
    real_parameter("C_da", "1/rad", "Drag coefficient slope in alpha, (51) (Table 1); [0, inf)", 0.17, 0.0),
    real_parameter("C_m0", "1", "Moment coefficient at alpha = 0, (53) (Table 1); [0, inf) as after (53)", 0.0, 0.0),
    real_parameter("C_ma", "1/rad", "Moment coefficient slope in alpha, (53) (Table 1)", 0.01),
    real_parameter("x0", "m", "Initial x_A (Sec V: 0)", 0.0),
    real_parameter("z0", "m", "Initial z_A (Sec V: 0)", 0.0),
    real_parameter("vx0", "m/s", "Initial x_A dot (Sec V: 0)", 0.0),
    real_parameter("vz0", "m/s", "Initial z_A dot (Sec V: 0)", 0.0),
    real_parameter("theta0", "rad", "Initial pitch angle (Sec V: pi/2, hover)", math.pi / 2),
    real_parameter("q0", "rad/s", "Initial pitch rate (Sec V: 0)", 0.0),
    real_parameter(
        "h_max",
        "s",
        "Longest internal RK4 substep: each communication step is split into equal substeps no longer than this",
        1e-3,
        TINY,
    ),
    choice_parameter(
        "actuation",
        "What drives the vehicle: its thrusts, or (a diagnostic) the forces and moment as given",
        "thrust",
        {
            "thrust": "The vehicle: T_upper, T_lower act through (44), (45), (47).",
            "direct-forces": "A diagnostic, not a vehicle: F_X, F_Z, M_y are applied as given, bypassing the thrust "
            "realization.",
        },
    ),
)

PORTS: tuple[Port, ...] = INPUTS + OUTPUTS + PARAMETERS

#: Parameter names that build :class:`.dynamics.PlantParameters`, in its field order.
PHYSICAL = ("m", "I_y", "l", "rho", "S", "g", "C_l0", "C_la", "C_d0", "C_da", "C_m0", "C_ma")
#: Parameter names of the initial state, in state order.
INITIAL = ("x0", "z0", "vx0", "vz0", "theta0", "q0")
