"""Numerical linearization of the whole output-tracking loop with frozen adaptive gains (Sec V.B analysis).

:mod:`cosim.paper.linearization` writes the hover loop of the paper's design by hand. This module differentiates
the loop itself, at any state: the controller's own :meth:`outputs` (baseline (14)/(38), (55), (56), (58),
(60)), the allocator's (62)-(64) and the plant's (42)-(47), so that what the design predicts (the spectrum of
A~_ref with K~_g = 0, of A~_transient with K~_g = K~_e) can be checked against the loop it is applied to,
and so that the loop can be examined along a run (frozen-time linearization, gains and x~_ref held).

Loop state w = [x, z, vx, vz, theta, q, s_1, s_2, s_3]: the plant's state (:mod:`fmus.plant.dynamics`
order) and the controller's integral of y - y_cmd. w' = f(w) with

    plant' = (42)-(47) with the thrusts of (62)-(64) for the controller's F_X, F_Z, M_y, theta_cmd at w,
    s' = [theta - theta_cmd, x - x_user, z - z_user].

The Jacobian is taken by central differences; the loop is only piecewise smooth (branches of (58), cases
of (62)-(64)), so it is meaningful where w stays inside one branch over the difference step.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fmus.allocator.allocation import MOMENT_ONLY, allocate
from fmus.controller.output_tracking import OutputTrackingController
from fmus.plant.dynamics import STATE_NAMES, PlantParameters, derivatives

#: Names of the loop state w.
LOOP_STATE = (*STATE_NAMES, "s_theta", "s_x", "s_z")


@dataclass(frozen=True)
class Allocation:
    """Parameters of (62)-(64) (Table 2: theta_max = 35 deg, l = 0.5 m)."""

    l: float = 0.5
    theta_max: float = float(np.radians(35.0))
    large_error_thrust: str = MOMENT_ONLY


class FrozenLoop:
    """The loop vector field f(w) around a controller whose gains, x~_ref and e~_tr are held (a copy)."""

    def __init__(
        self,
        controller: OutputTrackingController,
        plant: PlantParameters,
        allocation: Allocation | None = None,
        reference: tuple[float, float] = (0.0, 0.0),
        t: float = 0.0,
    ) -> None:
        self.ctrl = copy.deepcopy(controller)
        if not self.ctrl.started:
            raise ValueError("controller: start() it at the plant's initial state before linearizing")
        self.plant = plant
        self.alloc = allocation or Allocation()
        self.reference = (float(reference[0]), float(reference[1]), 0.0, 0.0, 0.0, 0.0)
        self.t = float(t)

    def field(self, w: np.ndarray) -> np.ndarray:
        """w' = f(w) (module text)."""
        w = np.asarray(w, float)
        ctrl = self.ctrl
        ctrl.s = w[6:9].copy()
        plant_state = dict(zip(STATE_NAMES, w[:6], strict=True))
        out = ctrl.outputs(self.t, plant_state, self.reference)
        a = self.alloc
        theta = float(w[4])
        T_u, T_l, _, _ = allocate(
            out["F_X"], out["F_Z"], out["M_y"], out["theta_cmd"], theta, a.l, a.theta_max, a.large_error_thrust
        )
        dw = np.empty(9)
        dw[:6] = derivatives(w[:6], T_u, T_l, self.plant)
        dw[6] = theta - out["theta_cmd"]
        dw[7] = w[0] - self.reference[0]
        dw[8] = w[1] - self.reference[1]
        return dw

    def jacobian(self, w: np.ndarray, rel: float = 1e-7) -> np.ndarray:
        """df/dw at w (:func:`central_jacobian` of :meth:`field`)."""
        return central_jacobian(self.field, w, rel)


def central_jacobian(field: Callable[[np.ndarray], np.ndarray], w: np.ndarray, rel: float = 1e-7) -> np.ndarray:
    """d field / dw at w by central differences, the step of entry i rel * max(1, |w_i|)."""
    w = np.asarray(w, float)
    J = np.empty((len(w), len(w)))
    for i in range(len(w)):
        d = rel * max(1.0, abs(float(w[i])))
        wp, wm = w.copy(), w.copy()
        wp[i] += d
        wm[i] -= d
        J[:, i] = (field(wp) - field(wm)) / (2.0 * d)
    return J


def spectrum(J: np.ndarray) -> np.ndarray:
    """Eigenvalues of J sorted by decreasing real part."""
    ev = np.linalg.eigvals(J)
    return ev[np.argsort(-ev.real)]


def loop_state(plant_state: dict[str, float] | np.ndarray, s: np.ndarray) -> np.ndarray:
    """w = [plant state in :data:`STATE_NAMES` order, s]."""
    if isinstance(plant_state, dict):
        plant_state = np.array([plant_state[n] for n in STATE_NAMES], float)
    return np.concatenate((np.asarray(plant_state, float), np.asarray(s, float)))


__all__ = ["LOOP_STATE", "Allocation", "FrozenLoop", "loop_state", "spectrum"]
