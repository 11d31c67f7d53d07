"""RK4 of the adaptive gains over one communication step, with the plant state, command and regressors held.

Over [t, t + h], split into n substeps of dt = h / n, classical RK4 evaluates the rates at the stage points
tau_j = t + j dt / 2, j = 0 .. 2n (start, middle and end of each substep; the end of one substep is the
start of the next). With x_p, r and pi held (zero-order hold) the reference and transient models have exact
solutions, so e(tau_j) and eps(tau_j) are linear in what the step starts from and holds, w (for state
tracking w = [x_p; x_ref(t); e_tr(t); r]): every linear form the laws read at every stage point (e, M e,
P_transient eps, (P_transient B)^T eps, ...) is a row of one matrix built once per step length
(:class:`StageForms`). Only V_g (26) depends on the gains, so:

- the rates of K_hat ((8), (29); (16), (39)) are known at every stage point before integrating, and RK4 of
  them is Simpson's rule: the increment is the sum of the rates weighted by :func:`rk4_weights`;
- K_g of (30), (40) moves along dK_g/dt = c(tau) V_g(K_g - K_e) O(tau), c = -2 / h_e, with O = Gamma_g e
  row^T, rank one on each block of K_g's mask. Every RK4 stage is D + s O(tau_j) (D = K_g - K_e at the
  substep's start), so V_g there is sqrt(||D||^2 + 2 s <D, O_j> + s^2 ||O_j||^2) in the inner product of
  (26): RK4 runs on those scalars (:func:`rk4_rank_one`), given the Gram matrix of the O_j
  (:func:`rank_one_increment`).

The same RK4 as stepping the gains stage by stage with the rate functions of :mod:`.laws`, to round-off
(tests/test_held_step.py checks it). These numpy forms are the derivation and a reference: the controllers
step with the hot modules :mod:`.core`, :mod:`.output_core` and :mod:`.held_core`, which compute the same
stage by stage on flat buffers (tests/test_native_controller.py checks them against the rates).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import lru_cache
from operator import mul
from typing import NamedTuple

import numpy as np

from .laws import BARRIER_SLOPE, BarrierViolation


@lru_cache(maxsize=64)
def rk4_weights(n: int, dt: float) -> tuple[float, ...]:
    """Weights of the 2n + 1 stage points in RK4 of a rate that does not depend on the state integrated.

    RK4 gives (dt / 6) (f(t_i) + 2 f(t_i + dt/2) + 2 f(t_i + dt/2) + f(t_i + dt)) per substep: Simpson's rule,
    dt / 6 [1, 4, 2, 4, 2, ..., 4, 1] over the stage points.
    """
    w = [2.0] * (2 * n + 1)
    w[1::2] = [4.0] * n
    w[0] = w[-1] = 1.0
    return tuple(dt / 6.0 * v for v in w)


def stage_times(h: float, n: int) -> tuple[float, ...]:
    """tau_j - t = j h / (2n), j = 0 .. 2n: the RK4 stage points of n equal substeps of a step h."""
    return tuple(j * h / (2 * n) for j in range(2 * n + 1))


class Group(NamedTuple):
    """One barrier (66) or (68): the states it constrains, the inputs its row drives, its level kappa^2."""

    states: slice
    inputs: slice
    level: float


class Block(NamedTuple):
    """A block of K_g that moves as a whole (mask one on it), and the barrier whose (30), (40) moves it."""

    rows: slice
    columns: slice
    group: int


class StageForms:
    """The linear forms of a barrier law at every stage point, as the rows of one matrix applied to w.

    ``E[j]`` and ``F[j]`` map w to e(tau_j) and eps(tau_j) (n states); per barrier g its blocks M_g, P_g of
    M and P_transient, and the blocks (P B)_g, (M B)_g of P_transient B and M B (block-diagonal over the
    barriers, m inputs); ``Gamma_g`` the diagonal of Gamma_g. Per stage point the forms are, in order:

    - left factors [M_g e, P_g eps per barrier; Gamma_g e on each block's rows] and the right factors they
      multiply [e, eps per barrier; e per block]: :meth:`quadratic` gives e^T M_g e, eps^T P_g eps and
      e_I^T Gamma_g,I e_I per stage point;
    - (P B)^T eps, (M B)^T eps (``"printed"``) or (M B)^T e (``"lyapunov"``): :meth:`rows`;
    - e and Gamma_g e: :meth:`errors` (for <D, O_j> and the increment of K_g).
    """

    def __init__(
        self,
        E: np.ndarray,
        F: np.ndarray,
        groups: Sequence[Group],
        blocks: Sequence[Block],
        M: np.ndarray,
        P: np.ndarray,
        PB: np.ndarray,
        MB: np.ndarray,
        Gamma_g: np.ndarray,
        form: str,
    ) -> None:
        if form not in ("printed", "lyapunov"):
            raise ValueError(f"pp_gradient = {form!r}: must be 'printed' or 'lyapunov'")
        n = E.shape[1]

        def on(rows: slice, A: np.ndarray) -> np.ndarray:
            out = np.zeros_like(A)
            out[rows, rows] = A[rows, rows]
            return out

        G = np.diag(Gamma_g)
        left = [on(g.states, M) for g in groups] + [on(g.states, P) for g in groups] + [on(b.rows, G) for b in blocks]
        right = [0] * len(groups) + [1] * len(groups) + [0] * len(blocks)  # 0: e, 1: eps
        per_point = []
        for Ej, Fj in zip(E, F, strict=True):
            ef = (Ej, Fj)
            last = Fj if form == "printed" else Ej
            per_point.append(
                np.vstack(
                    [L @ ef[r] for L, r in zip(left, right, strict=True)]
                    + [ef[r] for r in right]
                    + [PB.T @ Fj, MB.T @ last, Ej, G @ Ej]
                )
            )
        self.n, self.m, self.q = n, PB.shape[1], len(left)
        self.points = len(E)
        self.width = per_point[0].shape[0]
        self.matrix = np.vstack(per_point)
        self.indicator = np.kron(np.eye(self.q), np.ones((n, 1)))  # sum each factor's n products
        # What the held step reads at every step, built once: per barrier its level and input columns, and
        # per barrier its blocks of K_g (index of the block, rows, columns); whether one block is all of K_g.
        self.columns = tuple((g.level, range(g.inputs.start, g.inputs.stop)) for g in groups)
        self.mine = tuple(
            tuple((k, b.rows, b.columns) for k, b in enumerate(blocks) if b.group == g) for g in range(len(groups))
        )
        self.whole = len(blocks) == 1 and blocks[0].rows.start == 0 and blocks[0].rows.stop == n

    def split(self, y: np.ndarray) -> np.ndarray:
        """The forms as one row per stage point, from ``matrix @ w``."""
        return y.reshape(self.points, self.width)

    def quadratic(self, Y: np.ndarray) -> list[list[float]]:
        """Per stage point: e^T M_g e, then eps^T P_g eps per barrier, then e_I^T Gamma_g,I e_I per block."""
        qn = self.q * self.n
        return ((Y[:, :qn] * Y[:, qn : 2 * qn]) @ self.indicator).tolist()

    def rows(self, Y: np.ndarray) -> list[list[float]]:
        """Per stage point, [(P B)^T eps, (M B)^T (eps or e)] (2m)."""
        start = 2 * self.q * self.n
        return Y[:, start : start + 2 * self.m].tolist()

    def errors(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """e and Gamma_g e at the stage points (rows)."""
        start = 2 * self.q * self.n + 2 * self.m
        return Y[:, start : start + self.n], Y[:, start + self.n :]


def barrier_rows(
    quadratic: list[list[float]],
    rows: list[list[float]],
    columns: Sequence[tuple[float, range]],
    weights: Sequence[float],
    violation: Callable[[float, float], str],
) -> tuple[list[list[float]], list[list[float]], list[float]]:
    """h_e per barrier, the row of (29), (30) and the RK4-weighted sum of row / h_e, from the stage forms.

    ``quadratic`` and ``rows`` from :class:`StageForms`, ``columns`` its (level, input columns) per barrier.
    V_e (25) = eps^T P eps / h_e and row = (P B)^T eps - V_e h_e' (M B)^T (eps or e) (:func:`.laws.pp_row`).
    Returns (h per stage point and barrier, row per stage point (m), sum_j weight_j row_j / h_j (m)); raises
    BarrierViolation at the first stage point where h_e <= 0.
    """
    m = len(rows[0]) // 2
    ng = len(columns)
    hs, out = [], []
    total = [0.0] * m
    for q, f, wt in zip(quadratic, rows, weights, strict=True):
        row = f[:m]
        h_point = []
        for k, (level, J) in enumerate(columns):
            h = level - q[k]
            if not h > 0.0:
                raise BarrierViolation(violation(h, level))
            slope_V_e = BARRIER_SLOPE * q[ng + k] / h
            for c in J:
                row[c] = r = f[c] - slope_V_e * f[m + c]
                total[c] += wt * r / h
            h_point.append(h)
        hs.append(h_point)
        out.append(row)
    return hs, out, total


def rk4_rank_one(n0: float, p: list[float], G: list[list[float]], c: Sequence[float], n: int, dt: float) -> list[float]:
    """RK4 of D' = c(tau) ||D|| O(tau) over n substeps, on the coefficients of D in the basis O_j = O(tau_j).

    Every RK4 stage is D(t_i) + s O_j, and D(t_i) = D(t) + sum_j beta_j O_j, so with ``n0`` = ||D(t)||^2,
    ``p[j]`` = <D(t), O_j> and ``G[j][l]`` = <O_j, O_l> (the inner product of the norm; the last substep reads
    only G[j][j]) every norm is a scalar quadratic form; ``c[j]`` = c(tau_j). Returns beta (2n + 1 entries):
    D(t + h) = D(t) + sum_j beta_j O_j. The norm is sqrt(max(., 0)), as :func:`.laws.lyapunov_g`.
    """
    beta = [0.0] * (2 * n + 1)
    nd, pd = n0, list(p)  # ||D(t_i)||^2 and <D(t_i), O_j>
    half, sixth, sqrt = 0.5 * dt, dt / 6.0, math.sqrt
    for i in range(n):
        a, m, b = 2 * i, 2 * i + 1, 2 * i + 2
        Ga, Gm, Gb = G[a], G[m], G[b]
        c1 = c[a] * sqrt(max(nd, 0.0))
        s = half * c1
        c2 = c[m] * sqrt(max(nd + (2.0 * pd[a] + s * Ga[a]) * s, 0.0))
        s = half * c2
        c3 = c[m] * sqrt(max(nd + (2.0 * pd[m] + s * Gm[m]) * s, 0.0))
        s = dt * c3
        c4 = c[b] * sqrt(max(nd + (2.0 * pd[m] + s * Gm[m]) * s, 0.0))
        da, dm, db = sixth * c1, sixth * 2.0 * (c2 + c3), sixth * c4
        beta[a] += da
        beta[m] += dm
        beta[b] += db
        if i == n - 1:
            break
        # D(t_{i+1}) = D(t_i) + da O_a + dm O_m + db O_b: its norm and its products with the later O_j
        nd += 2.0 * (da * pd[a] + dm * pd[m] + db * pd[b]) + (
            da * (da * Ga[a] + 2.0 * (dm * Ga[m] + db * Ga[b])) + dm * (dm * Gm[m] + 2.0 * db * Gm[b]) + db * db * Gb[b]
        )
        for j in range(b, 2 * n + 1):
            pd[j] += da * Ga[j] + dm * Gm[j] + db * Gb[j]
    return beta


def rank_one_increment(
    K_g_error: np.ndarray,
    Y: np.ndarray,
    forms: StageForms,
    quadratic: list[list[float]],
    rows: list[list[float]],
    hs: list[list[float]],
    inverse_Gamma_g: np.ndarray,
    n: int,
    dt: float,
) -> np.ndarray:
    """Increment of K_g over the held step by (30), (40): dK_g/dt = -(2 V_g / h_e) Gamma_g e row, per barrier.

    ``K_g_error`` = K_g - K_e (n x m, zero off the blocks); the stage forms ``Y`` and what
    :func:`barrier_rows` made of them. On a block (rows I, columns C) of K_g, O_j = (Gamma_g e_j)_I
    row_j,C^T is rank one, so in the inner product of V_g (26) (weight 1 / Gamma_g by row)
    <O_j, O_l> = (e_j,I^T Gamma_g,I e_l,I)(row_j,C . row_l,C), <D, O_j> = e_j^T D_C row_j,C and
    ||D||^2 = sum_C 1/Gamma_g^T (D_C * D_C), summed over each barrier's blocks; :func:`rk4_rank_one`
    integrates, and the increment of a block is sum_j beta_j O_j = (Gamma_g E)_I^T (beta * R_C).
    """
    E, GE = forms.errors(Y)
    R = np.array(rows)
    ED = (E @ K_g_error).tolist()  # e_j^T D, by column
    column_norm = (inverse_Gamma_g @ (K_g_error * K_g_error)).tolist()
    first = 2 * len(hs[0])  # e_I^T Gamma_g e_I of block k is quadratic[j][first + k]
    points = range(len(rows))
    dK = None if forms.whole else np.zeros_like(K_g_error)
    for g, mine in enumerate(forms.mine):
        n0 = sum([sum(column_norm[C]) for _, _, C in mine])
        p = [sum([sum(map(mul, rows[j][C], ED[j][C])) for _, _, C in mine]) for j in points]
        if n > 1:
            G = sum((GE[:, I] @ E[:, I].T) * (R[:, C] @ R[:, C].T) for _, I, C in mine).tolist()
        else:  # the diagonal, from the quadratic forms (all that one substep reads: G[0][0], G[1][1])
            G = [[0.0] * len(rows) for _ in points]
            for j in points:
                G[j][j] = sum([quadratic[j][first + k] * sum(map(mul, rows[j][C], rows[j][C])) for k, _, C in mine])
        beta = rk4_rank_one(n0, p, G, [-2.0 / h[g] for h in hs], n, dt)
        for _, I, C in mine:
            increment = (GE[:, I].T * beta) @ R[:, C]
            if dK is None:
                return increment
            dK[I, C] = increment
    return dK


def barrier_step(
    forms: StageForms,
    y: np.ndarray,
    K_g_error: np.ndarray,
    groups: Sequence[Group],
    blocks: Sequence[Block],
    inverse_Gamma_g: np.ndarray,
    violation: Callable[[float, float], str],
    n: int,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The held step of a prescribed-performance law ((29), (30) or (39), (40)) from ``y`` = ``forms.matrix @ w``.

    Returns (sum_j weight_j row_j / h_j, the RK4 increment of K_hat per unit of its factor -Gamma pi (m), and
    the increment of K_g (n x m)); raises BarrierViolation if h_e <= 0 at a stage point. ``groups`` and
    ``blocks`` are those ``forms`` was built with: it keeps their index structure.
    """
    Y = forms.split(y)
    quadratic = forms.quadratic(Y)
    hs, rows, total = barrier_rows(quadratic, forms.rows(Y), forms.columns, rk4_weights(n, dt), violation)
    dK_g = rank_one_increment(K_g_error, Y, forms, quadratic, rows, hs, inverse_Gamma_g, n, dt)
    return np.array(total), dK_g
