"""The plant in a wind: the aerodynamics see the airspeed [xdot - w_x, zdot - w_z], nothing else.

docs/design.md section 10.
"""

from __future__ import annotations

import math
import struct
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmi_drive import run
from hypothesis import given, settings
from hypothesis import strategies as st

from fmus.plant.dynamics import PlantParameters, aero, airspeed, derivatives, initial_state, step, step_forces
from fmus.plant.ports import INPUTS, OUTPUTS

STATE = ["x", "z", "vx", "vz", "theta", "q"]
P2 = PlantParameters.table2()  # every coefficient nonzero (C_l0 = 0.005, C_m0 = 0.001)
finite = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False, allow_subnormal=True)


def _bits(values) -> bytes:  # noqa: ANN001
    return b"".join(struct.pack("<d", float(v)) for v in np.ravel(values))


def _still_air(state: np.ndarray, t_upper: float, t_lower: float, p: PlantParameters) -> list[float]:
    """(42)-(47), (51)-(53) in still air, transcribed from the paper in the plant's order of operations."""
    _, _, vx, vz, theta, q = (float(v) for v in state)
    alpha = math.atan2(vz + 0.0, vx + 0.0)  # after (45); signed zeros normalised
    qbar_s = 0.5 * p.rho * (vx * vx + vz * vz) * p.S
    lift, drag = qbar_s * (p.C_l0 + p.C_la * alpha), qbar_s * (p.C_d0 + p.C_da * alpha)
    m_a = qbar_s * p.l * (p.C_m0 + p.C_ma * alpha)
    thrust = t_upper + t_lower
    sg, cg = math.sin(theta - alpha), math.cos(theta - alpha)
    xdd = (thrust * math.cos(theta) - lift * sg - drag * cg) / p.m
    zdd = (-(thrust * math.sin(theta)) + p.m * p.g - lift * cg + drag * sg) / p.m
    return [vx, vz, xdd, zdd, q, (p.l * (t_lower - t_upper) - m_a) / p.I_y]


# ------------------------------------------------------------------ interface
def test_wind_inputs_are_declared_and_no_output_depends_on_them() -> None:
    wind = {p.name: p for p in INPUTS if p.name in ("w_x", "w_z")}
    assert set(wind) == {"w_x", "w_z"} and all(p.unit == "m/s" and p.start == 0.0 for p in wind.values())
    assert all(p.depends_on == () for p in OUTPUTS)


# ------------------------------------------------------------- no wind: to the bit
@given(st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True))
def test_no_wind_is_the_ground_velocity_to_the_bit(v: float) -> None:
    # the only arithmetic the wind adds is v - 0.0, which is v for every double, -0.0 included
    va_x, va_z = airspeed(v, -v, 0.0, 0.0)
    assert _bits([va_x, va_z]) == _bits([v, -v]) or math.isnan(v)


@settings(max_examples=300, deadline=None)
@given(finite, finite, st.floats(-4.0, 4.0), st.floats(-3.0, 3.0), st.floats(0.0, 25.0), st.floats(0.0, 25.0))
def test_no_wind_is_the_papers_still_air_plant_to_the_bit(vx, vz, theta, q, t_u, t_l) -> None:  # noqa: ANN001
    s = initial_state(1.0, -2.0, vx, vz, theta, q)
    assert _bits(derivatives(s, t_u, t_l, P2, (0.0, 0.0))) == _bits(_still_air(s, t_u, t_l, P2))
    assert _bits(derivatives(s, t_u, t_l, P2)) == _bits(_still_air(s, t_u, t_l, P2))


def test_a_flight_with_zero_wind_equals_the_still_air_flight_to_the_bit() -> None:
    s_wind = s_none = initial_state(theta0=1.4, vx0=4.0)
    for _ in range(50):
        s_wind = step(s_wind, 10.0, 10.005, P2, 0.1, 1e-3, (0.0, 0.0))
        s_none = step(s_none, 10.0, 10.005, P2, 0.1, 1e-3)
    assert _bits(s_wind) == _bits(s_none) and s_none[0] > 20.0


# ------------------------------------------------------------------ physics
@pytest.mark.parametrize(("vx", "vz"), [(4.9, -0.4), (-3.0, 1.5), (0.0, 2.0)])
def test_a_wind_equal_to_the_ground_speed_gives_no_aerodynamic_force_or_moment(vx: float, vz: float) -> None:
    s = initial_state(0.0, -2.0, vx, vz, 1.3, 0.2)
    a = aero(s, P2, (vx, vz))
    assert (a.L, a.D, a.M_a, a.alpha) == (0.0, 0.0, 0.0, 0.0) and a.gamma == 1.3
    # the derivatives are those of the vehicle without air (rho = 0): thrust and weight alone, exactly
    no_air = replace(P2, rho=0.0)
    assert _bits(derivatives(s, 8.0, 11.0, P2, (vx, vz))) == _bits(derivatives(s, 8.0, 11.0, no_air))
    thrust = 19.0
    expected = [vx, vz, thrust * math.cos(1.3) / P2.m, (-thrust * math.sin(1.3) + P2.m * P2.g) / P2.m, 0.2]
    np.testing.assert_allclose(derivatives(s, 8.0, 11.0, P2, (vx, vz))[:5], expected, rtol=1e-15, atol=1e-15)


def test_a_vehicle_balanced_in_a_steady_wind_drifts_with_it() -> None:
    # thrust exactly balancing the weight along the pitch axis, moving with the air: nothing acts on it
    theta = math.pi / 2
    w_x, w_z = -3.0, 0.0
    s = initial_state(vx0=w_x, theta0=theta)
    t_half = P2.m * P2.g / (2.0 * math.sin(theta))
    for _ in range(100):
        s = step(s, t_half, t_half, P2, 0.1, 1e-3, (w_x, w_z))
    # 10 s: x = w_x t (the thrust's cos(pi/2) = 6e-17 leaves ~1e-13), the rest at rest
    np.testing.assert_allclose(s, [w_x * 10.0, 0.0, w_x, 0.0, theta, 0.0], rtol=0, atol=1e-11)


@pytest.mark.parametrize("speed", [2.0, 4.9, 10.0])
def test_a_head_wind_on_a_hovering_vehicle_gives_the_drag_and_lift_of_that_airspeed(speed: float) -> None:
    hover = initial_state(theta0=math.pi / 2)
    flying = initial_state(vx0=speed, theta0=math.pi / 2)
    in_wind = aero(hover, P2, (-speed, 0.0))  # air moving towards -X: airspeed +speed along X
    assert in_wind == aero(flying, P2)  # the same aerodynamics as flying at that speed in still air
    q_s = 0.5 * P2.rho * speed**2 * P2.S
    assert in_wind.alpha == 0.0 and in_wind.gamma == math.pi / 2
    assert in_wind.D == pytest.approx(q_s * P2.C_d0, rel=1e-15)
    assert in_wind.L == pytest.approx(q_s * P2.C_l0, rel=1e-15)
    assert in_wind.M_a == pytest.approx(q_s * P2.l * P2.C_m0, rel=1e-15)
    # accelerations: those of the flying vehicle (only the kinematic rows differ: the hover is at rest)
    d_wind = derivatives(hover, 9.81, 9.81, P2, (-speed, 0.0))
    d_fly = derivatives(flying, 9.81, 9.81, P2)
    assert _bits(d_wind[2:]) == _bits(d_fly[2:]) and d_wind[0] == 0.0 and d_fly[0] == speed
    # (42), (43) as printed at theta = pi/2 (docs/design.md section 8): lift pushes back (-X), drag down (+Z)
    assert d_wind[2] == pytest.approx((9.81 * 2 * math.cos(math.pi / 2) - in_wind.L) / P2.m, rel=1e-12)
    assert d_wind[3] == pytest.approx((-2 * 9.81 + P2.m * P2.g + in_wind.D) / P2.m, rel=1e-12, abs=1e-15)


def test_an_updraft_on_a_hovering_vehicle_is_a_descent_through_still_air() -> None:
    hover = initial_state(theta0=math.pi / 2)
    assert aero(hover, P2, (0.0, -2.5)) == aero(initial_state(vz0=2.5, theta0=math.pi / 2), P2)
    assert aero(hover, P2, (0.0, -2.5)).alpha == math.pi / 2


def test_the_direct_forces_diagnostic_sees_the_wind_too() -> None:
    s = initial_state(vx0=3.0, theta0=1.2)
    weight = P2.m * P2.g  # forces that balance the weight: moving with the air, nothing else acts
    moved = step_forces(s, 0.0, weight, 0.0, P2, 0.5, 1e-3, (3.0, 0.0))
    assert _bits(moved) == _bits(step_forces(s, 0.0, weight, 0.0, replace(P2, rho=0.0), 0.5))
    np.testing.assert_allclose(moved, [1.5, 0.0, 3.0, 0.0, 1.2, 0.0], rtol=0, atol=1e-12)  # sums of 500 substeps
    assert step_forces(s, 0.0, weight, 0.0, P2, 0.5)[2] < 2.99  # in still air the drag slows it (2.970)


# ------------------------------------------------------------------ the FMU
def test_the_fmu_with_a_wind_input_equals_the_pure_function(fmu_dir: Path, tmp_path: Path) -> None:
    h, n = 0.01, 300
    t = np.arange(n) * h
    wind = {"w_x": -2.0 + 1.5 * np.sin(1.3 * t), "w_z": 0.8 * np.cos(2.1 * t)}
    params = {"theta0": 1.4, "vx0": 4.0, "C_l0": 0.005}
    thrust = {"T_upper": np.full(n, 10.0), "T_lower": np.full(n, 10.005)}
    diagnostics = ["alpha", "gamma", "L", "D", "M_a"]
    got = run(fmu_dir / "QuadBiplane.fmu", tmp_path, params, STATE + diagnostics, n, h, {**thrust, **wind})
    p = replace(PlantParameters.table1(), C_l0=0.005)
    s = initial_state(theta0=1.4, vx0=4.0)
    states, aeros = [], []
    last_wind = (0.0, 0.0)  # before the first step: the inputs at initialization (the start values)
    for k in range(n):
        states.append(s)
        aeros.append(aero(s, p, last_wind))
        last_wind = (float(wind["w_x"][k]), float(wind["w_z"][k]))
        s = step(s, 10.0, 10.005, p, h, 1e-3, last_wind)
    states_a = np.array(states)
    for i, name in enumerate(STATE):
        assert _bits(got[name]) == _bits(states_a[:, i]), name
    for i, name in enumerate(diagnostics):  # of the wind held over the step that led to t_k
        assert _bits(got[name]) == _bits([a[i] for a in aeros]), name
    calm = step(initial_state(theta0=1.4, vx0=4.0), 10.0, 10.005, p, h * n)
    assert abs(calm[0] - s[0]) > 0.01  # the wind did move the vehicle
