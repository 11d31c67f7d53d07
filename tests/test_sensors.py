"""Tests of the Sensors FMU: noise statistics, bias, delay, identity by default, and the FMU."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest
from fmi_drive import refusal, run

from fmus.common.controller_ports import CONTROLLER_INPUTS
from fmus.plant.ports import OUTPUTS as PLANT_OUTPUTS
from fmus.sensors.measurement import CHANNELS, SensorModel, SensorSpec
from fmus.sensors.ports import INPUT_NAMES, INPUTS, OUTPUTS, PARAMETERS

Z = 4.5  # confidence of the statistical checks: 4.5 standard errors


def _series(spec: SensorSpec, truth: np.ndarray) -> np.ndarray:
    """Outputs at t_0..t_{n-1} for true values ``truth`` (n x 6), as a master drives the model."""
    model = SensorModel(spec)
    out = []
    for y in truth:
        out.append(model.output(tuple(y)))
        model.step(tuple(y))
    return np.array(out)


def _bits(a: np.ndarray) -> bytes:
    return struct.pack(f"{a.size}d", *a.ravel())


# ------------------------------------------------------------------ interface
def test_outputs_are_the_controller_inputs_and_the_plant_outputs() -> None:
    plant = {p.name: p for p in PLANT_OUTPUTS}
    controller = {p.name: p for p in CONTROLLER_INPUTS}
    assert tuple(p.name for p in OUTPUTS) == CHANNELS
    for p in OUTPUTS:
        assert p.unit == plant[p.name].unit == controller[p.name].unit, p.name
        assert p.depends_on == (f"{p.name}_true",)  # direct feedthrough from its own channel only
    assert tuple(p.name for p in INPUTS) == INPUT_NAMES == tuple(f"{c}_true" for c in CHANNELS)
    assert {p.name: p.start for p in INPUTS}["theta_true"] == math.pi / 2  # hover, as the controller's theta
    defaults = {p.name: p.start for p in PARAMETERS}
    assert all(defaults[f"noise_{c}"] == 0.0 and defaults[f"bias_{c}"] == 0.0 for c in CHANNELS)
    assert defaults["delay_steps"] == 0


def _awkward(n: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    y = rng.standard_normal((n, 6)) * 10.0 ** rng.integers(-300, 300, (n, 6))
    y[0, :] = [-0.0, 0.0, 5e-324, -5e-324, 1e308, -1e308]
    return y


def test_identity_by_default_to_the_bit() -> None:
    y = _awkward(500)
    assert _bits(_series(SensorSpec(), y)) == _bits(y)


# ------------------------------------------------------------------- noise
def test_noise_mean_and_standard_deviation_within_their_confidence_intervals() -> None:
    n = 20_000
    sigma = (0.02, 0.05, 0.1, 0.2, 0.01, 0.03)
    bias = (0.5, -0.2, 0.0, 1.0, -0.01, 0.0)
    truth = np.tile([1.0, -2.0, 3.0, 0.0, 1.5, 0.1], (n, 1))
    out = _series(SensorSpec(sigma=sigma, bias=bias, seed=11), truth)
    e = out - truth - np.array(bias)
    for i, s in enumerate(sigma):
        assert abs(e[:, i].mean()) < Z * s / math.sqrt(n), CHANNELS[i]
        assert abs(e[:, i].std(ddof=1) / s - 1) < Z / math.sqrt(2 * (n - 1)), CHANNELS[i]
        # white: the lag-1 correlation of independent draws has standard error 1 / sqrt(n)
        r1 = np.corrcoef(e[1:, i], e[:-1, i])[0, 1]
        assert abs(r1) < Z / math.sqrt(n), CHANNELS[i]
    c = np.corrcoef(e.T)  # channels independent
    assert np.all(np.abs(c[np.triu_indices(6, 1)]) < Z / math.sqrt(n))


def test_noise_is_drawn_once_per_step() -> None:
    model = SensorModel(SensorSpec(sigma=(0.1,) * 6, seed=1))
    a = model.output((1.0,) * 6)
    b = model.output((2.0,) * 6)  # the input set again at the same point: same noise
    assert [y - x for x, y in zip(a, b, strict=True)] == pytest.approx([1.0] * 6, abs=1e-15)
    model.step((2.0,) * 6)
    assert model.output((2.0,) * 6) != b


def test_a_channels_noise_does_not_depend_on_the_others() -> None:
    y = np.zeros((200, 6))
    alone = _series(SensorSpec(sigma=(0.1, 0, 0, 0, 0, 0), seed=4), y)
    together = _series(SensorSpec(sigma=(0.1, 0, 0.3, 0, 0.2, 0), seed=4), y)
    assert np.array_equal(alone[:, 0], together[:, 0])
    assert np.all(alone[:, 1:] == 0.0)


def test_same_seed_same_noise_different_seed_different() -> None:
    y = np.zeros((300, 6))
    spec = SensorSpec(sigma=(0.1,) * 6, seed=9)
    a, b = _series(spec, y), _series(spec, y)
    c = _series(SensorSpec(sigma=(0.1,) * 6, seed=10), y)
    assert np.array_equal(a, b)
    assert not np.any(a == c)


# -------------------------------------------------------------- bias, delay
def test_bias_is_added_exactly() -> None:
    y = np.random.default_rng(0).standard_normal((100, 6))
    bias = (0.25, -1.5, 2.0, 0.0, 0.125, -3.0)
    assert np.array_equal(_series(SensorSpec(bias=bias), y), y + np.array(bias))


@pytest.mark.parametrize("d", [1, 2, 7])
def test_delay_is_exact(d: int) -> None:
    y = np.cumsum(np.random.default_rng(1).standard_normal((60, 6)), axis=0)
    out = _series(SensorSpec(delay_steps=d), y)
    assert np.array_equal(out[d:], y[:-d])  # out(t_k) = y(t_{k-d})
    assert np.array_equal(out[:d], np.tile(y[0], (d, 1)))  # the first measurement until the line fills


def test_delay_shifts_the_noisy_measurements_unchanged() -> None:
    y = np.cumsum(np.random.default_rng(2).standard_normal((80, 6)), axis=0)
    kw = dict(sigma=(0.1, 0.2, 0.0, 0.3, 0.01, 0.05), bias=(1.0, 0, 0, 0, 0, -1.0), seed=5)
    now = _series(SensorSpec(**kw), y)  # type: ignore[arg-type]
    late = _series(SensorSpec(delay_steps=3, **kw), y)  # type: ignore[arg-type]
    assert np.array_equal(late[3:], now[:-3])


def test_invalid_specs_are_refused() -> None:
    with pytest.raises(ValueError, match="noise_vz = -1"):
        SensorSpec(sigma=(0, 0, 0, -1.0, 0, 0))
    with pytest.raises(ValueError, match="delay_steps"):
        SensorSpec(delay_steps=-1)


# ------------------------------------------------------------------- the FMU
def _params(spec: SensorSpec) -> dict:
    p: dict = {f"noise_{c}": s for c, s in zip(CHANNELS, spec.sigma, strict=True)}
    p.update({f"bias_{c}": b for c, b in zip(CHANNELS, spec.bias, strict=True)})
    p.update(delay_steps=spec.delay_steps, seed=spec.seed)
    return p


@pytest.mark.parametrize(
    "spec",
    [SensorSpec(), SensorSpec(sigma=(0.1, 0.2, 0.3, 0.4, 0.01, 0.02), bias=(1, 2, 3, 4, 5, 6), delay_steps=2, seed=3)],
    ids=["identity", "noise-bias-delay"],
)
def test_fmu_gives_the_pure_functions_values(fmu_dir: Path, tmp_path: Path, spec: SensorSpec) -> None:
    y = np.cumsum(np.random.default_rng(7).standard_normal((150, 6)), axis=0)
    inputs = {name: y[:, i] for i, name in enumerate(INPUT_NAMES)}
    got = run(fmu_dir / "Sensors.fmu", tmp_path, _params(spec), list(CHANNELS), len(y), 0.01, inputs)
    want = _series(spec, y)
    assert _bits(np.column_stack([got[c] for c in CHANNELS])) == _bits(want)


@pytest.mark.parametrize(
    ("name", "value", "needle"),
    [
        ("noise_theta", -0.1, "noise_theta = -0.1 is outside its valid range"),
        ("delay_steps", -1, "delay_steps = -1 is outside its valid range [0, 100000]"),
        ("seed", -3, "seed = -3 is outside its valid range [0, 2147483647]"),
    ],
)
def test_fmu_refuses_bad_parameters(fmu_dir: Path, tmp_path: Path, name: str, value, needle: str) -> None:
    errors = refusal(fmu_dir / "Sensors.fmu", tmp_path, {name: value})
    assert any(needle in text for text in errors), errors
