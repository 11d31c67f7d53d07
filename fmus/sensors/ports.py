"""FMI interface of the ``Sensors`` FMU (declared once, read by the slave and the build).

The outputs carry the names the controllers read (:mod:`fmus.common.controller_ports`) and the
allocator reads (``theta``); the inputs carry the suffix ``_true``. So the sensors stand between the
plant and the controller with ``plant.x -> sensors.x_true`` and ``sensors.x -> controller.x``; with
``"connections": "auto"`` the controller's ``x`` would match both ``plant.x`` and ``sensors.x``, and
the master refuses the ambiguity instead of silently bypassing the sensors.
"""

from __future__ import annotations

import math

from ..common.ports import PARAMETER, Port, real_input, real_output, real_parameter
from ..common.seeded import SEED_MAX
from .measurement import CHANNELS, DELAY_MAX

#: (channel, unit, what it measures, start value of the input)
_CHANNELS = (
    ("x", "m", "position x_A (inertial X, forward)", 0.0),
    ("z", "m", "position z_A (inertial Z, down)", 0.0),
    ("vx", "m/s", "velocity xdot_A", 0.0),
    ("vz", "m/s", "velocity zdot_A", 0.0),
    ("theta", "rad", "pitch angle theta (pi/2 = hover)", math.pi / 2),
    ("q", "rad/s", "pitch rate thetadot", 0.0),
)

INPUT_NAMES = tuple(f"{name}_true" for name in CHANNELS)

#: The output of the plant each input measures (``x_true`` <- ``plant.x``): how a loop wires the sensors in.
SOURCES: dict[str, str] = {f"{name}_true": name for name in CHANNELS}

INPUTS: tuple[Port, ...] = tuple(
    real_input(f"{name}_true", unit, f"True {what} (from the plant)", start) for name, unit, what, start in _CHANNELS
)

OUTPUTS: tuple[Port, ...] = tuple(
    real_output(name, unit, f"Measured {what}: true + bias + noise, delayed by delay_steps", (f"{name}_true",))
    for name, unit, what, _ in _CHANNELS
)

PARAMETERS: tuple[Port, ...] = (
    *(
        real_parameter(f"noise_{name}", unit, f"Standard deviation of the white noise on {name}; [0, inf)", 0.0, 0.0)
        for name, unit, _, _ in _CHANNELS
    ),
    *(real_parameter(f"bias_{name}", unit, f"Constant bias added to {name}", 0.0) for name, unit, _, _ in _CHANNELS),
    Port(
        "delay_steps",
        PARAMETER,
        "1",
        f"Delay of every measurement in whole communication steps; [0, {DELAY_MAX}]",
        0,
        "Integer",
        (),
        0,
        DELAY_MAX,
    ),
    Port("seed", PARAMETER, "1", "Seed of the measurement noise (PCG64); [0, 2^31 - 1]", 0, "Integer", (), 0, SEED_MAX),
)

PORTS: tuple[Port, ...] = INPUTS + OUTPUTS + PARAMETERS
