"""A plain PD controller for the quad-biplane's longitudinal loop. Pure maths, no FMI.

Outer loop (position), with Z down as in the plant (docs/design.md section 1)::

    a_x = sat(ax_user + K_P_x (x_user - x) + K_D_x (vx_user - vx), a_max)
    a_z = sat(az_user + K_P_z (z_user - z) + K_D_z (vz_user - vz), a_max)
    F_Z = m (g - a_z),   F_X = sat(m a_x, F_Z tan(tilt_max))

(without aerodynamics m xdd = F_X and m zdd = m g - F_Z; sat(v, c) clips v to [-c, c], and a_max < g keeps
F_Z > 0). Command pitch: the direction of the requested thrust, theta_cmd = atan2(F_Z, F_X), so pi/2 is hover
and |theta_cmd - pi/2| <= tilt_max. Inner loop (attitude)::

    M_y = I_y (K_P_theta (theta_cmd - theta) - K_D_theta q)

No aerodynamics is compensated and nothing is integrated: the outputs at t_k are functions of the inputs at
t_k (direct feedthrough, no internal state), as the allocator (62)-(64) expects them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple


@dataclass(frozen=True)
class PDGains:
    """Mass and inertia the controller assumes, and the gains of both loops (see the module docstring)."""

    m: float = 2.0
    I_y: float = 0.08
    g: float = 9.81
    K_P_x: float = 4.0
    K_D_x: float = 4.0
    K_P_z: float = 4.0
    K_D_z: float = 4.0
    K_P_theta: float = 100.0
    K_D_theta: float = 20.0
    tilt_max: float = 0.5
    a_max: float = 5.0

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not math.isfinite(value):
                raise ValueError(f"{name} = {value!r} is not finite")
        if self.m <= 0 or self.I_y <= 0:
            raise ValueError(f"m = {self.m} and I_y = {self.I_y} must be > 0")
        if not 0.0 <= self.tilt_max < math.pi / 2:
            raise ValueError(f"tilt_max = {self.tilt_max} must be in [0, pi/2)")
        if not 0.0 <= self.a_max < self.g:
            raise ValueError(f"a_max = {self.a_max} must be in [0, g) so that F_Z > 0")


class PDOutputs(NamedTuple):
    """What the controller commands at one communication point, and its tracking errors."""

    F_X: float
    F_Z: float
    M_y: float
    theta_cmd: float
    e_x: float
    e_z: float
    e_theta: float


def saturate(value: float, limit: float) -> float:
    """``value`` clipped to [-limit, limit]."""
    return min(max(value, -limit), limit)


def pd_control(
    plant: tuple[float, float, float, float, float, float],
    reference: tuple[float, float, float, float, float, float],
    gains: PDGains,
) -> PDOutputs:
    """The PD law.

    Args:
        plant: x, z [m], vx, vz [m/s], theta [rad], q [rad/s] (the plant's outputs).
        reference: x_user, z_user [m], vx_user, vz_user [m/s], ax_user, az_user [m/s2].
        gains: see :class:`PDGains`.
    """
    x, z, vx, vz, theta, q = plant
    x_u, z_u, vx_u, vz_u, ax_u, az_u = reference
    g = gains
    a_x = saturate(ax_u + g.K_P_x * (x_u - x) + g.K_D_x * (vx_u - vx), g.a_max)
    a_z = saturate(az_u + g.K_P_z * (z_u - z) + g.K_D_z * (vz_u - vz), g.a_max)
    F_Z = g.m * (g.g - a_z)
    F_X = saturate(g.m * a_x, F_Z * math.tan(g.tilt_max)) + 0.0  # + 0.0: -0.0 -> 0.0, so that rest is hover
    theta_cmd = math.atan2(F_Z, F_X)
    M_y = g.I_y * (g.K_P_theta * (theta_cmd - theta) - g.K_D_theta * q)
    return PDOutputs(F_X, F_Z, M_y, theta_cmd, x - x_u, z - z_u, theta - theta_cmd)
