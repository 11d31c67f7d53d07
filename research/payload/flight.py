"""One Sec. V.A flight in this process, without the kernel: reference (65) C1 -> controller -> (62)-(64) -> plant.

The loop the kernel runs (Gauss-Seidel, docs/design.md section 1) written out, so that a study can record
what the kernel does not (the adaptive gains, x_ref and e_tr at chosen times) and swap the controller class. At
each t_k = k h:
the reference and the plant's state at t_k, the controller's outputs, the allocation, then the plant and the
controller advance over [t_k, t_k + h]. ``check_against_kernel`` compares it with ``cosim.runner`` on the
in-process engine (they agree to 1e-15: theta, x, z, e^T M e over 3 s).

A 50 s flight at 1 ms takes 15-40 s here. Run ``python research/payload/flight.py`` for the check (~10 s).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.paper.state_tracking import STATE_TRACKING
from fmus.allocator.allocation import MOMENT_ONLY, allocate
from fmus.controller.laws import BarrierViolation
from fmus.controller.parameters import ControllerParams
from fmus.controller.state_tracking import StateTrackingController
from fmus.plant.dynamics import PlantParameters, initial_state, step
from fmus.reference.trajectories import state_tracking_c1

HERE = Path(__file__).parent
THETA_MAX = math.radians(35.0)
#: Columns recorded every ``every`` steps.
COLUMNS = (
    "t x z vx vz theta q theta_cmd theta_ref x_ref z_ref F_X F_Z M_y T_u T_l case eMe h_e branch x_user z_user K_norm"
).split()


def preset_values(preset: str = "reproduction", law: str = "mrac-pp") -> dict[str, float | str]:
    """The controller's flat parameters of a V.A preset (``controller.*`` of the scenario, prefix removed)."""
    values = STATE_TRACKING.parameters(preset, law)
    return {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("controller.")}


@dataclass
class Flight:
    """What a flight recorded: columns every ``every`` steps, controller snapshots, how it ended."""

    columns: dict[str, np.ndarray]
    snapshots: dict[float, dict] = field(default_factory=dict)
    t_end: float = 0.0
    completed: bool = False
    reason: str = ""


def fly(
    values: dict[str, float | str] | None = None,
    plant: dict[str, float] | None = None,
    stop: float = 50.0,
    h: float = 1e-3,
    every: int = 10,
    snapshot_times: tuple[float, ...] = (),
    controller_class: type = StateTrackingController,
    theta_max: float = THETA_MAX,
    large_error_thrust: str = MOMENT_ONLY,
    progress: bool = False,
) -> Flight:
    """Fly the V.A loop from hover at rest; ``values`` are the controller's flat parameters (default: reproduction).

    Also accumulates e's L2 (sqrt(h sum ||e||^2) over every step) and L-inf into the columns ``L2``, ``Linf``.
    """
    values = preset_values() if values is None else values
    ctrl = controller_class(ControllerParams.paper(**values))
    pp = PlantParameters(**(plant or {}))
    state = initial_state()
    n = int(round(stop / h))
    rec: dict[str, list[float]] = {k: [] for k in COLUMNS}
    snaps: dict[float, dict] = {}
    want = sorted(snapshot_times)
    sum_e2, linf, peak = 0.0, 0.0, 0.0
    reason, completed, k = "", False, 0
    level = ctrl.laws.level
    for k in range(n + 1):
        t = k * h
        r = state_tracking_c1(t)
        x, z, vx, vz, theta, q = state.tolist()
        plant_in = (x, z, vx, vz, theta, q)
        try:
            out = ctrl.outputs(t, plant_in, tuple(r))
        except (ValueError, OverflowError) as exc:
            reason = f"controller: {exc}"
            break
        T_u, T_l, _, case = allocate(
            out["F_X"], out["F_Z"], out["M_y"], out["theta_cmd"], theta, 0.5, theta_max, large_error_thrust
        )
        e = np.array([out[f"e_{s}"] for s in ("theta", "q", "x", "z", "vx", "vz")])
        if k < n:
            sum_e2 += float(e @ e) * h
        linf = max(linf, float(np.max(np.abs(e))))
        peak = max(peak, T_u + T_l)
        if want and t >= want[0] - 1e-9:
            snaps[round(want.pop(0), 6)] = {"t": t, "plant": plant_in, "reference": tuple(r), "ctrl": ctrl.get_state()}
        if k % every == 0:
            row = (
                x,
                z,
                vx,
                vz,
                theta,
                q,
                out["theta_cmd"],
                out["theta_ref"],
                out["x_ref"],
                out["z_ref"],
                out["F_X"],
                out["F_Z"],
                out["M_y"],
                T_u,
                T_l,
                case,
                out["eMe"],
                out["h_e"],
                out["theta_cmd_branch"],
                r.x,
                r.z,
                out["K_norm"],
            )
            rec["t"].append(t)
            for name, v in zip(COLUMNS[1:], row, strict=True):
                rec[name].append(float(v))
        if k == n:
            completed = True
            break
        if progress and k % 5000 == 0:
            print(f"  t = {t:.1f} s", file=sys.stderr, flush=True)
        try:
            ctrl.advance(t, h)
        except BarrierViolation as exc:
            reason = f"controller: {exc}"
            break
        try:
            state = step(state, T_u, T_l, pp, h, 1e-3)
        except (ValueError, OverflowError) as exc:
            reason = f"plant: {exc}"
            break
        if not np.all(np.isfinite(state)):
            reason = "plant: non-finite state"
            break
    cols = {k2: np.array(v) for k2, v in rec.items()}
    cols["level"] = np.array([level])
    cols["L2"] = np.array([math.sqrt(sum_e2)])
    cols["Linf"] = np.array([linf])
    cols["peak"] = np.array([peak])
    return Flight(cols, snaps, k * h, completed, reason)


def summary(f: Flight) -> dict[str, float | str | bool]:
    """The metrics of docs/state-tracking.md for one flight (ratio over the recorded points)."""
    c = f.columns
    return {
        "completed": f.completed,
        "t_end": round(f.t_end, 4),
        "reason": f.reason[:90],
        "ratio_max": float(np.max(c["eMe"]) / c["level"][0]),
        "L2": float(c["L2"][0]),
        "Linf": float(c["Linf"][0]),
        "peak_thrust": float(c["peak"][0]),
        "pitch_err_max": float(np.max(np.abs(c["theta_cmd"] - c["theta"]))),
    }


def check_against_kernel(stop: float = 3.0, h: float = 1e-3) -> float:
    """Largest |difference| of theta, x, z, eMe between :func:`fly` and the kernel's in-process run (0 expected)."""
    from cosim import runner

    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=stop, step=h)
    res = runner.simulate(run, HERE / "no-fmus", engine="inprocess")  # the installed classes
    mine = fly(stop=stop, h=h, every=1)
    worst = 0.0
    for col, key in (("plant.theta", "theta"), ("plant.x", "x"), ("plant.z", "z"), ("controller.eMe", "eMe")):
        a = np.asarray(res.columns[col])
        worst = max(worst, float(np.max(np.abs(a - mine.columns[key][: len(a)]))))
    return worst


if __name__ == "__main__":
    print("max |fly - kernel| over 3 s at 1 ms:", check_against_kernel())
