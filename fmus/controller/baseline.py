"""Baseline of the inner and outer loops: estimated aerodynamics and the feedback linearizations (55), (56), (60).

Angles keep the paper's definitions (Sec IV.A): alpha = atan2(zdot, xdot) (called the angle of attack) and
gamma = theta - alpha (called the flight path angle); Theta and Phi of the Appendix are built on them. At zero
speed alpha = atan2(0, 0) = 0 and every aerodynamic term vanishes with ||v||^2.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class AeroAngles(NamedTuple):
    """alpha = atan2(zdot, xdot), gamma = theta - alpha and v2 = ||v||^2 = xdot^2 + zdot^2 (Sec IV.A)."""

    alpha: float
    gamma: float
    v2: float


def aero_angles(vx: float, vz: float, theta: float) -> AeroAngles:
    """alpha, gamma and ||v||^2 from the inertial velocity (xdot, zdot) and the pitch theta (Sec IV.A)."""
    vx, vz, theta = float(vx), float(vz), float(theta)
    alpha = math.atan2(vz, vx)
    return AeroAngles(alpha, theta - alpha, vx * vx + vz * vz)


class EstimatedAero(NamedTuple):
    """Estimated lift, drag and moment with the hat coefficients (Table 1).

    L_hat = 1/2 rho_hat ||v||^2 S_hat (C_l0_hat + C_la_hat alpha),
    D_hat = 1/2 rho_hat ||v||^2 S_hat (C_d0_hat + C_da_hat alpha),
    M_hat = 1/2 rho_hat ||v||^2 S_hat l (C_m0_hat + C_ma_hat alpha).
    """

    L_hat: float
    D_hat: float
    M_hat: float


def estimated_aero(
    angles: AeroAngles,
    rho_hat: float,
    S_hat: float,
    l: float,
    C_l0_hat: float,
    C_la_hat: float,
    C_d0_hat: float,
    C_da_hat: float,
    C_m0_hat: float,
    C_ma_hat: float,
) -> EstimatedAero:
    """L_hat, D_hat [N] and M_hat [N.m]: the aerodynamic terms the baseline (55), (56), (60) compensates."""
    q = 0.5 * rho_hat * angles.v2 * S_hat
    a = angles.alpha
    return EstimatedAero(
        q * (C_l0_hat + C_la_hat * a), q * (C_d0_hat + C_da_hat * a), q * l * (C_m0_hat + C_ma_hat * a)
    )


def force_x(u_outer_1: float, aero: EstimatedAero, angles: AeroAngles) -> float:
    """Horizontal thrust component (55): F_X = u_outer,1 + L_hat sin(gamma) + D_hat cos(gamma)."""
    return u_outer_1 + aero.L_hat * math.sin(angles.gamma) + aero.D_hat * math.cos(angles.gamma)


def force_z(u_outer_2: float, aero: EstimatedAero, angles: AeroAngles) -> float:
    """Vertical thrust component from (56): -F_Z = u_outer,2 - D_hat sin(gamma), so F_Z = D_hat sin(gamma) - u_outer,2.

    As printed, (56) compensates neither the weight nor the lift along Z (Theta_outer(5,2) = m and
    Theta_outer(1..2, 2) are left to the adaptive law).
    """
    return aero.D_hat * math.sin(angles.gamma) - u_outer_2


def moment_y(u_inner: float, aero: EstimatedAero) -> float:
    """Pitch moment of the thrust (60): M_y = u_inner + M_hat."""
    return u_inner + aero.M_hat
