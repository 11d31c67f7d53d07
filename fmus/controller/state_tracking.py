"""The state-tracking controller without FMI: classical MRAC (Thm II.1) and MRAC-PP (Thm III.1).

Order of evaluation at a communication point t_k (docs/design.md section 5.1): outer law -> (55), (56) -> (58) ->
r_1 = K_P,inner theta_cmd -> inner law -> (60).

Internal states: x_ref (3), e_ref,transient (31) and the adaptive gains K_inner, K_outer, K_g. Over
[t_k, t_k + h] the controller holds the plant state x_p(t_k), the command r(t_k) (so r_1 uses theta_cmd(t_k))
and the regressors pi(t_k); x_ref and e_tr follow their exact solutions (matrix exponentials), and the gains
are integrated with RK4 on substeps of at most h_max_ctrl, re-evaluating e(t) = x_p(t_k) - x_ref(t) and
eps(t) = e(t) - e_tr(t) at each RK4 stage (:mod:`.held_step`: e and eps at the stage points are linear in
w = [x_p; x_ref(t_k); e_tr(t_k); r]).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..common.integrate import substeps
from .baseline import aero_angles, estimated_aero, force_x, force_z, moment_y
from .block_laws import N_IN, N_PI, BlockLaws, gain_matrix, gain_vector, unpack
from .command_pitch import command_pitch_branch, pitch_of_branch
from .design import build_design, check_inside
from .held_step import StageForms, rk4_weights, stage_times
from .parameters import ControllerParams
from .reference_model import HeldInputStepper, reference_command_inner, reference_command_outer
from .regressors import phi_inner_terms, phi_outer_terms, pi_inner_terms, pi_outer_terms

#: Plant inputs, in the order a sequence is read: x, z [m], vx, vz [m/s], theta [rad], q [rad/s].
PLANT_INPUTS = ("x", "z", "vx", "vz", "theta", "q")
#: Reference inputs, in the order a sequence is read.
REFERENCE_INPUTS = ("x_user", "z_user", "vx_user", "vz_user", "ax_user", "az_user")
#: Output names of the tracking error e = x_p - x_ref, in the order of x_p (also entries 4-9 of e~).
ERROR_OUTPUTS = ("e_theta", "e_q", "e_x", "e_z", "e_vx", "e_vz")
#: Keys of :meth:`StateTrackingController.outputs` that are FMU outputs.
OUTPUTS = (
    "F_X F_Z M_y theta_cmd u_inner u_outer_1 u_outer_2 eMe eMe_bound h_e L_hat D_hat M_hat theta_ref x_ref "
    "z_ref K_norm e_theta e_q e_x e_z e_vx e_vz eMe_inner eMe_outer"
).split()


def _read(values: Mapping[str, float] | Sequence[float] | np.ndarray, names: tuple[str, ...]) -> list[float]:
    if isinstance(values, (list, tuple)) or not isinstance(values, Mapping):
        out = list(map(float, values))
        if len(out) != len(names):
            raise ValueError(f"expected {len(names)} values ({', '.join(names)}), got {len(out)}")
        return out
    return [float(values[n]) for n in names]


def plant_vector(plant_state: Mapping[str, float] | Sequence[float] | np.ndarray) -> np.ndarray:
    """x_p = [theta, thetadot, x, z, xdot, zdot] from the plant's outputs (mapping or (x, z, vx, vz, theta, q))."""
    x, z, vx, vz, theta, q = _read(plant_state, PLANT_INPUTS)
    return np.array([theta, q, x, z, vx, vz])


def error_outputs(e: Sequence[float]) -> dict[str, float]:
    """The :data:`ERROR_OUTPUTS` entries of an outputs dict from e = x_p - x_ref (6 entries, x_p's order)."""
    return {name: float(v) for name, v in zip(ERROR_OUTPUTS, e, strict=True)}


class StateTrackingController:
    """Pure-Python controller of Sec IV with the laws of Thm II.1 ("mrac") or Thm III.1 ("mrac-pp").

    Build it from :class:`ControllerParams` (the hypotheses of the law are checked here and refused with
    ValueError), call :meth:`outputs` at each communication point t_k and then :meth:`advance` (t_k, h).
    """

    def __init__(self, params: ControllerParams | None = None) -> None:
        self.params = p = params if params is not None else ControllerParams.paper()
        self.design = d = build_design(p)
        self.laws = BlockLaws(d, p)
        self._ref = HeldInputStepper(d.A_ref, d.B_ref)
        self._tr = HeldInputStepper(d.A_transient)
        self._weight = p.m * p.g
        self._aero_hat = (
            p.rho_hat,
            p.S_hat,
            p.l,
            p.C_l0_hat,
            p.C_la_hat,
            p.C_d0_hat,
            p.C_da_hat,
            p.C_m0_hat,
            p.C_ma_hat,
        )
        self._K_P_outer, self._K_D_outer = p.K_P_outer.tolist(), p.K_D_outer.tolist()
        self._matrices: dict[tuple[float, int], tuple[np.ndarray, int, np.ndarray, StageForms | None]] = {}
        # [pi_in; pi_out; e] -> [u (7)/(23); M e; M_inner e_inner; M_outer e_outer]: the gain matrix K
        # (:func:`gain_matrix`; without K_g for mrac, whose law (7) has none) in the first three columns
        self._outputs = np.zeros((N_PI + 6, 15))
        self._outputs[N_PI:, 3:] = self.laws.norm_rows.T
        self._K = np.zeros((N_PI + 6, 3))
        self.k = self.laws.initial_gains(d, p)
        self.t = 0.0
        self._set_zeta([0.0] * 12)
        self.started = False
        self.advanced = False
        self._hold: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ state
    @property
    def k(self) -> np.ndarray:
        """The flat gain vector [K_inner, K_outer, K_g] (a read-only copy: assign to set it)."""
        k = gain_vector(self._K)
        k.flags.writeable = False  # c.k[i] = v would change a copy only: refused instead of lost
        return k

    @k.setter
    def k(self, value: np.ndarray) -> None:
        self._K[:] = gain_matrix(value)
        self._gains_moved()

    def _gains_moved(self) -> None:
        K = self._K
        if self.laws.pp:
            self._outputs[:, :3] = K
        else:
            self._outputs[:N_PI, :3] = K[:N_PI]
        self._K_inner = K[:N_IN, 0].tolist()
        self._K_norm = math.sqrt(float(np.vdot(K, K)))

    @property
    def x_ref(self) -> np.ndarray:
        """x_ref of the reference model (3), x_p's order (a copy; assign to set it)."""
        return np.array(self._zeta[:6])

    @x_ref.setter
    def x_ref(self, value: np.ndarray) -> None:
        self._set_zeta([*np.asarray(value, float).tolist(), *self._zeta[6:]])

    @property
    def e_tr(self) -> np.ndarray:
        """e_tr of the transient model (31) (a copy; assign to set it)."""
        return np.array(self._zeta[6:])

    @e_tr.setter
    def e_tr(self, value: np.ndarray) -> None:
        self._set_zeta([*self._zeta[:6], *np.asarray(value, float).tolist()])

    def _set_zeta(self, zeta: np.ndarray | list[float]) -> None:
        """[x_ref; e_tr], held as floats."""
        self._zeta = zeta.tolist() if isinstance(zeta, np.ndarray) else list(zeta)
        self._x_ref_list = self._zeta[:6]

    def start(self, t0: float, plant_state: Mapping[str, float] | Sequence[float] | np.ndarray) -> None:
        """Set x_ref(t0) (x_p(t0) or the x_ref0 parameters) and e_tr(t0) = x_p(t0) - x_ref(t0) (31).

        Refuses (ValueError) e(t0) outside the interior of the constraint set for "mrac-pp". May be called
        again before the first :meth:`advance` (a host that sets the inputs after initialization).
        """
        if self.advanced:
            raise RuntimeError("start() after advance(): the controller is already running")
        x_p = plant_vector(plant_state)
        x_ref0 = x_p.copy() if self.params.x_ref0_source == "plant" else np.asarray(self.params.x_ref0, float).copy()
        e0 = x_p - x_ref0
        if self.laws.pp:
            b = self.laws.barriers(e0.tolist())
            for g, h in zip(self.laws.groups, b.h_groups, strict=True):
                which = (
                    "" if len(self.laws.groups) == 1 else (" (inner loop)" if g.states.start == 0 else " (outer loop)")
                )
                check_inside(h, g.level - h, g.level, which)
        self.t, self.x_ref, self.e_tr = float(t0), x_ref0, e0.copy()
        self.started = True
        self._hold = None

    @property
    def holding(self) -> bool:
        """True once :meth:`outputs` has recorded what the next :meth:`advance` holds."""
        return self._hold is not None

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of (K_inner (5x1), K_outer (11x2), K_g (6x3))."""
        return tuple(a.copy() for a in unpack(self.k))  # type: ignore[return-value]

    def get_state(self) -> dict[str, object]:
        """Internal state as plain lists (JSON-serializable), for FMU get/set state."""
        return {
            "t": self.t,
            "x_ref": self.x_ref.tolist(),
            "e_tr": self.e_tr.tolist(),
            "k": self.k.tolist(),
            "started": self.started,
            "advanced": self.advanced,
        }

    def set_state(self, state: Mapping[str, object]) -> None:
        """Restore a state of :meth:`get_state`."""
        self.t = float(state["t"])  # type: ignore[arg-type]
        self.x_ref = np.array(state["x_ref"], float)
        self.e_tr = np.array(state["e_tr"], float)
        self.k = np.array(state["k"], float)
        self.started, self.advanced = bool(state["started"]), bool(state["advanced"])
        self._hold = None

    # ---------------------------------------------------------------- outputs
    def outputs(
        self,
        t: float,
        plant_state: Mapping[str, float] | Sequence[float] | np.ndarray,
        reference: Mapping[str, float] | Sequence[float] | np.ndarray,
    ) -> dict[str, float]:
        """Forces, moment, theta_cmd and diagnostics at t from the inputs and the internal state at t.

        The internal state is the one reached by the last :meth:`advance` (``self.t``); ``t`` is only used to
        start the controller on the first call.

        ``plant_state``: mapping with keys x, z, vx, vz, theta, q, or a sequence in that order;
        ``reference``: mapping with keys x_user, z_user, vx_user, vz_user, ax_user, az_user, or a sequence.
        Also records what :meth:`advance` holds over the next step. Besides :data:`OUTPUTS` the dict has
        ``theta_cmd_branch`` (branch of (58), 0 = uncovered case) and ``h_e_inner``/``h_e_outer`` (split).
        """
        p, laws = self.params, self.laws
        if not self.started:
            self.start(t, plant_state)
        x, z, vx, vz, theta, q = _read(plant_state, PLANT_INPUTS)
        xu, zu, vxu, vzu, axu, azu = _read(reference, REFERENCE_INPUTS)
        x_p = [theta, q, x, z, vx, vz]
        ang = aero_angles(vx, vz, theta)
        aero = estimated_aero(ang, *self._aero_hat)
        e = [a - b for a, b in zip(x_p, self._x_ref_list, strict=True)]
        # outer loop: law, then (55), (56), (58)
        r_out = reference_command_outer(self._K_P_outer, self._K_D_outer, (xu, zu), (vxu, vzu), (axu, azu))
        pi_out = pi_outer_terms(x_p[2:], r_out, phi_outer_terms(ang, p.g))
        f = (np.array([*pi_out, *e]) @ self._outputs[N_IN:]).tolist()  # (7)/(23) without pi_in; the norms
        ge_1, u_1, u_2 = f[0] if laws.pp else 0.0, f[1], f[2]
        F_X, F_Z = force_x(u_1, aero, ang), force_z(u_2, aero, ang)
        branch = command_pitch_branch(F_X, F_Z, self._weight, p.eps_X, p.eps_Z)
        theta_cmd = pitch_of_branch(branch, F_X, F_Z)
        # inner loop: r_1 (theta_cmd_dot = theta_cmd_ddot = 0, Sec V.A), law, then (60)
        r_1 = reference_command_inner(p.K_P_inner, theta_cmd)
        pi_in = pi_inner_terms(theta, q, r_1, phi_inner_terms(ang, p.l))
        u_in = laws.inner_law(self._K_inner, pi_in, ge_1)
        M_y = moment_y(u_in, aero)
        self._hold = (x_p, [r_1, *r_out], pi_in, pi_out)
        b = laws.barriers_of(e, f[3:])
        x_ref = self._x_ref_list
        out = {
            "F_X": F_X,
            "F_Z": F_Z,
            "M_y": M_y,
            "theta_cmd": theta_cmd,
            "u_inner": u_in,
            "u_outer_1": u_1,
            "u_outer_2": u_2,
            "eMe": b.eMe,
            "eMe_bound": laws.level,
            "h_e": b.h_e,
            "L_hat": aero.L_hat,
            "D_hat": aero.D_hat,
            "M_hat": aero.M_hat,
            "theta_ref": x_ref[0],
            "x_ref": x_ref[2],
            "z_ref": x_ref[3],
            "K_norm": self._K_norm,
            **dict(zip(ERROR_OUTPUTS, e, strict=True)),
            "eMe_inner": b.eMe_inner,
            "eMe_outer": b.eMe_outer,
            "theta_cmd_branch": float(branch),
        }
        if len(b.h_groups) == 2:
            out["h_e_inner"], out["h_e_outer"] = b.h_groups
        return out

    # ---------------------------------------------------------------- advance
    def _stage_matrix(self, h: float, n: int) -> tuple[np.ndarray, int, np.ndarray, StageForms | None]:
        """Rows applied to w at each step of length h (cached): the law's (:meth:`BlockLaws.stage_matrix`), then
        [x_ref; e_tr; r] after half a substep; their number; the transition of half a substep; the law's stage
        forms of that matrix (a host may alternate step lengths: libcosim's differ by ulps).

        w = [x_p; x_ref(t); e_tr(t); r] (21): e(tau_j) = x_p - Phi_j x_ref - Gamma_j r, eps(tau_j) = e(tau_j) -
        Phi_tr,j e_tr (e_tr held for mrac), Phi_j, Gamma_j and Phi_tr,j the exact transitions of (3) and (31).
        """
        key = (h, n)
        hit = self._matrices.get(key)
        if hit is None:
            I, Z = np.eye(6), np.zeros((6, 6))
            E, F = [], []
            for tau in stage_times(h, n):
                Phi, Gam = self._ref.transition(tau)
                Phi_tr = self._tr.transition(tau)[0] if self.laws.pp else I
                E.append(np.hstack((I, -Phi, Z, -Gam)))
                F.append(np.hstack((I, -Phi, -Phi_tr, -Gam)))
            law = self.laws.stage_matrix(np.array(E), np.array(F), rk4_weights(n, h / n))
            # half a substep of [x_ref; e_tr; r]: (3) with r held, (31) (e_tr held for mrac), r unchanged
            Phi_r, Gam_r = self._ref.transition(0.5 * h / n)
            half = np.eye(15)
            half[:6, :6], half[:6, 12:] = Phi_r, Gam_r
            if self.laws.pp:
                half[6:12, 6:12] = self._tr.transition(0.5 * h / n)[0]
            carry = np.hstack((np.zeros((15, 6)), half))  # w = [x_p; x_ref; e_tr; r] -> after half a substep
            hit = self._matrices[key] = (np.vstack((law, carry)), len(law), half, self.laws.forms)
            if len(self._matrices) > 64:
                self._matrices.clear()
        return hit

    def advance(self, t: float, h: float) -> None:
        """Integrate x_ref, e_tr and the gains over [t, t + h] with x_p, r and pi held from :meth:`outputs`.

        x_ref and e_tr are stepped exactly, half a substep at a time; the gains by RK4 on ceil(h / h_max_ctrl)
        equal substeps, every stage at once (:meth:`BlockLaws.step`). On a BarrierViolation (mrac-pp,
        h_e <= 0 at an RK4 stage) the state is left at t and the error re-raised.
        """
        if self._hold is None:
            raise RuntimeError(f"advance(t = {t:g}) needs outputs() at the start of the step")
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step h = {h!r}: must be finite and > 0")
        x_p, r, pi_in, pi_out = self._hold
        n = substeps(h, self.params.h_max_ctrl)
        matrix, rows, half, forms = self._stage_matrix(h, n)
        y = matrix @ np.array([*x_p, *self._zeta, *r])
        dK = self.laws.step(self._K, y[:rows], np.array(pi_in + pi_out), n, h / n, forms)
        zeta = y[rows:]
        for _ in range(2 * n - 1):  # (3) and (31) exactly, half a substep at a time
            zeta = half @ zeta
        self._K += dK
        self._gains_moved()
        self._set_zeta(zeta[:12])
        self.t = t + h
        self.advanced = True
        self._hold = None
