"""The state-tracking controller without FMI: classical MRAC (Thm II.1) and MRAC-PP (Thm III.1).

Order of evaluation at a communication point t_k (docs/design.md section 5.1): outer law -> (55), (56) -> (58) ->
r_1 = K_P,inner theta_cmd -> inner law -> (60).

Internal states: x_ref (3), e_ref,transient (31) and the adaptive gains K_inner, K_outer, K_g. Over
[t_k, t_k + h] the controller holds the plant state x_p(t_k), the command r(t_k) (so r_1 uses theta_cmd(t_k))
and the regressors pi(t_k); x_ref and e_tr follow their exact solutions (matrix exponentials), and the gains
are integrated with RK4 on substeps of at most h_max_ctrl, re-evaluating e(t) = x_p(t_k) - x_ref(t) and
eps(t) = e(t) - e_tr(t) at each RK4 stage (:mod:`.held_step`).

The step itself is the hot module :mod:`.core` (with :mod:`.held_core` for the barriers), compiled when it can
be (:mod:`fmus.common.native`): this class builds the design with numpy once and hands the core what a step
reads; :meth:`StateTrackingController.outputs_into` and :meth:`StateTrackingController.advance` are then one
call each into the core, on flat buffers (:data:`INPUTS`, :data:`BUFFER`).
"""

from __future__ import annotations

from array import array
from collections.abc import Mapping, Sequence

import numpy as np

from ..common.integrate import substeps
from .block_laws import BlockLaws, gain_matrix, unpack
from .core_holder import CoreHolder
from .design import build_design, check_inside
from .hot import core, held_core
from .laws import BarrierViolation
from .parameters import ControllerParams
from .reference_model import HeldInputStepper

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
#: The augmented error e~ (12), (13) of the output laws; [0_3; e] for the state-tracking laws.
E_TILDE = tuple(f"e_tilde[{k + 1}]" for k in range(9))
#: The input buffer of :meth:`StateTrackingController.outputs_into`: the controller's Real inputs in port order.
INPUTS = PLANT_INPUTS + REFERENCE_INPUTS
#: The output buffer of :meth:`StateTrackingController.outputs_into` (h_e_inner, h_e_outer are h_e if joint).
BUFFER = (*OUTPUTS, *E_TILDE, "theta_cmd_branch", "h_e_inner", "h_e_outer")
# Return codes of core.StateCore.advance (C constants of the compiled core).
_OK, _VIOLATION, _NOT_HOLDING, _BAD_STEP, _NO_TRANSITION, _NO_ROOM = range(6)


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


class StateTrackingController(CoreHolder):
    """Pure-Python controller of Sec IV with the laws of Thm II.1 ("mrac") or Thm III.1 ("mrac-pp").

    Build it from :class:`ControllerParams` (the hypotheses of the law are checked here and refused with
    ValueError), call :meth:`outputs` (or :meth:`outputs_into`) at each communication point t_k and then
    :meth:`advance` (t_k, h). The state lives in :attr:`core` (x_ref, e_tr, the gains, the clock, the hold).
    """

    def __init__(self, params: ControllerParams | None = None) -> None:
        self.params = p = params if params is not None else ControllerParams.paper()
        self.design = d = build_design(p)
        self.laws = laws = BlockLaws(d, p)
        self._ref = HeldInputStepper(d.A_ref, d.B_ref)
        self._tr = HeldInputStepper(d.A_transient)
        groups, blocks = laws.groups, laws.blocks
        shape = [0] * 18
        for k, g in enumerate(groups):
            shape[4 * k : 4 * k + 4] = [g.states.start, g.states.stop, g.inputs.start, g.inputs.stop]
        for k, b in enumerate(blocks):
            shape[8 + 5 * k : 13 + 5 * k] = [b.rows.start, b.rows.stop, b.columns.start, b.columns.stop, b.group]
        barrier_mats = np.concatenate(
            [a.ravel() for a in (laws._M, laws._P, laws._PB, laws._MB, laws.Gamma_g, laws._inverse_Gamma_g)]
        )
        self._points = 3  # stage points the barrier's work buffer holds (2 n + 1)
        flags = [int(p.pp_gradient == "lyapunov"), len(groups), len(blocks)]
        levels = [g.level for g in groups]
        self._barrier_args = (6, 3, flags, shape, levels, array("d", barrier_mats))
        consts = [
            *(p.rho_hat, p.S_hat, p.l, p.C_l0_hat, p.C_la_hat, p.C_d0_hat, p.C_da_hat, p.C_m0_hat, p.C_ma_hat),
            *(p.m * p.g, p.eps_X, p.eps_Z, p.g, p.K_P_inner),
            *np.ravel(p.K_P_outer).tolist(),
            *np.ravel(p.K_D_outer).tolist(),
            *(p.h_max_ctrl, laws.level, *levels, *[0.0] * (2 - len(levels))),
        ]
        mats = np.concatenate((laws.M.ravel(), laws._PB_lyapunov.ravel(), laws._Gamma_pi, laws._mask_K_e.ravel()))
        #: The hot core: state and step (:mod:`.core`), compiled or as Python.
        self._core_args = ([int(laws.pp), len(groups)], array("d", consts), array("d", mats))
        self._classes = (held_core.BarrierStep, core.StateCore)
        self._hold_core()
        self._inp = array("d", bytes(8 * len(INPUTS)))
        self._out = array("d", bytes(8 * len(BUFFER)))
        self._zeta_k = (array("d", bytes(8 * 12)), array("d", bytes(8 * 45)))
        self.started = False
        self.k = laws.initial_gains(d, p)
        self.t = 0.0

    def _work(self, points: int) -> array:
        return array("d", bytes(8 * (3 * 6 + 2 * 3 + 6) * points))

    # ------------------------------------------------------------------ state
    def _saved(self) -> tuple[array, array]:
        zeta, k = self._zeta_k
        self.core.save(zeta, k)
        return zeta, k

    @property
    def k(self) -> np.ndarray:
        """The flat gain vector [K_inner, K_outer, K_g] (a read-only copy: assign to set it)."""
        k = np.array(self._saved()[1])
        k.flags.writeable = False  # c.k[i] = v would change a copy only: refused instead of lost
        return k

    @k.setter
    def k(self, value: np.ndarray) -> None:
        zeta, _ = self._saved()
        self.core.load(zeta, array("d", np.asarray(value, float).ravel().tolist()))

    @property
    def _K(self) -> np.ndarray:
        """The gain matrix (:func:`.block_laws.gain_matrix`), a copy."""
        return gain_matrix(self.k)

    def _set_zeta(self, lo: int, value: np.ndarray) -> None:
        zeta, k = self._saved()
        zeta[lo : lo + 6] = array("d", np.asarray(value, float).tolist())
        self.core.load(zeta, k)

    @property
    def x_ref(self) -> np.ndarray:
        """x_ref of the reference model (3), x_p's order (a copy; assign to set it)."""
        return np.array(self._saved()[0][:6])

    @x_ref.setter
    def x_ref(self, value: np.ndarray) -> None:
        self._set_zeta(0, value)

    @property
    def e_tr(self) -> np.ndarray:
        """e_tr of the transient model (31) (a copy; assign to set it)."""
        return np.array(self._saved()[0][6:])

    @e_tr.setter
    def e_tr(self, value: np.ndarray) -> None:
        self._set_zeta(6, value)

    @property
    def t(self) -> float:
        """The time the state is at (that of the last :meth:`advance`, or of :meth:`start`)."""
        return self.core.t  # type: ignore[no-any-return]

    @t.setter
    def t(self, value: float) -> None:
        self.core.t = float(value)

    @property
    def advanced(self) -> bool:
        """True once a step was taken (then :meth:`start` is refused)."""
        return bool(self.core.advanced)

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
        _, k = self._saved()
        self.core.load(array("d", [*x_ref0.tolist(), *e0.tolist()]), k)
        self.t = float(t0)
        self.started = True
        self.core.holding = False

    @property
    def holding(self) -> bool:
        """True once :meth:`outputs` has recorded what the next :meth:`advance` holds."""
        return bool(self.core.holding)

    @property
    def _hold(self) -> tuple[list[float], list[float], list[float], list[float]] | None:
        """(x_p, r, pi_inner, pi_outer) held for the next step, or None."""
        if not self.holding:
            return None
        held = array("d", bytes(8 * 25))
        self.core.held(held)
        v = held.tolist()
        return v[:6], v[6:9], v[9:14], v[14:]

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
        zeta = [float(v) for v in (*state["x_ref"], *state["e_tr"])]  # type: ignore[misc]
        self.core.load(array("d", zeta), array("d", [float(v) for v in state["k"]]))  # type: ignore[attr-defined]
        self.t = float(state["t"])  # type: ignore[arg-type]
        self.started = bool(state["started"])
        self.core.advanced = bool(state["advanced"])
        self.core.holding = False

    # ---------------------------------------------------------------- outputs
    def outputs_into(self, t: float, inp: Sequence[float], out: Sequence[float]) -> None:
        """:meth:`outputs` on buffers: ``inp`` in :data:`INPUTS` order (12), ``out`` in :data:`BUFFER` order (37,
        or only the 25 :data:`OUTPUTS` if it is shorter); float64 buffers (numpy arrays or array('d')).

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
        """Forces, moment, theta_cmd and diagnostics at t from the inputs and the internal state at t.

        The internal state is the one reached by the last :meth:`advance` (``self.t``); ``t`` is only used to
        start the controller on the first call.

        ``plant_state``: mapping with keys x, z, vx, vz, theta, q, or a sequence in that order;
        ``reference``: mapping with keys x_user, z_user, vx_user, vz_user, ax_user, az_user, or a sequence.
        Also records what :meth:`advance` holds over the next step. Besides :data:`OUTPUTS` the dict has
        ``theta_cmd_branch`` (branch of (58), 0 = uncovered case) and ``h_e_inner``/``h_e_outer`` (split).
        """
        if not self.started:
            self.start(t, plant_state)
        inp, out = self._inp, self._out
        inp[:] = array("d", [*_read(plant_state, PLANT_INPUTS), *_read(reference, REFERENCE_INPUTS)])
        self.core.outputs(inp, out)
        values = out.tolist()
        result = dict(zip(OUTPUTS, values, strict=False))
        result["theta_cmd_branch"] = values[34]
        if len(self.laws.groups) == 2:
            result["h_e_inner"], result["h_e_outer"] = values[35], values[36]
        return result

    # ---------------------------------------------------------------- advance
    def _install(self, h: float) -> None:
        """Give the core the transitions of half a substep of the step length h (cached there per h)."""
        n = substeps(h, self.params.h_max_ctrl)
        Phi, Gam = self._ref.transition(0.5 * h / n)
        Phi_tr = self._tr.transition(0.5 * h / n)[0] if self.laws.pp else np.eye(6)
        self.core.install(h, n, *(array("d", np.ravel(a).tolist()) for a in (Phi, Gam, Phi_tr)))
        self._matrices[h] = n
        if 2 * n + 1 > self._points:
            self._points = 2 * n + 1
            self.core.barrier.reserve(self._work(self._points))

    def advance(self, t: float, h: float) -> None:
        """Integrate x_ref, e_tr and the gains over [t, t + h] with x_p, r and pi held from :meth:`outputs`.

        x_ref and e_tr are stepped exactly, half a substep at a time; the gains by RK4 on ceil(h / h_max_ctrl)
        equal substeps (:mod:`.core`). On a BarrierViolation (mrac-pp, h_e <= 0 at an RK4 stage) the state is
        left at t and the error raised.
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
