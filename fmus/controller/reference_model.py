"""Reference model (3), its command r(t) (Sec IV.E), the transient model (31), and their exact steps.

A_ref = blockdiag([[0, 1], [-K_P,inner, -K_D,inner]], [[0, I2], [-K_P,outer, -K_D,outer]]) and
B_ref = blockdiag([0; 1], [0; I2]) (Sec IV.E); A_transient has the same structure with its own gains.

Over a communication step the command r is held (zero-order hold), so (3) is stepped exactly with the
matrix exponential of the augmented system d/dt [x_ref; r] = [[A_ref, B_ref], [0, 0]] [x_ref; r], and (31)
with expm(A_transient h).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import block_diag, expm


def companion_inner(K_P: float, K_D: float) -> np.ndarray:
    """[[0, 1], [-K_P, -K_D]]: A_ref,inner or A_transient,inner (Sec IV.E, Appendix)."""
    return np.array([[0.0, 1.0], [-K_P, -K_D]])


def companion_outer(K_P: np.ndarray, K_D: np.ndarray) -> np.ndarray:
    """[[0_2, I_2], [-K_P, -K_D]]: A_ref,outer or A_transient,outer (Sec IV.E, Appendix)."""
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-np.asarray(K_P, float), -np.asarray(K_D, float)]])


def loop_matrix(K_P_inner: float, K_D_inner: float, K_P_outer: np.ndarray, K_D_outer: np.ndarray) -> np.ndarray:
    """blockdiag(inner, outer) companion matrix in R^(6x6): A_ref of Sec IV.E or A_transient of the Appendix."""
    return block_diag(companion_inner(K_P_inner, K_D_inner), companion_outer(K_P_outer, K_D_outer))


def reference_input_matrix() -> np.ndarray:
    """B_ref = blockdiag([0; 1], [0_2; I_2]) in R^(6x3) (Sec IV.E)."""
    return block_diag(np.array([[0.0], [1.0]]), np.vstack((np.zeros((2, 2)), np.eye(2))))


def reference_command_outer(
    K_P_outer: np.ndarray | Sequence[Sequence[float]],
    K_D_outer: np.ndarray | Sequence[Sequence[float]],
    pos_user: Sequence[float],
    vel_user: Sequence[float],
    acc_user: Sequence[float],
) -> tuple[float, float]:
    """r_2, r_3 of Sec IV.E: K_P,outer [x_user; z_user] + K_D,outer [xdot_user; zdot_user] + [xddot; zddot]_user."""
    (p00, p01), (p10, p11) = K_P_outer
    (d00, d01), (d10, d11) = K_D_outer
    (x, z), (vx, vz), (ax, az) = pos_user, vel_user, acc_user
    return (p00 * x + p01 * z) + (d00 * vx + d01 * vz) + ax, (p10 * x + p11 * z) + (d10 * vx + d11 * vz) + az


def reference_command_inner(
    K_P_inner: float, theta_cmd: float, K_D_inner: float = 0.0, theta_cmd_dot: float = 0.0, theta_cmd_ddot: float = 0.0
) -> float:
    """r_1 of Sec IV.E: K_P,inner theta_cmd + K_D,inner theta_cmd_dot + theta_cmd_ddot.

    Sec V.A sets theta_cmd_dot = theta_cmd_ddot = 0, so the controller calls it with theta_cmd only.
    """
    return K_P_inner * theta_cmd + K_D_inner * theta_cmd_dot + theta_cmd_ddot


class HeldInputStepper:
    """Exact solution of x' = A x + B r over a step with r held: [x; r](t + h) = expm([[A, B], [0, 0]] h) [x; r].

    With B = None the system is autonomous, x' = A x (the transient model (31)). Transition matrices are
    cached per step length.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray | None = None) -> None:
        self.A = np.asarray(A, float)
        n = self.A.shape[0]
        self.B = np.zeros((n, 0)) if B is None else np.asarray(B, float)
        m = self.B.shape[1]
        self._aug = np.zeros((n + m, n + m))
        self._aug[:n, :n] = self.A
        self._aug[:n, n:] = self.B
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def transition(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Gamma) with x(t + h) = Phi x(t) + Gamma r: Phi = expm(A h), Gamma = int_0^h expm(A s) ds B."""
        hit = self._cache.get(h)
        if hit is None:
            n = self.A.shape[0]
            E = expm(self._aug * h)
            hit = (E[:n, :n].copy(), E[:n, n:].copy())
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[h] = hit
        return hit

    def stage_states(self, x: np.ndarray, r: np.ndarray | None, h: float, n: int) -> np.ndarray:
        """x at the 2n + 1 RK4 stage points t + j h / (2n) (rows), from x(t) with r held over the step.

        Each row is the previous one stepped exactly over h / (2n) (:meth:`step`): the same transition
        matrices at every step, applied in turn, so rounding does not accumulate into a bias of the model.
        """
        Phi, Gam = self.transition(0.5 * h / n)
        g = Gam @ r if r is not None and Gam.shape[1] else None
        rows = [x]
        for _ in range(2 * n):
            x = Phi @ x if g is None else Phi @ x + g
            rows.append(x)
        return np.array(rows)

    def step(self, x: np.ndarray, h: float, r: np.ndarray | None = None) -> np.ndarray:
        """x(t + h) from x(t), with r held over [t, t + h]."""
        Phi, Gam = self.transition(h)
        out = Phi @ x
        if r is not None and Gam.shape[1]:
            out = out + Gam @ r
        return out
