"""The held step (fmus/controller/held_step.py): a bound left inside a step refuses it whole, and alternating
step lengths each use their own transitions. That the step is RK4 of the laws as written (BlockLaws.rates,
OutputLaws.rates) is tests/test_native_controller.py's, for both cores, compiled and as Python.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import paper as scenarios
from fmus.controller.output_parameters import OutputParams
from fmus.controller.output_tracking import OutputTrackingController
from fmus.controller.parameters import ControllerParams
from fmus.controller.state_tracking import StateTrackingController

PLANT = dict(x=0.3, z=-0.2, vx=2.0, vz=-0.5, theta=1.3, q=0.1)
REF = dict(x_user=1.0, z_user=-0.5, vx_user=0.5, vz_user=-0.1, ax_user=0.0, az_user=0.2)
X_REF0 = {f"x_ref0[{i + 1}]": v for i, v in enumerate([1.3, 0.1, 0.3, -0.2, 2.0, -0.5])}


def _extended(law: str) -> OutputParams:
    """The controller's parameters under the scenario's ``extended`` preset: x_p in trim coordinates, (13) driven
    by [theta_reference, x_user, z_user] while s integrates C_p x_p - y_cmd."""
    values = scenarios.get("output-tracking").parameters("extended", law)
    return OutputParams.from_values({k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("controller.")})


def test_barrier_violation_at_a_middle_stage_point_is_refused_whole() -> None:
    """The held step checks h_e at every stage point: a bound left only inside the step refuses the step."""
    c = StateTrackingController(ControllerParams.paper(x_ref0_source="parameter", **X_REF0))
    c.start(0.0, PLANT)
    level = c.laws.level
    # e_vz just inside the set at t; az_user = -50 m/s2 drives zdot_ref down, so e_vz grows over the step
    x_p = np.array([PLANT[k] for k in ("theta", "q", "x", "z", "vx", "vz")])
    e0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    c.x_ref = x_p - math.sqrt(0.999 * level / float(e0 @ c.laws.M @ e0)) * e0
    out = c.outputs(0.0, PLANT, dict(REF, az_user=-50.0))
    assert 0.0 < out["h_e"] < 0.002 * level
    before = (c.x_ref, c.k, c.t)
    with pytest.raises(Exception, match=r"h_e = .* <= 0"):
        c.advance(0.0, 0.005)
    np.testing.assert_array_equal(c.x_ref, before[0])
    np.testing.assert_array_equal(c.k, before[1])
    assert c.t == before[2]


@pytest.mark.parametrize("kind", ["state", "output"])
def test_alternating_step_lengths_use_each_steps_own_cached_forms(kind: str) -> None:
    """A host may alternate step lengths (libcosim's differ by ulps; a last step is shorter): a cached stage
    matrix must be applied with the barrier forms built with it, so the run equals one that builds every step's
    matrices afresh, to the bit (5 ms has 5 substeps, 1 ms one: forms of the wrong step would not even fit)."""
    steps = [0.005, 0.001, 0.005, 0.001, 0.003]

    def make():
        if kind == "state":
            c = StateTrackingController(ControllerParams.paper(x_ref0_source="parameter", **X_REF0))
            c.start(0.0, PLANT)
            return c, lambda c: c._matrices.clear()
        c = OutputTrackingController(_extended("mrac-pp-output"))
        c.start(0.0, dict(x=0.0, z=0.0, vx=0.0, vz=0.0, theta=math.pi / 2, q=0.0))
        return c, lambda c: c._matrices.clear()

    plant = PLANT if kind == "state" else dict(x=0.03, z=-0.02, vx=0.2, vz=-0.05, theta=1.57, q=0.01)
    (cached, _), (fresh, forget) = make(), make()
    t = 0.0
    for h in steps:
        for c in (cached, fresh):
            c.outputs(t, plant, REF)
        forget(fresh)
        cached.advance(t, h)
        fresh.advance(t, h)
        t += h
    assert np.max(np.abs(cached.k - make()[0].k)) > 0  # the gains moved
    np.testing.assert_array_equal(cached.k, fresh.k)
