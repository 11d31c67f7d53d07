"""Issue #25 (a vehicle whose mass is not known): the hover pitch-position mode in closed form, the inner
reference model of the payload extension and its LMI (22) bound (fmus/controller/payload.py, docs/payload.md).

What is asserted: the closed-form quartic of :mod:`fmus.controller.payload` has the roots of the whole V.A loop
(plant (42)-(47), allocation (62)-(64), the controller's own (55), (56), (58), (60) with x_ref (3) inside the
loop) linearized at hover with frozen nominal gains, for the nominal, a light and a heavy vehicle; the damping it
predicts (unstable at 0.8 m, 1.2 I_y under the reproduction preset, damped under the payload extension); the
LMI bound on K_D,inner against the controller's own check of LMI (22); one-line refusals of bad input.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.paper.state_tracking import STATE_TRACKING
from fmus.allocator.allocation import allocate
from fmus.controller.parameters import M_PAPER, ControllerParams
from fmus.controller.payload import (
    damping,
    hover_matrix,
    hover_modes,
    inner_reference_gains,
    lmi_inner_damping_range,
)
from fmus.controller.state_tracking import StateTrackingController
from fmus.plant.dynamics import PlantParameters, derivatives

#: The payload extension's inner reference model: 6 rad/s, zeta 0.6 (docs/payload.md).
PAYLOAD = {"K_P_inner": 36.0, "K_D_inner": 7.2}
#: Index of Theta_outer(5,2) (g regressor, z column of K_outer) in the flat gain vector: the weight's gain.
G_ROW = 5 + 10 * 2 + 1
HOVER = (110.0, -2.0, 0.0, 0.0, math.pi / 2, 0.0)


def reproduction(**overrides: float) -> dict[str, float | str]:
    values = STATE_TRACKING.parameters("reproduction", "mrac-pp")
    return {**{k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("controller.")}, **overrides}


def loop_modes(mass: float, inertia: float, **overrides: float) -> list[complex]:
    """Eigenvalues (Im >= 0) of the V.A loop's Jacobian at hover, gains frozen at their nominal values, the weight
    learned (Theta_outer(5,2) = the true m), (58) on its smooth branch; w = [plant (6), x_ref (6)]."""
    p = ControllerParams.paper(**reproduction(eps_X=1e-300, eps_Z=1e-300, **overrides))
    c = StateTrackingController(p)
    c.start(30.0, HOVER)
    k = c.k.copy()
    k[G_ROW] = 2.0 * mass
    c.k = k
    plant = PlantParameters(m=2.0 * mass, I_y=0.08 * inertia)
    A_ref, B_ref = c.design.A_ref, c.design.B_ref
    ref = (110.0, -2.0, 0.0, 0.0, 0.0, 0.0)

    def field(w: np.ndarray) -> np.ndarray:
        c.x_ref = w[6:]
        out = c.outputs(30.0, tuple(w[:6]), ref)
        T_u, T_l, _, _ = allocate(out["F_X"], out["F_Z"], out["M_y"], out["theta_cmd"], w[4], 0.5, math.radians(35.0))
        r = np.array([p.K_P_inner * out["theta_cmd"], p.K_P_outer[0, 0] * 110.0, p.K_P_outer[1, 1] * -2.0])
        return np.concatenate((derivatives(w[:6], T_u, T_l, plant), A_ref @ w[6:] + B_ref @ r))

    w0 = np.array([*HOVER, *c.x_ref])
    J = np.empty((12, 12))
    for i in range(12):
        d = 1e-7 * max(1.0, abs(w0[i]))
        wp, wm = w0.copy(), w0.copy()
        wp[i] += d
        wm[i] -= d
        J[:, i] = (field(wp) - field(wm)) / (2.0 * d)
    return [complex(s) for s in np.linalg.eigvals(J) if s.imag > 1e-6]


def least_damped_plant_mode(ev: list[complex], inner: tuple[float, float]) -> complex:
    """The least damped of the loop's oscillatory roots, less those of A_ref (x_ref's own, triangular part)."""
    ref = np.roots([1.0, inner[1], inner[0]]).tolist() + np.roots([1.0, 2.0, 3.0]).tolist()
    plant = [s for s in ev if min(abs(s - r) for r in ref) > 1e-3]
    return min(plant, key=damping)


@pytest.mark.parametrize(
    ("mass", "inertia", "overrides"),
    [(1.0, 1.0, {}), (0.8, 1.2, {}), (1.2, 0.8, {}), (0.8, 1.2, PAYLOAD), (1.0, 1.0, {"K_g0_scale": 1e-4})],
)
def test_closed_form_hover_mode_is_the_loops(mass: float, inertia: float, overrides: dict) -> None:
    inner = (overrides.get("K_P_inner", 25.0), overrides.get("K_D_inner", 4.0))
    loop = least_damped_plant_mode(loop_modes(mass, inertia, **overrides), inner)
    closed = hover_modes(
        lam=1.0 / mass,
        mu=1.0 / inertia,
        K_P_inner=inner[0],
        K_D_inner=inner[1],
        K_g_scale=overrides.get("K_g0_scale", 0.001),
    )[0]
    assert abs(loop - closed) < 1e-4 * abs(closed), (loop, closed)


def test_the_light_sluggish_corner_is_unstable_and_the_payload_model_damps_it() -> None:
    # Table 1's inner model (5 rad/s, zeta 0.4) at 0.8 m, 1.2 I_y: the pitch-position mode grows
    s = hover_modes(lam=1 / 0.8, mu=1 / 1.2)[0]
    assert damping(s) == pytest.approx(-0.042, abs=5e-4)
    assert abs(s) == pytest.approx(3.955, abs=1e-3)
    # the nominal vehicle: damping 0.141 at 3.91 rad/s
    assert damping(hover_modes()[0]) == pytest.approx(0.141, abs=5e-4)
    # 6 rad/s, zeta 0.6: every corner of m, I_y in [0.8, 1.2] damped by at least 0.16
    corners = [(m, i) for m in (0.8, 1.2) for i in (0.8, 1.2)]
    worst = min(damping(hover_modes(lam=1 / m, mu=1 / i, **PAYLOAD)[0]) for m, i in corners)
    assert worst == pytest.approx(0.162, abs=5e-4)


def test_matrix_without_inner_k_g_is_the_quartic() -> None:
    # with K_g's inner share removed (K_P,tr,in = K_P,in, K_D,tr,in = K_D,in) the x-pitch roots are those of
    # s^4 + mu K_D s^3 + mu K_P s^2 + lambda mu K_P (k_d s + k_p), k_p = 3 + 0.001 (1000 - 3), k_d = 2 + 0.001 (60 - 2)
    lam, mu = 1.25, 0.5
    A = hover_matrix(lam=lam, mu=mu, K_P_transient_inner=25.0, K_D_transient_inner=4.0)
    quartic = np.roots([1.0, mu * 4.0, mu * 25.0, lam * mu * 25.0 * 2.058, lam * mu * 25.0 * 3.997])
    ev = np.linalg.eigvals(A)
    ref = np.roots([1.0, 4.0, 25.0])  # delta_ref's own roots (triangular part)
    rest = sorted((s for s in ev if min(abs(s - r) for r in ref) > 1e-6), key=lambda s: (s.real, s.imag))
    assert np.allclose(rest, sorted(quartic, key=lambda s: (s.real, s.imag)), atol=1e-9)


def test_inner_reference_gains() -> None:
    assert inner_reference_gains(6.0, 0.6) == pytest.approx((36.0, 7.2))
    assert inner_reference_gains(5.0, 0.4) == pytest.approx((25.0, 4.0))  # Table 1's A_ref,inner


def test_lmi_bound_is_the_controllers_check() -> None:
    low, high = lmi_inner_damping_range(36.0, M_PAPER[:2, :2])
    assert low == pytest.approx(4.518, abs=1e-3)
    StateTrackingController(ControllerParams.paper(**reproduction(K_P_inner=36.0, K_D_inner=low + 0.01)))
    with pytest.raises(ValueError, match=r"LMI \(22\) requires <= 0"):
        StateTrackingController(ControllerParams.paper(**reproduction(K_P_inner=36.0, K_D_inner=low - 0.01)))
    with pytest.raises(ValueError, match=r"LMI \(22\) requires <= 0"):
        StateTrackingController(ControllerParams.paper(**reproduction(K_P_inner=36.0, K_D_inner=high + 1.0)))
    # Table 1's K_P,in = 25 admits K_D,in from 0.432; 7 rad/s needs K_D,in >= 14.6 (zeta >= 1.04)
    assert lmi_inner_damping_range(25.0, M_PAPER[:2, :2])[0] == pytest.approx(0.432, abs=1e-3)
    assert lmi_inner_damping_range(49.0, M_PAPER[:2, :2])[0] == pytest.approx(14.60, abs=0.01)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: hover_matrix(lam=0.0), r"lam = 0\.0: must be finite and > 0"),
        (lambda: hover_matrix(mu=math.nan), r"mu = nan: must be finite and > 0"),
        (lambda: inner_reference_gains(-1.0, 0.6), r"omega = -1\.0, zeta = 0\.6: both must be finite and > 0"),
        (lambda: lmi_inner_damping_range(0.0, M_PAPER[:2, :2]), r"K_P_inner = 0\.0, M_inner = .*: needs K_P_inner > 0"),
    ],
)
def test_refusals(call, message: str) -> None:  # noqa: ANN001 - a lambda
    with pytest.raises(ValueError, match=message):
        call()


def test_payload_preset_is_the_payload_extension() -> None:
    """The state-tracking scenario's ``payload`` preset: the reproduction plus the inner reference model at 6 rad/s."""
    values = STATE_TRACKING.parameters("payload", "mrac-pp")
    repro = STATE_TRACKING.parameters("reproduction", "mrac-pp")
    assert values == {**repro, "controller.K_P_inner": 36.0, "controller.K_D_inner": 4.8}
    reverted = STATE_TRACKING.parameters("payload", "mrac-pp", ("inner-reference-6",))
    assert reverted == {**repro, "controller.K_P_inner": 25.0, "controller.K_D_inner": 4.0}
    # its inner reference model is the one tested above: 6 rad/s, damping ratio 0.4, inside LMI (22)
    assert inner_reference_gains(6.0, 0.4) == pytest.approx((36.0, 4.8))
    assert lmi_inner_damping_range(36.0, M_PAPER[:2, :2])[0] < 4.8


def test_payload_preset_runs_a_light_vehicle(tmp_path) -> None:  # noqa: ANN001 - pytest's fixture
    from cosim import runner

    run = runner.prepare(
        scenario="state-tracking", law="mrac-pp", preset="payload", stop_time=0.2, step=0.001, sets={"plant.m": "1.6"}
    )
    assert "(payload)" in run.label
    res = runner.simulate(run, tmp_path, engine="inprocess")
    assert res.completed
    assert float(res.columns["controller.eMe"][-1]) < 1e-2 * (10.0**2 + 0.017**2)
