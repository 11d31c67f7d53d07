"""The state-tracking controller without FMI: classical MRAC (Thm II.1) and MRAC-PP (Thm III.1).

Order of evaluation at a communication point t_k (DESIGN 5.1): outer law -> (55), (56) -> (58) ->
r_1 = K_P,inner theta_cmd -> inner law -> (60).

Internal states: x_ref (3), e_ref,transient (31) and the adaptive gains K_inner, K_outer, K_g. Over
[t_k, t_k + h] the controller holds the plant state x_p(t_k), the command r(t_k) (so r_1 uses theta_cmd(t_k))
and the regressors pi(t_k); x_ref and e_tr follow their exact solutions (matrix exponentials), and the gains
are integrated with RK4 on substeps of at most h_max_ctrl, re-evaluating e(t) = x_p(t_k) - x_ref(t) and
eps(t) = e(t) - e_tr(t) at each RK4 stage.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..common.integrate import substeps
from .baseline import aero_angles, estimated_aero, force_x, force_z, moment_y
from .block_laws import N_IN, N_OUT, OUTER, BlockLaws, unpack
from .command_pitch import command_pitch, command_pitch_branch
from .design import build_design, check_inside
from .parameters import ControllerParams
from .reference_model import HeldInputStepper, reference_command_inner, reference_command_outer
from .regressors import phi_inner, phi_outer, pi_inner, pi_outer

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
    if isinstance(values, Mapping):
        return [float(values[n]) for n in names]
    out = [float(v) for v in values]
    if len(out) != len(names):
        raise ValueError(f"expected {len(names)} values ({', '.join(names)}), got {len(out)}")
    return out


def plant_vector(plant_state: Mapping[str, float] | Sequence[float] | np.ndarray) -> np.ndarray:
    """x_p = [theta, thetadot, x, z, xdot, zdot] from the plant's outputs (mapping or (x, z, vx, vz, theta, q))."""
    x, z, vx, vz, theta, q = _read(plant_state, PLANT_INPUTS)
    return np.array([theta, q, x, z, vx, vz])


def error_outputs(e: np.ndarray) -> dict[str, float]:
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
        self.k = self.laws.initial_gains(d, p)
        self.t = 0.0
        self.x_ref = np.zeros(6)
        self.e_tr = np.zeros(6)
        self.started = False
        self.advanced = False
        self._hold: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ state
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
            b = self.laws.barriers(e0)
            for g, h in zip(self.laws.groups, b.h_groups, strict=True):
                which = "" if len(self.laws.groups) == 1 else (" (inner loop)" if g.states[0] == 0 else " (outer loop)")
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
        x_p = plant_vector(plant_state)
        xu, zu, vxu, vzu, axu, azu = _read(reference, REFERENCE_INPUTS)
        theta, q = x_p[0], x_p[1]
        ang = aero_angles(x_p[4], x_p[5], theta)
        aero = estimated_aero(ang, *self._aero_hat)
        e = x_p - self.x_ref
        # outer loop: law, then (55), (56), (58)
        r_out = reference_command_outer(
            p.K_P_outer, p.K_D_outer, np.array([xu, zu]), np.array([vxu, vzu]), np.array([axu, azu])
        )
        pi_out = pi_outer(x_p[OUTER], r_out, phi_outer(ang, p.g))
        u_out = laws.u_outer(self.k, pi_out, e)
        F_X, F_Z = force_x(float(u_out[0]), aero, ang), force_z(float(u_out[1]), aero, ang)
        theta_cmd = command_pitch(F_X, F_Z, self._weight, p.eps_X, p.eps_Z)
        # inner loop: r_1 (theta_cmd_dot = theta_cmd_ddot = 0, Sec V.A), law, then (60)
        r_1 = reference_command_inner(p.K_P_inner, theta_cmd)
        pi_in = pi_inner(theta, q, r_1, phi_inner(ang, p.l))
        u_in = laws.u_inner(self.k, pi_in, e)
        M_y = moment_y(u_in, aero)
        self._hold = (x_p, np.concatenate(([r_1], r_out)), pi_in, pi_out)
        b = laws.barriers(e)
        out = {
            "F_X": F_X,
            "F_Z": F_Z,
            "M_y": M_y,
            "theta_cmd": theta_cmd,
            "u_inner": u_in,
            "u_outer_1": float(u_out[0]),
            "u_outer_2": float(u_out[1]),
            "eMe": b.eMe,
            "eMe_bound": laws.level,
            "h_e": b.h_e,
            "L_hat": aero.L_hat,
            "D_hat": aero.D_hat,
            "M_hat": aero.M_hat,
            "theta_ref": float(self.x_ref[0]),
            "x_ref": float(self.x_ref[2]),
            "z_ref": float(self.x_ref[3]),
            "K_norm": float(np.linalg.norm(self.k)),
            **error_outputs(e),
            "eMe_inner": b.eMe_inner,
            "eMe_outer": b.eMe_outer,
            "theta_cmd_branch": float(command_pitch_branch(F_X, F_Z, self._weight, p.eps_X, p.eps_Z)),
        }
        if len(b.h_groups) == 2:
            out["h_e_inner"], out["h_e_outer"] = b.h_groups
        return out

    # ---------------------------------------------------------------- advance
    def advance(self, t: float, h: float) -> None:
        """Integrate x_ref, e_tr and the gains over [t, t + h] with x_p, r and pi held from :meth:`outputs`.

        x_ref and e_tr are stepped exactly; the gains by RK4 on ceil(h / h_max_ctrl) equal substeps. On a
        BarrierViolation (mrac-pp, h_e <= 0 at an RK4 stage) the state is left at t and the error re-raised.
        """
        if self._hold is None:
            raise RuntimeError(f"advance(t = {t:g}) needs outputs() at the start of the step")
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step h = {h!r}: must be finite and > 0")
        x_p, r, pi_in, pi_out = self._hold
        n = substeps(h, self.params.h_max_ctrl)
        dt = h / n
        half = 0.5 * dt
        laws, pp = self.laws, self.laws.pp
        stage, rate_g = laws.stage, laws.rate_g
        neg_gpi = laws.held(pi_in, pi_out)
        # x_ref (3) and e_tr (31) over a half substep: exact transition matrices (held r)
        Phi_r, Gam_r = self._ref.transition(half)
        Phi_t, _ = self._tr.transition(half)
        g_r = Gam_r @ r
        x_ref, e_tr, k = self.x_ref, self.e_tr, self.k.copy()
        kb, kg = k[: N_IN + N_OUT], k[N_IN + N_OUT :]  # views: [K_inner, K_outer] and K_g
        e0 = x_p - x_ref
        s0 = stage(e0, e0 - e_tr, neg_gpi)
        for _ in range(n):
            # RK4 (k1 .. k4) on the gains; the rates at the midpoint serve k2 and k3, those at the end of this
            # substep k1 of the next: only V_g (26) of (30) depends on the gains (BlockLaws.stage / rate_g).
            xr_mid = Phi_r @ x_ref + g_r
            xr_end = Phi_r @ xr_mid + g_r
            if pp:
                et_mid = Phi_t @ e_tr
                et_end = Phi_t @ et_mid
            else:
                et_mid = et_end = e_tr
            e1, e2 = x_p - xr_mid, x_p - xr_end
            g1 = rate_g(kg, s0)
            s1 = stage(e1, e1 - et_mid, neg_gpi)
            g2 = rate_g(kg + half * g1, s1)
            g3 = rate_g(kg + half * g2, s1)
            g4_k = kg + dt * g3
            s2 = stage(e2, e2 - et_end, neg_gpi)
            g4 = rate_g(g4_k, s2)
            kb += (dt / 6.0) * (s0.base + 2.0 * s1.base + 2.0 * s1.base + s2.base)
            kg += (dt / 6.0) * (g1 + 2.0 * g2 + 2.0 * g3 + g4)
            x_ref, e_tr, s0 = xr_end, et_end, s2
        self.x_ref, self.e_tr, self.k = x_ref, e_tr, k
        self.t = t + h
        self.advanced = True
        self._hold = None
