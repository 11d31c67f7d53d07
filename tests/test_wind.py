"""Tests of the Wind FMU: the Dryden turbulence against its spectra, the 1-cosine gust's shape, and the FMU."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmi_drive import refusal, run
from scipy import integrate
from scipy.linalg import expm, solve_continuous_lyapunov
from scipy.signal import spectrogram

from fmus.common.seeded import WIND, NormalStream
from fmus.wind.dryden import (
    FT,
    H_FLOOR,
    SQRT3,
    W20_MODERATE,
    DrydenTurbulence,
    chain_step,
    low_altitude_scales,
    lower_gamma,
    psd_u,
    psd_w,
)
from fmus.wind.field import WindField, WindSpec
from fmus.wind.gust import gust_velocity, one_minus_cosine
from fmus.wind.ports import OUTPUTS, PARAMETERS, PORTS

OUT = [p.name for p in OUTPUTS]


def _chain(a: float) -> tuple[np.ndarray, np.ndarray]:
    """The forming-filter chain of dryden.py as matrices: d eta/dt = A eta + B eps (unit intensity)."""
    return np.array([[-a, 0.0], [a, -a]]), np.array([[math.sqrt(a)], [0.0]])


C_U = np.array([math.sqrt(2.0), 0.0])  # u = sigma_u C_U eta (first state only)
C_W = np.array([SQRT3, 1.0 - SQRT3])  # w = sigma_w C_W eta


def _record(scales, V: float, h: float, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    turb = DrydenTurbulence(scales, V, NormalStream(seed, WIND))
    u, w = np.empty(n), np.empty(n)
    for k in range(n):
        u[k], w[k] = turb.value()
        turb.step(h)
    return u, w


# ------------------------------------------------------------------ interface
def test_ports() -> None:
    assert OUT[:2] == ["w_x", "w_z"]
    assert not [p for p in PORTS if p.causality == "input"]
    for p in OUTPUTS:
        assert p.depends_on == (), p.name  # no inputs: functions of time and parameters
    for p in PORTS:
        assert p.description and (p.unit or p.kind == "String"), p.name
    defaults = {p.name: p.start for p in PARAMETERS}
    assert defaults["W20"] == 0.0 and defaults["gust_amplitude"] == 0.0  # off by default
    assert defaults["steady_x"] == defaults["steady_z"] == 0.0


# --------------------------------------------------- scale lengths, intensities
@pytest.mark.parametrize("h_ft", [10.0, 20.0, 100.0, 500.0, 1000.0])
def test_low_altitude_scales_are_the_mil_f_8785c_formulas(h_ft: float) -> None:
    s = low_altitude_scales(h_ft * FT, 10.0)
    k = 0.177 + 0.000823 * h_ft
    assert s.sigma_w == pytest.approx(1.0, rel=1e-15)  # 0.1 W20
    assert s.sigma_u == pytest.approx(1.0 / k**0.4, rel=1e-15)
    assert s.L_w == pytest.approx(h_ft * FT, rel=1e-15)
    assert s.L_u == pytest.approx(h_ft / k**1.2 * FT, rel=1e-15)


def test_low_altitude_model_becomes_isotropic_at_1000_ft() -> None:
    # 0.177 + 0.000823 * 1000 = 1: the low-altitude model meets the isotropic medium-altitude one
    s = low_altitude_scales(1000.0 * FT, W20_MODERATE)
    assert s.sigma_u == pytest.approx(s.sigma_w, rel=1e-12)
    assert s.L_u == pytest.approx(s.L_w, rel=1e-12)


def test_below_10_ft_the_10_ft_values_are_used() -> None:
    assert low_altitude_scales(0.0, 5.0) == low_altitude_scales(H_FLOOR, 5.0) == low_altitude_scales(2.0, 5.0)
    assert low_altitude_scales(H_FLOOR * 1.01, 5.0).L_w > H_FLOOR
    with pytest.raises(ValueError, match="altitude"):
        low_altitude_scales(305.0, 5.0)


def test_mil_hdbk_1797_w_spectrum_with_half_scale_length_is_the_same_function() -> None:
    # MIL-HDBK-1797 writes Phi_w with 2 L_w and L_w = h / 2
    sigma, L, V = 1.3, 50.0, 12.0
    om = np.geomspace(1e-3, 1e3, 200)
    x = (L / 2) * om / V
    hdbk = sigma**2 * (2 * (L / 2) / (math.pi * V)) * (1 + 12 * x**2) / (1 + 4 * x**2) ** 2
    np.testing.assert_allclose(psd_w(om, sigma, L, V), hdbk, rtol=1e-14)


# ----------------------------------------------------------- spectra, filters
@pytest.mark.parametrize("psd", [psd_u, psd_w])
def test_psd_integrates_to_the_variance(psd) -> None:
    sigma, L, V = 1.7, 23.0, 5.0
    area = integrate.quad(lambda om: float(psd(om, sigma, L, V)), 0.0, np.inf, limit=400)[0]
    assert area == pytest.approx(sigma**2, rel=1e-8)


@pytest.mark.parametrize(("psd", "c_out"), [(psd_u, C_U), (psd_w, C_W)])
def test_state_space_chain_has_the_forming_filters_spectrum(psd, c_out) -> None:
    # one-sided PSD of C eta for unit-intensity white noise: |C (i om - A)^-1 B|^2 / pi
    sigma, L, V = 2.0, 30.0, 7.0
    A, B = _chain(V / L)
    for om in np.geomspace(1e-3, 1e3, 60):
        g = sigma * c_out @ np.linalg.solve(1j * om * np.eye(2) - A, B)[:, 0]
        assert abs(g) ** 2 / math.pi == pytest.approx(float(psd(om, sigma, L, V)), rel=1e-12)


def test_stationary_covariance_of_the_chain() -> None:
    A, B = _chain(0.37)
    P = solve_continuous_lyapunov(A, -B @ B.T)
    np.testing.assert_allclose(P, [[0.5, 0.25], [0.25, 0.25]], rtol=1e-12)
    assert C_U @ P @ C_U == pytest.approx(1.0, rel=1e-14) and C_W @ P @ C_W == pytest.approx(1.0, rel=1e-14)
    s = chain_step(1.0, math.inf)  # the initial draw: Q of an infinite step is P
    G = np.array([[s.g11, 0.0], [s.g21, s.g22]])
    np.testing.assert_allclose(G @ G.T, P, rtol=1e-14)


@pytest.mark.parametrize("x", [0.0, 1e-12, 1e-6, 0.01, 0.5, 0.999, 1.0, 1.001, 3.0, 40.0, 800.0])
def test_lower_gamma(x: float) -> None:
    from scipy.special import gammainc

    for n in (1, 2, 3):
        expected = math.factorial(n - 1) * gammainc(n, x)
        assert lower_gamma(n, x) == pytest.approx(expected, rel=1e-13, abs=0.0)


@pytest.mark.parametrize("ah", [1e-6, 1e-4, 1e-2, 0.1, 0.7, 2.0, 5.0])
def test_chain_step_is_the_exact_discretization(ah: float) -> None:
    # against Van Loan's method: exp([[-A, B B^T], [0, A^T]] h)
    a, h = 3.0, ah / 3.0
    A, B = _chain(a)
    M = np.zeros((4, 4))
    M[:2, :2], M[:2, 2:], M[2:, 2:] = -A, B @ B.T, A.T
    E = expm(M * h)
    Phi, Q = E[2:, 2:].T, E[2:, 2:].T @ E[:2, 2:]
    s = chain_step(a, h)
    G = np.array([[s.g11, 0.0], [s.g21, s.g22]])
    np.testing.assert_allclose([[s.phi, 0.0], [s.c, s.phi]], Phi, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(G @ G.T, Q, rtol=1e-11, atol=1e-14 * np.abs(Q).max())


@pytest.mark.parametrize("ah", [1e-9, 1e-5, 1e-2, 1.0, 30.0, 1e3])
def test_stationary_covariance_is_kept_by_every_step(ah: float) -> None:
    # P = Phi P Phi^T + Q: every sample has the continuous variance, whatever the step
    s = chain_step(1.0, ah)
    Phi = np.array([[s.phi, 0.0], [s.c, s.phi]])
    G = np.array([[s.g11, 0.0], [s.g21, s.g22]])
    P = np.array([[0.5, 0.25], [0.25, 0.25]])
    np.testing.assert_allclose(Phi @ P @ Phi.T + G @ G.T, P, rtol=1e-14, atol=1e-16)


def test_samples_have_the_continuous_autocovariance_at_every_lag() -> None:
    # Dryden correlation functions: R_u(t) = s^2 exp(-t/T), R_w(t) = s^2 (1 - t/(2T)) exp(-t/T), T = L/V
    T, h = 0.8, 0.013
    s = chain_step(1.0 / T, h)
    Phi = np.array([[s.phi, 0.0], [s.c, s.phi]])
    P = np.array([[0.5, 0.25], [0.25, 0.25]])
    Pk = P.copy()  # E[eta_{j+k} eta_j^T] = Phi^k P
    for k in range(400):
        t = k * h
        assert C_U @ Pk @ C_U == pytest.approx(math.exp(-t / T), rel=1e-11, abs=1e-300)
        assert C_W @ Pk @ C_W == pytest.approx((1 - t / (2 * T)) * math.exp(-t / T), rel=1e-10, abs=1e-13)
        Pk = Phi @ Pk


# ------------------------------------------------------- statistics of a record
H = 0.01  # communication step of the statistical tests [s]
N = 2**18  # samples: 2621 s, 570 times the u correlation time
SCALES = low_altitude_scales(2.0, W20_MODERATE)  # the 10 ft values: L_u = 23.1 m, L_w = 3.05 m
V = 5.0  # T_u = 4.6 s, T_w = 0.61 s


def _aliased(psd, f: np.ndarray, sigma: float, L: float, tail: float, K: int = 500) -> np.ndarray:
    """PSD of the sampled continuous process: sum_k Phi(|omega + k omega_s|), the tail beyond K summed as c/omega^2."""
    om, om_s = 2 * np.pi * f, 2 * np.pi / H
    k = np.arange(-K, K + 1)[:, None]
    return psd(np.abs(om[None, :] + k * om_s), sigma, L, V).sum(0) + 2 * tail / (om_s**2 * (K + 0.5))


@pytest.fixture(scope="module")
def record() -> tuple[np.ndarray, np.ndarray]:
    return _record(SCALES, V, H, N, seed=2024)


# Bands [Hz] of the spectral comparison: the aliased PSD up to 45 Hz (Nyquist 50 Hz), the continuous one up to
# 4 Hz, where sampling aliases less than 1 % of it (asserted below). The corners are 0.035 Hz (u) and 0.26 Hz (w);
# the low bands are wide enough (a record of 2621 s) for standard errors below 15 % (0.08-0.10 seen in the lowest).
BANDS = np.array([0.02, 0.12, 0.3, 0.6, 1.2, 2.5, 4.0, 8.0, 16.0, 30.0, 45.0])
CONTINUOUS_TOP = 4.0
Z = 4.5  # confidence: 4.5 standard errors (two-sided 7e-6 per band)


@pytest.mark.parametrize("component", ["u", "w"])
def test_welch_psd_of_the_turbulence_matches_the_dryden_psd(record, component: str) -> None:
    x = record[0] if component == "u" else record[1]
    psd, sigma, L, tail_c = (
        (psd_u, SCALES.sigma_u, SCALES.L_u, 2.0) if component == "u" else (psd_w, SCALES.sigma_w, SCALES.L_w, 3.0)
    )
    nper = 8192
    # Welch's estimate (Hann, 50 % overlap) is the mean of these segments' periodograms
    f, _, seg = spectrogram(x, fs=1 / H, window="hann", nperseg=nper, noverlap=nper // 2, detrend=False)
    seg = seg / (2 * np.pi)  # one-sided density per rad/s, as the Dryden PSD
    aliased = _aliased(psd, f, sigma, L, tail_c * sigma**2 * V / (math.pi * L))
    continuous = psd(2 * np.pi * f, sigma, L, V)
    below = (f > 0) & (f <= CONTINUOUS_TOP)
    assert np.all(aliased[below] / continuous[below] - 1 < 0.01)
    for lo, hi in zip(BANDS[:-1], BANDS[1:], strict=True):
        m = (f >= lo) & (f < hi)
        for target, use in ((aliased, True), (continuous, hi <= CONTINUOUS_TOP)):
            if not use:
                continue
            ratio = seg[m].sum(0) / target[m].sum()  # per segment: band power / Dryden band power
            # standard error of the mean over overlapping Hann segments (variance inflated by 1 + 2 * 0.167)
            se = ratio.std(ddof=1) / math.sqrt(len(ratio)) * math.sqrt(1.34)
            assert se < 0.15, (lo, hi, se)  # the test has power: every band known within 15 % (one s.e.)
            bias = 0.0 if target is aliased else float((aliased[m].sum() / target[m].sum()) - 1)
            assert abs(ratio.mean() - 1.0) < Z * se + bias, (component, lo, hi, ratio.mean(), se)


def test_record_variance_is_sigma_squared_within_its_confidence_interval(record) -> None:
    # Var of the sample variance of a Gaussian process: (2 sigma^4 / N) sum_k rho_k^2 (rho from the filters)
    for x, sigma, L, c_out in (
        (record[0], SCALES.sigma_u, SCALES.L_u, C_U),
        (record[1], SCALES.sigma_w, SCALES.L_w, C_W),
    ):
        s = chain_step(V / L, H)
        Phi = np.array([[s.phi, 0.0], [s.c, s.phi]])
        Pk, rho1, rho2 = np.array([[0.5, 0.25], [0.25, 0.25]]), 0.0, 0.0
        for k in range(200_000):
            rho = c_out @ Pk @ c_out
            rho1 += rho * (1 if k == 0 else 2)
            rho2 += rho * rho * (1 if k == 0 else 2)
            if abs(rho) < 1e-12:
                break
            Pk = Phi @ Pk
        assert abs(np.mean(x * x) / sigma**2 - 1) < Z * math.sqrt(2 * rho2 / len(x))  # (2 / N) sum rho_k^2
        assert abs(np.mean(x)) / sigma < Z * math.sqrt(rho1 / len(x))  # Var(mean) = (sigma^2 / N) sum rho_k


# ---------------------------------------------------------------------- gust
def test_ramp_gust_is_the_mil_f_8785c_1_cosine_exactly() -> None:
    A, psi, t0, tm = 4.0, 0.3, 2.0, 1.5
    for t in np.linspace(0.0, 6.0, 601):
        w_x, w_z = gust_velocity(float(t), A, psi, t0, tm, "ramp")
        x = t - t0
        v = 0.0 if x < 0 else A if x > tm else A / 2 * (1 - math.cos(math.pi * x / tm))
        assert (w_x, w_z) == (v * math.cos(psi), v * math.sin(psi))
    assert one_minus_cosine(t0 + tm / 2, t0, tm, "ramp") == pytest.approx(0.5, abs=1e-15)
    assert one_minus_cosine(t0 + tm, t0, tm, "ramp") == 1.0
    assert one_minus_cosine(t0 + 100.0, t0, tm, "ramp") == 1.0  # holds


def test_pulse_gust_rises_and_falls_back_symmetrically() -> None:
    t0, tm = 1.0, 0.8
    g = [one_minus_cosine(t, t0, tm, "pulse") for t in np.linspace(0, 4, 4001)]
    assert max(g) == one_minus_cosine(t0 + tm, t0, tm, "pulse") == 1.0
    for d in np.linspace(0, tm, 50):
        assert one_minus_cosine(t0 + tm - d, t0, tm, "pulse") == pytest.approx(
            one_minus_cosine(t0 + tm + d, t0, tm, "pulse"), abs=1e-15
        )
    assert one_minus_cosine(t0 + 2 * tm + 1e-9, t0, tm, "pulse") == 0.0
    assert one_minus_cosine(t0 + 2 * tm, t0, tm, "pulse") == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("shape", ["ramp", "pulse"])
def test_gust_is_continuously_differentiable(shape: str) -> None:
    # the 1-cosine starts and ends with zero slope: one-sided difference quotients O(delta)
    t0, tm, d = 0.5, 1.0, 1e-6
    for corner in (t0, t0 + tm) if shape == "ramp" else (t0, t0 + 2 * tm):
        g = one_minus_cosine(corner, t0, tm, shape)
        for side in (-d, d):
            assert abs(one_minus_cosine(corner + side, t0, tm, shape) - g) / d < 1e-5


def test_gust_direction() -> None:
    assert gust_velocity(10.0, 3.0, math.pi / 2, 0.0, 1.0)[1] == 3.0  # pi/2 blows down (+Z)
    assert gust_velocity(10.0, 3.0, -math.pi / 2, 0.0, 1.0)[1] == -3.0  # updraft
    assert gust_velocity(10.0, 3.0, 0.0, 0.0, 1.0) == (3.0, 0.0)


# ------------------------------------------------------------------ the field
def _spec(**kw) -> WindSpec:
    base = dict(
        steady_x=2.0,
        steady_z=-0.5,
        gust_amplitude=3.0,
        gust_direction=0.4,
        gust_start=0.5,
        gust_duration=0.7,
        gust_shape="pulse",
        W20=W20_MODERATE,
        altitude=10.0,
        V=8.0,
        seed=7,
    )
    base.update(kw)
    return WindSpec(**base)  # type: ignore[arg-type]


def _times(n: int, h: float) -> list[float]:
    """The communication points as the FMU sees them: t_0 = 0, t_{k+1} = t_k + h with t_k = k h from the master."""
    return [0.0] + [(k - 1) * h + h for k in range(1, n)]


def _pure(spec: WindSpec, n: int, h: float) -> dict[str, np.ndarray]:
    field = WindField(spec)
    rows = []
    for t in _times(n, h):
        s = field.sample(t)
        rows.append((s.w_x, s.w_z, s.u_g, s.w_g))
        field.step(h)
    a = np.array(rows)
    return {"w_x": a[:, 0], "w_z": a[:, 1], "u_g": a[:, 2], "w_g": a[:, 3]}


def test_same_seed_same_series_different_seed_different() -> None:
    a, b, c = _pure(_spec(), 500, 0.01), _pure(_spec(), 500, 0.01), _pure(_spec(seed=8), 500, 0.01)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not np.any(a["u_g"] == c["u_g"]) and not np.any(a["w_g"] == c["w_g"])


def test_turbulence_depends_only_on_seed_and_step() -> None:
    a = _pure(_spec(), 300, 0.01)
    b = _pure(_spec(steady_x=-7.0, gust_amplitude=0.0, gust_start=3.0), 300, 0.01)
    assert np.array_equal(a["u_g"], b["u_g"]) and np.array_equal(a["w_g"], b["w_g"])
    assert np.array_equal(
        a["w_x"],
        2.0 + np.array([gust_velocity(t, 3.0, 0.4, 0.5, 0.7, "pulse")[0] for t in _times(300, 0.01)]) + a["u_g"],
    )


def test_the_first_normal_numbers_of_a_seed_are_fixed() -> None:
    # The reproducibility contract "same seed, same gusts on any host" rests on PCG64, SeedSequence and
    # numpy's ziggurat normals; these are the numbers numpy 2.4 draws here. If this fails on a host or a
    # numpy version, every turbulence and noise record there differs from the ones made here.
    assert NormalStream(0, WIND).take(3) == [-0.12701648629901663, -0.9208161404997431, 0.11425775437239227]


def test_normal_stream_does_not_depend_on_how_it_is_consumed() -> None:
    one = NormalStream(5, WIND)
    many = [x for _ in range(3000) for x in one.take(1)]
    assert many == NormalStream(5, WIND).take(3000)
    chunks = NormalStream(5, WIND)
    assert [x for n in (7, 1500, 1, 1492) for x in chunks.take(n)] == many
    assert NormalStream(5, WIND).take(10) != NormalStream(5, 0x53454E53).take(10)  # streams differ


def test_no_turbulence_draws_nothing_and_is_zero() -> None:
    field = WindField(WindSpec())
    assert field.turbulence is None
    for _ in range(10):
        s = field.sample(0.3)
        assert (s.w_x, s.w_z, s.u_g, s.w_g) == (0.0, 0.0, 0.0, 0.0)
        field.step(0.01)


def test_airspeed_floor() -> None:
    assert _spec(V=0.0, V_min=1.5).V_turb == 1.5 and _spec(V=4.0, V_min=1.5).V_turb == 4.0
    a, b = _pure(_spec(V=0.0, V_min=1.5), 100, 0.01), _pure(_spec(V=1.5, V_min=1.0), 100, 0.01)
    assert np.array_equal(a["w_g"], b["w_g"])


# ------------------------------------------------------------------- the FMU
def test_fmu_gives_the_pure_functions_values(fmu_dir: Path, tmp_path: Path) -> None:
    spec = _spec()
    params = {f: getattr(spec, f) for f in WindSpec.__dataclass_fields__}
    got = run(fmu_dir / "Wind.fmu", tmp_path, params, OUT, 400, 0.01)
    want = _pure(spec, 400, 0.01)
    for name in want:
        assert np.array_equal(got[name], want[name]), name
    scales = low_altitude_scales(spec.altitude, spec.W20)
    assert np.all(got["sigma_u"] == scales.sigma_u) and np.all(got["L_w"] == scales.L_w)


def test_fmu_default_is_no_wind(fmu_dir: Path, tmp_path: Path) -> None:
    got = run(fmu_dir / "Wind.fmu", tmp_path, {}, ["w_x", "w_z"], 50, 0.01)
    assert np.all(got["w_x"] == 0.0) and np.all(got["w_z"] == 0.0)


@pytest.mark.parametrize(
    ("name", "value", "needle"),
    [
        ("W20", -1.0, "W20 = -1.0 is outside its valid range"),
        ("altitude", 400.0, "altitude = 400.0 is outside its valid range"),
        ("V_min", 0.0, "V_min = 0.0 is outside its valid range"),
        ("gust_duration", 0.0, "gust_duration = 0.0 is outside its valid range"),
        ("gust_shape", "square", "gust_shape = 'square' is not one of"),
        ("seed", -3, "seed = -3 is outside its valid range"),
    ],
)
def test_fmu_refuses_bad_parameters(fmu_dir: Path, tmp_path: Path, name: str, value, needle: str) -> None:
    errors = refusal(fmu_dir / "Wind.fmu", tmp_path, {name: value})
    assert any(needle in text for text in errors), errors
