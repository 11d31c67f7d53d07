"""The state-tracking laws with the tail-sitter's block structure (DESIGN 5.1, 5.2).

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .design import StateTrackingDesign
from .laws import BARRIER_SLOPE, BarrierViolation, lyapunov_g, pp_row
from .parameters import ControllerParams

INNER = slice(0, 2)
OUTER = slice(2, 6)
N_IN, N_OUT, N_G = 5, 22, 18  # sizes of K_inner (5x1), K_outer (11x2), K_g (6x3) in the flat gain vector


@dataclass(frozen=True)
class Group:
    """One barrier: the states it constrains, the inputs (columns of B) its row drives, and its level."""

    states: np.ndarray
    inputs: np.ndarray
    level: float


class Stage(NamedTuple):
    """The gain-independent terms of the adaptive laws at one (e, eps) (see :meth:`BlockLaws.stage`).

    ``base``: d/dt of [K_inner, K_outer] (flat, 27 entries); ``terms``: per barrier, h and Gamma_g e row.
    """

    base: np.ndarray
    terms: tuple[tuple[float, np.ndarray], ...]


@dataclass(frozen=True)
class Barriers:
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
        if p.barrier == "split":
            self.groups = (Group(np.arange(0, 2), np.array([0]), ki), Group(np.arange(2, 6), np.array([1, 2]), ko))
        else:
            self.groups = (Group(np.arange(6), np.arange(3), ki + ko),)
        # Per barrier: the index grid of K_g's block and the blocks of M, P_transient, B, Gamma_g it uses
        # (taken once here: fancy indexing in the adaptive-law right-hand side was its main cost).
        self.blocks = tuple(
            (
                g,
                np.ix_(g.states, g.inputs),
                self.M[np.ix_(g.states, g.states)],
                self.P_transient[np.ix_(g.states, g.states)],
                self.B[np.ix_(g.states, g.inputs)],
                self.Gamma_g[g.states],
            )
            for g in self.groups
        )
        self._joint = len(self.groups) == 1 and len(self.groups[0].states) == 6 and len(self.groups[0].inputs) == 3
        self._full_mask = bool(np.all(self.mask == 1.0))
        self._mask_K_e = self.mask * self.K_e
        self._Gamma_g_col = np.asarray(self.Gamma_g, float)[:, None]
        # d/dt [K_inner, K_outer] (flat) = neg_gpi[i] * wK[_W[i]], neg_gpi = -[Gamma_in pi_in, Gamma_out pi_out (x) 1_2]
        self._W = np.array([0] * N_IN + [1, 2] * 11)
        self._SPREAD = np.array(list(range(N_IN)) + [N_IN + i for i in range(11) for _ in (0, 1)])

    # ------------------------------------------------------------------ gains
    def initial_gains(self, design: StateTrackingDesign, p: ControllerParams) -> np.ndarray:
        """K_hat(t0) = K_hat0_scale K_nominal; K_g(t0) = K_g0_scale K_e (mrac-pp) or 0 (mrac)."""
        K_g0 = p.K_g0_scale * self.mask * design.K_e if self.pp else np.zeros((6, 3))
        s = p.K_hat0_scale
        return pack(s * design.K_nominal_inner, s * design.K_nominal_outer, K_g0)

    def u_outer(self, k: np.ndarray, pi_out: np.ndarray, e: np.ndarray) -> np.ndarray:
        """u_outer = K_outer^T pi_outer (7), plus columns 2-3 of K_g^T e (23) for mrac-pp."""
        _, K_out, K_g = unpack(k)
        u = K_out.T @ pi_out
        return u + K_g[:, 1:].T @ e if self.pp else u

    def u_inner(self, k: np.ndarray, pi_in: np.ndarray, e: np.ndarray) -> float:
        """u_inner = K_inner^T pi_inner (7), plus column 1 of K_g^T e (23) for mrac-pp."""
        K_in, _, K_g = unpack(k)
        u = float(K_in[:, 0] @ pi_in)
        return u + float(K_g[:, 0] @ e) if self.pp else u

    # --------------------------------------------------------------- barriers
    def barriers(self, e: np.ndarray) -> Barriers:
        """e^T M e, its inner and outer blocks, and h_e: level - e^T M e (joint) or min over the loops (split)."""
        M = self.M
        eMe = float(e @ M @ e)
        hs = tuple(g.level - float(e[g.states] @ M_I @ e[g.states]) for g, _, M_I, *_ in self.blocks)
        return Barriers(
            eMe, float(e[INNER] @ M[INNER, INNER] @ e[INNER]), float(e[OUTER] @ M[OUTER, OUTER] @ e[OUTER]), min(hs), hs
        )

    # ------------------------------------------------------------------ rates
    def rates(self, k: np.ndarray, e: np.ndarray, eps: np.ndarray, pi_in: np.ndarray, pi_out: np.ndarray) -> np.ndarray:
        """d/dt of the flat gain vector: (8) for "mrac", (29)-(30) for "mrac-pp"; raises BarrierViolation."""
        st = self.stage(e, eps, self.held(pi_in, pi_out))
        return np.concatenate((st.base, self.rate_g(k[N_IN + N_OUT :], st)))

    def held(self, pi_in: np.ndarray, pi_out: np.ndarray) -> np.ndarray:
        """-Gamma pi of (8), (29), spread over the 27 entries of [K_inner, K_outer] (held over a step)."""
        return np.concatenate((-(self.Gamma_inner * pi_in), -(self.Gamma_outer * pi_out)))[self._SPREAD]

    def stage(self, e: np.ndarray, eps: np.ndarray, neg_gpi: np.ndarray) -> Stage:
        """The part of :meth:`rates` that does not depend on the gains, at one (e, eps).

        ``neg_gpi`` is :meth:`held`. Everything of (8), (29) and the factor Gamma_g e row of (30) depends on e and
        eps only; V_g (26), the one gain-dependent factor, is applied by :meth:`rate_g`. RK4 evaluates the rates
        twice at each midpoint and at each substep's end and start, so one stage serves two evaluations.
        Raises BarrierViolation.
        """
        if not self.pp:
            return Stage(neg_gpi * (e @ self.P @ self.B)[self._W], ())
        if self._joint:
            _, _, M, P, B, Gamma_g = self.blocks[0]
            h = self.level - float(e @ M @ e)
            if not h > 0.0:
                raise BarrierViolation(self._violation(h, self.level))
            V_e = float(eps @ P @ eps) / h
            if self.form == "printed":  # pp_row, inlined
                row = eps @ (P - (V_e * BARRIER_SLOPE) * M) @ B
            else:
                row = pp_row(e, eps, P, M, B, V_e, BARRIER_SLOPE, self.form)
            return Stage(neg_gpi * (row / h)[self._W], ((h, (Gamma_g * e)[:, None] * row),))
        wK = np.zeros(3)  # row_j / h for each input column j
        terms = []
        for g, _, M_I, P_I, B_IJ, Gamma_g_I in self.blocks:
            eI, epsI = e[g.states], eps[g.states]
            h = g.level - float(eI @ M_I @ eI)
            if not h > 0.0:
                raise BarrierViolation(self._violation(h, g.level))
            V_e = float(epsI @ P_I @ epsI) / h
            row = pp_row(eI, epsI, P_I, M_I, B_IJ, V_e, BARRIER_SLOPE, self.form)
            wK[g.inputs] = row / h
            terms.append((h, (Gamma_g_I * eI)[:, None] * row))
        return Stage(neg_gpi * wK[self._W], tuple(terms))

    @staticmethod
    def _violation(h: float, level: float) -> str:
        return (
            f"h_e = {h:.6g} <= 0 (e^T M e = {level - h:.6g} >= {level:.6g}): the tracking error left "
            f"the constraint set (21), where the adaptive laws (29), (30) are undefined"
        )

    def rate_g(self, k_g: np.ndarray, st: Stage) -> np.ndarray:
        """d/dt of the flat K_g (18 entries), (30): -(2 V_g / h) Gamma_g e row per barrier, V_g (26) at ``k_g``."""
        if not self.pp:
            return np.zeros(N_G)
        dK_g_err = k_g.reshape(6, 3) - self._mask_K_e
        if self._joint:
            h, outer = st.terms[0]
            V_g = math.sqrt(max(float((dK_g_err * (dK_g_err / self._Gamma_g_col)).sum()), 0.0))  # lyapunov_g
            dK_g = (-(2.0 * V_g / h)) * outer
        else:
            dK_g = np.zeros((6, 3))
            for (_, IJ, *_, Gamma_g_I), (h, outer) in zip(self.blocks, st.terms, strict=True):
                dK_g[IJ] = -(2.0 * lyapunov_g(dK_g_err[IJ], Gamma_g_I) / h) * outer
        return (dK_g if self._full_mask else self.mask * dK_g).ravel()
