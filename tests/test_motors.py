"""Tests of the Motors FMU: the lag against the exponential, saturation and rate limit exact, identity, the FMU."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest
from fmi_drive import Driven, refusal, run
from scipy.integrate import solve_ivp

from fmus.motors.lag import STATE, STEP_MEAN, UNLIMITED, Motor, MotorSpec, lag_step, saturate
from fmus.motors.ports import INPUTS, OUTPUTS, PAIRS, PARAMETERS
from fmus.plant.ports import INPUTS as PLANT_INPUTS


def _series(spec: MotorSpec, commands: np.ndarray, h: float) -> np.ndarray:
    """Outputs of one pair at t_0..t_{n-1} for the commands held over each step, as a master drives it."""
    motor = Motor(spec)
    out = []
    for c in commands:
        out.append(motor.output(float(c)))
        motor.step(float(c), h)
    return np.array(out)


def _states(spec: MotorSpec, commands: np.ndarray, h: float) -> np.ndarray:
    """T(t_k) of one pair, k = 0..n (T(t_0) = the first saturated command)."""
    motor = Motor(spec)
    states = [saturate(float(commands[0]), spec.T_min, spec.T_max)]
    for c in commands:
        motor.step(float(c), h)
        states.append(motor.T)
    return np.array(states)


def _bits(a: np.ndarray) -> bytes:
    return struct.pack(f"{a.size}d", *a.ravel())


# ------------------------------------------------------------------ interface
def test_ports() -> None:
    plant = {p.name: p for p in PLANT_INPUTS}
    assert tuple(p.name for p in OUTPUTS) == PAIRS == ("T_upper", "T_lower")
    for p in OUTPUTS:
        assert p.unit == plant[p.name].unit == "N"
        assert p.depends_on == (f"{p.name}_cmd",)  # direct feedthrough from its own command
    assert [p.name for p in INPUTS] == ["T_upper_cmd", "T_lower_cmd"]
    defaults = {p.name: p.start for p in PARAMETERS}
    assert defaults == {"tau": 0.0, "T_min": -UNLIMITED, "T_max": UNLIMITED, "T_dot_max": UNLIMITED,
                        "output": STEP_MEAN}  # fmt: skip


def _awkward(n: int) -> np.ndarray:
    rng = np.random.default_rng(5)
    c = rng.standard_normal(n) * 10.0 ** rng.integers(-300, 300, n)
    c[:6] = [-0.0, 0.0, 5e-324, -5e-324, 1e308, -1e308]
    return c


@pytest.mark.parametrize("output", [STEP_MEAN, STATE])
def test_identity_by_default_to_the_bit(output: str) -> None:
    c = _awkward(400)
    assert _bits(_series(MotorSpec(output=output), c, 0.01)) == _bits(c)


# ------------------------------------------------------------------- the lag
TAU, H = 0.03, 0.005


def test_state_follows_the_exponential_step_response() -> None:
    c = np.full(200, 12.0)
    c[0] = 4.0  # T(t_0) = 4, then a step to 12 at t_0 held from t_1
    T = _states(MotorSpec(tau=TAU), c, H)
    t = np.arange(len(T) - 1) * H  # T[k+1] = T(t_1 + k h)
    expected = 12.0 + (4.0 - 12.0) * np.exp(-t / TAU)
    np.testing.assert_allclose(T[1:], expected, rtol=1e-13)


def test_step_mean_is_the_mean_of_the_exponential_over_each_step() -> None:
    c = np.full(100, 12.0)
    c[0] = 4.0
    out = _series(MotorSpec(tau=TAU), c, H)
    assert out[0] == 4.0  # equilibrium start
    for k in range(1, len(c)):  # over [t_k, t_k + h]: T = 12 - 8 exp(-(t - t_1) / tau)
        a, b = (k - 1) * H, k * H
        mean = 12.0 - 8.0 * TAU * (math.exp(-a / TAU) - math.exp(-b / TAU)) / H
        assert out[k] == pytest.approx(mean, rel=1e-13)


def test_state_output_reacts_one_step_later_and_step_mean_at_once() -> None:
    state = Motor(MotorSpec(tau=TAU, output=STATE))
    mean = Motor(MotorSpec(tau=TAU))
    for m in (state, mean):
        m.output(5.0)
        m.step(5.0, H)
    assert state.output(9.0) == 5.0 == state.output(1.0)  # T(t_1): the command of t_1 acts over the step
    assert 5.0 < mean.output(9.0) < 9.0 and mean.output(1.0) < 5.0  # depends on the command of t_1


def test_step_mean_tends_to_the_command_when_tau_tends_to_zero() -> None:
    c = np.random.default_rng(1).uniform(0.0, 20.0, 50)
    for tau in (1e-6, 1e-9):
        np.testing.assert_allclose(_series(MotorSpec(tau=tau), c, H), c, rtol=0, atol=20.0 * tau / H)


# ------------------------------------------------------ saturation, rate limit
def test_saturation_is_exact() -> None:
    c = np.random.default_rng(2).uniform(-5.0, 25.0, 300)
    out = _series(MotorSpec(T_min=0.5, T_max=15.0), c, H)
    assert np.array_equal(out, np.clip(c, 0.5, 15.0))
    lagged = _series(MotorSpec(tau=TAU, T_min=0.5, T_max=15.0), c, H)
    assert lagged.min() >= 0.5 and lagged.max() <= 15.0


def test_rate_limit_is_exact() -> None:
    rate = 40.0  # N/s: 0.2 N per 5 ms step
    c = np.array([2.0] + [10.0] * 60 + [3.0] * 60)
    T = _states(MotorSpec(T_dot_max=rate), c, H)
    ramp = 2.0 + rate * H * np.arange(1, 41)
    np.testing.assert_allclose(T[2:42], ramp, rtol=1e-14)  # T(t_1) = 2, then +0.2 N per step
    assert np.all(T[42:62] == 10.0)  # 40 steps up at the limit, then at the command
    np.testing.assert_allclose(T[62:97], 10.0 - rate * H * np.arange(1, 36), rtol=1e-14)
    assert np.all(T[97:] == 3.0)
    out = _series(MotorSpec(T_dot_max=rate), c, H)  # the mean of a ramp is its midpoint
    np.testing.assert_allclose(out[1:41], (T[1:41] + T[2:42]) / 2, rtol=1e-14)


@pytest.mark.parametrize("c", [30.0, 3.0, 9.5])
def test_lag_with_rate_limit_against_the_ode(c: float) -> None:
    # dT/dt = clamp((c - T) / tau, -r, r) integrated numerically against the closed form over one long step
    tau, rate, T0, h = 0.05, 100.0, 10.0, 0.4
    sol = solve_ivp(lambda t, T: [min(max((c - T[0]) / tau, -rate), rate)], (0.0, h), [T0], method="DOP853",
                    rtol=1e-12, atol=1e-12, dense_output=True)  # fmt: skip
    T1, mean = lag_step(T0, c, tau, rate, h)
    assert T1 == pytest.approx(sol.y[0, -1], rel=1e-9, abs=1e-9)
    ts = np.linspace(0.0, h, 40_001)
    assert mean == pytest.approx(np.trapezoid(sol.sol(ts)[0], ts) / h, rel=1e-8)
    for hk in (0.001, 0.01, 0.1, 0.2):  # the same curve at every step length
        assert lag_step(T0, c, tau, rate, hk)[0] == pytest.approx(sol.sol(hk)[0], rel=1e-9, abs=1e-9)


def test_rate_limit_binds_only_beyond_rate_times_tau() -> None:
    tau, rate = 0.05, 100.0  # linear while |c - T| > 5 N
    T1, _ = lag_step(0.0, 4.0, tau, rate, 0.01)
    assert T1 == pytest.approx(4.0 - 4.0 * math.exp(-0.2), rel=1e-15)  # pure exponential
    T1, _ = lag_step(0.0, 20.0, tau, rate, 0.01)
    assert T1 == pytest.approx(1.0, rel=1e-15)  # rate limited: 100 N/s * 10 ms


def test_invalid_specs_are_refused() -> None:
    with pytest.raises(ValueError, match="T_min = 5.0 must not exceed T_max = 1.0"):
        MotorSpec(T_min=5.0, T_max=1.0)
    with pytest.raises(ValueError, match="output"):
        MotorSpec(output="average")


# ------------------------------------------------------------------- the FMU
@pytest.mark.parametrize(
    "params",
    [{}, {"tau": 0.03, "T_min": 0.0, "T_max": 14.0, "T_dot_max": 300.0},
     {"tau": 0.02, "T_max": 12.0, "output": STATE}],
    ids=["identity", "lag-limits", "state"],
)  # fmt: skip
def test_fmu_gives_the_pure_functions_values(fmu_dir: Path, tmp_path: Path, params: dict) -> None:
    rng = np.random.default_rng(3)
    cmd = {"T_upper_cmd": rng.uniform(-2.0, 18.0, 200), "T_lower_cmd": rng.uniform(-2.0, 18.0, 200)}
    got = run(fmu_dir / "Motors.fmu", tmp_path, params, list(PAIRS), 200, 0.01, cmd)
    spec = MotorSpec(**params)
    for pair in PAIRS:
        assert _bits(got[pair]) == _bits(_series(spec, cmd[f"{pair}_cmd"], 0.01)), pair


@pytest.mark.parametrize(
    ("values", "needle"),
    [
        ({"tau": -0.01}, "tau = -0.01 is outside its valid range"),
        ({"T_dot_max": 0.0}, "T_dot_max = 0.0 is outside its valid range"),
        ({"T_min": 5.0, "T_max": 1.0}, "T_min = 5.0 must not exceed T_max = 1.0"),
        ({"output": "average"}, "output = 'average' is not one of"),
    ],
)
def test_fmu_refuses_bad_parameters(fmu_dir: Path, tmp_path: Path, values: dict, needle: str) -> None:
    errors = refusal(fmu_dir / "Motors.fmu", tmp_path, values)
    assert any(needle in text for text in errors), errors


def test_fmu_state_round_trip_with_moving_commands(fmu_dir: Path, tmp_path: Path) -> None:
    # the generic round trip (test_fmu_state.py) holds the commands constant; here the lag state moves
    fmu = Driven(fmu_dir / "Motors.fmu", tmp_path, "motors_state")
    fmu.start({"tau": 0.05, "T_dot_max": 200.0})
    cmd = np.random.default_rng(4).uniform(0.0, 20.0, 60)

    def steps(k0: int, k1: int) -> list[list[float]]:
        rows = []
        for k in range(k0, k1):
            fmu.set({"T_upper_cmd": cmd[k], "T_lower_cmd": 20.0 - cmd[k]})
            rows.append(fmu.get(list(PAIRS)))
            fmu.fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        return rows

    steps(0, 20)
    state = fmu.fmu.getFMUstate()
    first = steps(20, 60)
    fmu.fmu.setFMUstate(state)
    assert steps(20, 60) == first
    assert len({row[0] for row in first}) > 30  # the state moved
    fmu.fmu.freeFMUstate(state)
    fmu.free()
