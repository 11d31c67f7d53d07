# cython: boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, annotation_typing=False
"""The output-tracking controller's step as two calls on flat buffers: outputs at t_k, advance over the step.

A hot module (:mod:`fmus.common.native`, types in ``output_core.pxd``), the output-tracking twin of :mod:`.core`:
:class:`.output_tracking.OutputTrackingController` builds the design with numpy and hands :class:`OutputCore`
what a step reads; the core holds s (the integral of C_p x_p - y_cmd), x_p(t0), x~_ref (13), e~_tr (41) and the
gains [K~; K~_g] (19 x 3, row-major).

:meth:`OutputCore.outputs`: x = [e_y,I; x_p - x_trim] (12), u = -K_LQR x + K~^T pi (+ K~_g^T e~) with pi =
[-K_LQR x; Phi_inner; Phi_outer] (15), (14)/(38), then (55), (56), (58) (:func:`.core.command_pitch_branch`'s
code, here again: a hot module imports nothing), (60); it records x_p, C_p x_p - y_cmd, the input y_ref of (13)
and pi. :meth:`OutputCore.advance`: x~_ref and e~_tr at the RK4 stage points by the exact transitions of half a
substep, x(tau) = x(t) + (tau - t) [C_p x_p - y_cmd; 0], e~ and eps~ there; RK4 of (16) by Simpson's weights, or
of (39), (40) by :class:`.held_core.BarrierStep`. Inputs are finite in a run (a NaN h_e is a violation);
divisions are by h_e > 0, by the number of substeps or by constants.
"""

try:
    import cython
except ModuleNotFoundError:  # a host without Cython: the module runs as Python
    from ..common import pure_python as cython

if not cython.compiled:
    from math import atan2, cos, sin, sqrt

#: Entries of the output buffer: OUTPUTS (25), e~ (9), theta_cmd_branch, e_I (3).
N_OUT = 38
#: Transitions cached per step length (:meth:`OutputCore.install`).
SLOTS = 4
#: Doubles of one cache slot: h, n, then over half a substep Phi (9x9), Gamma (9x3) of (13), Phi_transient (41).
SLOT = 191
#: pi / 2, branch 5 of (58) (``0.5 * math.pi``).
HALF_PI = 1.5707963267948966
LARGEST = 1.7976931348623157e308
#: Return codes of :meth:`OutputCore.advance` and :meth:`OutputCore.evaluate` (those of :mod:`.core`).
OK, VIOLATION, NOT_HOLDING, BAD_STEP, NO_TRANSITION, NO_ROOM, NOT_BOUND = 0, 1, 2, 3, 4, 5, 6


def branch_of(F_X: float, F_Z: float, weight: float, eps_X: float, eps_Z: float) -> int:
    """The branch of (58): :func:`.core.command_pitch_branch`."""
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


class OutputCore:
    """s, x_p(t0), x~_ref, e~_tr, the gains and the held step of the output laws.

    ``flags``: [pp (0/1), feed (0/1: y = "model", e_y,I = s + D_p B_p^+ (x_p - x_p(t0))), theta_reference
    (0/1: (13) driven by it instead of theta_cmd)]; ``consts``: [rho_hat, S_hat, l, C_l0_hat, C_la_hat,
    C_d0_hat, C_da_hat, C_m0_hat, C_ma_hat, weight of (58), eps_X, eps_Z, g, kappa^2, theta_reference,
    theta of x_trim, sign of (16)/(39)]; ``mats``: K_LQR (27), feed (18), x_trim (6), M~ (81), P_y B~ (27),
    Gamma~ (10), K~_e (27), row-major; ``barrier``: the :class:`.held_core.BarrierStep` of (68) (9 states,
    3 inputs; unused for mrac-output). The numbers are copied.
    """

    def __init__(self, flags, consts, mats, barrier) -> None:
        self.pp = flags[0] != 0
        self.feed = flags[1] != 0
        self.fixed_theta = flags[2] != 0
        self.c = [0.0] * 17
        for i in range(17):
            self.c[i] = consts[i]
        self.mats = [0.0] * 196
        for i in range(196):
            self.mats[i] = mats[i]
        self.barrier = barrier
        self.cache = [-1.0] * 764  # SLOTS * SLOT; h = -1: an empty slot
        self.next_slot = 0
        self.state = [0.0] * 84  # s (3), x_p(t0) (6), x~_ref (9), e~_tr (9), K (57)
        self.hold = [0.0] * 22  # x_p (6), C_p x_p - y_cmd (3), y_ref (3), pi (10)
        self.xa = [0.0] * 9
        self.err = [0.0] * 9
        self.zeta = [0.0] * 36  # [x~_ref; e~_tr] at a stage point and at the next
        self.total = [0.0] * 3
        self.t = 0.0
        self.advanced = False
        self.holding = False
        self.bound = False

    # ------------------------------------------------------------------ state
    def install(self, h: float, n: int, Phi, Gam, Phi_tr) -> None:
        """Cache the transitions of half a substep of the step length h (n substeps): Phi, Gamma of (13) and
        Phi_transient of (41), row-major; the oldest of :data:`SLOTS` entries is replaced."""
        base = SLOT * self.next_slot
        self.next_slot = (self.next_slot + 1) % SLOTS
        self.cache[base] = h
        self.cache[base + 1] = n
        for i in range(81):
            self.cache[base + 2 + i] = Phi[i]
            self.cache[base + 110 + i] = Phi_tr[i]
        for i in range(27):
            self.cache[base + 83 + i] = Gam[i]

    def assign(self, other) -> None:
        """Take the state, the hold, the clock and the cached transitions of ``other`` (a copy of a controller)."""
        for i in range(84):
            self.state[i] = other.state[i]
        for i in range(22):
            self.hold[i] = other.hold[i]
        for i in range(764):
            self.cache[i] = other.cache[i]
        self.next_slot = other.next_slot
        self.t = other.t
        self.advanced = other.advanced
        self.holding = other.holding

    def forget(self) -> None:
        """Empty the cache of :meth:`install`."""
        for s in range(SLOTS):
            self.cache[SLOT * s] = -1.0

    def load(self, state) -> None:
        """Set [s (3), x_p(t0) (6), x~_ref (9), e~_tr (9), K~ (30), K~_g (27)] (84)."""
        for i in range(84):
            self.state[i] = state[i]

    def save(self, state) -> None:
        """Write the state of :meth:`load` (84)."""
        for i in range(84):
            state[i] = self.state[i]

    def held(self, out) -> None:
        """Write what the next step holds: x_p (6), C_p x_p - y_cmd (3), y_ref (3), pi (10)."""
        for i in range(22):
            out[i] = self.hold[i]

    def augment(self, xp) -> None:
        """x = [e_y,I; x_p - x_trim] (12) into :attr:`xa`, for the current s and x_p (6)."""
        S = self.state
        mt = self.mats
        X = self.xa
        for i in range(3):
            X[i] = S[i]
            if self.feed:
                f = 0.0
                for k in range(6):
                    f += mt[27 + 6 * i + k] * (xp[k] - S[3 + k])
                X[i] = S[i] + f
        for i in range(6):
            X[3 + i] = xp[i] - mt[45 + i]

    # ---------------------------------------------------------------- outputs
    def outputs(self, inp, out) -> int:
        """The outputs at t_k into ``out`` (:data:`N_OUT`, or only OUTPUTS' 25 if it is shorter) from ``inp`` =
        [x, z, vx, vz, theta, q, x_user, z_user, ...] (the rest of the reference is not read); records the hold."""
        c = self.c
        mt = self.mats
        S = self.state
        K = self.state
        H = self.hold
        X = self.xa
        e = self.err
        x, z, vx, vz, theta, q = inp[0], inp[1], inp[2], inp[3], inp[4], inp[5]
        H[0], H[1], H[2], H[3], H[4], H[5] = theta, q, x, z, vx, vz
        alpha = atan2(vz, vx)
        gamma = theta - alpha
        v2 = vx * vx + vz * vz
        qd = 0.5 * c[0] * v2 * c[1]
        L_hat = qd * (c[3] + c[4] * alpha)
        D_hat = qd * (c[5] + c[6] * alpha)
        M_hat = qd * c[2] * (c[7] + c[8] * alpha)
        self.augment(H)
        for i in range(9):
            e[i] = X[i] - S[9 + i]
        # pi (15): the baseline -K_LQR x, Phi_inner (69)-(70), Phi_outer (73)-(77)
        for i in range(3):
            a = 0.0
            for k in range(9):
                a += mt[9 * i + k] * X[k]
            H[12 + i] = -a
        ci = -0.5 * c[2] * v2
        co = -0.5 * v2
        cg = cos(gamma)
        sg = sin(gamma)
        H[15], H[16] = ci, ci * alpha
        H[17], H[18], H[19], H[20], H[21] = co * cg, co * cg * alpha, co * sg, co * sg * alpha, c[12]
        # (14)/(38): u = -K_LQR x + K~^T pi (+ K~_g^T e~)
        u0 = 0.0
        u1 = 0.0
        u2 = 0.0
        for i in range(10):
            u0 += K[27 + 3 * i] * H[12 + i]
            u1 += K[28 + 3 * i] * H[12 + i]
            u2 += K[29 + 3 * i] * H[12 + i]
        u0 = H[12] + u0
        u1 = H[13] + u1
        u2 = H[14] + u2
        if self.pp:
            g0 = 0.0
            g1 = 0.0
            g2 = 0.0
            for i in range(9):
                g0 += K[57 + 3 * i] * e[i]
                g1 += K[58 + 3 * i] * e[i]
                g2 += K[59 + 3 * i] * e[i]
            u0 = u0 + g0
            u1 = u1 + g1
            u2 = u2 + g2
        F_X = u1 + L_hat * sg + D_hat * cg
        F_Z = D_hat * sg - u2
        branch = branch_of(F_X, F_Z, c[9], c[10], c[11])
        if branch == 1:
            theta_cmd = atan2(F_Z, F_X + 0.0)
        elif branch == 5:
            theta_cmd = HALF_PI
        else:
            theta_cmd = atan2(abs(F_Z), F_X + 0.0)
        M_y = u0 + M_hat
        # y_cmd = [theta_cmd, x_user, z_user]: C_p x_p - y_cmd, and the input of (13)
        H[6], H[7], H[8] = theta - theta_cmd, x - inp[6], z - inp[7]
        H[9], H[10], H[11] = (c[14] if self.fixed_theta else theta_cmd), inp[6], inp[7]
        eMe = 0.0
        inner = 0.0
        outer = 0.0
        for i in range(9):
            Me = 0.0
            for k in range(9):
                Me += mt[51 + 9 * i + k] * e[k]
            eMe += e[i] * Me
        for i in range(3, 5):
            Mb = 0.0
            for k in range(3, 5):
                Mb += mt[51 + 9 * i + k] * e[k]
            inner += e[i] * Mb
        for i in range(5, 9):
            Mb = 0.0
            for k in range(5, 9):
                Mb += mt[51 + 9 * i + k] * e[k]
            outer += e[i] * Mb
        out[0], out[1], out[2], out[3], out[4], out[5], out[6] = F_X, F_Z, M_y, theta_cmd, u0, u1, u2
        out[7], out[8], out[9], out[10], out[11], out[12] = eMe, c[13], c[13] - eMe, L_hat, D_hat, M_hat
        out[13], out[14], out[15] = S[12] + c[15], S[14], S[15]
        kn = 0.0
        for i in range(57):
            kn += K[27 + i] * K[27 + i]
        out[16] = sqrt(kn)
        for i in range(6):
            out[17 + i] = e[3 + i]
        out[23], out[24] = inner, outer
        if (out.shape[0] if cython.compiled else len(out)) >= N_OUT:
            for i in range(9):
                out[25 + i] = e[i]
            out[34] = branch
            out[35], out[36], out[37] = X[0], X[1], X[2]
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
        """Integrate s, x~_ref, e~_tr and the gains over [t, t + h] with what :meth:`outputs` held.

        Returns the codes of :meth:`.core.StateCore.advance` (the state unchanged unless OK).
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
        X = self.xa
        Z = self.zeta
        E = self.err
        sign = self.c[16]
        T = self.total
        T[0] = T[1] = T[2] = 0.0
        W = bs.work
        pp = self.pp
        stride = bs.stride
        self.augment(H)  # x(t); x(tau) = x(t) + (tau - t) [C_p x_p - y_cmd; 0]
        for i in range(18):
            Z[i] = S[9 + i]
        for j in range(points):
            # [x~_ref; e~_tr] at tau_j in Z[cur], stepped exactly by half a substep ((13) with y_ref held, (41))
            cur = 18 * (j % 2)
            if j > 0:
                prev = 18 - cur
                for i in range(9):
                    a = 0.0
                    for k in range(9):
                        a += C[base + 2 + 9 * i + k] * Z[prev + k]
                    b = 0.0
                    for k in range(3):
                        b += C[base + 83 + 3 * i + k] * H[9 + k]
                    Z[cur + i] = a + b
                    if pp:
                        a = 0.0
                        for k in range(9):
                            a += C[base + 110 + 9 * i + k] * Z[prev + 9 + k]
                        Z[cur + 9 + i] = a
                    else:  # (16) does not read e~_tr: it is held
                        Z[cur + 9 + i] = Z[prev + 9 + i]
            tau = j * h / (2 * n)
            o = stride * j
            wt = sixth * (1.0 if j == 0 or j == points - 1 else (4.0 if j % 2 == 1 else 2.0))
            for i in range(9):
                xi = X[i] + tau * H[6 + i] if i < 3 else X[i]
                ei = xi - Z[cur + i]
                if pp:  # e~ and eps~ at tau_j, for the barrier step
                    W[o + i] = ei
                    W[o + 9 + i] = ei - Z[cur + 9 + i]
                else:
                    E[i] = ei
            if not pp:  # (16): RK4 of sign Gamma~ pi e~^T P_y B~ is Simpson's rule on e~^T P_y B~
                for cc in range(3):
                    f = 0.0
                    for i in range(9):
                        f += mt[132 + 3 * i + cc] * E[i]
                    T[cc] += wt * f
        if pp:
            if bs.rows(points, sixth) != OK:
                return VIOLATION
            for i in range(27):
                bs.D[i] = S[57 + i] - mt[169 + i]
            bs.increment(n, dt)
            for cc in range(3):
                T[cc] = bs.total[cc]
        # commit: K~ += (sign Gamma~ pi) times the sum, K~_g += its increment, x~_ref, e~_tr, s at t + h
        for i in range(10):
            g = sign * mt[159 + i] * H[12 + i]
            for cc in range(3):
                S[27 + 3 * i + cc] = S[27 + 3 * i + cc] + g * T[cc]
        if pp:
            for i in range(27):
                S[57 + i] = S[57 + i] + bs.incr[i]
        cur = 18 * ((points - 1) % 2)
        for i in range(18):
            S[9 + i] = Z[cur + i]
        for i in range(3):
            S[i] = S[i] + h * H[6 + i]
        self.t = t + h
        self.advanced = True
        self.holding = False
        return OK
