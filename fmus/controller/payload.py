"""The pitch-position mode of the V.A loop at hover, in closed form, and the inner reference model (issue #25).

This project's analysis and extension, not the paper's. About hover (theta = pi/2, v = 0: every aerodynamic
term vanishes with ||v||^2), with the adaptive gains at their nominal values (matching (5), (6): the outer law is
m (A_ref,outer - A_p), the inner one I_y (A_ref,inner - A_p), with the controller's m and I_y of Table 1),
K_g = s_g K_e (27), the weight held (F_Z = m_true g), (58) on its smooth branch and (62)-(64) in their regular
case, the x-pitch part of the loop in delta = theta - pi/2 is linear:

    x'' = -g delta                                                        (42), (44) at hover
    delta_cmd = (lambda / g) (k_p x + k_d x'),   lambda = m / m_true      (55), (58): delta_cmd = -F_X / F_Z
    delta'' = mu (K_P,in (delta_cmd - delta) - K_D,in delta' - g_p (delta - delta_ref) - g_d (delta' - delta_ref'))
    delta_ref'' = K_P,in (delta_cmd - delta_ref) - K_D,in delta_ref'                          (3), r_1 = K_P theta_cmd

with mu = I_y / I_y,true, k_p = K_P,out + s_g (K_P,tr,out - K_P,out), k_d = K_D,out + s_g (K_D,tr,out - K_D,out)
(the outer reference model plus K_g's share of K_e) and g_p, g_d K_g's share of the inner K_e. Without K_g's inner
share (s_g -> 0 there) it is the quartic s^4 + mu K_D,in s^3 + mu K_P,in s^2 + lambda mu K_P,in (k_d s + k_p).

A lighter vehicle (lambda > 1) raises the outer loop's gain by m / m_true: the outer loop moves up towards the
pitch loop that points its thrust, and the faster pair of roots (the pitch-position mode) loses its damping; a
larger I_y (mu < 1) slows the pitch loop and does the same. The inner reference model (A_ref,inner: K_P,in =
omega^2, K_D,in = 2 zeta omega) sets how far apart the two loops are. The frozen-gain Jacobian of the whole loop
at hover has these roots (tests/test_payload.py).
"""

from __future__ import annotations

import math

import numpy as np

#: g of Table 1 [m/s2].
G = 9.81


def hover_matrix(
    lam: float = 1.0,
    mu: float = 1.0,
    K_P_inner: float = 25.0,
    K_D_inner: float = 4.0,
    K_P_outer: float = 3.0,
    K_D_outer: float = 2.0,
    K_g_scale: float = 0.001,
    K_P_transient_inner: float = 4000.0,
    K_D_transient_inner: float = 20.0,
    K_P_transient_outer: float = 1000.0,
    K_D_transient_outer: float = 60.0,
) -> np.ndarray:
    """The 6x6 state matrix of the hover loop of the module text, states [x, x', delta, delta', delta_ref, delta_ref'].

    ``lam`` = m / m_true (the controller's mass over the vehicle's), ``mu`` = I_y / I_y,true; the defaults are
    Table 1's reference models, the Appendix's A_transient and the reproduction preset's K_g(t0) = 0.001 K_e.
    """
    for name, v in (("lam", lam), ("mu", mu), ("K_P_inner", K_P_inner), ("K_D_inner", K_D_inner)):
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"{name} = {v!r}: must be finite and > 0")
    k_p = K_P_outer + K_g_scale * (K_P_transient_outer - K_P_outer)
    k_d = K_D_outer + K_g_scale * (K_D_transient_outer - K_D_outer)
    g_p = K_g_scale * (K_P_transient_inner - K_P_inner)
    g_d = K_g_scale * (K_D_transient_inner - K_D_inner)
    A = np.zeros((6, 6))
    A[0, 1] = 1.0
    A[1, 2] = -G  # x'' = -g delta
    cmd = np.array([lam * k_p / G, lam * k_d / G, 0.0, 0.0, 0.0, 0.0])  # delta_cmd as a row over the states
    A[2, 3] = 1.0
    A[3] = mu * K_P_inner * cmd  # (46), (60): delta'' = mu (K_P (delta_cmd - delta) - K_D delta' - K_g's share)
    A[3, 2] -= mu * (K_P_inner + g_p)
    A[3, 3] -= mu * (K_D_inner + g_d)
    A[3, 4] += mu * g_p
    A[3, 5] += mu * g_d
    A[4, 5] = 1.0
    A[5] = K_P_inner * cmd  # (3): delta_ref'' = K_P (delta_cmd - delta_ref) - K_D delta_ref'
    A[5, 4] -= K_P_inner
    A[5, 5] -= K_D_inner
    return A


def hover_modes(**kw: float) -> list[complex]:
    """Eigenvalues of :func:`hover_matrix` with Im >= 0, least damped first (keywords as there)."""
    roots = [complex(r) for r in np.linalg.eigvals(hover_matrix(**kw)) if r.imag >= -1e-12]
    return sorted(roots, key=damping)


def damping(s: complex) -> float:
    """Damping ratio zeta = -Re s / |s| of a root (1 for s = 0)."""
    return -s.real / abs(s) if s != 0 else 1.0


def inner_reference_gains(omega: float, zeta: float) -> tuple[float, float]:
    """(K_P,inner, K_D,inner) of A_ref,inner = [[0, 1], [-K_P, -K_D]] with natural frequency omega and damping zeta."""
    if not (math.isfinite(omega) and omega > 0.0 and math.isfinite(zeta) and zeta > 0.0):
        raise ValueError(f"omega = {omega!r}, zeta = {zeta!r}: both must be finite and > 0")
    return omega * omega, 2.0 * zeta * omega


def lmi_inner_damping_range(K_P_inner: float, M_inner: np.ndarray) -> tuple[float, float]:
    """The K_D,inner for which the inner block of LMI (22), A^T M + M A <= 0, holds for A_ref,inner: [low, high].

    With A = [[0, 1], [-a, -b]] and M = [[m11, m12], [m12, m22]] (the Appendix: 70, 1, 3), A^T M + M A is
    [[-2 a m12, m11 - b m12 - a m22], [., 2 (m12 - b m22)]]; it is negative semidefinite iff its diagonal is <= 0
    and its determinant >= 0, a quadratic inequality in b between two roots (M is block diagonal and its outer
    block and the outer reference model are unchanged, so LMI (22) holds iff this block does). Refuses a K_P for
    which no K_D exists.
    """
    M = np.asarray(M_inner, float)
    m11, m12, m22 = float(M[0, 0]), float(M[0, 1]), float(M[1, 1])
    a = float(K_P_inner)
    if not (a > 0.0 and m12 > 0.0 and m22 > 0.0):
        raise ValueError(f"K_P_inner = {a!r}, M_inner = {M.tolist()}: needs K_P_inner > 0 and M[1,2], M[2,2] > 0")
    # det >= 0:  (2 a m12)(2 b m22 - 2 m12) >= (m11 - b m12 - a m22)^2, i.e. c2 b^2 + c1 b + c0 <= 0
    c2 = m12 * m12
    c1 = -2.0 * m12 * (m11 - a * m22) - 4.0 * a * m12 * m22
    c0 = (m11 - a * m22) ** 2 + 4.0 * a * m12 * m12
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        raise ValueError(f"K_P_inner = {a!r}: no K_D_inner satisfies the inner block of LMI (22) with M = {M.tolist()}")
    root = math.sqrt(disc)
    low, high = (-c1 - root) / (2.0 * c2), (-c1 + root) / (2.0 * c2)
    return max(low, m12 / m22), high  # and 2 (m12 - b m22) <= 0
