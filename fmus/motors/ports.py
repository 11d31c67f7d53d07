"""FMI interface of the ``Motors`` FMU (declared once, read by the slave and the build).

The outputs carry the names the plant reads (``T_upper``, ``T_lower``); the inputs carry the suffix
``_cmd``. So the motors stand between the allocator and the plant with ``allocator.T_upper ->
motors.T_upper_cmd`` and ``motors.T_upper -> plant.T_upper``; with ``"connections": "auto"`` the
plant's ``T_upper`` would match both ``allocator.T_upper`` and ``motors.T_upper``, and the master
refuses the ambiguity instead of silently bypassing the motors.
"""

from __future__ import annotations

from ..common.ports import Port, choice_parameter, real_input, real_output, real_parameter
from .lag import STATE, STEP_MEAN, UNLIMITED

_HOVER_THRUST = 2.0 * 9.81 / 2.0  # m g / 2 with Table 1 values, as the plant's thrust inputs start

PAIRS = ("T_upper", "T_lower")

#: The output of the allocator each input carries (``T_upper_cmd`` <- ``allocator.T_upper``): how a loop wires
#: the motors in.
SOURCES: dict[str, str] = {f"{pair}_cmd": pair for pair in PAIRS}

INPUTS: tuple[Port, ...] = (
    real_input(
        "T_upper_cmd", "N", "Commanded thrust of the upper propeller pair (from the allocator, (63))", _HOVER_THRUST
    ),
    real_input(
        "T_lower_cmd", "N", "Commanded thrust of the lower propeller pair (from the allocator, (64))", _HOVER_THRUST
    ),
)

OUTPUTS: tuple[Port, ...] = (
    real_output("T_upper", "N", "Realized thrust of the upper pair (to the plant): see 'output'", ("T_upper_cmd",)),
    real_output("T_lower", "N", "Realized thrust of the lower pair (to the plant): see 'output'", ("T_lower_cmd",)),
)

PARAMETERS: tuple[Port, ...] = (
    real_parameter("tau", "s", "Time constant of the first-order lag of each pair; 0 = no lag; [0, inf)", 0.0, 0.0),
    real_parameter(
        "T_min", "N", "Lowest thrust of each pair (default: the largest double, negated = no limit)", -UNLIMITED
    ),
    real_parameter("T_max", "N", "Highest thrust of each pair (default: the largest double = no limit)", UNLIMITED),
    real_parameter(
        "T_dot_max",
        "N/s",
        "Rate limit of each pair's thrust (default: the largest double = no limit); (0, inf)",
        UNLIMITED,
        1e-300,
    ),
    choice_parameter(
        "output",
        "Which thrust of each pair the outputs give",
        STEP_MEAN,
        {
            STEP_MEAN: "The mean thrust over the step starting at t_k, with the command of t_k acting through the lag.",
            STATE: "The thrust at t_k.",
        },
    ),
)

PORTS: tuple[Port, ...] = INPUTS + OUTPUTS + PARAMETERS
