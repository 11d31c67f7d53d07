"""Tests of the plant FMU QuadBiplane: pure dynamics (42)-(53) and the in-process slave."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fmus.plant.dynamics import (
    PlantParameters,
    aero,
    angle_of_attack,
    derivatives,
    initial_state,
    step,
    thrust_forces,
)
from fmus.plant.ports import INPUTS, OUTPUTS, PARAMETERS, PORTS
from fmus.plant.slave import QuadBiplane

VR = {p.name: i for i, p in enumerate(PORTS)}
STATE = ["x", "z", "vx", "vz", "theta", "q"]
SI_UNITS = {"m", "m/s", "m/s2", "rad", "rad/s", "N", "N.m", "kg", "kg.m2", "kg/m3", "m2", "s", "1/rad", "1"}

# An open-loop forward flight with aerodynamics well away from zero (D grows to ~17 N, x to 40 m),
# vx stays above 4 m/s (no jump of alpha) and |q| below 2.4 rad/s.
FLIGHT = {"theta0": 1.4, "vx0": 4.0}
FLIGHT_THRUST = (10.0, 10.005)


def make(**params: float) -> QuadBiplane:
    s = QuadBiplane(instance_name="t")
    for name, value in params.items():
        s.set_real([VR[name]], [value])
    s.setup_experiment(0.0)
    s.exit_initialization_mode()
    return s


def run(s: QuadBiplane, t_upper: float, t_lower: float, h: float, t_end: float) -> np.ndarray:
    s.set_real([VR["T_upper"], VR["T_lower"]], [t_upper, t_lower])
    n = round(t_end / h)
    for k in range(n):
        assert s.do_step(k * h, h)
    return np.array(s.get_real([VR[n] for n in STATE]))


# ------------------------------------------------------------------ interface
def test_ports_have_units_descriptions_ranges_and_no_feedthrough() -> None:
    assert [p.name for p in INPUTS] == ["T_upper", "T_lower", "F_X", "F_Z", "M_y", "w_x", "w_z"]
    assert all(p.start == pytest.approx(9.81) for p in INPUTS[:2])  # the plant alone hovers
    # 'direct-forces' diagnostic inputs; no wind (docs/design.md section 10)
    assert all(p.start == 0.0 for p in INPUTS[2:])

    for p in PORTS:
        assert p.unit in SI_UNITS or (p.kind == "String" and p.unit == ""), p.name
        assert p.description, p.name
    for p in OUTPUTS:
        assert p.depends_on == (), p.name
    defaults = {p.name: p.start for p in PARAMETERS}
    assert defaults["theta0"] == math.pi / 2 and defaults["h_max"] == 1e-3
    for name in ("m", "I_y", "l", "h_max"):
        p = next(q for q in PARAMETERS if q.name == name)
        assert p.check(0.0) is not None and p.check(1e-6) is None


def test_table1_and_table2() -> None:
    t1, t2 = PlantParameters.table1(), PlantParameters.table2()
    assert (t1.m, t1.I_y, t1.l, t1.rho, t1.S, t1.g) == (2.0, 0.08, 0.5, 1.225, 0.5, 9.81)
    assert (t1.C_l0, t1.C_d0, t1.C_m0, t1.C_la, t1.C_da, t1.C_ma) == (0.0, 0.1, 0.0, 0.07, 0.17, 0.01)
    assert (t2.C_l0, t2.C_d0, t2.C_m0, t2.C_la, t2.C_da, t2.C_ma) == (0.005, 0.1, 0.001, 0.1, 0.15, 0.01)
    assert (t2.m, t2.I_y, t2.l, t2.rho, t2.S, t2.g) == (t1.m, t1.I_y, t1.l, t1.rho, t1.S, t1.g)
    slave_defaults = {p.name: p.start for p in PARAMETERS}
    for name, value in vars(t1).items():
        assert slave_defaults[name] == value


@pytest.mark.parametrize("name", ["m", "I_y", "l"])
def test_pure_parameters_refuse_nonpositive(name: str) -> None:
    with pytest.raises(ValueError, match=name):
        PlantParameters(**{name: 0.0})


@pytest.mark.parametrize(("name", "value"), [("m", 0.0), ("I_y", -1.0), ("h_max", 0.0), ("rho", -1.0)])
def test_slave_refuses_out_of_range_parameters(name: str, value: float) -> None:
    s = QuadBiplane(instance_name="t")
    s.set_real([VR[name]], [value])
    s.setup_experiment(0.0)
    with pytest.raises(ValueError, match=rf"^{name} = .*valid range"):
        s.initialize()


# ------------------------------------------------------------------ equations
def test_derivatives_match_hand_computation() -> None:
    p = PlantParameters.table2()
    s = initial_state(x0=1.0, z0=-2.0, vx0=6.0, vz0=-1.5, theta0=0.7, q0=0.3)
    tu, tl = 7.0, 9.5
    alpha = math.atan2(-1.5, 6.0)
    gamma = 0.7 - alpha
    qs = 0.5 * p.rho * (36.0 + 2.25) * p.S
    lift, drag = qs * (p.C_l0 + p.C_la * alpha), qs * (p.C_d0 + p.C_da * alpha)
    m_a = qs * p.l * (p.C_m0 + p.C_ma * alpha)
    xdd = ((tu + tl) * math.cos(0.7) - lift * math.sin(gamma) - drag * math.cos(gamma)) / p.m
    zdd = (-(tu + tl) * math.sin(0.7) + p.m * p.g - lift * math.cos(gamma) + drag * math.sin(gamma)) / p.m
    thdd = (p.l * (tl - tu) - m_a) / p.I_y
    np.testing.assert_allclose(derivatives(s, tu, tl, p), [6.0, -1.5, xdd, zdd, 0.3, thdd], rtol=1e-14)
    a = aero(s, p)
    assert a == pytest.approx((alpha, gamma, lift, drag, m_a), rel=1e-14)
    assert thrust_forces(0.7, tu, tl, p.l) == pytest.approx(
        ((tu + tl) * math.cos(0.7), (tu + tl) * math.sin(0.7), 1.25)
    )


def test_alpha_definition_is_the_papers() -> None:
    assert angle_of_attack(0.0, 0.0) == 0.0
    assert angle_of_attack(-0.0, -0.0) == 0.0  # signed zeros normalised: 0 at rest
    assert angle_of_attack(-3.0, 0.0) == math.pi
    assert angle_of_attack(-3.0, -0.0) == math.pi
    # the documented 2 pi jump: xdot < 0 and zdot changing sign
    assert angle_of_attack(-3.0, 1e-9) == pytest.approx(math.pi)
    assert angle_of_attack(-3.0, -1e-9) == pytest.approx(-math.pi)
    p = PlantParameters.table1()
    up, down = aero(initial_state(vx0=-3.0, vz0=1e-9), p), aero(initial_state(vx0=-3.0, vz0=-1e-9), p)
    assert up.D - down.D == pytest.approx(0.5 * p.rho * 9.0 * p.S * p.C_da * 2 * math.pi, rel=1e-6)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-math.pi, math.pi),
    st.floats(-50.0, 50.0),
    st.floats(-50.0, 50.0),
)
def test_no_aero_at_rest(theta: float, tu: float, tl: float) -> None:
    p = PlantParameters.table2()
    d = derivatives(initial_state(theta0=theta), tu, tl, p)
    a = aero(initial_state(theta0=theta), p)
    assert a.alpha == 0.0 and a.L == 0.0 and a.D == 0.0 and a.M_a == 0.0
    expected = [0, 0, (tu + tl) * math.cos(theta) / p.m, (-(tu + tl) * math.sin(theta) + p.m * p.g) / p.m, 0]
    np.testing.assert_allclose(d[:5], expected, rtol=1e-13, atol=1e-13)
    assert d[5] == pytest.approx(p.l * (tl - tu) / p.I_y, rel=1e-13, abs=1e-13)


# ------------------------------------------------------------ slave behaviour
def test_hover_stays_put_for_10_s() -> None:
    s = make()
    out = run(s, 9.81, 9.81, 0.1, 10.0)  # start values of the inputs are m g / 2 already
    np.testing.assert_allclose(out, [0, 0, 0, 0, math.pi / 2, 0], rtol=0, atol=1e-12)


def test_hover_with_start_inputs_and_no_set() -> None:
    s = make()
    for k in range(10):
        s.do_step(k * 0.1, 0.1)
    assert max(abs(v) for v in s.get_real([VR["x"], VR["z"], VR["vz"], VR["q"]])) < 1e-12


def test_free_fall_without_air() -> None:
    g = 9.81
    s = make(rho=0.0, theta0=0.3, x0=1.5)
    out = run(s, 0.0, 0.0, 0.25, 3.0)
    np.testing.assert_allclose(out, [1.5, 0.5 * g * 9.0, 0.0, g * 3.0, 0.3, 0.0], rtol=1e-13, atol=1e-13)


def test_pitch_parabola_from_differential_thrust_at_rest() -> None:
    # g = 0 and opposite thrusts: zero total thrust, the vehicle stays at rest and only pitches (46), (47)
    l, i_y, a = 0.5, 0.08, 0.02
    s = make(g=0.0)
    t_end = 2.0
    out = run(s, -a, a, 0.05, t_end)
    acc = l * (2 * a) / i_y
    assert out[4] == pytest.approx(math.pi / 2 + 0.5 * acc * t_end**2, abs=1e-10)
    assert out[5] == pytest.approx(acc * t_end, abs=1e-10)
    assert out[:4].tolist() == [0.0, 0.0, 0.0, 0.0]


def test_pitch_parabola_with_translation_when_cm_is_zero() -> None:
    # moving and with aerodynamic forces, but C_m = 0: theta(t) = theta0 + 0.5 l (T_lower - T_upper) / I_y t^2
    s = make(C_m0=0.0, C_ma=0.0)
    t_u, t_l, t_end = 9.9, 10.0, 2.0
    out = run(s, t_u, t_l, 0.1, t_end)
    assert out[4] == pytest.approx(math.pi / 2 + 0.5 * 0.5 * (t_l - t_u) / 0.08 * t_end**2, abs=1e-10)
    assert abs(out[2]) > 0.1  # it did translate


def test_outputs_have_no_direct_feedthrough_and_diagnostics_match() -> None:
    s = make(**FLIGHT)
    run(s, *FLIGHT_THRUST, 0.1, 1.0)
    names = STATE + ["alpha", "gamma", "L", "D", "M_a"]
    before = s.get_real([VR[n] for n in names])
    s.set_real([VR["T_upper"], VR["T_lower"]], [100.0, -50.0])
    assert s.get_real([VR[n] for n in names]) == before
    a = aero(np.array(before[:6]), PlantParameters.table1())
    assert before[6:] == list(a)
    assert a.D > 0.5 and a.L != 0.0 and a.M_a != 0.0


def _slave_flight(h: float, t_end: float = 5.0) -> np.ndarray:
    return run(make(**FLIGHT), *FLIGHT_THRUST, h, t_end)


def test_results_independent_of_the_communication_step() -> None:
    coarse, fine = _slave_flight(0.1), _slave_flight(0.01)
    # Same 1 ms RK4 substeps either way: at most round-off can differ (measured: bitwise identical).
    np.testing.assert_allclose(coarse, fine, rtol=1e-12, atol=1e-12)
    # A step that is not a multiple of h_max (1/64 s: 16 substeps of 0.977 ms): RK4 truncation only
    # (measured: 2.8e-13 max abs over the state, x ~ 40 m).
    odd = _slave_flight(1.0 / 64.0)
    np.testing.assert_allclose(odd, fine, rtol=0, atol=1e-11)


def test_converges_to_a_tight_reference_solution() -> None:
    p = PlantParameters.table1()
    x0 = initial_state(**FLIGHT)
    ref = solve_ivp(
        lambda _t, s: derivatives(s, *FLIGHT_THRUST, p), (0.0, 5.0), x0, method="DOP853", rtol=1e-13, atol=1e-13
    ).y[:, -1]
    err = {}
    for h_max in (1e-3, 2.5e-3, 1e-2):
        s = x0
        for _ in range(50):
            s = step(s, *FLIGHT_THRUST, p, 0.1, h_max)
        err[h_max] = float(np.max(np.abs(s - ref)))
    assert err[1e-3] < 1e-11  # the default h_max: measured 3.4e-13 (near the reference's own error)
    assert err[1e-2] < 1e-8  # measured 2.9e-9
    # fourth order, well above the reference's error floor: 4^4 = 256 (measured 252)
    assert 150.0 < err[1e-2] / err[2.5e-3] < 400.0
    # the slave is the same computation
    np.testing.assert_array_equal(_slave_flight(0.1), _pure_flight(p, 0.1))


def _pure_flight(p: PlantParameters, h: float) -> np.ndarray:
    s = initial_state(**FLIGHT)
    for _ in range(round(5.0 / h)):
        s = step(s, *FLIGHT_THRUST, p, h, 1e-3)
    return s


def test_crossing_the_alpha_jump_stays_finite() -> None:
    # flying backwards (xdot < 0) through zdot = 0: alpha jumps between -pi and pi; RK4 stays bounded
    p = PlantParameters.table1()
    s = initial_state(vx0=-8.0, vz0=-3.0, theta0=math.pi / 2)
    seen = set()
    for _ in range(20):
        s = step(s, 9.0, 9.0, p, 0.05, 1e-3)
        seen.add(math.copysign(1.0, aero(s, p).alpha))
        assert np.all(np.isfinite(s))
    assert seen == {1.0, -1.0}


def test_direct_forces_equal_the_thrusts_that_produce_them() -> None:
    """actuation = 'direct-forces' with (F_X, F_Z, M_y) = (44), (45), (47) of some thrusts is the same plant."""
    from fmus.plant.dynamics import _rhs_forces, step_forces, thrust_forces

    p = PlantParameters.table2()
    s0 = np.array([1.0, -2.0, 3.0, -0.5, 1.2, 0.3])
    T_u, T_l = 7.0, 12.5
    forces = thrust_forces(float(s0[4]), T_u, T_l, p.l)
    via_forces = np.array(_rhs_forces(*(float(v) for v in s0[2:]), *forces, p))
    np.testing.assert_allclose(via_forces, derivatives(s0, T_u, T_l, p), rtol=1e-14, atol=1e-15)
    # held forces do not turn with theta (held thrusts do): the two steps differ by O(q h^2) only
    gap = step_forces(s0, *forces, p, 1e-3) - step(s0, T_u, T_l, p, 1e-3)
    assert 0.0 < np.max(np.abs(gap)) < 1e-5
    # a force the propellers could not produce (pure horizontal push at hover) is applied as given
    hover = np.array([0.0, 0.0, 0.0, 0.0, math.pi / 2, 0.0])
    pushed = step_forces(hover, 2.0, p.m * p.g, 0.0, p, 1e-3)
    assert pushed[2] == pytest.approx(2.0 / p.m * 1e-3, rel=1e-6)
    assert pushed[3] == pytest.approx(0.0, abs=1e-10)  # only the drag of 1 mm/s
