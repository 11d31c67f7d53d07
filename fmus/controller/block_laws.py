"""The state-tracking laws with the tail-sitter's block structure (docs/design.md sections 5.1 and 5.2).

K_hat = blockdiag(K_inner, K_outer): the inner law has pi_inner = [theta, thetadot, r_1, -Phi_inner] (5) and
one input, the outer law pi_outer = [x, z, xdot, zdot, r_2, r_3, -Phi_outer] (11) and two inputs, with
Gamma = blockdiag(Gamma_inner, Gamma_outer). Restricting (8), (29) to the blocks is exact for the Lyapunov
argument: with a block-diagonal gain error dK, e^T P B dK^T pi = w_1 dK_in^T pi_in + w_23 dK_out^T pi_out
(w = e^T P B), which the block laws cancel term by term.

K_g (23), (30) is 6x3 ("full", as printed) or blockdiag(2x1, 4x2) ("block"); the "block" law is (30)
with the off-block entries masked, again exact for the Lyapunov argument (dK_g stays in the mask).

Barriers: "joint" is (66) as printed, one barrier h_e = kappa_outer^2 + kappa_inner^2 - e^T M e over the
6-vector, one V_e (25) and one V_g (26). "split" is Thm III.1 applied to each loop on its own, each loop
being a plant (61) or (57) of the form (1):

    h_i = kappa_i^2 - e_i^T M_i e_i,   V_e,i = eps_i^T P_transient,i eps_i / h_i,
    row_i = eps_i^T [P_transient,i - V_e,i h_i' M_i] B_i,
    dK_i/dt = -Gamma_i pi_i row_i / h_i,   dK_g,i/dt = -(2 V_g,i / h_i) Gamma_g,i e_i row_i,

with V_g,i over K_g,i - K_e,i, i in {inner, outer}.

:meth:`BlockLaws.rates` is these laws at one point; the controller's hot module (:mod:`.core`) integrates them over
a held communication step by RK4 (:mod:`.held_step`). The controller holds the gains as one matrix
K = [blockdiag(K_inner, K_outer); K_g] (22 x 3, :func:`gain_matrix`), so that (7), (23) read
u = [u_inner, u_outer] = K^T [pi_inner; pi_outer; e].
"""

from __future__ import annotations

from collections.abc import Sequence
from operator import mul
from typing import NamedTuple

import numpy as np

from .design import StateTrackingDesign
from .held_step import Block, Group
from .laws import BARRIER_SLOPE, BarrierViolation, lyapunov_e, lyapunov_g, pp_row
from .parameters import ControllerParams

INNER = slice(0, 2)
OUTER = slice(2, 6)
N_IN, N_OUT, N_G = 5, 22, 18  # sizes of K_inner (5x1), K_outer (11x2), K_g (6x3) in the flat gain vector
N_PI = 16  # rows of blockdiag(K_inner, K_outer) in the gain matrix: pi_inner (5), then pi_outer (11)

__all__ = ["Barriers", "BlockLaws", "Group", "gain_matrix", "gain_vector", "pack", "unpack"]


class Barriers(NamedTuple):
    """Weighted norms and barrier values at one error e."""

    eMe: float
    eMe_inner: float
    eMe_outer: float
    h_e: float
    h_groups: tuple[float, ...]


def unpack(k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Views (K_inner (5x1), K_outer (11x2), K_g (6x3)) of the flat gain vector."""
    return k[:N_IN].reshape(5, 1), k[N_IN : N_IN + N_OUT].reshape(11, 2), k[N_IN + N_OUT :].reshape(6, 3)


def pack(K_inner: np.ndarray, K_outer: np.ndarray, K_g: np.ndarray) -> np.ndarray:
    """Flat gain vector [K_inner, K_outer, K_g] (row-major)."""
    return np.concatenate((np.ravel(K_inner), np.ravel(K_outer), np.ravel(K_g))).astype(float)


def gain_matrix(k: np.ndarray) -> np.ndarray:
    """K = [blockdiag(K_inner, K_outer); K_g] (22 x 3) from the flat gain vector: u = K^T [pi_in; pi_out; e]."""
    K_in, K_out, K_g = unpack(np.asarray(k, float))
    K = np.zeros((N_PI + 6, 3))
    K[:N_IN, :1], K[N_IN:N_PI, 1:], K[N_PI:] = K_in, K_out, K_g
    return K


def gain_vector(K: np.ndarray) -> np.ndarray:
    """The flat gain vector of a gain matrix (:func:`gain_matrix`)."""
    return pack(K[:N_IN, :1], K[N_IN:N_PI, 1:], K[N_PI:])


class BlockLaws:
    """Control law (7)/(23) and adaptive laws (8)/(29)-(30) of the inner and outer loops."""

    def __init__(self, design: StateTrackingDesign, p: ControllerParams) -> None:
        self.pp = p.law == "mrac-pp"
        self.form = p.pp_gradient
        self.B = design.B
        self.P = design.P
        self.P_transient = design.P_transient
        self.M = np.asarray(p.M, float)
        self.K_e = design.K_e
        self.Gamma_inner = p.Gamma_inner
        self.Gamma_outer = p.Gamma_outer
        self.Gamma_g = p.Gamma_g
        self.mask = np.ones((6, 3))
        if p.K_g_structure == "block":
            self.mask[INNER, 1:] = 0.0
            self.mask[OUTER, :1] = 0.0
        ki, ko = p.kappa_inner**2, p.kappa_outer**2
        self.level = ki + ko
        inner, outer = (INNER, slice(0, 1)), (OUTER, slice(1, 3))  # the blocks of a "block" K_g
        if p.barrier == "split":
            self.groups = (Group(*inner, ki), Group(*outer, ko))
            self.blocks = (Block(*inner, 0), Block(*outer, 1))
        else:
            self.groups = (Group(slice(0, 6), slice(0, 3), ki + ko),)
            full = p.K_g_structure != "block"
            self.blocks = (Block(slice(0, 6), slice(0, 3), 0),) if full else (Block(*inner, 0), Block(*outer, 0))
        self._mask_K_e = self.mask * self.K_e
        # The per-barrier blocks of M, P_transient, P_transient B, M B, block-diagonal over the barriers.
        self._M, self._P, self._PB, self._MB = (np.zeros((6, 6)), np.zeros((6, 6)), np.zeros((6, 3)), np.zeros((6, 3)))
        for g in self.groups:
            S, J = g.states, g.inputs
            self._M[S, S], self._P[S, S] = self.M[S, S], self.P_transient[S, S]
            self._PB[S, J], self._MB[S, J] = self.P_transient[S, S] @ self.B[S, J], self.M[S, S] @ self.B[S, J]
        #: e -> [M e; M_inner e_inner; M_outer e_outer]: e^T M e and the inner and outer norms of Fig 9
        self.norm_rows = np.vstack((self.M, np.zeros((6, 6))))
        self.norm_rows[6:8, INNER], self.norm_rows[8:, OUTER] = self.M[INNER, INNER], self.M[OUTER, OUTER]
        self._PB_lyapunov = self.P @ self.B  # the row e^T P B of (8)
        self._Gamma_pi = -np.concatenate((self.Gamma_inner, self.Gamma_outer))
        self._inverse_Gamma_g = 1.0 / np.asarray(self.Gamma_g, float)  # the inner product of V_g (26)

    # ------------------------------------------------------------------ gains
    def initial_gains(self, design: StateTrackingDesign, p: ControllerParams) -> np.ndarray:
        """K_hat(t0) = K_hat0_scale K_nominal; K_g(t0) = K_g0_scale K_e (mrac-pp) or 0 (mrac)."""
        K_g0 = p.K_g0_scale * self.mask * design.K_e if self.pp else np.zeros((6, 3))
        s = p.K_hat0_scale
        return pack(s * design.K_nominal_inner, s * design.K_nominal_outer, K_g0)

    def outer_law(self, K: np.ndarray, pi_out: Sequence[float], e: Sequence[float]) -> tuple[float, float, float]:
        """u_outer = K_outer^T pi_outer (7), plus columns 2-3 of K_g^T e (23) for mrac-pp; and column 1 of K_g^T e.

        ``K`` is the gain matrix (:func:`gain_matrix`). Returns (u_outer,1, u_outer,2, (K_g^T e)_1), the last
        one for :meth:`inner_law` (0 for mrac).
        """
        if not self.pp:
            u1, u2 = (np.array(pi_out) @ K[N_IN:N_PI, 1:]).tolist()
            return u1, u2, 0.0
        g1, u1, u2 = (np.array([*pi_out, *e]) @ K[N_IN:]).tolist()
        return u1, u2, g1

    def inner_law(self, K_inner: Sequence[float], pi_in: Sequence[float], ge_1: float) -> float:
        """u_inner = K_inner^T pi_inner (7), plus column 1 of K_g^T e (23), given by :meth:`outer_law`."""
        u = sum(map(mul, K_inner, pi_in))
        return u + ge_1 if self.pp else u

    def u_outer(self, k: np.ndarray, pi_out: np.ndarray, e: np.ndarray) -> np.ndarray:
        """u_outer (7)/(23) from the flat gain vector (:meth:`outer_law`)."""
        return np.array(self.outer_law(gain_matrix(k), list(pi_out), list(e))[:2])

    def u_inner(self, k: np.ndarray, pi_in: np.ndarray, e: np.ndarray) -> float:
        """u_inner (7)/(23) from the flat gain vector (:meth:`inner_law`)."""
        K = gain_matrix(k)
        return self.inner_law(K[:N_IN, 0].tolist(), list(pi_in), self.outer_law(K, [0.0] * 11, list(e))[2])

    # --------------------------------------------------------------- barriers
    def barriers(self, e: Sequence[float]) -> Barriers:
        """e^T M e, its inner and outer blocks, and h_e: level - e^T M e (joint) or min over the loops (split)."""
        return self.barriers_of(e, (self.norm_rows @ np.array(e)).tolist())

    def barriers_of(self, e: Sequence[float], Me: Sequence[float]) -> Barriers:
        """:meth:`barriers` given ``Me`` = :attr:`norm_rows` e: [M e; M_inner e_inner; M_outer e_outer]."""
        eMe = sum(map(mul, e, Me[:6]))
        inner = sum(map(mul, e[:2], Me[6:8]))
        outer = sum(map(mul, e[2:], Me[8:]))
        if len(self.groups) == 1:
            hs: tuple[float, ...] = (self.level - eMe,)
        else:
            hs = (self.groups[0].level - inner, self.groups[1].level - outer)
        return Barriers(eMe, inner, outer, min(hs), hs)

    @staticmethod
    def _violation(h: float, level: float) -> str:
        return (
            f"h_e = {h:.6g} <= 0 (e^T M e = {level - h:.6g} >= {level:.6g}): the tracking error left "
            f"the constraint set (21), where the adaptive laws (29), (30) are undefined"
        )

    # ------------------------------------------------------------------ rates
    def held(self, pi_in: np.ndarray, pi_out: np.ndarray) -> np.ndarray:
        """-Gamma pi of (8), (29), spread over the 27 entries of [K_inner, K_outer] (held over a step)."""
        spread = [0, 1, 2, 3, 4] + [5 + i // 2 for i in range(22)]
        return np.concatenate((-(self.Gamma_inner * pi_in), -(self.Gamma_outer * pi_out)))[spread]

    def rates(self, k: np.ndarray, e: np.ndarray, eps: np.ndarray, pi_in: np.ndarray, pi_out: np.ndarray) -> np.ndarray:
        """d/dt of the flat gain vector at one point: (8) for "mrac", (29)-(30) for "mrac-pp".

        The laws as written, one barrier at a time; raises BarrierViolation where h_e <= 0.
        """
        columns = [0] * N_IN + [1, 2] * 11  # the input column of each entry of [K_inner, K_outer]
        neg_gpi = self.held(pi_in, pi_out)
        if not self.pp:
            return np.concatenate((neg_gpi * (e @ self.P @ self.B)[columns], np.zeros(N_G)))
        w = np.zeros(3)  # row_j / h for each input column j
        dK_g = np.zeros((6, 3))
        dK_g_err = k[N_IN + N_OUT :].reshape(6, 3) - self._mask_K_e
        for g in self.groups:
            S, J = g.states, g.inputs
            M, P, B, Gamma_g = self.M[S, S], self.P_transient[S, S], self.B[S, J], self.Gamma_g[S]
            h = g.level - float(e[S] @ M @ e[S])
            if not h > 0.0:
                raise BarrierViolation(self._violation(h, g.level))
            row = pp_row(e[S], eps[S], P, M, B, lyapunov_e(eps[S], P, h), BARRIER_SLOPE, self.form)
            w[J] = row / h
            dK_g[S, J] = -(2.0 * lyapunov_g(dK_g_err[S, J], Gamma_g) / h) * np.outer(Gamma_g * e[S], row)
        return np.concatenate((neg_gpi * w[columns], (self.mask * dK_g).ravel()))
