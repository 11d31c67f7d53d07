"""Regressors Phi (69)-(70), (73)-(77), feedback vectors pi (10) per loop, and the matched uncertainty Theta.

Only Phi enters the controller. Theta (71)-(72), (78)-(87) is the unknown the laws learn; it is computed
here for tests and investigations only (ideal gains, matched plant), from the true and the estimated
coefficients. Derived from (54) and (59) with the baseline (55), (56), (60), the second column of
Theta_outer has entries (3,2) and (4,2) of the opposite sign to (85), (86) as printed: the Z channel
carries +(D - D_hat) sin(gamma) while Phi_3, Phi_4 carry -1/2 ||v||^2 sin(gamma). :func:`theta_outer`
returns the derived matrix by default, the printed one with ``printed=True``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .baseline import AeroAngles


def phi_inner_terms(angles: AeroAngles, l: float) -> tuple[float, float]:
    """Phi_inner (69)-(70): [-l/2 ||v||^2, -l/2 ||v||^2 alpha]."""
    c = -0.5 * l * angles.v2
    return c, c * angles.alpha


def phi_outer_terms(angles: AeroAngles, g: float) -> tuple[float, float, float, float, float]:
    """Phi_outer (73)-(77): -1/2 ||v||^2 [cos(gamma), cos(gamma) alpha, sin(gamma), sin(gamma) alpha], then g."""
    c = -0.5 * angles.v2
    cg, sg, a = math.cos(angles.gamma), math.sin(angles.gamma), angles.alpha
    return c * cg, c * cg * a, c * sg, c * sg * a, g


def pi_inner_terms(theta: float, q: float, r_1: float, phi_in: Sequence[float]) -> list[float]:
    """Inner feedback vector (10) of the inner law: [theta, thetadot, r_1, -Phi_inner] (5 entries)."""
    return [theta, q, r_1, -phi_in[0], -phi_in[1]]


def pi_outer_terms(x_outer: Sequence[float], r_outer: Sequence[float], phi_out: Sequence[float]) -> list[float]:
    """Outer feedback vector (10) of the outer law: [x, z, xdot, zdot, r_2, r_3, -Phi_outer] (11 entries)."""
    return [*x_outer, *r_outer, *[-v for v in phi_out]]


def phi_inner(angles: AeroAngles, l: float) -> np.ndarray:
    """:func:`phi_inner_terms` as an array."""
    return np.array(phi_inner_terms(angles, l))


def phi_outer(angles: AeroAngles, g: float) -> np.ndarray:
    """:func:`phi_outer_terms` as an array."""
    return np.array(phi_outer_terms(angles, g))


def pi_inner(theta: float, q: float, r_1: float, phi_in: Sequence[float]) -> np.ndarray:
    """:func:`pi_inner_terms` as an array."""
    return np.array(pi_inner_terms(theta, q, r_1, phi_in))


def pi_outer(x_outer: Sequence[float], r_outer: Sequence[float], phi_out: Sequence[float]) -> np.ndarray:
    """:func:`pi_outer_terms` as an array (11 entries)."""
    return np.array(pi_outer_terms(x_outer, r_outer, phi_out))


def theta_inner(
    rho: float, S: float, C_m0: float, C_ma: float, rho_hat: float, S_hat: float, C_m0_hat: float, C_ma_hat: float
) -> np.ndarray:
    """Theta_inner (71)-(72), shape (2, 1): rho S C_m - rho_hat S_hat C_m_hat for the 0 and alpha terms."""
    return np.array([[rho * S * C_m0 - rho_hat * S_hat * C_m0_hat], [rho * S * C_ma - rho_hat * S_hat * C_ma_hat]])


def theta_outer(
    rho: float,
    S: float,
    C_l0: float,
    C_la: float,
    C_d0: float,
    C_da: float,
    m: float,
    rho_hat: float,
    S_hat: float,
    C_l0_hat: float,
    C_la_hat: float,
    C_d0_hat: float,
    C_da_hat: float,
    printed: bool = False,
) -> np.ndarray:
    """Theta_outer (78)-(87), shape (5, 2), such that (54) with (55), (56) equals (57).

    ``printed=False`` (default) gives the entries derived from (54): Theta(3,2) = -(rho S C_d0 - rho_hat S_hat
    C_d0_hat) and Theta(4,2) = -(rho S C_da - rho_hat S_hat C_da_hat); ``printed=True`` the signs of (85), (86).
    """
    dd0 = rho * S * C_d0 - rho_hat * S_hat * C_d0_hat
    dda = rho * S * C_da - rho_hat * S_hat * C_da_hat
    dl0 = rho * S * C_l0 - rho_hat * S_hat * C_l0_hat
    dla = rho * S * C_la - rho_hat * S_hat * C_la_hat
    sign = 1.0 if printed else -1.0
    return np.array(
        [
            [dd0, rho * S * C_l0],
            [dda, rho * S * C_la],
            [dl0, sign * dd0],
            [dla, sign * dda],
            [0.0, m],
        ]
    )
