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

python research/payload/frozen.py LABEL [T ...]  prints the pitch mode at the snapshot times (~1 s).
"""

from __future__ import annotations

import copy
import json
import math
import sys
from dataclasses import dataclass

import numpy as np
from flight import HERE, THETA_MAX, preset_values

from fmus.allocator.allocation import MOMENT_ONLY, allocate
from fmus.controller.parameters import ControllerParams
from fmus.controller.state_tracking import StateTrackingController
from fmus.plant.dynamics import PlantParameters, derivatives

#: Names of the loop state w.
LOOP_STATE = ("x", "z", "vx", "vz", "theta", "q", "theta_ref", "q_ref", "x_ref", "z_ref", "vx_ref", "vz_ref")
#: Index of theta and q in w.
THETA, Q = 4, 5


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of the frozen loop: s = -zeta omega +- i omega sqrt(1 - zeta^2)."""

    eig: complex
    omega: float  #: natural frequency |s| [rad/s]
    zeta: float  #: damping ratio -Re s / |s|
    theta_share: float  #: |v_theta|^2 + |v_q / omega|^2 over the plant part of the eigenvector (normalized)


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
        """df/dw at w by central differences (step rel * max(1, |w_i|))."""
        w = np.asarray(w, float)
        J = np.empty((12, 12))
        for i in range(12):
            d = rel * max(1.0, abs(float(w[i])))
            wp, wm = w.copy(), w.copy()
            wp[i] += d
            wm[i] -= d
            J[:, i] = (self.field(wp) - self.field(wm)) / (2.0 * d)
        return J


def _replace(p: ControllerParams, **changes: float) -> ControllerParams:
    import dataclasses

    return dataclasses.replace(p, **changes)


def modes(J: np.ndarray) -> list[Mode]:
    """Every eigenvalue of J with frequency, damping and its pitch share, by decreasing real part."""
    ev, V = np.linalg.eig(J)
    out = []
    for s, v in zip(ev, V.T, strict=True):
        om = abs(s)
        plant = v[:6]
        scale = max(om, 1e-9)
        # plant part in comparable units: position / velocity scaled to "rad", q by the frequency
        num = abs(plant[THETA]) ** 2 + abs(plant[Q] / scale) ** 2
        den = num + sum(abs(plant[i]) ** 2 for i in (0, 1)) / 100.0 + sum(abs(plant[i] / scale) ** 2 for i in (2, 3)) / 100
        out.append(Mode(complex(s), om, (-s.real / om) if om > 0 else 1.0, float(num / den) if den > 0 else 0.0))
    return sorted(out, key=lambda m: -m.eig.real)


def pitch_mode(J: np.ndarray, band: tuple[float, float] = (1.0, 30.0)) -> Mode:
    """The oscillatory mode (Im s > 0) in ``band`` with the largest pitch share: the one the study follows."""
    cands = [m for m in modes(J) if m.eig.imag > 1e-6 and band[0] <= m.omega <= band[1]]
    return max(cands, key=lambda m: m.theta_share)


def least_damped(J: np.ndarray) -> Mode:
    """The mode with the largest real part (an oscillatory one counted once)."""
    return max((m for m in modes(J) if m.eig.imag >= 0.0), key=lambda m: m.eig.real)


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


def fmt(m: Mode) -> str:
    return f"{m.eig.real:+8.3f} {m.eig.imag:+8.3f}i  omega {m.omega:6.3f}  zeta {m.zeta:+.3f}  share {m.theta_share:.2f}"


if __name__ == "__main__":
    label = sys.argv[1]
    mass = float(label[1:]) if label.startswith("m") and label[1:].replace(".", "").isdigit() else 1.0
    snaps = load_snapshots(label)
    times = [float(t) for t in sys.argv[2:]] or sorted(snaps)
    plant = PlantParameters(m=2.0 * mass)
    for t in times:
        if t not in snaps:
            continue
        for smooth in (False, True):
            loop, w = loop_at(snaps[t], preset_values(), plant, smooth_58=smooth)
            J = loop.jacobian(w)
            print(f"t = {t:5.1f}  {'smooth' if smooth else 'as is '}  pitch {fmt(pitch_mode(J))}  | max Re "
                  f"{least_damped(J).eig.real:+.3f}")
    _ = math
