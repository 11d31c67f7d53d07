"""Linearization at hover of the output-tracking loop (Sec IV.E, Thm II.2/III.2 baseline) with frozen gains.

Used to explain what the simulations of Sec V.B show (docs/output-tracking.md). Around hover at rest
(theta = pi/2, v = 0: every aerodynamic term vanishes with ||v||^2), with the adaptive terms frozen at the
nominal gains (they cancel the weight exactly) and K~_g = 0, the loop is linear:

- plant (42)-(47) through the thrust realization (62)-(64), case 1 / row 3 (|theta_cmd - theta| small,
  F_Z >= 0): T_hat = F_Z to first order and M_y is realized, so x'' = -g (theta - pi/2), z'' = u_2 / m,
  theta'' = u_inner / I_y;
- the controller: u = -K_LQR [e_y,I; x_p] (14) with e_y,I = s + F x_p (F = D_p B_p^+ for ``output_y =
  "model"``, 0 for "physical"), s' = C_p x_p - y_cmd;
- the command pitch (58): on its smooth branch theta_cmd = atan2(F_Z, F_X) = pi/2 - u_1 / (m g) to first
  order; inside its dead zone (|F_X| <= eps_X, |F_Z - m g| <= eps_Z) theta_cmd = pi/2.

State order [s (3), theta, q, x, z, xdot, zdot] (deviations from hover).
"""

from __future__ import annotations

import numpy as np

from fmus.controller.output_design import OutputTrackingDesign
from fmus.controller.output_parameters import OutputParams

BRANCHES = ("smooth", "dead-zone")


def hover_matrix(design: OutputTrackingDesign, p: OutputParams, branch: str = "smooth") -> np.ndarray:
    """The 9x9 state matrix of the hover loop described in the module text."""
    if branch not in BRANCHES:
        raise ValueError(f"branch = {branch!r}: must be one of {', '.join(BRANCHES)}")
    c = p.common
    K = design.K_LQR
    F = p.D_p @ np.linalg.pinv(design.B_p) if p.output_y == "model" else np.zeros((3, 6))
    U = np.hstack((-K[:, :3], -(K[:, :3] @ F + K[:, 3:])))  # u = U z
    A = np.zeros((9, 9))
    A[:3, 3:] = design.C_p  # s' = C_p x_p - y_cmd (y_cmd deviation from hover: theta_cmd - pi/2)
    if branch == "smooth":
        A[0] += U[1] / (c.m * c.g)  # -(theta_cmd - pi/2) = u_1 / (m g)
    A[3, 4] = 1.0
    A[4] = U[0] / c.I_y
    A[5, 7] = A[6, 8] = 1.0
    A[7, 3] = -c.g
    A[8] = U[2] / c.m
    return A


def hover_spectrum(design: OutputTrackingDesign, p: OutputParams, branch: str = "smooth") -> np.ndarray:
    """Eigenvalues of :func:`hover_matrix`, sorted by decreasing real part."""
    ev = np.linalg.eigvals(hover_matrix(design, p, branch))
    return ev[np.argsort(-ev.real)]
