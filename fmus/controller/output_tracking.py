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
at the stage points are linear in w = [x_p; s; x_p - x_p(t0); x~_ref(t_k); e~_tr(t_k); y_cmd]). The step itself
is the hot module :mod:`.output_core` (with :mod:`.held_core`), on flat buffers, as for state tracking.

y in e_y,I (parameter ``output_y``): "physical" y = C_p x_p, so e_y,I = s; "model" y = C_p x_p +
D_p (u + Theta^T Phi) as (2). For the plant (1), B_p (u + Theta^T Phi) = x_p' - A_p x_p, so
D_p (u + Theta^T Phi) = D_p B_p^+ x_p' (B_p^+ A_p = 0 here) and its integral is D_p B_p^+ (x_p - x_p(t0)):
e_y,I = s + D_p B_p^+ (x_p - x_p(t0)), exact, with no derivative.
"""

from __future__ import annotations

from array import array
from collections.abc import Mapping, Sequence

import numpy as np

from ..common.integrate import substeps
from .core_holder import CoreHolder
from .extended_design import build_design, pitch_dead_zone_center
from .hot import held_core, output_core
from .laws import BarrierViolation
from .output_design import OUTPUT_ROWS
from .output_laws import OutputLaws, unpack_output
from .output_parameters import OutputParams
from .reference_model import HeldInputStepper
from .state_tracking import INPUTS, OUTPUTS, PLANT_INPUTS, REFERENCE_INPUTS, _read, plant_vector

_ROWS = list(OUTPUT_ROWS)
E_TILDE_OUTPUTS = tuple(f"e_tilde[{i + 1}]" for i in range(9))
E_I_OUTPUTS = tuple(f"e_I[{i + 1}]" for i in range(3))
#: The output buffer of :meth:`OutputTrackingController.outputs_into`.
BUFFER = (*OUTPUTS, *E_TILDE_OUTPUTS, "theta_cmd_branch", *E_I_OUTPUTS)
# Return codes of output_core.OutputCore.advance (C constants of the compiled core).
_OK, _VIOLATION, _NOT_HOLDING, _BAD_STEP, _NO_TRANSITION, _NO_ROOM = range(6)


def integral_trim(K_LQR: np.ndarray, x_p: np.ndarray) -> np.ndarray:
    """e_y,I with -K_LQR [e_y,I; x_p] = 0: the integral state at which the baseline of (14) is silent.

    For x_p at rest with y = C_p x_p = y_cmd this is the equilibrium of (13) (``integral_start = "trim"``).
    """
    return -np.linalg.solve(K_LQR[:, :3], K_LQR[:, 3:] @ x_p)


class OutputTrackingController(CoreHolder):
    """Pure-Python controller of Sec IV.E with the laws of Thm II.2 ("mrac-output") or III.2 ("mrac-pp-output").

    Same protocol as :class:`.state_tracking.StateTrackingController`: :meth:`start`, :meth:`outputs` (or
    :meth:`outputs_into`) at each communication point, then :meth:`advance`. Only x_user and z_user of the
    reference are read. The state lives in :attr:`core`.
    """

    def __init__(self, params: OutputParams | None = None) -> None:
        self.params = p = params if params is not None else OutputParams.paper()
        self.design = d = build_design(p)
        self.laws = laws = OutputLaws(d, p)
        c = p.common
        self._ref = HeldInputStepper(d.A_ref, d.B_tilde_ref)
        self._tr = HeldInputStepper(d.A_transient)
        self._trim = d.x_trim  # 0 for the paper's design: x_p as is
        self._theta_ref = d.theta_reference  # None: (13) is driven by theta_cmd (58), as printed
        self._feed = p.D_p @ np.linalg.pinv(d.B_p) if p.output_y == "model" else None
        self._points = 3  # stage points the barrier's work buffer holds (2 n + 1)
        PB, MB = laws.P_tr @ laws.B, laws.M @ laws.B
        shape = [0, 9, 0, 3, 0, 0, 0, 0, 0, 9, 0, 3, 0, 0, 0, 0, 0, 0]
        mats = np.concatenate([np.ravel(a) for a in (laws.M, laws.P_tr, PB, MB, laws.Gamma_g)])
        mats = np.concatenate((mats, laws._inverse_Gamma_g))
        flags = [int(laws.form == "lyapunov"), 1, 1]
        self._barrier_args = (9, 3, flags, shape, [laws.level], array("d", mats))
        feed = np.zeros((3, 6)) if self._feed is None else self._feed
        consts = [
            *(c.rho_hat, c.S_hat, c.l, c.C_l0_hat, c.C_la_hat, c.C_d0_hat, c.C_da_hat, c.C_m0_hat, c.C_ma_hat),
            *(pitch_dead_zone_center(p), c.eps_X, c.eps_Z, c.g, laws.level),
            *(0.0 if self._theta_ref is None else float(self._theta_ref), float(d.x_trim[0]), laws.sign),
        ]
        parts = (d.K_LQR, feed, d.x_trim, d.M, laws.PyB, laws.Gamma, laws.K_e)
        core_mats = np.concatenate([np.ravel(np.asarray(a, float)) for a in parts])
        flags = [int(laws.pp), int(self._feed is not None), int(self._theta_ref is not None)]
        #: The hot core: state and step (:mod:`.output_core`), compiled or as Python.
        self._core_args = (flags, array("d", consts), array("d", core_mats))
        self._classes = (held_core.BarrierStep, output_core.OutputCore)
        self._hold_core()
        self._inp = array("d", bytes(8 * len(INPUTS)))
        self._out = array("d", bytes(8 * len(BUFFER)))
        self._state = array("d", bytes(8 * 84))
        self.started = False
        self.k = laws.initial_gains(d, p)
        self.t = 0.0

    def _work(self, points: int) -> array:
        return array("d", bytes(8 * (3 * 9 + 2 * 3 + 6) * points))

    # ------------------------------------------------------------------ state
    def _get(self, lo: int, hi: int) -> np.ndarray:
        self.core.save(self._state)
        return np.array(self._state[lo:hi])

    def _set(self, lo: int, hi: int, value: np.ndarray) -> None:
        self.core.save(self._state)
        self._state[lo:hi] = array("d", np.asarray(value, float).ravel().tolist())
        self.core.load(self._state)

    @property
    def k(self) -> np.ndarray:
        """The flat gain vector [K~, K~_g] (row-major; a read-only copy: assign to set it)."""
        k = self._get(27, 84)
        k.flags.writeable = False  # c.k[i] = v would change a copy only: refused instead of lost
        return k

    @k.setter
    def k(self, value: np.ndarray) -> None:
        self._set(27, 84, value)

    @property
    def _K(self) -> np.ndarray:
        """[K~; K~_g] (19 x 3), a copy."""
        return self.k.reshape(19, 3)

    @property
    def s(self) -> np.ndarray:
        """s, the integral of C_p x_p - y_cmd (a copy; assign to set it)."""
        return self._get(0, 3)

    @s.setter
    def s(self, value: np.ndarray) -> None:
        self._set(0, 3, value)

    @property
    def x_p0(self) -> np.ndarray:
        """x_p(t0) (a copy; assign to set it)."""
        return self._get(3, 9)

    @x_p0.setter
    def x_p0(self, value: np.ndarray) -> None:
        self._set(3, 9, value)

    @property
    def x_ref(self) -> np.ndarray:
        """x~_ref of the reference model (13) (a copy; assign to set it)."""
        return self._get(9, 18)

    @x_ref.setter
    def x_ref(self, value: np.ndarray) -> None:
        self._set(9, 18, value)

    @property
    def e_tr(self) -> np.ndarray:
        """e~_tr of the transient model (41) (a copy; assign to set it)."""
        return self._get(18, 27)

    @e_tr.setter
    def e_tr(self, value: np.ndarray) -> None:
        self._set(18, 27, value)

    @property
    def t(self) -> float:
        """The time the state is at."""
        return self.core.t  # type: ignore[no-any-return]

    @t.setter
    def t(self, value: float) -> None:
        self.core.t = float(value)

    @property
    def advanced(self) -> bool:
        """True once a step was taken (then :meth:`start` is refused)."""
        return bool(self.core.advanced)

    def augmented(self, x_p: np.ndarray) -> np.ndarray:
        """x = [e_y,I; x_p] (12) for the current s and x_p."""
        s = self.s
        e_I = s if self._feed is None else s + self._feed @ (x_p - self.x_p0)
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
        self.core.holding = False

    @property
    def holding(self) -> bool:
        """True once :meth:`outputs` has recorded what the next :meth:`advance` holds."""
        return bool(self.core.holding)

    @property
    def _hold(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """(x_p, C_p x_p - y_cmd, y_ref, pi) held for the next step, or None."""
        if not self.holding:
            return None
        held = array("d", bytes(8 * 22))
        self.core.held(held)
        v = np.array(held)
        return v[:6], v[6:9], v[9:12], v[12:]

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
        values = [float(v) for k in ("s", "x_p0", "x_ref", "e_tr", "k") for v in state[k]]  # type: ignore[attr-defined]
        self.core.load(array("d", values))
        self.t = float(state["t"])  # type: ignore[arg-type]
        self.started = bool(state["started"])
        self.core.advanced = bool(state["advanced"])
        self.core.holding = False

    # ---------------------------------------------------------------- outputs
    def outputs_into(self, t: float, inp: Sequence[float], out: Sequence[float]) -> None:
        """:meth:`outputs` on buffers: ``inp`` in :data:`.state_tracking.INPUTS` order (12), ``out`` in
        :data:`BUFFER` order (38, or only the 25 OUTPUTS if it is shorter); float64 buffers.

        Once :meth:`start` was called, ``self.core.outputs(inp, out)`` is the same in one call.
        """
        if not self.started:
            self.start(t, inp[:6])
        self.core.outputs(inp, out)

    def outputs(
        self,
        t: float,
        plant_state: Mapping[str, float] | Sequence[float] | np.ndarray,
        reference: Mapping[str, float] | Sequence[float] | np.ndarray,
    ) -> dict[str, float]:
        """Forces, moment, theta_cmd and diagnostics at t (keys of :data:`.state_tracking.OUTPUTS`, plus
        ``e_tilde[1..9]``, ``theta_cmd_branch`` and ``e_I[1..3]``); records what :meth:`advance` holds."""
        if not self.started:
            self.start(t, plant_state)
        inp, out = self._inp, self._out
        inp[:] = array("d", [*_read(plant_state, PLANT_INPUTS), *_read(reference, REFERENCE_INPUTS)])
        self.core.outputs(inp, out)
        return dict(zip(BUFFER, out.tolist(), strict=True))

    # ---------------------------------------------------------------- advance
    def _install(self, h: float) -> None:
        """Give the core the transitions of half a substep of the step length h (cached there per h)."""
        n = substeps(h, self.params.common.h_max_ctrl)
        Phi, Gam = self._ref.transition(0.5 * h / n)
        Phi_tr = self._tr.transition(0.5 * h / n)[0] if self.laws.pp else np.eye(9)
        self.core.install(h, n, *(array("d", np.ravel(a).tolist()) for a in (Phi, Gam, Phi_tr)))
        self._matrices[h] = n
        if 2 * n + 1 > self._points:
            self._points = 2 * n + 1
            self.core.barrier.reserve(self._work(self._points))

    def advance(self, t: float, h: float) -> None:
        """Integrate s, x~_ref, e~_tr and the gains over [t, t + h] with x_p, y_cmd (y_ref) and pi held.

        On a BarrierViolation ("mrac-pp-output", h_e <= 0 at an RK4 stage) the state is left at t and the
        error raised.
        """
        code = self.core.advance(t, h)
        if code in (_NO_TRANSITION, _NO_ROOM):
            self._install(h)
            code = self.core.advance(t, h)
        if code == _OK:
            return
        if code == _NOT_HOLDING:
            raise RuntimeError(f"advance(t = {t:g}) needs outputs() at the start of the step")
        if code == _BAD_STEP:
            raise ValueError(f"step h = {h!r}: must be finite and > 0")
        if code == _VIOLATION:
            b = self.core.barrier
            raise BarrierViolation(self.laws._violation(b.violation_h, b.violation_level))
        raise AssertionError(f"core.advance returned {code}")  # pragma: no cover


__all__ = ["BarrierViolation", "OutputTrackingController"]
