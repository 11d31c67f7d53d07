"""Frozen-gain linearization of the V.A loop along a recorded flight, and its spectrum (the payload study).

The state-tracking counterpart of ``cosim.paper.loop_linearization`` (V.B). At a recorded time the controller's
adaptive gains K_hat, K_g and its e_tr are held at their recorded values (``Flight.snapshots``), the user's
reference at its value there, and the loop is

    w = [x, z, vx, vz, theta, q, x_ref (6)],
    plant' = (42)-(47) with the thrusts of (62)-(64) for the controller's F_X, F_Z, M_y, theta_cmd at w,
    x_ref' = A_ref x_ref + B_ref r,  r = [K_P,inner theta_cmd(w), r_2, r_3]  ((3); r_1 of Sec V.A),

so the inner reference model, driven by theta_cmd, is inside the loop. The Jacobian is taken by central
differences; the loop is piecewise smooth (branches of (58), cases of (62)-(64)): ``smooth_58=True``
linearizes on the smooth branch atan2(F_Z, F_X) of (58) (the dead zone removed) at the same point.

python research/payload/frozen.py LABEL MASS_FACTOR [T ...]  prints the pitch mode at the snapshot times (~1 s).
"""

from __future__ import annotations

import copy
import json
import math
import sys

import numpy as np
from flight import HERE, THETA_MAX, preset_values

from cosim.paper.loop_linearization import central_jacobian
from fmus.allocator.allocation import MOMENT_ONLY, allocate
from fmus.controller.parameters import ControllerParams
from fmus.controller.state_tracking import StateTrackingController
from fmus.plant.dynamics import PlantParameters, derivatives

#: Names of the loop state w.
LOOP_STATE = ("x", "z", "vx", "vz", "theta", "q", "theta_ref", "q_ref", "x_ref", "z_ref", "vx_ref", "vz_ref")


class FrozenLoop:
    """The V.A loop vector field with a controller's gains and e_tr held (a copy of it)."""

    def __init__(
        self,
        ctrl: StateTrackingController,
        plant: PlantParameters,
        reference: tuple[float, ...],
        t: float,
        theta_max: float = THETA_MAX,
        large_error_thrust: str = MOMENT_ONLY,
        smooth_58: bool = False,
    ) -> None:
        self.ctrl = copy.deepcopy(ctrl)
        if smooth_58:  # (58) on atan2(F_Z, F_X) everywhere: no dead zone (eps -> 0 in the branch test)
            self.ctrl.params = _replace(self.ctrl.params, eps_X=1e-300, eps_Z=1e-300)
        self.plant, self.reference, self.t = plant, tuple(reference), float(t)
        self.theta_max, self.large = theta_max, large_error_thrust
        d = self.ctrl.design
        self.A_ref, self.B_ref = d.A_ref, d.B_ref

    def field(self, w: np.ndarray) -> np.ndarray:
        """w' = f(w) (module text)."""
        c = self.ctrl
        c.x_ref = w[6:12]
        x, z, vx, vz, theta, q = (float(v) for v in w[:6])
        out = c.outputs(self.t, (x, z, vx, vz, theta, q), self.reference)
        T_u, T_l, _, _ = allocate(
            out["F_X"], out["F_Z"], out["M_y"], out["theta_cmd"], theta, 0.5, self.theta_max, self.large
        )
        r = np.array(c._hold[1])  # [r_1, r_2, r_3] the controller computed at w
        dw = np.empty(12)
        dw[:6] = derivatives(w[:6], T_u, T_l, self.plant)
        dw[6:] = self.A_ref @ w[6:12] + self.B_ref @ r
        return dw

    def jacobian(self, w: np.ndarray, rel: float = 1e-7) -> np.ndarray:
        """df/dw at w (:func:`cosim.paper.loop_linearization.central_jacobian` of :meth:`field`)."""
        return central_jacobian(self.field, w, rel)


def _replace(p: ControllerParams, **changes: float) -> ControllerParams:
    import dataclasses

    return dataclasses.replace(p, **changes)


def pitch_mode(J: np.ndarray, band: tuple[float, float] = (2.0, 8.0)) -> complex:
    """The pitch-position mode of a frozen-loop Jacobian: the least damped oscillatory eigenvalue (Im s > 0.3 rad/s,
    |s| in ``band``) among those whose participation factors are mostly the plant's (not x_ref's); NaN if none."""
    ev, V = np.linalg.eig(J)
    P = np.abs(V * np.linalg.inv(V).T)  # participation factors
    plant = [i for i in range(len(ev)) if ev[i].imag > 0.3 and P[:6, i].sum() > 0.5]
    cands = [i for i in plant if band[0] <= abs(ev[i]) <= band[1]]
    if not cands:
        return complex(math.nan, math.nan)
    return complex(ev[max(cands, key=lambda i: ev[i].real / abs(ev[i]))])


def zeta(s: complex) -> float:
    """Damping ratio -Re s / |s|."""
    return -s.real / abs(s)


def controller_at(snapshot: dict, values: dict, cls: type = StateTrackingController) -> StateTrackingController:
    """A controller of ``values`` restored to a recorded snapshot (gains, x_ref, e_tr, clock)."""
    c = cls(ControllerParams.paper(**values))
    c.set_state(snapshot["ctrl"])
    return c


def loop_at(
    snapshot: dict,
    values: dict,
    plant: PlantParameters,
    cls: type = StateTrackingController,
    **kw: object,
) -> tuple[FrozenLoop, np.ndarray]:
    """The frozen loop at a snapshot and the recorded w there."""
    c = controller_at(snapshot, values, cls)
    loop = FrozenLoop(c, plant, snapshot["reference"], snapshot["t"], **kw)  # type: ignore[arg-type]
    w = np.array([*snapshot["plant"], *snapshot["ctrl"]["x_ref"]], float)
    return loop, w


def load_snapshots(label: str) -> dict[float, dict]:
    """The snapshots research/payload/runs.py saved for a flight."""
    return {float(k): v for k, v in json.loads((HERE / "out" / f"{label}.json").read_text()).items()}


if __name__ == "__main__":
    label, mass = sys.argv[1], float(sys.argv[2])
    snaps = load_snapshots(label)
    for t in [float(t) for t in sys.argv[3:]] or sorted(snaps):
        for smooth in (False, True):
            loop, w = loop_at(snaps[t], preset_values(), PlantParameters(m=2.0 * mass), smooth_58=smooth)
            s = pitch_mode(loop.jacobian(w))
            print(f"t = {t:5.1f} {'smooth' if smooth else 'as is '}: {s.real:+.3f} {s.imag:+.3f}i, zeta {zeta(s):+.3f}")
