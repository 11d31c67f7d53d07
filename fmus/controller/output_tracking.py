"""The output-tracking controller without FMI: classical MRAC (Thm II.2) and MRAC-PP (Thm III.2).

Order of evaluation at a communication point t_k: x = [e_y,I; x_p] (12) -> u = [u_inner, u_outer] (14)/(38)
-> (55), (56) -> (58) -> (60); y_cmd = [theta_cmd, x_user, z_user] (Sec IV.E). No derivative of the
reference is used: u(t_k) depends on e_y,I(t_k), a state, so theta_cmd(t_k) from (58) closes no algebraic
loop; it drives e_y,I and the reference model (13) over the next step.

Internal states: s (the integral of C_p x_p - y_cmd), x~_ref (13), e~_tr (41) and the gains K~, K~_g. Over
[t_k, t_k + h] x_p(t_k), y_cmd(t_k) and pi(t_k) are held; s, x~_ref and e~_tr follow their exact solutions
(s is linear in time, (13) and (41) by matrix exponentials: A~_transient has eigenvalues at -10^4, which no
explicit scheme at these steps could follow), and the gains are integrated by RK4 on substeps of at most
h_max_ctrl with e~(tau) = x(tau) - x~_ref(tau) re-evaluated at every stage.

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
from .command_pitch import command_pitch, command_pitch_branch
from .extended_design import build_design, pitch_dead_zone_center
from .laws import BarrierViolation
from .output_design import OUTPUT_ROWS
from .output_laws import OutputLaws, pi_tracking, unpack_output
from .output_parameters import OutputParams
from .reference_model import HeldInputStepper
from .regressors import phi_inner, phi_outer
from .state_tracking import REFERENCE_INPUTS, _read, error_outputs, plant_vector

_ROWS = list(OUTPUT_ROWS)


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
        self._aero_hat = (c.rho_hat, c.S_hat, c.l, c.C_l0_hat, c.C_la_hat, c.C_d0_hat, c.C_da_hat)
        self._aero_hat += (c.C_m0_hat, c.C_ma_hat)
        self._feed = p.D_p @ np.linalg.pinv(d.B_p) if p.output_y == "model" else None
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
        x_p = plant_vector(plant_state)
        xu, zu = _read(reference, REFERENCE_INPUTS)[:2]
        theta = x_p[0]
        ang = aero_angles(x_p[4], x_p[5], theta)
        aero = estimated_aero(ang, *self._aero_hat)
        x = self.augmented(x_p)
        e = x - self.x_ref
        u_bl = -(self.design.K_LQR @ x)
        pi = pi_tracking(u_bl, np.concatenate((phi_inner(ang, c.l), phi_outer(ang, c.g))))
        u = laws.control(self.k, u_bl, pi, e)
        u_in, u1, u2 = float(u[0]), float(u[1]), float(u[2])
        F_X, F_Z = force_x(u1, aero, ang), force_z(u2, aero, ang)
        theta_cmd = command_pitch(F_X, F_Z, self._weight, c.eps_X, c.eps_Z)
        M_y = moment_y(u_in, aero)
        y_cmd = np.array([theta_cmd, xu, zu])
        theta_ref = self.design.theta_reference  # None: (13) is driven by theta_cmd (58), as printed
        y_ref = y_cmd if theta_ref is None else np.array([theta_ref, xu, zu])
        self._hold = (x_p, x_p[_ROWS] - y_cmd, y_ref, pi)
        M = laws.M
        eMe = laws.weighted(e)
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
            "theta_ref": float(self.x_ref[3] + self._trim[0]),
            "x_ref": float(self.x_ref[5]),
            "z_ref": float(self.x_ref[6]),
            "K_norm": float(np.linalg.norm(self.k)),
            **error_outputs(e[3:]),
            "eMe_inner": float(e[3:5] @ M[3:5, 3:5] @ e[3:5]),
            "eMe_outer": float(e[5:] @ M[5:, 5:] @ e[5:]),
            "theta_cmd_branch": float(command_pitch_branch(F_X, F_Z, self._weight, c.eps_X, c.eps_Z)),
        }
        for i in range(9):
            out[f"e_tilde[{i + 1}]"] = float(e[i])
        for i in range(3):
            out[f"e_I[{i + 1}]"] = float(x[i])
        return out

    # ---------------------------------------------------------------- advance
    def advance(self, t: float, h: float) -> None:
        """Integrate s, x~_ref, e~_tr and the gains over [t, t + h] with x_p, y_cmd and pi held.

        On a BarrierViolation ("mrac-pp-output", h_e <= 0 at an RK4 stage) the state is left at t and the
        error re-raised.
        """
        if self._hold is None:
            raise RuntimeError(f"advance(t = {t:g}) needs outputs() at the start of the step")
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step h = {h!r}: must be finite and > 0")
        x_p, ds, y_cmd, pi = self._hold
        n = substeps(h, self.params.common.h_max_ctrl)
        dt = h / n
        half = 0.5 * dt
        rates, pp = self.laws.rates, self.laws.pp
        x0 = self.augmented(x_p)
        x_ref, e_tr, k = self.x_ref, self.e_tr, self.k.copy()
        lift = np.zeros(9)
        for i in range(n):
            xr_mid = self._ref.step(x_ref, half, y_cmd)
            xr_end = self._ref.step(xr_mid, half, y_cmd)
            et_mid = self._tr.step(e_tr, half) if pp else e_tr
            et_end = self._tr.step(et_mid, half) if pp else e_tr
            lift[:3] = (i * dt) * ds
            e0 = x0 + lift - x_ref
            lift[:3] = (i * dt + half) * ds
            e1 = x0 + lift - xr_mid
            lift[:3] = (i + 1) * dt * ds
            e2 = x0 + lift - xr_end
            k1 = rates(k, e0, e0 - e_tr, pi)
            k2 = rates(k + half * k1, e1, e1 - et_mid, pi)
            k3 = rates(k + half * k2, e1, e1 - et_mid, pi)
            k4 = rates(k + dt * k3, e2, e2 - et_end, pi)
            k += (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            x_ref, e_tr = xr_end, et_end
        self.x_ref, self.e_tr, self.k = x_ref, e_tr, k
        self.s = self.s + h * ds
        self.t = t + h
        self.advanced = True
        self._hold = None


__all__ = ["BarrierViolation", "OutputTrackingController"]
