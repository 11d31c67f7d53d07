"""The controller's hot core (fmus/controller/core.py, held_core.py): compiled and Python to the bit, and RK4.

- The compiled core and the same source run as Python give the same outputs and states, to the bit, step by
  step, when driven by the plant and reference of a V.A run (joint barrier, split barrier with a block K_g and
  the lyapunov row, classical MRAC; 1 ms and 5 ms steps, so one and several RK4 substeps), and so does the
  output-tracking core on a V.B run (reproduction and extended presets, both laws, 1 and 3 substeps).
- The core's step is classical RK4 of the laws at one point (:meth:`BlockLaws.rates`, the laws as written) with
  e and eps from the exact solutions of (3), (31), to round-off, for every law and structure.
"""

from __future__ import annotations

import copy
import math
import sys
import tempfile
from array import array

import numpy as np
import pytest

from cosim import paper as scenarios
from cosim import runner
from cosim.bench.floor import run_floor
from fmus.common import native
from fmus.controller import hot, output_tracking, state_tracking
from fmus.controller.baseline import aero_angles, estimated_aero, force_x, force_z, moment_y
from fmus.controller.command_pitch import command_pitch, command_pitch_branch
from fmus.controller.extended_design import pitch_dead_zone_center
from fmus.controller.laws import BarrierViolation
from fmus.controller.output_parameters import OutputParams
from fmus.controller.output_tracking import OutputTrackingController
from fmus.controller.parameters import ControllerParams
from fmus.controller.regressors import phi_inner_terms, phi_outer_terms
from fmus.controller.state_tracking import BUFFER, INPUTS, StateTrackingController

PLANT = dict(x=0.3, z=-0.2, vx=2.0, vz=-0.5, theta=1.3, q=0.1)
REF = dict(x_user=1.0, z_user=-0.5, vx_user=0.5, vz_user=-0.1, ax_user=0.0, az_user=0.2)
X_REF0 = {f"x_ref0[{i + 1}]": v for i, v in enumerate([1.3, 0.1, 0.3, -0.2, 2.0, -0.5])}

VARIANTS = {
    "mrac-pp": ("mrac-pp", {}),
    "split-block-lyapunov": (
        "mrac-pp",
        {"barrier": "split", "K_g_structure": "block", "pp_gradient": "lyapunov", "kappa_inner": 2.0},
    ),
    "mrac": ("mrac", {}),
}


@pytest.fixture(scope="module")
def va_inputs() -> np.ndarray:
    """The controller's inputs (INPUTS order) of 2 s of V.A (mrac-pp, reproduction preset) at 1 ms, per step."""
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=2.0, step=0.001)
    res = run_floor(run.system, run.stop_time, run.step)
    assert res.completed
    names = [f"plant.{n}" for n in INPUTS[:6]] + [f"reference.{n}" for n in INPUTS[6:]]
    return np.column_stack([np.asarray(res[n], float) for n in names])


def _python_controller(monkeypatch: pytest.MonkeyPatch, params: ControllerParams) -> StateTrackingController:
    with monkeypatch.context() as m:
        m.setattr(state_tracking, "held_core", native.load_python("fmus.controller", "held_core"))
        m.setattr(state_tracking, "core", native.load_python("fmus.controller", "core"))
        c = StateTrackingController(params)
    assert not native.compiled(sys.modules[type(c.core).__module__])
    return c


@pytest.mark.parametrize("h", [0.001, 0.005])
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_compiled_core_equals_python_core_to_the_bit(
    monkeypatch: pytest.MonkeyPatch, va_inputs: np.ndarray, variant: str, h: float
) -> None:
    if not native.compiled(hot.core):
        pytest.skip(f"the controller's core is not compiled here: {native.STATUS.get('fmus.controller.core')}")
    law, extra = VARIANTS[variant]
    params = ControllerParams.paper(law=law, **extra)
    fast, slow = StateTrackingController(params), _python_controller(monkeypatch, params)
    assert native.compiled(sys.modules[type(fast.core).__module__])
    outs = [array("d", bytes(8 * len(BUFFER))) for _ in range(2)]
    stride = round(h / 0.001)
    t, steps, refused = 0.0, 0, []
    for row in va_inputs[::stride][:400]:
        inp = array("d", row.tolist())
        for c, out in zip((fast, slow), outs, strict=True):
            c.outputs_into(t, inp, out)
        assert outs[0].tobytes() == outs[1].tobytes(), f"outputs differ at t = {t}"
        messages = []
        for c in (fast, slow):
            try:
                c.advance(t, h)
            except BarrierViolation as exc:
                messages.append(str(exc))
        if messages:  # both refuse the same step with the same message
            assert len(messages) == 2 and messages[0] == messages[1]
            refused.append(t)
            break
        for a, b in ((fast.k, slow.k), (fast.x_ref, slow.x_ref), (fast.e_tr, slow.e_tr)):
            assert a.tobytes() == b.tobytes(), f"states differ after t = {t}"
        t += h
        steps += 1
    assert steps >= 100, (steps, refused)
    assert np.max(np.abs(fast.k)) > 0.0  # the gains moved
    if law == "mrac-pp":
        assert np.max(np.abs(fast.gains[2] - slow.laws.initial_gains(slow.design, params)[27:].reshape(6, 3))) > 0.0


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
def test_core_step_is_rk4_of_the_rates(law: str, extra: dict, h: float) -> None:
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
    x_ref0, e_tr0, k0 = c.x_ref, c.e_tr, c.k.copy()
    E = [x_p - c._ref.step(x_ref0, tau, r) for tau in taus]
    EPS = [e - (c._tr.step(e_tr0, tau) if c.laws.pp else e_tr0) for e, tau in zip(E, taus, strict=True)]
    want = _rk4(lambda k, j: c.laws.rates(k, E[j], EPS[j], pi_in, pi_out), k0, n, dt)
    c.advance(0.0, h)
    got = c.k - k0  # to the ulps of the gains the increment was added to (K_g(t0) = K_e / 2 is ~1e3)
    scale = np.max(np.abs(want))
    assert scale > 0.0
    assert np.all(np.abs(got - want) <= 1e-12 * scale + 2.0 * np.spacing(np.abs(c.k))), np.max(np.abs(got - want))
    if c.laws.pp:  # K_g moved too, and by the rank-one RK4, not only K_hat
        assert np.max(np.abs(want[27:])) > 1e-6 * scale
    np.testing.assert_allclose(c.x_ref, c._ref.step(x_ref0, h, r), rtol=1e-13, atol=1e-15)  # (3) exactly
    e_tr = c._tr.step(e_tr0, h) if c.laws.pp else e_tr0
    np.testing.assert_allclose(c.e_tr, e_tr, rtol=1e-12, atol=1e-17)  # (31) exactly (e_tr held for mrac)
    assert c.t == h and not c.holding


def test_buffer_api_equals_the_dict_api() -> None:
    """outputs_into writes OUTPUTS, e~ = [0_3; e], the branch of (58) and the loops' h_e in BUFFER order."""
    c = StateTrackingController(ControllerParams.paper(barrier="split", K_g_structure="block", kappa_inner=0.2))
    d = StateTrackingController(ControllerParams.paper(barrier="split", K_g_structure="block", kappa_inner=0.2))
    inp = array("d", [*(PLANT[k] for k in INPUTS[:6]), *(REF[k] for k in INPUTS[6:])])
    out = array("d", bytes(8 * len(BUFFER)))
    for t in (0.0, 0.001):
        c.outputs_into(t, inp, out)
        want = d.outputs(t, PLANT, REF)
        got = dict(zip(BUFFER, out.tolist(), strict=True))
        assert {k: got[k] for k in want} == want
        assert [got[f"e_tilde[{i + 1}]"] for i in range(9)] == [0.0] * 3 + [
            want[k] for k in state_tracking.ERROR_OUTPUTS
        ]
        c.advance(t, 0.001)
        d.advance(t, 0.001)
    short = array("d", bytes(8 * 25))  # only OUTPUTS: the rest is not written
    c.outputs_into(0.002, inp, short)
    assert short.tolist() == list(d.outputs(0.002, PLANT, REF).values())[:25]


def _output_params(preset: str, law: str) -> OutputParams:
    values = scenarios.get("output-tracking").parameters(preset, law)
    return OutputParams.from_values({k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("controller.")})


@pytest.fixture(scope="module")
def vb_inputs() -> np.ndarray:
    """The controller's inputs (INPUTS order) of 2 s of V.B (mrac-pp-output, reproduction preset) at 1 ms."""
    run = runner.prepare(scenario="output-tracking", law="mrac-pp-output", preset="reproduction", stop_time=2.0)
    with tempfile.TemporaryDirectory() as tmp:
        res = runner.simulate(run, tmp, engine="inprocess")
    names = [f"plant.{n}" for n in INPUTS[:6]] + [f"reference.{n}" for n in INPUTS[6:]]
    return np.column_stack([np.asarray(res[n], float) for n in names])


@pytest.mark.parametrize(
    ("preset", "law", "h"),
    [
        ("reproduction", "mrac-pp-output", 0.001),
        ("reproduction", "mrac-pp-output", 0.003),
        ("extended", "mrac-pp-output", 0.001),
        ("reproduction", "mrac-output", 0.001),
    ],
)
def test_compiled_output_core_equals_python_core_to_the_bit(
    monkeypatch: pytest.MonkeyPatch, vb_inputs: np.ndarray, preset: str, law: str, h: float
) -> None:
    if not native.compiled(hot.output_core):
        pytest.skip(f"the output core is not compiled here: {native.STATUS.get('fmus.controller.output_core')}")
    params = _output_params(preset, law)
    fast = OutputTrackingController(params)
    with monkeypatch.context() as m:
        m.setattr(output_tracking, "held_core", native.load_python("fmus.controller", "held_core"))
        m.setattr(output_tracking, "output_core", native.load_python("fmus.controller", "output_core"))
        slow = OutputTrackingController(params)
    assert native.compiled(sys.modules[type(fast.core).__module__])
    assert not native.compiled(sys.modules[type(slow.core).__module__])
    outs = [array("d", bytes(8 * len(output_tracking.BUFFER))) for _ in range(2)]
    stride = round(h / 0.001)
    t, steps = 0.0, 0
    for row in vb_inputs[::stride][:500]:
        inp = array("d", row.tolist())
        for c, out in zip((fast, slow), outs, strict=True):
            c.outputs_into(t, inp, out)
        assert outs[0].tobytes() == outs[1].tobytes(), f"outputs differ at t = {t}"
        messages = []
        for c in (fast, slow):
            try:
                c.advance(t, h)
            except BarrierViolation as exc:
                messages.append(str(exc))
        if messages:
            assert len(messages) == 2 and messages[0] == messages[1]
            break
        for name in ("k", "s", "x_ref", "e_tr"):
            assert getattr(fast, name).tobytes() == getattr(slow, name).tobytes(), f"{name} differs after t = {t}"
        t += h
        steps += 1
    assert steps >= 300, steps
    assert np.max(np.abs(fast.k - params_gains(fast))) > 0.0  # the gains moved


def params_gains(c: OutputTrackingController) -> np.ndarray:
    """The gains the controller started from."""
    return c.laws.initial_gains(c.design, c.params)


@pytest.mark.parametrize("kind", ["state", "output"])
def test_a_deep_copy_has_its_own_core_in_the_same_state(kind: str) -> None:
    """copy.deepcopy (the V.B loop linearization copies the controller) copies the core's state and hold."""
    c = (
        StateTrackingController()
        if kind == "state"
        else OutputTrackingController(_output_params("extended", "mrac-pp-output"))
    )
    plant = PLANT if kind == "state" else dict(x=0.03, z=-0.02, vx=0.2, vz=-0.05, theta=1.57, q=0.01)
    c.outputs(0.0, plant, REF)
    c.advance(0.0, 0.001)
    c.outputs(0.001, plant, REF)
    d = copy.deepcopy(c)
    assert d.core is not c.core and d.holding
    d.advance(0.001, 0.005)  # the hold was copied; a step length c never took
    c.advance(0.001, 0.005)
    assert d.k.tobytes() == c.k.tobytes() and d.x_ref.tobytes() == c.x_ref.tobytes() and d.t == c.t
    d.outputs(0.006, plant, REF)
    d.advance(0.006, 0.001)
    assert d.k.tobytes() != c.k.tobytes()  # and it moves on its own


def test_the_cores_restate_the_baseline_and_58_to_the_bit() -> None:
    """The cores inline (55), (56), (58), (60), the hat aerodynamics and the regressors (69)-(77): on random
    inputs (thrusts on every branch of (58)) they equal baseline.py, command_pitch.py and regressors.py."""
    rng = np.random.default_rng(3)
    state = StateTrackingController(ControllerParams.paper())
    output = OutputTrackingController(_output_params("reproduction", "mrac-pp-output"))
    branches = set()
    for kind, c, weight in (
        ("state", state, state.params.m * state.params.g),
        ("output", output, pitch_dead_zone_center(output.params)),
    ):
        p = c.params if kind == "state" else c.params.common
        hat = dict(
            rho_hat=p.rho_hat,
            S_hat=p.S_hat,
            l=p.l,
            C_l0_hat=p.C_l0_hat,
            C_la_hat=p.C_la_hat,
            C_d0_hat=p.C_d0_hat,
            C_da_hat=p.C_da_hat,
            C_m0_hat=p.C_m0_hat,
            C_ma_hat=p.C_ma_hat,
        )
        c.start(0.0, PLANT)
        k0 = c.k.copy()
        for _ in range(1000):
            plant = dict(zip(INPUTS[:6], (rng.normal(0, 0.05, 6) + [0, 0, 0, 0, 1.5, 0]).tolist(), strict=True))
            plant.update(vx=float(rng.normal(0, 3)), vz=float(rng.normal(0, 3)))
            c.k = k0 * rng.uniform(0, 2) + rng.normal(0, 10.0 ** rng.uniform(-4, 1), len(k0))  # all of (58)
            out = c.outputs(0.0, plant, REF)
            ang = aero_angles(plant["vx"], plant["vz"], plant["theta"])
            aero = estimated_aero(ang, **hat)
            assert (out["L_hat"], out["D_hat"], out["M_hat"]) == tuple(aero)
            assert out["F_X"] == force_x(out["u_outer_1"], aero, ang)
            assert out["F_Z"] == force_z(out["u_outer_2"], aero, ang)
            assert out["M_y"] == moment_y(out["u_inner"], aero)
            branch = command_pitch_branch(out["F_X"], out["F_Z"], weight, p.eps_X, p.eps_Z)
            assert out["theta_cmd_branch"] == branch
            assert out["theta_cmd"] == command_pitch(out["F_X"], out["F_Z"], weight, p.eps_X, p.eps_Z)
            assert hot.output_core.branch_of(out["F_X"], out["F_Z"], weight, p.eps_X, p.eps_Z) == branch
            branches.add(branch)
            phi = [*phi_inner_terms(ang, p.l), *phi_outer_terms(ang, p.g)]
            pi = np.concatenate(c._hold[2:]) if kind == "state" else c._hold[3]
            if (
                kind == "state"
            ):  # pi_inner = [theta, q, r_1, -Phi_inner], pi_outer = [x, z, vx, vz, r_2, r_3, -Phi_outer]
                assert pi[3:5].tolist() == [-v for v in phi[:2]] and pi[11:].tolist() == [-v for v in phi[2:]]
            else:  # pi = [-K_LQR x; Phi_inner; Phi_outer] (15)
                assert pi[3:].tolist() == phi
    assert branches >= {0, 1, 2, 4}, branches
    eps, weight = 1.962, 19.62  # and on a grid through every branch and its boundaries
    grid = [-5.0, -eps, -1.0, -0.0, 0.0, 1.0, eps, 5.0]
    seen = set()
    for F_X in grid:
        for dZ in grid:
            branch = command_pitch_branch(F_X, weight + dZ, weight, eps, eps)
            assert hot.output_core.branch_of(F_X, weight + dZ, weight, eps, eps) == branch
            seen.add(branch)
    assert seen == {0, 1, 2, 3, 4, 5}


@pytest.mark.parametrize("h", [0.001, 0.003])
@pytest.mark.parametrize("law", ["mrac-output", "mrac-pp-output"])
@pytest.mark.parametrize("design", ["paper", "extended"])
def test_output_core_step_is_rk4_of_the_rates(design: str, law: str, h: float) -> None:
    if design == "paper":
        p = OutputParams.paper(
            law=law, output_y="model", output_sign="lyapunov", K_hat0_scale=1.0, K_g0_scale=0.001, integral_start="trim"
        )
    else:
        p = _output_params("extended", law)
    c = OutputTrackingController(p)
    c.start(0.0, dict(x=0.0, z=0.0, vx=0.0, vz=0.0, theta=math.pi / 2, q=0.0))
    rng = np.random.default_rng(1)
    c.k = c.k + rng.normal(0, 0.01, 57)
    c.e_tr = rng.normal(0, 1e-3, 9)
    c.outputs(0.0, dict(x=0.03, z=-0.02, vx=0.2, vz=-0.05, theta=1.57, q=0.01), REF)
    x_p, ds, y_ref, pi = c._hold
    n = math.ceil(h / 1e-3 - 1e-9)
    dt = h / n
    taus = np.arange(2 * n + 1) * dt / 2
    x0, x_ref0, e_tr0, s0, k0 = c.augmented(x_p), c.x_ref, c.e_tr, c.s, c.k.copy()
    lift = np.concatenate((ds, np.zeros(6)))
    E = [x0 + tau * lift - c._ref.step(x_ref0, tau, y_ref) for tau in taus]
    EPS = [e - (c._tr.step(e_tr0, tau) if c.laws.pp else e_tr0) for e, tau in zip(E, taus, strict=True)]
    want = _rk4(lambda k, j: c.laws.rates(k, E[j], EPS[j], pi), k0, n, dt)
    c.advance(0.0, h)
    got = c.k - k0
    scale = np.max(np.abs(want))
    assert scale > 0.0
    assert np.all(np.abs(got - want) <= 1e-12 * scale + 2.0 * np.spacing(np.abs(c.k))), np.max(np.abs(got - want))
    if c.laws.pp:
        assert np.max(np.abs(want[30:])) > 1e-9 * scale
    np.testing.assert_array_equal(c.s, s0 + h * ds)  # s is linear in time
    np.testing.assert_allclose(c.x_ref, c._ref.step(x_ref0, h, y_ref), rtol=1e-12, atol=1e-15)  # (13)
    if c.laws.pp:
        np.testing.assert_allclose(c.e_tr, c._tr.step(e_tr0, h), rtol=1e-9, atol=1e-18)  # (41), fast: -1e4


@pytest.mark.parametrize("kind", ["state", "output"])
def test_bound_buffers_evaluate_as_outputs(kind: str) -> None:
    """core.bind(inp, out) then core.evaluate() is core.outputs(inp, out) on buffers taken once (numpy here)."""
    make = StateTrackingController if kind == "state" else OutputTrackingController
    a, b = make(), make()
    assert a.core.evaluate() == 6 and not a.core.bound  # NOT_BOUND: nothing read, nothing written
    n = len(BUFFER) if kind == "state" else len(output_tracking.BUFFER)
    inp, out, want = np.zeros(len(INPUTS)), np.zeros(n), array("d", bytes(8 * n))
    a.start(0.0, PLANT)
    a.core.bind(inp, out)
    t = 0.0
    for step in range(5):
        inp[:] = [*(PLANT[k] for k in INPUTS[:6]), *(REF[k] for k in INPUTS[6:])]
        inp[0] += 0.01 * step  # the bound buffer is read afresh at every call
        assert a.core.evaluate() == 0
        b.outputs_into(t, array("d", inp.tolist()), want)
        assert out.tobytes() == want.tobytes()
        a.advance(t, 0.001)
        b.advance(t, 0.001)
        t += 0.001
    assert a.k.tobytes() == b.k.tobytes()
