"""pythonfmu adapter of the controller: a thin map of FMI variables onto :class:`StateTrackingController`."""

from __future__ import annotations

import operator
from array import array
from typing import Any

from pythonfmu.enums import Fmi2Status

from ..common.ports import PARAMETER
from ..common.slave import PortSlave
from .laws import BarrierViolation
from .output_parameters import OutputParams
from .output_tracking import OutputTrackingController
from .parameters import OUTPUT_LAWS, ControllerParams
from .ports import PORTS
from .state_tracking import E_TILDE, INPUTS, OUTPUTS, PLANT_INPUTS, REFERENCE_INPUTS, StateTrackingController

_INPUT_VALUES = operator.itemgetter(*INPUTS)
_PLANT_VALUES = operator.itemgetter(*PLANT_INPUTS)
_REFERENCE_VALUES = operator.itemgetter(*REFERENCE_INPUTS)
#: The FMU outputs at the head of both cores' output buffers (OUTPUTS, then e~; [0_3; e] for state tracking).
_BUFFER_PORTS = (*OUTPUTS, *E_TILDE)


class MRACController(PortSlave):
    """MRAC / MRAC-PP controller of the tail-sitter (Marshall, Carter, L'Afflitto), Sec IV-V: state tracking
    (Thms II.1, III.1) or output tracking (Thms II.2, III.2), by the parameter ``law``.

    Direct feedthrough: F_X, F_Z, M_y, theta_cmd and the diagnostics at t_k are computed from the inputs at
    t_k; doStep integrates the reference model, the transient model and the adaptive gains over the step
    with the inputs held (zero-order hold).
    """

    PORTS = PORTS
    description = "MRAC and MRAC for prescribed performance (state and output tracking) of a quad-biplane tail-sitter"
    author = "tailsitter-mrac"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.controller: StateTrackingController | OutputTrackingController | None = None
        self._time = 0.0
        self._parameter_names = tuple(p.name for p in PORTS if p.causality == PARAMETER)
        self._out = array("d", bytes(8 * 38))  # the cores' output buffers (state_tracking.BUFFER, output_tracking's)

    def _plant(self) -> tuple[float, ...]:
        return _PLANT_VALUES(self.values)  # type: ignore[no-any-return]

    def _reference(self) -> tuple[float, ...]:
        return _REFERENCE_VALUES(self.values)  # type: ignore[no-any-return]

    def setup(self) -> None:
        values = {n: self.values[n] for n in self._parameter_names}
        if str(values["law"]) in OUTPUT_LAWS:
            self._setup_output(OutputParams.from_values(values))
            return
        params = ControllerParams.from_values(values)
        self.controller = StateTrackingController(params)
        self._time = self.start_time
        self.controller.start(self.start_time, self._plant())
        r = self.controller.design.report()
        self.log(
            f"MRACController: law = {params.law!r}, barrier = {params.barrier!r}: residuals of (9) "
            f"{r['residual_lyapunov']:.2g}, (28) {r['residual_lyapunov_transient']:.2g}, (27) "
            f"{r['residual_matching_e']:.2g}; max eig of A_ref^T M + M A_ref = {r['lmi_max']:.4g}; "
            f"Re lambda_max(A_transient) = {r['re_max_transient']:.4g} < Re lambda_min(A_ref) = {r['re_min_ref']:.4g}",
            Fmi2Status.ok,
        )

    def _setup_output(self, params: OutputParams) -> None:
        self.controller = ctrl = OutputTrackingController(params)
        self._time = self.start_time
        ctrl.start(self.start_time, self._plant())
        r = ctrl.design.report()
        extension = "" if params.extended.design_model == "paper" else " (this project's extension, not the paper)"
        self.log(
            f"MRACController: law = {params.common.law!r}, y = {params.output_y!r}, sign of (16)/(39) = "
            f"{params.output_sign!r}, design_model = {params.extended.design_model!r}{extension}: residuals of (11) "
            f"{r['residual_riccati']:.2g}, (17) "
            f"{r['residual_lyapunov_y']:.2g}, (37) {r['residual_lyapunov_transient']:.2g}; M~ "
            f"({params.M_tilde_source}: {ctrl.design.M_origin}): max eig of A~_ref^T M~ + M~ A~_ref = "
            f"{r['lmi_max']:.3g}, condition "
            f"{r['M_condition']:.4g}",
            Fmi2Status.ok,
        )
        if params.pp and r["residual_matching_e"] > params.common.matching_tol:
            self.log(
                f"MRACController: matching condition (36) has no exact solution: least-squares K~_e leaves a "
                f"relative residual of {r['residual_matching_e']:.3g} (A~_ref + B~ K~_e^T has Re lambda_max = "
                f"{r['re_max_achieved']:.4g}, not A~_transient's {r['re_max_transient']:.4g}); Thm III.2's "
                f"guarantee does not apply, the bound is checked by simulation",
                Fmi2Status.warning,
            )

    def evaluate(self) -> None:
        ctrl = self.controller
        assert ctrl is not None
        if not ctrl.advanced:  # the host may set the initial inputs after initialization
            ctrl.start(self.start_time, self._plant())
        ctrl.outputs_into(self._time, array("d", _INPUT_VALUES(self.values)), self._out)  # one buffer each way
        self.values.update(zip(_BUFFER_PORTS, self._out.tolist(), strict=False))

    def advance(self, t: float, h: float) -> None:
        self._time = t
        if self._dirty or self.controller is None or not self.controller.holding:
            self._refresh()  # hold the inputs at t (outputs not read since they were set)
        assert self.controller is not None
        self.controller.advance(t, h)
        self._time = t + h

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            return super().do_step(current_time, step_size)
        except BarrierViolation as exc:
            self.log(f"MRACController: t = {current_time:g} s: {exc}", Fmi2Status.error)
            return False

    # FMU state: the controller's evolving state (gains, reference and transient models, integral) and its clock.
    def model_state(self) -> dict[str, Any] | None:
        if self.controller is None:
            return None
        return {"controller": self.controller.get_state(), "time": self._time}

    def set_model_state(self, state: object) -> None:
        if state is None:
            return
        assert self.controller is not None and isinstance(state, dict)
        self.controller.set_state(state["controller"])
        self._time = float(state["time"])
