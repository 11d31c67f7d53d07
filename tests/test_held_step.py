"""The held step (fmus/controller/held_step.py) is RK4 of the adaptive laws as written, stage by stage.

Reference: classical RK4 on the gains with the rate functions at one point (BlockLaws.rates, OutputLaws.rates:
the laws (8), (29)-(30), (16), (39)-(40) as written), e and eps at each stage point from the exact solutions of
(3), (31) (or (13), (41)) with the inputs held. The held step computes every stage at once (one linear map,
Simpson weights, the rank-one Gram scalars of K_g); it must agree to round-off, for every law and structure,
with one and with several substeps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import paper as scenarios
from fmus.controller.block_laws import gain_vector
from fmus.controller.output_parameters import OutputParams
from fmus.controller.output_tracking import _ROWS, OutputTrackingController
from fmus.controller.parameters import ControllerParams
from fmus.controller.state_tracking import StateTrackingController

PLANT = dict(x=0.3, z=-0.2, vx=2.0, vz=-0.5, theta=1.3, q=0.1)
REF = dict(x_user=1.0, z_user=-0.5, vx_user=0.5, vz_user=-0.1, ax_user=0.0, az_user=0.2)
X_REF0 = {f"x_ref0[{i + 1}]": v for i, v in enumerate([1.3, 0.1, 0.3, -0.2, 2.0, -0.5])}


def _rk4(rate, k0: np.ndarray, n: int, dt: float) -> np.ndarray:
    """Increment of k over n substeps by RK4, ``rate(k, j)`` at stage point j = 0 .. 2n (accumulated apart)."""
    d = np.zeros_like(k0)
    for i in range(n):
        a, m, b = 2 * i, 2 * i + 1, 2 * i + 2
        k1 = rate(k0 + d, a)
        k2 = rate(k0 + d + 0.5 * dt * k1, m)
        k3 = rate(k0 + d + 0.5 * dt * k2, m)
        k4 = rate(k0 + d + dt * k3, b)
        d = d + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return d


STATE_CASES = [
    ("mrac", {}),
    ("mrac-pp", {}),
    ("mrac-pp", {"pp_gradient": "lyapunov"}),
    ("mrac-pp", {"K_g_structure": "block"}),
    ("mrac-pp", {"barrier": "split", "K_g_structure": "block", "kappa_inner": 0.2}),
]


@pytest.mark.parametrize("h", [0.001, 0.005])
@pytest.mark.parametrize(("law", "extra"), STATE_CASES, ids=lambda v: str(v))
def test_state_tracking_held_step_is_rk4_of_the_rates(law: str, extra: dict, h: float) -> None:
    c = StateTrackingController(
        ControllerParams.paper(law=law, x_ref0_source="parameter", K_hat0_scale=1.0, **X_REF0, **extra)
    )
    c.start(0.0, PLANT)
    rng = np.random.default_rng(0)
    c.x_ref = c.x_ref + rng.normal(0, 0.002, 6)
    c.e_tr = rng.normal(0, 0.002, 6)
    c.k = c.k + rng.normal(0, 0.3, 45) * np.concatenate((np.ones(27), c.laws.mask.ravel()))
    c.outputs(0.0, PLANT, REF)
    x_p, r, pi_in, pi_out = (np.array(v) for v in c._hold)
    n = math.ceil(h / 1e-3 - 1e-9)
    dt = h / n
    taus = np.arange(2 * n + 1) * dt / 2
    E = [x_p - c._ref.step(c.x_ref, tau, r) for tau in taus]
    EPS = [e - (c._tr.step(c.e_tr, tau) if c.laws.pp else c.e_tr) for e, tau in zip(E, taus, strict=True)]
    k0 = c.k.copy()
    want = _rk4(lambda k, j: c.laws.rates(k, E[j], EPS[j], pi_in, pi_out), k0, n, dt)
    matrix, rows, _, _ = c._stage_matrix(h, n)
    w = np.concatenate((x_p, c.x_ref, c.e_tr, r))
    got = gain_vector(c.laws.step(c._K, (matrix @ w)[:rows], np.concatenate((pi_in, pi_out)), n, dt))
    assert np.max(np.abs(want)) > 0.0
    scale = np.max(np.abs(want))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale)
    if c.laws.pp:  # K_g moved too, and by the rank-one RK4, not only K_hat
        assert np.max(np.abs(want[27:])) > 1e-6 * scale


def _extended(law: str) -> OutputParams:
    """The controller's parameters under the scenario's ``extended`` preset: x_p in trim coordinates, (13) driven
    by [theta_reference, x_user, z_user] while s integrates C_p x_p - y_cmd."""
    values = scenarios.get("output-tracking").parameters("extended", law)
    return OutputParams.from_values({k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("controller.")})


@pytest.mark.parametrize("h", [0.001, 0.003])
@pytest.mark.parametrize("law", ["mrac-output", "mrac-pp-output"])
@pytest.mark.parametrize("design", ["paper", "extended"])
def test_output_tracking_held_step_is_rk4_of_the_rates(design: str, law: str, h: float) -> None:
    if design == "paper":
        p = OutputParams.paper(
            law=law,
            output_y="model",
            output_sign="lyapunov",
            K_hat0_scale=1.0,
            K_g0_scale=0.001,
            integral_start="trim",
        )
    else:
        p = _extended(law)
    c = OutputTrackingController(p)
    c.start(0.0, dict(x=0.0, z=0.0, vx=0.0, vz=0.0, theta=math.pi / 2, q=0.0))
    rng = np.random.default_rng(1)
    c.k = c.k + rng.normal(0, 0.01, 57)
    c.e_tr = rng.normal(0, 1e-3, 9)
    plant = dict(x=0.03, z=-0.02, vx=0.2, vz=-0.05, theta=1.57, q=0.01)
    out = c.outputs(0.0, plant, REF)
    x_p, ds, y_ref, pi = c._hold
    y_cmd = np.array([out["theta_cmd"], REF["x_user"], REF["z_user"]])
    np.testing.assert_array_equal(ds, x_p[_ROWS] - y_cmd)  # s integrates C_p x_p - y_cmd (12) ...
    if design == "extended":  # ... while (13) is driven by the hover pitch, in trim coordinates
        assert np.any(c._trim) and y_ref[0] == 0.0 and y_cmd[0] != 0.0
    n = math.ceil(h / 1e-3 - 1e-9)
    dt = h / n
    taus = np.arange(2 * n + 1) * dt / 2
    x0 = c.augmented(x_p)
    lift = np.concatenate((ds, np.zeros(6)))
    E = [x0 + tau * lift - c._ref.step(c.x_ref, tau, y_ref) for tau in taus]
    EPS = [e - (c._tr.step(c.e_tr, tau) if c.laws.pp else c.e_tr) for e, tau in zip(E, taus, strict=True)]
    k0 = c.k.copy()
    want = _rk4(lambda k, j: c.laws.rates(k, E[j], EPS[j], pi), k0, n, dt)
    matrix, _, _ = c._stage_matrix(h, n)
    w = np.concatenate((x_p - c._trim, c.s, x_p - c.x_p0, c.x_ref, c.e_tr, y_ref, ds))
    got = c.laws.step(c._K, matrix @ w, pi, n, dt).ravel()
    scale = np.max(np.abs(want))
    assert scale > 0.0
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale)
    if c.laws.pp:
        assert np.max(np.abs(want[30:])) > 1e-9 * scale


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
        return c, lambda c: c._forms.clear()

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
