"""FMI interface of the ``Wind`` FMU (declared once, read by the slave and the build)."""

from __future__ import annotations

import math

from ..common.ports import PARAMETER, Port, choice_parameter, real_output, real_parameter
from ..common.seeded import SEED_MAX
from .dryden import H_CEILING
from .gust import PULSE, RAMP

_NO_INPUTS = ()  # the FMU has no inputs: every output is a function of time and the parameters

OUTPUTS: tuple[Port, ...] = (
    real_output("w_x", "m/s", "Wind velocity along inertial X (forward): steady + gust + Dryden u", _NO_INPUTS),
    real_output(
        "w_z", "m/s", "Wind velocity along inertial Z (down; > 0 blows downwards): steady + gust + Dryden w", _NO_INPUTS
    ),
    real_output("u_g", "m/s", "Diagnostic: Dryden longitudinal turbulence u (along X), part of w_x", _NO_INPUTS),
    real_output("w_g", "m/s", "Diagnostic: Dryden vertical turbulence w (along Z, down), part of w_z", _NO_INPUTS),
    real_output(
        "sigma_u", "m/s", "Diagnostic: RMS intensity of u, sigma_w / (0.177 + 0.000823 h)^0.4 (MIL-F-8785C)", _NO_INPUTS
    ),
    real_output("sigma_w", "m/s", "Diagnostic: RMS intensity of w, 0.1 W20 (MIL-F-8785C)", _NO_INPUTS),
    real_output("L_u", "m", "Diagnostic: scale length of u, h / (0.177 + 0.000823 h)^1.2 (h in ft)", _NO_INPUTS),
    real_output("L_w", "m", "Diagnostic: scale length of w, h (at least 10 ft)", _NO_INPUTS),
)

PARAMETERS: tuple[Port, ...] = (
    real_parameter("steady_x", "m/s", "Steady wind along inertial X", 0.0),
    real_parameter("steady_z", "m/s", "Steady wind along inertial Z (down)", 0.0),
    real_parameter("gust_amplitude", "m/s", "1-cosine gust amplitude v_m (MIL-F-8785C sec. 3.7); [0, inf)", 0.0, 0.0),
    real_parameter(
        "gust_direction",
        "rad",
        "Direction of the gust velocity from +X towards +Z (down): 0 along +X, pi/2 down, -pi/2 up; [-pi, pi]",
        0.0,
        -math.pi,
        math.pi,
    ),
    real_parameter("gust_start", "s", "Time at which the gust starts", 0.0),
    real_parameter(
        "gust_duration", "s", "Build-up time t_m of the gust (gust length d_m / airspeed); (0, inf)", 1.0, 1e-9
    ),
    choice_parameter(
        "gust_shape",
        "Shape of the 1-cosine gust in time (MIL-F-8785C sec. 3.7)",
        RAMP,
        {
            RAMP: "1-cosine up over gust_duration, then held (MIL-F-8785C sec. 3.7).",
            PULSE: "The full 1-cosine: up over gust_duration and back to 0 over the same time.",
        },
    ),
    real_parameter(
        "W20",
        "m/s",
        "Dryden turbulence: mean wind speed at 20 ft (light 7.72, moderate 15.43, severe 23.15); 0 = no "
        "turbulence; [0, inf)",
        0.0,
        0.0,
    ),
    real_parameter(
        "altitude",
        "m",
        "Dryden turbulence: height above ground of the low-altitude model (values at 10 ft = 3.048 m below it); "
        "[0, 304.8]",
        2.0,
        0.0,
        H_CEILING,
    ),
    real_parameter(
        "V", "m/s", "Dryden turbulence: nominal airspeed through the frozen field (T = L / V); [0, inf)", 5.0, 0.0
    ),
    real_parameter(
        "V_min", "m/s", "Dryden turbulence: floor of the airspeed, used as max(V, V_min) at hover; (0, inf)", 1.0, 1e-3
    ),
    Port(
        "seed",
        PARAMETER,
        "1",
        "Seed of the turbulence's white noise (PCG64); [0, 2^31 - 1]",
        0,
        "Integer",
        (),
        0,
        SEED_MAX,
    ),
)

PORTS: tuple[Port, ...] = OUTPUTS + PARAMETERS
