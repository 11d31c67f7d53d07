"""This project's extension of Sec V.B (not in the paper): a design model that contains the thrust direction.

Why. The paper builds (12) on the decoupled double integrators (57), (61): u_outer,1 is a force along X.
Through (55), (58) and (62)-(64) it is not: u_outer,1 moves theta_cmd, the pitch loop turns the thrust, and
only the pitch accelerates x. Linearized at hover with frozen gains, the paper's LQR baseline closes that
loop unstably (+5.65 +- 9.41i, docs/output-tracking.md). Here the same equations (11)-(17), (32)-(41) are
applied to the model the loop actually is near hover.

``design_model = "thrust-coupled"``: the linearization at hover (theta = pi/2, v = 0, where every
aerodynamic term vanishes with ||v||^2) of the plant (42)-(47) with the baseline (55), (56), (60), the
command pitch (58) on its smooth branch and (62)-(64) in their regular case (|theta_cmd - theta| < theta_max,
F_Z >= 0, row 3 of (63), (64)); x_p is taken relative to the trim x_trim = [pi/2, 0, 0, 0, 0, 0]:

- (46), (47), (60): M_y is realized exactly, theta'' = u_inner / I_y;
- (42), (44), (62): T_hat = |F| / cos(theta_cmd - theta), |F| = F_Z + O(F_X^2), so F_X^I = T_hat cos(theta)
  = -m g (theta - pi/2) + O(2): x'' = -g (theta - pi/2). u_outer,1 does not act on x directly;
- (43), (45): F_Z^I = F_Z + O(2), so z'' = u_outer,2 / m (the weight is held by K~(t0), as in the paper);
- (58): theta_cmd = atan2(F_Z, F_X) = pi/2 - u_outer,1 / (m g) + O(2), so the integrated output error of (12),
  y_1 - y_cmd,1 = theta - theta_cmd = (theta - pi/2) + u_outer,1 / (m g): the feedthrough D_p of (2) is
  D_p = [[0, 1/(m g), 0], [0, 0, 0], [0, 0, 0]] (D_p != 0, as Thms II.2 and III.2 require; the D_p[i,j]
  parameters are not used). y is the physical [theta, x_A, z_A].

Since the dependence of theta_cmd on u is part of this model, the reference model (13) is driven by
y_cmd = [pi/2, x_user, z_user] (in trim coordinates [0, x_user, z_user]), not by theta_cmd(t): x~_ref is the
linearized closed loop itself, and x'' follows the pitch in it as in the vehicle.

``A_tilde_transient_source = "shifted-lqr"``: A~_transient = A~ - B~ K_s, K_s = R^-1 B~^T P_s with P_s the
stabilizing solution of (11) for A~ + s I (the LQR with prescribed degree of stability s, Anderson and
Moore, Linear Optimal Control, 1971, Sec 3.5): every eigenvalue of A~_transient has Re < -s, and (36) holds
exactly with K~_e^T = K_LQR - K_s. With s = transient_shift |Re lambda_min(A~_ref)| and transient_shift > 1,
Re lambda_max(A~_transient) < Re lambda_min(A~_ref) holds by construction (it is still checked).

``pitch_dead_zone = "zero-thrust"``: (58) with dZ = F_Z instead of F_Z - m g, i.e. its dead zone around zero
thrust, where atan2 is ill-conditioned, as the text after (58) motivates it ("if |F_X| <= eps_X and |F_Z| <=
eps_Z, then the command pitch angle may rapidly switch ..."); the hover thrust is then on the smooth branch.
"""

from __future__ import annotations

import math
from math import comb

import numpy as np

from .output_design import (
    DesignModel,
    OutputTrackingDesign,
    TransientRule,
    build_output_design,
    output_matrix,
    riccati,
)
from .output_parameters import OutputParams

#: Hover trim of x_p = [theta, thetadot, x_A, z_A, xdot_A, zdot_A] (positions are tracked, not trimmed).
HOVER_TRIM = np.array([0.5 * math.pi, 0.0, 0.0, 0.0, 0.0, 0.0])


def thrust_coupled_matrices(m: float, I_y: float, g: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_p, B_p, D_p) of the hover linearization through (58), (62)-(64) (module text), x_p relative to the trim.

    x_p = [theta - pi/2, thetadot, x_A, z_A, xdot_A, zdot_A], u = [u_inner, u_outer,1, u_outer,2]:
    theta'' = u_inner / I_y, x'' = -g (theta - pi/2), z'' = u_outer,2 / m, D_p[1, 2] = 1 / (m g).
    """
    A_p = np.zeros((6, 6))
    A_p[0, 1] = A_p[2, 4] = A_p[3, 5] = 1.0
    A_p[4, 0] = -g
    B_p = np.zeros((6, 3))
    B_p[1, 0] = 1.0 / I_y
    B_p[5, 2] = 1.0 / m
    D_p = np.zeros((3, 3))
    D_p[0, 1] = 1.0 / (m * g)
    return A_p, B_p, D_p


def thrust_coupled_model(m: float, I_y: float, g: float) -> DesignModel:
    """The :class:`DesignModel` of ``design_model = "thrust-coupled"``: trim coordinates, (13) driven by the hover
    pitch."""
    A_p, B_p, D_p = thrust_coupled_matrices(m, I_y, g)
    return DesignModel(A_p, B_p, output_matrix(), D_p, x_trim=HOVER_TRIM.copy(), theta_reference=0.0)


def shifted_lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, shift: float) -> np.ndarray:
    """K_s = R^-1 B^T P_s, P_s solving (11) for A + shift I: every eigenvalue of A - B K_s has Re < -shift."""
    n = A.shape[0]
    P = riccati(A + shift * np.eye(n), B, Q, R)
    return np.linalg.solve(R, B.T @ P)


def shifted_lqr_transient(p: OutputParams) -> TransientRule:
    """The rule A~_transient = A~ - B~ K_s of ``A_tilde_transient_source = "shifted-lqr"`` (module text)."""
    Q, R = np.diag(p.Q_LQR), np.diag(p.R_LQR)
    factor = p.extended.transient_shift

    def rule(A_t: np.ndarray, B_t: np.ndarray, K_lqr: np.ndarray, A_ref: np.ndarray) -> np.ndarray:
        shift = factor * abs(float(np.min(np.linalg.eigvals(A_ref).real)))
        return A_t - B_t @ shifted_lqr_gain(A_t, B_t, Q, R, shift)

    return rule


def chain_weights(
    omega: float, m: float, I_y: float, g: float, r: tuple[float, float, float] = (1.0, 1e-6, 1.0)
) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal Q_LQR (9) and R_LQR (3) that put the thrust-coupled LQR's poles near (s + omega)^n per chain.

    The hover model is three chains of integrators: u_inner -> thetadot -> theta -> xdot -> x -> s_x (n = 5, the
    gains 1/I_y, 1, -g, 1, 1), u_outer,2 -> zdot -> z -> s_z (n = 3, gain 1/m) and u_outer,1 -> s_theta (n = 1,
    gain 1/(m g), (58)). For one chain with R = r and weights q_k on the states c_k s^k/a(s) of its output end
    (k = 0: the integral), the return-difference identity of the LQR (Anderson and Moore, Sec 5.2; Kwakernaak
    and Sivan, Sec 3.8, the symmetric root locus) gives Delta(s) Delta(-s) = (-1)^n s^2n + (1/r) sum_k q_k c_k^2
    (-1)^k s^2k for the closed-loop polynomial Delta; equating it with (omega^2 - s^2)^n, i.e. Delta = (s +
    omega)^n, gives q_k = r binom(n, k) omega^(2(n - k)) / c_k^2, all positive. The three chains are exact
    apart from theta entering s_theta' = theta - theta_cmd; a cheap u_outer,1 (r_1 << r_in) makes that
    coupling small (measured spectrum for omega = 2: Re lambda in [-2.43, -1.64], tests/test_vb_extended.py).
    Order of Q_LQR: [s_theta, s_x, s_z, theta, thetadot, x, z, xdot, zdot]; of R_LQR: [u_inner, u_outer,1,
    u_outer,2].
    """
    r_in, r_1, r_2 = r
    q = np.zeros(9)
    c_x = (g / I_y, g / I_y, g / I_y, 1.0 / I_y, 1.0 / I_y)  # s_x, x, xdot, theta, thetadot
    for k, (i, c) in enumerate(zip((1, 5, 7, 3, 4), c_x, strict=True)):
        q[i] = r_in * comb(5, k) * omega ** (2 * (5 - k)) / c**2
    for k, i in enumerate((2, 6, 8)):  # s_z, z, zdot
        q[i] = r_2 * comb(3, k) * omega ** (2 * (3 - k)) * m**2
    q[0] = r_1 * (m * g * omega) ** 2
    return q, np.array([r_in, r_1, r_2], float)


def build_design(p: OutputParams, check: bool = True) -> OutputTrackingDesign:
    """The output-tracking design of ``p``: the paper's (:func:`.output_design.build_output_design` as is) or,
    with the extension's parameters, on the thrust-coupled model and/or with the shifted-LQR A~_transient."""
    x = p.extended
    c = p.common
    model = thrust_coupled_model(c.m, c.I_y, c.g) if x.design_model == "thrust-coupled" else None
    transient = shifted_lqr_transient(p) if x.A_tilde_transient_source == "shifted-lqr" else None
    return build_output_design(p, check, model=model, transient=transient)


def pitch_dead_zone_center(p: OutputParams) -> float:
    """The F_Z [N] around which (58) has its dead zone: m g as printed, 0 for ``pitch_dead_zone = "zero-thrust"``.

    It is the ``weight`` argument of :func:`.command_pitch.command_pitch`, whose dZ is F_Z - weight.
    """
    c = p.common
    return c.m * c.g if p.extended.pitch_dead_zone == "printed" else 0.0


__all__ = [
    "HOVER_TRIM",
    "build_design",
    "chain_weights",
    "pitch_dead_zone_center",
    "shifted_lqr_gain",
    "shifted_lqr_transient",
    "thrust_coupled_matrices",
    "thrust_coupled_model",
]
