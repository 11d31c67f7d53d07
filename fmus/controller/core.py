# cython: boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, annotation_typing=False
"""The state-tracking controller's step as two calls on flat buffers: outputs at t_k, advance over [t_k, t_k + h].

A hot module (:mod:`fmus.common.native`): Cython compiles it with the types of ``core.pxd``, else it runs as
Python, to the same bits. :class:`.state_tracking.StateTrackingController` builds the design with numpy and
hands this core what a step reads (:class:`StateCore`); the core holds x_ref (3), e_tr (31) and the gains.

:meth:`StateCore.outputs` is docs/design.md section 5.1: the outer law (7)/(23), (55), (56), the command pitch
(58) (:func:`command_pitch_branch`, :func:`pitch_of_branch`), r_1, the inner law and (60), with the estimated
aerodynamics and the regressors (69)-(77) of :mod:`.baseline` and :mod:`.regressors`, and records what the step
holds (x_p, r, pi). :meth:`StateCore.advance` is the held step of :mod:`.held_step`: x_ref and e_tr at the RK4
stage points tau_j = t + j dt / 2 by the exact transitions of half a substep (one after the other, as the state
itself is carried), e and eps there, then RK4 of the gains: Simpson's weights for K_hat ((8), (29)), and for
K_g (30) RK4 on the scalars of its rank-one stages (:class:`.held_core.BarrierStep`).

Inputs are finite in a run; a non-finite input gives NaN outputs (atan2, sin, cos of NaN), and a NaN h_e is a
barrier violation, as in :meth:`.block_laws.BlockLaws.rates`. Divisions are by h_e > 0 (checked first), by the
number of substeps or by constants.
"""

try:
    import cython
except ModuleNotFoundError:  # a host without Cython: the module runs as Python
    from ..common import pure_python as cython

if not cython.compiled:
    from math import atan2, cos, sin, sqrt

#: h_e' of (66) (as :data:`.laws.BARRIER_SLOPE`).
SLOPE = -1.0
#: pi / 2, branch 5 of (58) (``0.5 * math.pi``).
HALF_PI = 1.5707963267948966
#: Entries of the output buffer: OUTPUTS (25), e~ (9), theta_cmd_branch, h_e_inner, h_e_outer (h_e if joint).
N_OUT = 37
#: Held values (:meth:`StateCore.held`): x_p (6), r (3), pi_inner (5), pi_outer (11).
N_HELD = 25
#: Transitions cached per step length (:meth:`StateCore.install`).
SLOTS = 4
#: Doubles of one cache slot: h, n, then over half a substep Phi (6x6), Gamma (6x3) of (3), Phi_transient (6x6) of (31).
SLOT = 92
#: Return codes of :meth:`StateCore.advance` and :meth:`StateCore.evaluate`.
OK, VIOLATION, NOT_HOLDING, BAD_STEP, NO_TRANSITION, NO_ROOM, NOT_BOUND = 0, 1, 2, 3, 4, 5, 6
LARGEST = 1.7976931348623157e308


def command_pitch_branch(F_X: float, F_Z: float, weight: float, eps_X: float, eps_Z: float) -> int:
    """Which branch of (58) applies (1-5 as printed, 0 for the uncovered case); weight = m g."""
    dz = F_Z - weight
    if abs(F_X) > eps_X and dz > eps_Z:
        return 1
    if abs(F_X) > eps_X and dz <= -eps_Z:
        return 2
    if F_X <= -eps_X and abs(dz) <= eps_Z:
        return 3
    if abs(F_X) <= eps_X and abs(dz) > eps_Z:
        return 4
    if abs(F_X) <= eps_X and abs(dz) <= eps_Z:
        return 5
    return 0


def pitch_of_branch(branch: int, F_X: float, F_Z: float) -> float:
    """theta_cmd (58) [rad] on the branch ``branch`` of :func:`command_pitch_branch` (F_X + 0.0: no signed zero)."""
    if branch == 1:
        return atan2(F_Z, F_X + 0.0)
    if branch == 5:
        return HALF_PI
    return atan2(abs(F_Z), F_X + 0.0)


class StateCore:
    """x_ref, e_tr, the gain matrix K = [blockdiag(K_inner, K_outer); K_g] (22 x 3, row-major) and the step.

    ``flags``: [pp (0/1), number of barriers (1 joint, 2 split)]; ``consts``: [rho_hat, S_hat, l, C_l0_hat,
    C_la_hat, C_d0_hat, C_da_hat, C_m0_hat, C_ma_hat, m g, eps_X, eps_Z, g, K_P_inner, K_P_outer (4,
    row-major), K_D_outer (4), h_max_ctrl, eMe_bound, the level of each barrier (2)]; ``mats``: M (36), P B (18,
    the row of (8)), -[Gamma_inner, Gamma_outer] (16), mask * K_e (18) (:class:`.block_laws.BlockLaws`);
    ``barrier``: the :class:`.held_core.BarrierStep` of the barriers (6 states, 3 inputs; unused for mrac).
    The numbers are copied.
    """

    def __init__(self, flags, consts, mats, barrier) -> None:
        self.pp = flags[0] != 0
        self.groups = flags[1]
        self.c = [0.0] * 26
        for i in range(26):
            self.c[i] = consts[i]
        self.mats = [0.0] * 88
        for i in range(88):
            self.mats[i] = mats[i]
        self.barrier = barrier
        self.cache = [-1.0] * 368  # SLOTS * SLOT; h = -1: an empty slot
        self.next_slot = 0
        self.state = [0.0] * 78  # x_ref (6), e_tr (6), K (66)
        self.hold = [0.0] * 25  # N_HELD
        self.err = [0.0] * 6
        self.zeta = [0.0] * 24  # [x_ref; e_tr] at a stage point and at the next
        self.total = [0.0] * 3
        self.t = 0.0
        self.advanced = False
        self.holding = False
        self.bound = False

    # ------------------------------------------------------------------ state
    def install(self, h: float, n: int, Phi, Gam, Phi_tr) -> None:
        """Cache the transitions of half a substep of the step length h (n substeps): Phi, Gamma of (3) and
        Phi_transient of (31), row-major; the oldest of :data:`SLOTS` entries is replaced."""
        base = SLOT * self.next_slot
        self.next_slot = (self.next_slot + 1) % SLOTS
        self.cache[base] = h
        self.cache[base + 1] = n
        for i in range(36):
            self.cache[base + 2 + i] = Phi[i]
            self.cache[base + 56 + i] = Phi_tr[i]
        for i in range(18):
            self.cache[base + 38 + i] = Gam[i]

    def assign(self, other) -> None:
        """Take the state, the hold, the clock and the cached transitions of ``other`` (a copy of a controller)."""
        for i in range(78):
            self.state[i] = other.state[i]
        for i in range(25):
            self.hold[i] = other.hold[i]
        for i in range(368):
            self.cache[i] = other.cache[i]
        self.next_slot = other.next_slot
        self.t = other.t
        self.advanced = other.advanced
        self.holding = other.holding

    def forget(self) -> None:
        """Empty the cache of :meth:`install`."""
        for s in range(SLOTS):
            self.cache[SLOT * s] = -1.0

    def load(self, zeta, k) -> None:
        """Set [x_ref; e_tr] (12) and the flat gains [K_inner (5), K_outer (22), K_g (18)] (row-major)."""
        S = self.state
        for i in range(12):
            S[i] = zeta[i]
        for i in range(66):
            S[12 + i] = 0.0
        for i in range(5):
            S[12 + 3 * i] = k[i]
        for i in range(11):
            S[12 + 3 * (5 + i) + 1] = k[5 + 2 * i]
            S[12 + 3 * (5 + i) + 2] = k[6 + 2 * i]
        for i in range(18):
            S[60 + i] = k[27 + i]

    def save(self, zeta, k) -> None:
        """Write [x_ref; e_tr] (12) and the flat gains (45) (the layout of :meth:`load`)."""
        S = self.state
        for i in range(12):
            zeta[i] = S[i]
        for i in range(5):
            k[i] = S[12 + 3 * i]
        for i in range(11):
            k[5 + 2 * i] = S[12 + 3 * (5 + i) + 1]
            k[6 + 2 * i] = S[12 + 3 * (5 + i) + 2]
        for i in range(18):
            k[27 + i] = S[60 + i]

    def held(self, out) -> None:
        """Write what the next step holds: x_p (6), r (3), pi_inner (5), pi_outer (11)."""
        for i in range(N_HELD):
            out[i] = self.hold[i]

    def k_norm(self) -> float:
        """||K||_F, the output K_norm (entries in row-major order)."""
        S = self.state
        s = 0.0
        for i in range(12, 78):
            s += S[i] * S[i]
        return sqrt(s)

    # ---------------------------------------------------------------- outputs
    def outputs(self, inp, out) -> int:
        """The outputs at t_k into ``out`` (:data:`N_OUT` entries, or only OUTPUTS' 25 if it is shorter) from
        ``inp`` = [x, z, vx, vz, theta, q, x_user, z_user, vx_user, vz_user, ax_user, az_user]; records the hold."""
        c = self.c
        M = self.mats
        K = self.state
        e = self.err
        H = self.hold  # x_p (0-5), r (6-8), pi_inner (9-13), pi_outer (14-24)
        x, z, vx, vz, theta, q = inp[0], inp[1], inp[2], inp[3], inp[4], inp[5]
        H[0], H[1], H[2], H[3], H[4], H[5] = theta, q, x, z, vx, vz
        for i in range(6):
            e[i] = H[i] - K[i]
        # the angles of Sec IV.A and the hat aerodynamics (baseline.aero_angles, estimated_aero)
        alpha = atan2(vz, vx)
        gamma = theta - alpha
        v2 = vx * vx + vz * vz
        qd = 0.5 * c[0] * v2 * c[1]
        L_hat = qd * (c[3] + c[4] * alpha)
        D_hat = qd * (c[5] + c[6] * alpha)
        M_hat = qd * c[2] * (c[7] + c[8] * alpha)
        # r_2, r_3 (Sec IV.E), pi_outer (10) with Phi_outer (73)-(77)
        r2 = (c[14] * inp[6] + c[15] * inp[7]) + (c[18] * inp[8] + c[19] * inp[9]) + inp[10]
        r3 = (c[16] * inp[6] + c[17] * inp[7]) + (c[20] * inp[8] + c[21] * inp[9]) + inp[11]
        co = -0.5 * v2
        cg = cos(gamma)
        sg = sin(gamma)
        H[14], H[15], H[16], H[17], H[18], H[19] = x, z, vx, vz, r2, r3
        H[20], H[21], H[22], H[23], H[24] = -(co * cg), -(co * cg * alpha), -(co * sg), -(co * sg * alpha), -c[12]
        H[7], H[8] = r2, r3
        # outer law (7)/(23): K_outer^T pi_outer (+ K_g^T e, whose first column goes to the inner law)
        u1 = 0.0
        u2 = 0.0
        for i in range(11):
            u1 += H[14 + i] * K[28 + 3 * i]
            u2 += H[14 + i] * K[29 + 3 * i]
        ge1 = 0.0
        if self.pp:
            for i in range(6):
                ge1 += e[i] * K[60 + 3 * i]
                u1 += e[i] * K[61 + 3 * i]
                u2 += e[i] * K[62 + 3 * i]
        # (55), (56), (58)
        F_X = u1 + L_hat * sg + D_hat * cg
        F_Z = D_hat * sg - u2
        branch = command_pitch_branch(F_X, F_Z, c[9], c[10], c[11])
        theta_cmd = pitch_of_branch(branch, F_X, F_Z)
        # r_1 = K_P,inner theta_cmd + K_D,inner 0 + 0 (Sec V.A), pi_inner (10) with Phi_inner (69)-(70), (60)
        r1 = c[13] * theta_cmd + 0.0 + 0.0
        ci = -0.5 * c[2] * v2
        H[6] = r1
        H[9], H[10], H[11], H[12], H[13] = theta, q, r1, -ci, -(ci * alpha)
        u_in = 0.0
        for i in range(5):
            u_in += K[12 + 3 * i] * H[9 + i]
        if self.pp:
            u_in = u_in + ge1
        M_y = u_in + M_hat
        # e^T M e, its inner and outer blocks (Fig 9); h_e (66), or the smaller of the loops' (split)
        eMe = 0.0
        inner = 0.0
        outer = 0.0
        for i in range(6):
            Me = 0.0
            for k in range(6):
                Me += M[6 * i + k] * e[k]
            eMe += e[i] * Me
            Mb = 0.0
            lo = 0 if i < 2 else 2
            for k in range(lo, lo + 2 if i < 2 else 6):
                Mb += M[6 * i + k] * e[k]
            if i < 2:
                inner += e[i] * Mb
            else:
                outer += e[i] * Mb
        if self.groups == 1:
            h_in = h_out = h_e = c[24] - eMe
        else:
            h_in = c[24] - inner
            h_out = c[25] - outer
            h_e = h_out if h_out < h_in else h_in
        out[0], out[1], out[2], out[3], out[4], out[5], out[6] = F_X, F_Z, M_y, theta_cmd, u_in, u1, u2
        out[7], out[8], out[9], out[10], out[11], out[12] = eMe, c[23], h_e, L_hat, D_hat, M_hat
        out[13], out[14], out[15], out[16] = K[0], K[2], K[3], self.k_norm()
        out[17], out[18], out[19], out[20], out[21], out[22] = e[0], e[1], e[2], e[3], e[4], e[5]
        out[23], out[24] = inner, outer
        if (out.shape[0] if cython.compiled else len(out)) >= N_OUT:
            out[25], out[26], out[27] = 0.0, 0.0, 0.0
            out[28], out[29], out[30], out[31], out[32], out[33] = e[0], e[1], e[2], e[3], e[4], e[5]
            out[34], out[35], out[36] = branch, h_in, h_out
        self.holding = True
        return OK

    def bind(self, inp, out) -> None:
        """Keep ``inp`` and ``out`` for :meth:`evaluate`: a host whose buffers stay the same takes them once,
        not at every call (a typed buffer taken from Python costs about as much as the outputs themselves)."""
        self.bound_inp = inp
        self.bound_out = out
        self.bound = True

    def evaluate(self) -> int:
        """:meth:`outputs` on the buffers of :meth:`bind`; NOT_BOUND if there are none."""
        if not self.bound:
            return NOT_BOUND
        return self.outputs(self.bound_inp, self.bound_out)

    # ---------------------------------------------------------------- advance
    def advance(self, t: float, h: float) -> int:
        """Integrate x_ref, e_tr and the gains over [t, t + h] with what :meth:`outputs` held.

        Returns OK; or, the state unchanged: VIOLATION (h_e <= 0 at a stage point: the barrier's
        ``violation_h``, ``violation_level`` say which), NOT_HOLDING (no outputs() since the last step), BAD_STEP
        (h not finite and > 0), NO_TRANSITION (no :meth:`install` for h) or NO_ROOM (the barrier's work buffer
        is too small for its stage points).
        """
        if not self.holding:
            return NOT_HOLDING
        if not (h > 0.0 and h <= LARGEST):
            return BAD_STEP
        base = -1
        for s in range(SLOTS):
            if self.cache[SLOT * s] == h:
                base = SLOT * s
                break
        if base < 0:
            return NO_TRANSITION
        n = int(self.cache[base + 1])
        points = 2 * n + 1
        bs = self.barrier
        if self.pp and points > bs.capacity:
            return NO_ROOM
        dt = h / n
        sixth = dt / 6.0
        C = self.cache
        S = self.state
        H = self.hold
        mt = self.mats
        Z = self.zeta
        T = self.total
        T[0] = T[1] = T[2] = 0.0
        W = bs.work
        pp = self.pp
        stride = bs.stride
        for i in range(12):
            Z[i] = S[i]
        for j in range(points):
            # [x_ref; e_tr] at tau_j in Z[cur], stepped exactly by half a substep ((3) with r held, (31))
            cur = 12 * (j % 2)
            if j > 0:
                prev = 12 - cur
                for i in range(6):
                    a = 0.0
                    for k in range(6):
                        a += C[base + 2 + 6 * i + k] * Z[prev + k]
                    for k in range(3):
                        a += C[base + 38 + 3 * i + k] * H[6 + k]
                    Z[cur + i] = a
                    if pp:
                        b = 0.0
                        for k in range(6):
                            b += C[base + 56 + 6 * i + k] * Z[prev + 6 + k]
                        Z[cur + 6 + i] = b
                    else:  # (8) does not read e_tr: it is held
                        Z[cur + 6 + i] = Z[prev + 6 + i]
            if pp:  # e = x_p - x_ref, eps = e - e_tr at tau_j, for the barrier step
                o = stride * j
                for i in range(6):
                    W[o + i] = H[i] - Z[cur + i]
                    W[o + 6 + i] = W[o + i] - Z[cur + 6 + i]
            else:  # (8): RK4 of -Gamma pi e^T P B is Simpson's rule on e^T P B
                wt = sixth * (1.0 if j == 0 or j == points - 1 else (4.0 if j % 2 == 1 else 2.0))
                for cc in range(3):
                    f = 0.0
                    for i in range(6):
                        f += mt[36 + 3 * i + cc] * (H[i] - Z[cur + i])
                    T[cc] += wt * f
        if pp:
            if bs.rows(points, sixth) != OK:
                return VIOLATION
            for i in range(18):
                bs.D[i] = S[60 + i] - mt[70 + i]
            bs.increment(n, dt)
            for cc in range(3):
                T[cc] = bs.total[cc]
        # commit: K_hat += (-Gamma pi) times the sum, K_g += its increment, [x_ref; e_tr] at t + h
        for i in range(5):
            S[12 + 3 * i] = S[12 + 3 * i] + (mt[54 + i] * H[9 + i]) * T[0]
        for i in range(5, 16):
            S[12 + 3 * i + 1] = S[12 + 3 * i + 1] + (mt[54 + i] * H[9 + i]) * T[1]
            S[12 + 3 * i + 2] = S[12 + 3 * i + 2] + (mt[54 + i] * H[9 + i]) * T[2]
        if pp:
            for i in range(18):
                S[60 + i] = S[60 + i] + bs.incr[i]
        cur = 12 * ((points - 1) % 2)
        for i in range(12):
            S[i] = Z[cur + i]
        self.t = t + h
        self.advanced = True
        self.holding = False
        return OK
