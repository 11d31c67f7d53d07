"""The inputs every controller of the tail-sitter loop reads (docs/design.md section 1).

``MRACController`` and ``PDController`` declare the same inputs, so the master and an SSP take either;
an FMU ships ``fmus/common`` beside its own folder, which is why the declaration lives here.
"""

from __future__ import annotations

import math

from .ports import Port, real_input

CONTROLLER_INPUTS: tuple[Port, ...] = (
    real_input("x", "m", "plant position x_A (inertial X, forward)"),
    real_input("z", "m", "plant position z_A (inertial Z, down)"),
    real_input("vx", "m/s", "plant velocity xdot_A"),
    real_input("vz", "m/s", "plant velocity zdot_A"),
    real_input("theta", "rad", "plant pitch angle theta (pi/2 = hover)", math.pi / 2),
    real_input("q", "rad/s", "plant pitch rate thetadot"),
    real_input("x_user", "m", "user reference x_A,user (65)"),
    real_input("z_user", "m", "user reference z_A,user (65)"),
    real_input("vx_user", "m/s", "derivative of x_A,user, in r(t) (Sec IV.E)"),
    real_input("vz_user", "m/s", "derivative of z_A,user, in r(t) (Sec IV.E)"),
    real_input("ax_user", "m/s2", "second derivative of x_A,user, in r(t) (Sec IV.E)"),
    real_input("az_user", "m/s2", "second derivative of z_A,user, in r(t) (Sec IV.E)"),
)

#: The plant's state the controllers read, x_p = [x, z, vx, vz, theta, q] (names of the first six inputs).
PLANT_STATE: tuple[str, ...] = tuple(p.name for p in CONTROLLER_INPUTS[:6])
#: The user's reference the controllers read, [x_user, z_user, vx_user, vz_user, ax_user, az_user].
REFERENCE_SIGNALS: tuple[str, ...] = tuple(p.name for p in CONTROLLER_INPUTS[6:])
