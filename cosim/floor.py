"""The floor of the benchmark: the closed loop with the models' own code called directly, no FMI.

:func:`run_floor` flies the loop of DESIGN.md section 1 (reference, controller, allocator, plant) as a
plain Python loop over the pure model code (:mod:`fmus.plant.dynamics`, :mod:`fmus.allocator.allocation`,
:class:`fmus.controller.state_tracking.StateTrackingController` or :func:`fmus.pdcontroller.pd.pd_control`,
:mod:`fmus.reference.trajectories`), with the communication step and the internal substepping of the FMUs
and the sampled-data protocol of the master's Gauss-Seidel coupling: at t_k the plant's state gives the
controller's outputs, then the allocator's thrusts, which are held over [t_k, t_k + h]. It computes and
records every output the models compute (46 columns with the MRAC controller; the FMU may add copies
of them, such as e~ = [0; e] for the state-tracking laws), so it is what the models cost on their own:
no slave adapter, no value references, no ctypes. tests/test_bench.py checks that its trajectory equals
the FMU master's.
"""

from __future__ import annotations

import time as _time

import numpy as np

from fmus.allocator.allocation import allocate
from fmus.allocator.ports import OUTPUTS as ALLOCATOR_OUTPUTS
from fmus.allocator.ports import PORTS as ALLOCATOR_PORTS
from fmus.common.ports import PARAMETER, Port
from fmus.controller.laws import BarrierViolation
from fmus.controller.parameters import ControllerParams
from fmus.controller.ports import PORTS as CONTROLLER_PORTS
from fmus.controller.state_tracking import OUTPUTS as MRAC_OUTPUTS
from fmus.controller.state_tracking import StateTrackingController
from fmus.pdcontroller.pd import PDGains, pd_control
from fmus.pdcontroller.ports import GAIN_NAMES
from fmus.pdcontroller.ports import PORTS as PD_PORTS
from fmus.plant.dynamics import PlantParameters, aero, initial_state, step
from fmus.plant.ports import INITIAL, PHYSICAL
from fmus.plant.ports import PORTS as PLANT_PORTS
from fmus.reference.ports import OUTPUTS as REFERENCE_OUTPUTS
from fmus.reference.ports import PORTS as REFERENCE_PORTS
from fmus.reference.trajectories import make_trajectory

from .errors import SystemDescriptionError
from .results import Results
from .stops import step_count
from .system import System

PD_OUTPUTS = ("F_X", "F_Z", "M_y", "theta_cmd", "e_x", "e_z", "e_theta")
PLANT_OUTPUTS = ("x", "z", "vx", "vz", "theta", "q", "alpha", "gamma", "L", "D", "M_a")
#: Components of the loop, in the master's Gauss-Seidel evaluation order.
ORDER = ("reference", "plant", "controller", "allocator")


def _values(ports: tuple[Port, ...], sets: dict[str, object]) -> dict[str, object]:
    """Start values of the parameters, then the system's values (as the FMU holds them after fmi2Set*)."""
    values: dict[str, object] = {p.name: p.start for p in ports if p.causality == PARAMETER}
    unknown = [k for k in sets if k not in values]
    if unknown:
        raise SystemDescriptionError(f"the floor knows no parameter {', '.join(unknown)}")
    values.update(sets)
    return values


def controller_kind(system: System) -> str:
    """``"mrac"`` or ``"pd"``: which controller FMU the closed loop holds."""
    fmu = system.components.get("controller", "")
    name = fmu.rsplit("/", 1)[-1].removesuffix(".fmu")
    if name == "MRACController":
        return "mrac"
    if name == "PDController":
        return "pd"
    raise SystemDescriptionError(f"the floor runs the closed loop with MRACController or PDController, not {fmu!r}")


def columns(system: System) -> list[str]:
    """Recorded columns, in the FMU master's order."""
    ctrl = MRAC_OUTPUTS if controller_kind(system) == "mrac" else PD_OUTPUTS
    names = {
        "reference": [p.name for p in REFERENCE_OUTPUTS],
        "plant": list(PLANT_OUTPUTS),
        "controller": list(ctrl),
        "allocator": [p.name for p in ALLOCATOR_OUTPUTS],
    }
    return [f"{c}.{n}" for c in ORDER for n in names[c]]


def run_floor(system: System, stop_time: float, h: float, start_time: float = 0.0) -> Results:
    """Fly the closed loop ``system`` (its parameters) from ``start_time`` to ``stop_time`` with step ``h``.

    The same model calls as the FMUs, in the order of the master's Gauss-Seidel coupling; stops (and keeps
    the rows so far) at a step the controller refuses (BarrierViolation, mrac-pp) or a non-finite value.
    """
    kind = controller_kind(system)
    sets = system.parameters
    pv = _values(PLANT_PORTS, sets.get("plant", {}))
    av = _values(ALLOCATOR_PORTS, sets.get("allocator", {}))
    rv = _values(REFERENCE_PORTS, sets.get("reference", {}))
    cv = _values(CONTROLLER_PORTS if kind == "mrac" else PD_PORTS, sets.get("controller", {}))
    n = step_count(start_time, stop_time, h)
    wall0 = _time.perf_counter()
    params = PlantParameters(**{k: float(pv[k]) for k in PHYSICAL})  # type: ignore[arg-type]
    h_max = float(pv["h_max"])  # type: ignore[arg-type]
    state = initial_state(*(float(pv[k]) for k in INITIAL))  # type: ignore[arg-type]
    l_arm, theta_max, large = float(av["l"]), float(av["theta_max"]), str(av["large_error_thrust"])  # type: ignore[arg-type]
    trajectory = make_trajectory(str(rv["trajectory"]))
    if kind == "mrac":
        ctrl = StateTrackingController(ControllerParams.from_values(cv))  # type: ignore[arg-type]
        ctrl.start(start_time, state[:6].tolist())
        names = MRAC_OUTPUTS
    else:
        gains = PDGains(**{k: float(cv[k]) for k in GAIN_NAMES})  # type: ignore[arg-type]
        names = PD_OUTPUTS
    cols = columns(system)
    data = np.empty((n + 1, len(cols)))
    times = start_time + h * np.arange(n + 1)

    def evaluate(k: int, t_ref: float) -> tuple[float, float]:
        """Every output at t_k (the reference at ``t_ref``, as the FMU's clock has it); the thrusts to hold."""
        ref = trajectory(t_ref)
        plant = state.tolist()
        a = aero(state, params)
        if kind == "mrac":
            out = ctrl.outputs(t_ref, plant, ref)
            ctrl_row = [out[c] for c in names]
            F_X, F_Z, M_y, theta_cmd = out["F_X"], out["F_Z"], out["M_y"], out["theta_cmd"]
        else:
            o = pd_control(tuple(plant), tuple(ref), gains)  # type: ignore[arg-type]
            ctrl_row = [getattr(o, c) for c in names]
            F_X, F_Z, M_y, theta_cmd = o.F_X, o.F_Z, o.M_y, o.theta_cmd
        t_u, t_l, t_hat, case = allocate(F_X, F_Z, M_y, theta_cmd, plant[4], l_arm, theta_max, large)
        data[k] = [*ref, *plant, *a, *ctrl_row, t_u, t_l, t_hat, float(case)]
        return t_u, t_l

    t_u, t_l = evaluate(0, start_time)
    reason = None
    k = 0
    while k < n:
        t = float(times[k])
        state = step(state, t_u, t_l, params, h, h_max)
        if kind == "mrac":
            try:
                ctrl.advance(t, h)
            except BarrierViolation as exc:
                reason = f"controller refused the step at t = {t:.6g} s: MRACController: t = {t:g} s: {exc}"
                break
        k += 1
        t_u, t_l = evaluate(k, t + h)
        if not np.isfinite(data[k]).all():
            reason = f"non-finite value at t = {times[k]:.6g} s"
            break
    wall = _time.perf_counter() - wall0
    series = {c: data[: k + 1, i].copy() for i, c in enumerate(cols)}
    return Results(times[: k + 1].copy(), series, {}, {}, reason is None, reason or "completed", wall)
