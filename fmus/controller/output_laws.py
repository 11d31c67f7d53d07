"""Output-tracking laws: feedback (14), (38), regressor (15), adaptive laws (16), (39), (40).

Signs. The printed (16) and (39) carry a plus sign; (8), (29) and (40) a minus sign. With the augmented error
e~ = x - x~_ref, u = -K_LQR x + K~^T pi + K~_g^T e~ and the ideal K~* (K~*^T pi = -Theta^T Phi), the design
model (12) gives e~' = A~_transient e~ + B~ (dK~^T pi + dK~_g^T e~) (dK = K - K*, exact matching), and with
V = e~^T P e~ + tr(dK~^T Gamma~^-1 dK~) (classical, P = P_y, A~_ref in place of A~_transient):

    dV/dt = -e~^T Q_y e~ + 2 e~^T P_y B~ dK~^T pi + 2 tr(dK~^T Gamma~^-1 dK~/dt),

which only dK~/dt = -Gamma~ pi e~^T P_y B~ reduces to -e~^T Q_y e~: the minus sign (``sign="lyapunov"``).
``sign="printed"`` keeps the plus of (16), (39); the cross term then doubles instead of cancelling. (40) is
printed with the minus sign and is used as printed under both readings.
"""

from __future__ import annotations

import numpy as np

from .held_step import Block, Group
from .laws import BARRIER_SLOPE, BarrierViolation, lyapunov_g, pp_row
from .output_design import OutputTrackingDesign
from .output_parameters import OutputParams

N_K, N_G = 30, 27  # sizes of K~ (10x3) and K~_g (9x3) in the flat gain vector


def pi_tracking(u_baseline: np.ndarray, Phi: np.ndarray) -> np.ndarray:
    """Regressor (15): pi_tracking = [-(R^-1 B~^T P_LQR x); Phi] = [u_baseline; Phi] (3 + 7 = 10 entries)."""
    return np.concatenate((u_baseline, Phi))


def unpack_output(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Views (K~ (10x3), K~_g (9x3)) of the flat gain vector."""
    return k[:N_K].reshape(10, 3), k[N_K:].reshape(9, 3)


class OutputLaws:
    """Control law (14)/(38) and adaptive laws (16)/(39)-(40) for the 9-state augmented system (12)."""

    def __init__(self, design: OutputTrackingDesign, p: OutputParams) -> None:
        self.pp = p.pp
        self.sign = 1.0 if p.output_sign == "printed" else -1.0
        self.form = p.common.pp_gradient
        self.B = design.B_tilde
        self.PyB = design.P_y @ design.B_tilde
        self.P_tr = design.P_transient
        self.M = design.M
        self.K_e = design.K_e
        self.K_LQR = design.K_LQR
        self.Gamma = p.Gamma_tilde
        self.Gamma_g = p.Gamma_tilde_g
        self.level = p.kappa**2
        self.groups = (Group(slice(0, 9), slice(0, 3), self.level),)
        self.blocks = (Block(slice(0, 9), slice(0, 3), 0),)
        self._inverse_Gamma_g = 1.0 / np.asarray(self.Gamma_g, float)

    def initial_gains(self, design: OutputTrackingDesign, p: OutputParams) -> np.ndarray:
        """K~(t0) = K_hat0_scale K~_nominal; K~_g(t0) = K_g0_scale K~_e ("mrac-pp-output") or 0.

        K~_nominal: zero on the baseline entries of pi (15) and -Theta_nominal on Phi, Theta_nominal being
        what the baseline (55), (56), (60) leaves uncompensated if the estimated coefficients were exact:
        the weight (Theta_outer(5,2) = m) and the lift along Z (rho_hat S_hat C_l hat).
        """
        c = p.common
        K = np.zeros((10, 3))
        K[5, 2] = -c.rho_hat * c.S_hat * c.C_l0_hat
        K[6, 2] = -c.rho_hat * c.S_hat * c.C_la_hat
        K[9, 2] = -c.m
        K_g = c.K_g0_scale * design.K_e if self.pp else np.zeros((9, 3))
        return np.concatenate(((c.K_hat0_scale * K).ravel(), K_g.ravel()))

    def control(self, k: np.ndarray, u_baseline: np.ndarray, pi: np.ndarray, e: np.ndarray) -> np.ndarray:
        """u = -K_LQR x + K~^T pi (14), plus K~_g^T e~ (38) for "mrac-pp-output"."""
        K, K_g = unpack_output(k)
        u = u_baseline + K.T @ pi
        return u + K_g.T @ e if self.pp else u

    def weighted(self, e: np.ndarray) -> float:
        """e~^T M~ e~ of (32), (68)."""
        return float(e @ self.M @ e)

    def rates(self, k: np.ndarray, e: np.ndarray, eps: np.ndarray, pi: np.ndarray) -> np.ndarray:
        """d/dt of the flat gain vector: (16) for "mrac-output", (39)-(40) for "mrac-pp-output".

        Raises BarrierViolation where h_e = kappa^2 - e~^T M~ e~ <= 0 (the laws are undefined there).
        """
        if not self.pp:
            dK = self.sign * np.outer(self.Gamma * pi, e @ self.PyB)
            return np.concatenate((dK.ravel(), np.zeros(N_G)))
        h = self.level - float(e @ self.M @ e)
        if not h > 0.0:
            raise BarrierViolation(self._violation(h, self.level))
        _, K_g = unpack_output(k)
        V_e = float(eps @ self.P_tr @ eps) / h
        row = pp_row(e, eps, self.P_tr, self.M, self.B, V_e, BARRIER_SLOPE, self.form)
        V_g = lyapunov_g(K_g - self.K_e, self.Gamma_g)
        dK = (self.sign / h) * np.outer(self.Gamma * pi, row)
        dK_g = -(2.0 * V_g / h) * np.outer(self.Gamma_g * e, row)
        return np.concatenate((dK.ravel(), dK_g.ravel()))

    @staticmethod
    def _violation(h: float, level: float) -> str:
        return (
            f"h_e = {h:.6g} <= 0 (e~^T M~ e~ = {level - h:.6g} >= kappa^2 = {level:.6g}): the error "
            f"left the constraint set (32), where the adaptive laws (39), (40) are undefined"
        )
