# cython: boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, annotation_typing=False
"""The barrier laws' held step on flat buffers: (29), (30) for state tracking, (39), (40) for output tracking.

A hot module (:mod:`fmus.common.native`, types in ``held_core.pxd``). The controller's core writes e(tau_j) and
eps(tau_j) at the RK4 stage points tau_j = t + j dt / 2, j = 0 .. 2n, into the work buffer
(:meth:`BarrierStep.point`), then :meth:`BarrierStep.rows` gives per barrier h (66) and the row of (29), (30),
and the RK4 sum of row / h by Simpson's weights (:attr:`BarrierStep.total`; K_hat's increment is -Gamma pi times
it), and :meth:`BarrierStep.increment` the increment of K_g by RK4 of (30) on the scalars of its rank-one
stages (:mod:`.held_step` says why that is RK4 of the law as written). Divisions are by h > 0 (checked first),
by the number of substeps or by constants; a NaN h is a violation, as in :meth:`.block_laws.BlockLaws.rates`.
"""

try:
    import cython
except ModuleNotFoundError:  # a host without Cython: the module runs as Python
    from ..common import pure_python as cython

if not cython.compiled:
    from math import sqrt

#: h_e' of (66) (as :data:`.laws.BARRIER_SLOPE`).
SLOPE = -1.0
#: Return codes of :meth:`BarrierStep.rows`.
OK, VIOLATION = 0, 1


def nonnegative(x: float) -> float:
    """max(x, 0.0) as Python's max gives it (x unless 0.0 > x)."""
    return 0.0 if 0.0 > x else x


class BarrierStep:
    """The barriers of a prescribed-performance law and the blocks of its K_g (n states, m inputs, n <= 9, m <= 3).

    ``flags``: [lyapunov row (0/1), number of barriers (1, 2), number of blocks of K_g (1, 2)]; ``shape``: per
    barrier [first state, end, first input, end], then per block [first row, end, first column, end, barrier]
    (:class:`.held_step.Group`, :class:`.held_step.Block`; unused entries 0); ``levels``: kappa^2 per barrier;
    ``mats``: M, P_transient per barrier (n x n each, zero off the barriers' blocks), (P_transient B), (M B)
    per barrier (n x m each), Gamma_g, 1 / Gamma_g (n each), row-major. The numbers are copied; ``work`` is the
    scratch (:meth:`reserve`).

    Per stage point j the work buffer holds at ``stride * j``: e (n), eps (n), Gamma_g e (n), the row (m),
    e^T D (m), h per barrier (2), <D, O_j>, <D(t_i), O_j>, beta_j, c_j = -2 / h.
    """

    def __init__(self, n: int, m: int, flags, shape, levels, mats, work) -> None:
        self.n = n
        self.m = m
        self.lyapunov = flags[0] != 0
        self.groups = flags[1]
        self.blocks = flags[2]
        self.shape = [0] * 18
        for i in range(18):
            self.shape[i] = shape[i]
        self.levels = [0.0] * 2
        for i in range(self.groups):
            self.levels[i] = levels[i]
        self.M = [0.0] * 81
        self.P = [0.0] * 81
        self.PB = [0.0] * 27
        self.MB = [0.0] * 27
        self.Gg = [0.0] * 9
        self.iGg = [0.0] * 9
        for i in range(n * n):
            self.M[i] = mats[i]
            self.P[i] = mats[n * n + i]
        for i in range(n * m):
            self.PB[i] = mats[2 * n * n + i]
            self.MB[i] = mats[2 * n * n + n * m + i]
        for i in range(n):
            self.Gg[i] = mats[2 * n * n + 2 * n * m + i]
            self.iGg[i] = mats[2 * n * n + 2 * n * m + n + i]
        self.D = [0.0] * 27
        self.incr = [0.0] * 27
        self.total = [0.0] * 3
        self.violation_h = 0.0
        self.violation_level = 0.0
        self.stride = 3 * n + 2 * m + 6
        self.reserve(work)

    def reserve(self, work) -> None:
        """Take ``work`` (:attr:`stride` doubles per stage point) as the scratch."""
        self.work = work
        self.capacity = (work.shape[0] if cython.compiled else len(work)) // self.stride

    def point(self, j: int) -> int:
        """Offset of stage point j in the work buffer (e at +0, eps at +n)."""
        return self.stride * j

    def rows(self, points: int, sixth: float) -> int:
        """h, the row of (29), (30) and Gamma_g e at every stage point, and the RK4 sum of row / h into
        :attr:`total` (Simpson's weights sixth [1, 4, 2, ..., 4, 1], :mod:`.held_step`).

        Returns VIOLATION (:attr:`violation_h`, :attr:`violation_level`) at the first point and barrier where
        h <= 0, else OK. The row is (P B)^T eps - V_e h' (M B)^T (eps, or e for "lyapunov"), V_e = eps^T P eps / h.
        """
        W = self.work
        sh = self.shape
        T = self.total
        Mm, Pm, PB, MB, Gg, levels = self.M, self.P, self.PB, self.MB, self.Gg, self.levels
        n = self.n
        m = self.m
        stride = self.stride
        for cc in range(m):
            T[cc] = 0.0
        last = 0 if self.lyapunov else n
        for j in range(points):
            o = stride * j
            wt = sixth * (1.0 if j == 0 or j == points - 1 else (4.0 if j % 2 == 1 else 2.0))
            for g in range(self.groups):
                s0, s1, j0, j1 = sh[4 * g], sh[4 * g + 1], sh[4 * g + 2], sh[4 * g + 3]
                eMe = 0.0
                ePe = 0.0
                for i in range(s0, s1):
                    Me = 0.0
                    Pe = 0.0
                    for k in range(s0, s1):
                        Me += Mm[n * i + k] * W[o + k]
                        Pe += Pm[n * i + k] * W[o + n + k]
                    eMe += Me * W[o + i]
                    ePe += Pe * W[o + n + i]
                level = levels[g]
                h = level - eMe
                if not h > 0.0:
                    self.violation_h = h
                    self.violation_level = level
                    return VIOLATION
                sv = SLOPE * ePe / h  # V_e h', V_e (25)
                for cc in range(j0, j1):
                    f = 0.0
                    fm = 0.0
                    for i in range(s0, s1):
                        f += PB[m * i + cc] * W[o + n + i]
                        fm += MB[m * i + cc] * W[o + last + i]
                    r = f - sv * fm
                    W[o + 3 * n + cc] = r
                    T[cc] += wt * r / h
                W[o + 3 * n + 2 * m + g] = h
            for i in range(n):
                W[o + 2 * n + i] = Gg[i] * W[o + i]
        return OK

    def gram(self, j: int, l: int, g: int) -> float:
        """<O_j, O_l> over barrier g's blocks of K_g: sum of (e_j,I^T Gamma_g,I e_l,I)(row_j,C . row_l,C)."""
        W = self.work
        sh = self.shape
        n = self.n
        oj = self.stride * j
        ol = self.stride * l
        r = 3 * n
        total = 0.0
        for b in range(self.blocks):
            if sh[8 + 5 * b + 4] == g:
                ge = 0.0
                for i in range(sh[8 + 5 * b], sh[8 + 5 * b + 1]):
                    ge += W[oj + 2 * n + i] * W[ol + i]
                rr = 0.0
                for cc in range(sh[8 + 5 * b + 2], sh[8 + 5 * b + 3]):
                    rr += W[oj + r + cc] * W[ol + r + cc]
                total += ge * rr
        return total

    def increment(self, substeps: int, dt: float) -> None:
        """The increment of K_g over the step by (30), (40) into :attr:`incr` (n x m), after :meth:`rows`, from
        :attr:`D` = K_g - K_e (n x m, zero off the blocks), :mod:`.held_step`.

        On a block (rows I, columns C), O_j = (Gamma_g e_j)_I row_j,C^T; ||D||^2 = sum_C 1/Gamma_g^T (D_C * D_C),
        <D, O_j> = e_j^T D_C row_j,C, summed over each barrier's blocks; RK4 (:meth:`rk4_rank_one`) gives beta
        and the increment of a block is sum_j beta_j O_j.
        """
        W = self.work
        sh = self.shape
        n = self.n
        m = self.m
        D = self.D
        iGg = self.iGg
        incr = self.incr
        stride = self.stride
        points = 2 * substeps + 1
        ed = 3 * n + m  # e^T D in the work buffer
        hg = 3 * n + 2 * m  # h per barrier, then p, pd, beta, c
        for j in range(points):
            o = stride * j
            for cc in range(m):
                a = 0.0
                for i in range(n):
                    a += W[o + i] * D[m * i + cc]
                W[o + ed + cc] = a
        for i in range(n * m):
            incr[i] = 0.0
        for g in range(self.groups):
            n0 = 0.0
            for b in range(self.blocks):
                if sh[8 + 5 * b + 4] == g:
                    s = 0.0
                    for cc in range(sh[8 + 5 * b + 2], sh[8 + 5 * b + 3]):
                        norm = 0.0
                        for i in range(n):
                            norm += iGg[i] * (D[m * i + cc] * D[m * i + cc])
                        s += norm
                    n0 += s
            for j in range(points):
                o = stride * j
                pj = 0.0
                for b in range(self.blocks):
                    if sh[8 + 5 * b + 4] == g:
                        s = 0.0
                        for cc in range(sh[8 + 5 * b + 2], sh[8 + 5 * b + 3]):
                            s += W[o + 3 * n + cc] * W[o + ed + cc]
                        pj += s
                W[o + hg + 2] = pj
                W[o + hg + 3] = pj
                W[o + hg + 4] = 0.0
                W[o + hg + 5] = -2.0 / W[o + hg + g]
            self.rk4_rank_one(n0, g, substeps, dt)
            for b in range(self.blocks):
                if sh[8 + 5 * b + 4] == g:
                    for i in range(sh[8 + 5 * b], sh[8 + 5 * b + 1]):
                        for cc in range(sh[8 + 5 * b + 2], sh[8 + 5 * b + 3]):
                            a = 0.0
                            for j in range(points):
                                o = stride * j
                                a += (W[o + 2 * n + i] * W[o + hg + 4]) * W[o + 3 * n + cc]
                            incr[m * i + cc] = a

    def rk4_rank_one(self, n0: float, g: int, substeps: int, dt: float) -> None:
        """RK4 of D' = c(tau) ||D|| O(tau) over the substeps on the coefficients beta_j of D in the basis O_j, from
        ||D(t)||^2 = n0 and <D(t), O_j>, with the Gram entries of :meth:`gram` (:mod:`.held_step`)
        (the norm is sqrt(max(., 0)))."""
        W = self.work
        S = self.stride
        pd = 3 * self.n + 2 * self.m + 3  # <D(t_i), O_j>, then beta, then c
        nd = n0
        half = 0.5 * dt
        sixth = dt / 6.0
        for i in range(substeps):
            a, m, b = 2 * i, 2 * i + 1, 2 * i + 2
            oa, om, ob = S * a, S * m, S * b
            c1 = W[oa + pd + 2] * sqrt(nonnegative(nd))
            s = half * c1
            c2 = W[om + pd + 2] * sqrt(nonnegative(nd + (2.0 * W[oa + pd] + s * self.gram(a, a, g)) * s))
            s = half * c2
            Gmm = self.gram(m, m, g)
            c3 = W[om + pd + 2] * sqrt(nonnegative(nd + (2.0 * W[om + pd] + s * Gmm) * s))
            s = dt * c3
            c4 = W[ob + pd + 2] * sqrt(nonnegative(nd + (2.0 * W[om + pd] + s * Gmm) * s))
            da, dm, db = sixth * c1, sixth * 2.0 * (c2 + c3), sixth * c4
            W[oa + pd + 1] += da
            W[om + pd + 1] += dm
            W[ob + pd + 1] += db
            if i == substeps - 1:
                break
            # D(t_{i+1}) = D(t_i) + da O_a + dm O_m + db O_b: its norm and its products with the later O_j
            Gaa, Gam, Gab = self.gram(a, a, g), self.gram(a, m, g), self.gram(a, b, g)
            Gmb, Gbb = self.gram(m, b, g), self.gram(b, b, g)
            nd += 2.0 * (da * W[oa + pd] + dm * W[om + pd] + db * W[ob + pd]) + (
                da * (da * Gaa + 2.0 * (dm * Gam + db * Gab)) + dm * (dm * Gmm + 2.0 * db * Gmb) + db * db * Gbb
            )
            for j in range(b, 2 * substeps + 1):
                W[S * j + pd] += da * self.gram(a, j, g) + dm * self.gram(m, j, g) + db * self.gram(b, j, g)
