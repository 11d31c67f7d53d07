"""The output-tracking controller without FMI: classical MRAC (Thm II.2) and MRAC-PP (Thm III.2).

Order of evaluation at a communication point t_k: x = [e_y,I; x_p] (12) -> u = [u_inner, u_outer] (14)/(38)
-> (55), (56) -> (58) -> (60); y_cmd = [theta_cmd, x_user, z_user] (Sec IV.E). No derivative of the
reference is used: u(t_k) depends on e_y,I(t_k), a state, so theta_cmd(t_k) from (58) closes no algebraic
loop; it drives e_y,I and the reference model (13) over the next step.

Internal states: s (the integral of C_p x_p - y_cmd), x~_ref (13), e~_tr (41) and the gains K~, K~_g. Over
[t_k, t_k + h] x_p(t_k), y_cmd(t_k) and pi(t_k) are held; s, x~_ref and e~_tr follow their exact solutions
(s is linear in time, (13) and (41) by matrix exponentials: A~_transient has eigenvalues at -10^4, which no
explicit scheme at these steps could follow), and the gains are integrated by RK4 on substeps of at most
h_max_ctrl with e~(tau) = x(tau) - x~_ref(tau) re-evaluated at every stage (:mod:`.held_step`: e~ and eps~
at the stage points are linear in w = [x_p; s; x_p - x_p(t0); x~_ref(t_k); e~_tr(t_k); y_cmd]).

y in e_y,I (parameter ``output_y``): "physical" y = C_p x_p, so e_y,I = s; "model" y = C_p x_p +
D_p (u + Theta^T Phi) as (2). For the plant (1), B_p (u + Theta^T Phi) = x_p' - A_p x_p, so
D_p (u + Theta^T Phi) = D_p B_p^+ x_p' (B_p^+ A_p = 0 here) and its integral is D_p B_p^+ (x_p - x_p(t0)):
e_y,I = s + D_p B_p^+ (x_p - x_p(t0)), exact, with no derivative.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..common.integrate import substeps
from .baseline import aero_angles, estimated_aero, force_x, force_z, moment_y
from .command_pitch import command_pitch_branch, pitch_of_branch
from .extended_design import build_design, pitch_dead_zone_center
from .held_step import StageForms, rk4_weights, stage_times
from .laws import BarrierViolation
from .output_design import OUTPUT_ROWS
from .output_laws import OutputLaws, unpack_output
from .output_parameters import OutputParams
from .reference_model import HeldInputStepper
from .regressors import phi_inner, phi_outer
from .state_tracking import ERROR_OUTPUTS, PLANT_INPUTS, REFERENCE_INPUTS, _read, plant_vector

_ROWS = list(OUTPUT_ROWS)
E_TILDE_OUTPUTS = tuple(f"e_tilde[{i + 1}]" for i in range(9))
E_I_OUTPUTS = tuple(f"e_I[{i + 1}]" for i in range(3))


def integral_trim(K_LQR: np.ndarray, x_p: np.ndarray) -> np.ndarray:
    """e_y,I with -K_LQR [e_y,I; x_p] = 0: the integral state at which the baseline of (14) is silent.

    For x_p at rest with y = C_p x_p = y_cmd this is the equilibrium of (13) (``integral_start = "trim"``).
    """
    return -np.linalg.solve(K_LQR[:, :3], K_LQR[:, 3:] @ x_p)


class OutputTrackingController:
    """Pure-Python controller of Sec IV.E with the laws of Thm II.2 ("mrac-output") or III.2 ("mrac-pp-output").

    Same protocol as :class:`.state_tracking.StateTrackingController`: :meth:`start`, :meth:`outputs` at each
    communication point, then :meth:`advance`. Only x_user and z_user of the reference are read.
    """

    def __init__(self, params: OutputParams | None = None) -> None:
        self.params = p = params if params is not None else OutputParams.paper()
        self.design = d = build_design(p)
        self.laws = OutputLaws(d, p)
        c = p.common
        self._ref = HeldInputStepper(d.A_ref, d.B_tilde_ref)
        self._tr = HeldInputStepper(d.A_transient)
        self._weight = pitch_dead_zone_center(p)  # m g: (58) as printed
        self._trim = d.x_trim  # 0 for the paper's design: x_p as is
        self._theta_trim = float(d.x_trim[0])
        self._theta_ref = d.theta_reference  # None: (13) is driven by theta_cmd (58), as printed
        self._aero_hat = (c.rho_hat, c.S_hat, c.l, c.C_l0_hat, c.C_la_hat, c.C_d0_hat, c.C_da_hat)
        self._aero_hat += (c.C_m0_hat, c.C_ma_hat)
        self._feed = p.D_p @ np.linalg.pinv(d.B_p) if p.output_y == "model" else None
        # x = [e_y,I; x_p - x_trim] (12) = [s + feed (x_p - x_p(t0)); x_p - x_trim]
        # from [x_p - x_trim; s; x_p - x_p(t0)]
        self._x_of = np.zeros((9, 15))
        self._x_of[3:, :6], self._x_of[:3, 6:9] = np.eye(6), np.eye(3)
        if self._feed is not None:
            self._x_of[:3, 9:] = self._feed
        # e~ -> [M~ e~; the blocks of Fig 9 times e~]
        self._M_norms = np.zeros((18, 9))
        self._M_norms[:9] = d.M
        self._M_norms[12:14, 3:5], self._M_norms[14:, 5:] = d.M[3:5, 3:5], d.M[5:, 5:]
        self._forms: dict[tuple[float, int], tuple[np.ndarray, float, StageForms | None]] = {}
        self.k = self.laws.initial_gains(d, p)
        self.t = 0.0
        self.s = np.zeros(3)
        self.x_p0 = np.zeros(6)
        self.x_ref = np.zeros(9)
        self.e_tr = np.zeros(9)
        self.started = False
        self.advanced = False
        self._hold: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ state
    @property
    def k(self) -> np.ndarray:
        """The flat gain vector [K~, K~_g] (row-major; a read-only copy: assign to set it)."""
        k = self._K.ravel().copy()
        k.flags.writeable = False  # c.k[i] = v would change a copy only: refused instead of lost
        return k

    @k.setter
    def k(self, value: np.ndarray) -> None:
        self._K = np.array(value, float).reshape(19, 3)
        self._gains_moved()

    def _gains_moved(self) -> None:
        self._K_norm = math.sqrt(float(np.vdot(self._K, self._K)))

    @property
    def x_ref(self) -> np.ndarray:
        """x~_ref of the reference model (13) (a copy; assign to set it)."""
        return self._x_ref.copy()

    @x_ref.setter
    def x_ref(self, value: np.ndarray) -> None:
        self._x_ref = np.array(value, float)

    @property
    def e_tr(self) -> np.ndarray:
        """e~_tr of the transient model (41) (a copy; assign to set it)."""
        return self._e_tr.copy()

    @e_tr.setter
    def e_tr(self, value: np.ndarray) -> None:
        self._e_tr = np.array(value, float)

    def augmented(self, x_p: np.ndarray) -> np.ndarray:
        """x = [e_y,I; x_p] (12) for the current s and x_p."""
        e_I = self.s if self._feed is None else self.s + self._feed @ (x_p - self.x_p0)
        return np.concatenate((e_I, x_p - self._trim))

    def start(self, t0: float, plant_state: Mapping[str, float] | Sequence[float] | np.ndarray) -> None:
        """x~_ref(t0) = [0; x_ref0] (13) (or its trim), e~_tr(t0) = x(t0) - x~_ref(t0) (41); e~(t0) must lie in (32)."""
        if self.advanced:
            raise RuntimeError("start() after advance(): the controller is already running")
        c = self.params.common
        x_p = plant_vector(plant_state)
        x_ref0 = x_p.copy() if c.x_ref0_source == "plant" else np.asarray(c.x_ref0, float).copy()
        trim = self.params.integral_start == "trim"
        K = self.design.K_LQR
        self.x_p0 = x_p.copy()
        x_p, x_ref0 = x_p - self._trim, x_ref0 - self._trim
        self.s = integral_trim(K, x_p) if trim else np.zeros(3)
        self.x_ref = np.concatenate((integral_trim(K, x_ref0) if trim else np.zeros(3), x_ref0))
        e0 = self.augmented(self.x_p0) - self.x_ref
        if self.laws.pp:
            eMe = self.laws.weighted(e0)
            if not eMe < self.laws.level:
                raise ValueError(
                    f"e~(t0): e~^T M~ e~ = {eMe:.6g} >= kappa^2 = {self.laws.level:.6g}: Thm III.2 requires e~(t0) "
                    f"in the interior of the constraint set (32); set x_ref0 closer to the plant's initial state"
                )
        self.t, self.e_tr = float(t0), e0
        self.started = True
        self._hold = None

    @property
    def holding(self) -> bool:
        """True once :meth:`outputs` has recorded what the next :meth:`advance` holds."""
        return self._hold is not None

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of (K~ (10x3), K~_g (9x3))."""
        return tuple(a.copy() for a in unpack_output(self.k))  # type: ignore[return-value]

    def get_state(self) -> dict[str, object]:
        """Internal state as plain lists (JSON-serializable), for FMU get/set state."""
        arrays = {k: getattr(self, k).tolist() for k in ("s", "x_p0", "x_ref", "e_tr", "k")}
        return {"t": self.t, "started": self.started, "advanced": self.advanced, **arrays}

    def set_state(self, state: Mapping[str, object]) -> None:
        """Restore a state of :meth:`get_state`."""
        self.t = float(state["t"])  # type: ignore[arg-type]
        for k in ("s", "x_p0", "x_ref", "e_tr", "k"):
            setattr(self, k, np.array(state[k], float))
        self.started, self.advanced = bool(state["started"]), bool(state["advanced"])
        self._hold = None

    # ---------------------------------------------------------------- outputs
    def outputs(
        self,
        t: float,
        plant_state: Mapping[str, float] | Sequence[float] | np.ndarray,
        reference: Mapping[str, float] | Sequence[float] | np.ndarray,
    ) -> dict[str, float]:
        """Forces, moment, theta_cmd and diagnostics at t (keys of :data:`.state_tracking.OUTPUTS`, plus
        ``e_tilde[1..9]``, ``theta_cmd_branch`` and ``e_I[1..3]``); records what :meth:`advance` holds."""
        c, laws = self.params.common, self.laws
        if not self.started:
            self.start(t, plant_state)
        x, z, vx, vz, theta, q = _read(plant_state, PLANT_INPUTS)
        xu, zu = _read(reference, REFERENCE_INPUTS)[:2]
        x_p = np.array([theta, q, x, z, vx, vz])
        ang = aero_angles(vx, vz, theta)
        aero = estimated_aero(ang, *self._aero_hat)
        # x (12), e~ and (14)/(38): u = -K_LQR x + K~^T pi (15) + K~_g^T e~ (pp). At hover these sums are the
        # same at every step, so their rounding does not average out: they keep the order of 4a9d2cd's code.
        xa = self.augmented(x_p)
        e = xa - self._x_ref
        u_bl = -(self.design.K_LQR @ xa)
        pi = np.concatenate((u_bl, phi_inner(ang, c.l), phi_outer(ang, c.g)))
        u = u_bl + self._K[:10].T @ pi
        if laws.pp:
            u = u + self._K[10:].T @ e
        u_in, u1, u2 = u.tolist()
        F_X, F_Z = force_x(u1, aero, ang), force_z(u2, aero, ang)
        branch = command_pitch_branch(F_X, F_Z, self._weight, c.eps_X, c.eps_Z)
        theta_cmd = pitch_of_branch(branch, F_X, F_Z)
        M_y = moment_y(u_in, aero)
        y_cmd = np.array([theta_cmd, xu, zu])
        y_ref = y_cmd if self._theta_ref is None else np.array([self._theta_ref, xu, zu])
        self._hold = (x_p, x_p[_ROWS] - y_cmd, y_ref, pi)
        Me = (self._M_norms @ e).tolist()
        e, e_I = e.tolist(), xa[:3].tolist()
        eMe = sum(map(float.__mul__, e, Me[:9]))
        x_ref = self._x_ref.tolist()
        out = {
            "F_X": F_X,
            "F_Z": F_Z,
            "M_y": M_y,
            "theta_cmd": theta_cmd,
            "u_inner": u_in,
            "u_outer_1": u1,
            "u_outer_2": u2,
            "eMe": eMe,
            "eMe_bound": laws.level,
            "h_e": laws.level - eMe,
            "L_hat": aero.L_hat,
            "D_hat": aero.D_hat,
            "M_hat": aero.M_hat,
            "theta_ref": x_ref[3] + self._theta_trim,
            "x_ref": x_ref[5],
            "z_ref": x_ref[6],
            "K_norm": self._K_norm,
            **dict(zip(ERROR_OUTPUTS, e[3:], strict=True)),
            "eMe_inner": sum(map(float.__mul__, e[3:5], Me[12:14])),
            "eMe_outer": sum(map(float.__mul__, e[5:], Me[14:])),
            "theta_cmd_branch": float(branch),
            **dict(zip(E_TILDE_OUTPUTS, e, strict=True)),
            **dict(zip(E_I_OUTPUTS, e_I, strict=True)),
        }
        return out

    # ---------------------------------------------------------------- advance
    def _stage_matrix(self, h: float, n: int) -> tuple[np.ndarray, float, StageForms | None]:
        """The rows of :meth:`OutputLaws.stage_matrix`, applied to w at each step of length h (cached), the
        length of half a substep and the law's stage forms of that matrix (a host may alternate step lengths:
        libcosim's differ by ulps).

        w = [x_p - x_trim; s; x_p - x_p(t0); x~_ref(t); e~_tr(t); y_ref; C_p x_p - y_cmd] (39). x(tau) = x(t) +
        (tau - t) [C_p x_p - y_cmd; 0] (s is linear in time), e~(tau_j) = x(tau_j) - Phi_j x~_ref - Gamma_j y_ref
        and eps~(tau_j) = e~(tau_j) - Phi_tr,j e~_tr (e~_tr held for the classical law), with the exact
        transitions of (13) and (41). y_ref is y_cmd, except under a design with a theta_reference
        (:mod:`.extended_design`), where (13) is driven by [theta_reference, x_user, z_user].
        """
        key = (h, n)
        hit = self._forms.get(key)
        if hit is None:
            base, lift = np.zeros((9, 39)), np.zeros((9, 39))  # x(t) and d/dt x = [C_p x_p - y_cmd; 0]
            base[:, :15] = self._x_of
            lift[:3, 36:] = np.eye(3)
            I9 = np.eye(9)
            E, F = [], []
            for tau in stage_times(h, n):
                Phi, Gam = self._ref.transition(tau)
                Ej = base + tau * lift
                Ej[:, 15:24], Ej[:, 33:36] = -Phi, -Gam
                Fj = Ej.copy()
                Fj[:, 24:33] = -self._tr.transition(tau)[0] if self.laws.pp else -I9
                E.append(Ej)
                F.append(Fj)
            law = self.laws.stage_matrix(np.array(E), np.array(F), rk4_weights(n, h / n))
            hit = self._forms[key] = (law, 0.5 * h / n, self.laws.forms)
            if len(self._forms) > 64:
                self._forms.clear()
        return hit

    def advance(self, t: float, h: float) -> None:
        """Integrate s, x~_ref, e~_tr and the gains over [t, t + h] with x_p, y_cmd (y_ref) and pi held.

        On a BarrierViolation ("mrac-pp-output", h_e <= 0 at an RK4 stage) the state is left at t and the
        error re-raised.
        """
        if self._hold is None:
            raise RuntimeError(f"advance(t = {t:g}) needs outputs() at the start of the step")
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step h = {h!r}: must be finite and > 0")
        x_p, ds, y_ref, pi = self._hold
        n = substeps(h, self.params.common.h_max_ctrl)
        matrix, half, forms = self._stage_matrix(h, n)
        w = np.concatenate((x_p - self._trim, self.s, x_p - self.x_p0, self._x_ref, self._e_tr, y_ref, ds))
        dK = self.laws.step(self._K, matrix @ w, pi, n, h / n, forms)
        x_ref, e_tr = self._x_ref, self._e_tr  # (13) and (41) exactly, half a substep at a time, as 4a9d2cd
        for _ in range(2 * n):
            x_ref = self._ref.step(x_ref, half, y_ref)
            if self.laws.pp:
                e_tr = self._tr.step(e_tr, half)
        self._K += dK
        self._gains_moved()
        self._x_ref, self._e_tr = x_ref, e_tr
        self.s = self.s + h * ds
        self.t = t + h
        self.advanced = True
        self._hold = None


__all__ = ["BarrierViolation", "OutputTrackingController"]
