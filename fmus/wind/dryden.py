"""Dryden continuous turbulence, low-altitude model of MIL-F-8785C (1980) sec. 3.7. Pure maths, no FMI.

Longitudinal (u, horizontal) and vertical (w) components only: the vehicle's model is longitudinal.

Low-altitude intensities and scale lengths (MIL-F-8785C sec. 3.7, as restated by MIL-HDBK-1797,
altitude ``h`` above ground in ft, ``W20`` the mean wind speed at 20 ft)::

    L_w = h                         sigma_w = 0.1 W20
    L_u = h / (0.177 + 0.000823 h)^1.2     sigma_u = sigma_w / (0.177 + 0.000823 h)^0.4

for h below 1000 ft (at 1000 ft, ``0.177 + 0.000823 h = 1`` and the model is isotropic). As h -> 0 the
scale ``L_w = h`` vanishes; below 10 ft the values at 10 ft are used (:data:`H_FLOOR`): a floor chosen
here, as common implementations do, not a statement of the standard.
MIL-HDBK-1797 writes the w spectrum with 2 L_w and L_w = h/2: the same function of frequency.

Spectra (one-sided in the temporal frequency omega [rad/s], flown through at airspeed V,
Taylor's frozen field: Omega = omega / V; integral over [0, inf) = sigma^2)::

    Phi_u(omega) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u omega / V)^2)
    Phi_w(omega) = sigma_w^2 (L_w / (pi V)) (1 + 3 (L_w omega / V)^2) / (1 + (L_w omega / V)^2)^2

Forming filters (MIL-HDBK-1797), driven by white noise of one-sided PSD 1 (intensity pi)::

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + T_u s)
    H_w(s) = sigma_w sqrt(L_w / (pi V)) (1 + sqrt(3) T_w s) / (1 + T_w s)^2,      T = L / V

State-space form used here, with ``a = 1/T`` and unit-intensity white noise ``eps``
(``E[eps(t) eps(s)] = delta(t - s)``); the states have the stationary covariance ``P``::

    d eta1 / dt = -a eta1 + sqrt(a) eps          P = [[1/2, 1/4],
    d eta2 / dt =  a eta1 - a eta2                    [1/4, 1/4]]

    u = sigma_u sqrt(2) eta1                                  (the chain's first state, a = V / L_u)
    w = sigma_w (sqrt(3) eta1 + (1 - sqrt(3)) eta2)           (both states, a = V / L_w)

(``(1 + sqrt(3) T s) / (1 + T s)^2 = sqrt(3) / (1 + T s) + (1 - sqrt(3)) / (1 + T s)^2``.)
Exact discretization over a step ``h`` (:func:`chain_step`): ``eta_{k+1} = Phi eta_k + G n_k`` with
``n_k`` independent standard normals, ``Phi = exp(A h)`` and ``G G^T = Q = int_0^h exp(A s) B B^T exp(A^T s) ds``::

    Phi = exp(-a h) [[1, 0], [a h, 1]]
    Q   = [[g1(x) / 2, g2(x) / 4], [g2(x) / 4, g3(x) / 8]],    x = 2 a h,
    g_n(x) = int_0^x t^(n-1) exp(-t) dt    (the lower incomplete gamma function; g_n(inf) = (n-1)!)

so ``P = Phi P Phi^T + Q`` holds exactly: the samples ``u(t_k), w(t_k)`` are those of the continuous
stationary process, with variance sigma^2 at every step and the continuous autocovariance at every lag
(their PSD is the continuous one aliased at the sampling rate). The initial state is drawn from ``P``
(``Q`` at ``h = inf``): the record is stationary from its first sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..common.seeded import NormalStream

FT = 0.3048  #: m per ft
H_FLOOR = 10.0 * FT  #: altitude floor of the scales [m] (10 ft): lower altitudes use the 10 ft values
H_CEILING = 1000.0 * FT  #: highest altitude of the low-altitude model [m] (1000 ft)
SQRT3 = math.sqrt(3.0)

#: W20 of MIL-F-8785C sec. 3.7 [m/s]: light, moderate, severe turbulence (15, 30, 45 kt).
KNOT = 1852.0 / 3600.0
W20_LIGHT, W20_MODERATE, W20_SEVERE = 15.0 * KNOT, 30.0 * KNOT, 45.0 * KNOT


@dataclass(frozen=True)
class DrydenScales:
    """RMS intensities [m/s] and scale lengths [m] of the u and w turbulence components."""

    sigma_u: float
    sigma_w: float
    L_u: float
    L_w: float


def low_altitude_scales(altitude: float, W20: float) -> DrydenScales:
    """Low-altitude intensities and scale lengths (MIL-F-8785C sec. 3.7) at ``altitude`` [m].

    Args:
        altitude: Height above ground [m], in [0, 304.8]; below 3.048 m (10 ft) the 10 ft values are used.
        W20: Mean wind speed at 20 ft [m/s], >= 0 (light 7.7, moderate 15.4, severe 23.2).
    """
    if not 0.0 <= altitude <= H_CEILING:
        raise ValueError(f"altitude = {altitude!r} is outside the low-altitude model's range [0, {H_CEILING:g}] m")
    if not W20 >= 0.0:
        raise ValueError(f"W20 = {W20!r} must be >= 0")
    h_ft = max(altitude, H_FLOOR) / FT
    f = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * W20
    return DrydenScales(sigma_u=sigma_w / f**0.4, sigma_w=sigma_w, L_u=h_ft / f**1.2 * FT, L_w=h_ft * FT)


def psd_u(omega: np.ndarray | float, sigma: float, L: float, V: float) -> np.ndarray:
    """One-sided Dryden PSD of u [(m/s)^2 / (rad/s)] at ``omega`` [rad/s] (MIL-F-8785C sec. 3.7)."""
    x = L * np.asarray(omega, dtype=float) / V
    return sigma**2 * (2.0 * L / (math.pi * V)) / (1.0 + x**2)


def psd_w(omega: np.ndarray | float, sigma: float, L: float, V: float) -> np.ndarray:
    """One-sided Dryden PSD of w [(m/s)^2 / (rad/s)] at ``omega`` [rad/s] (MIL-F-8785C sec. 3.7)."""
    x2 = (L * np.asarray(omega, dtype=float) / V) ** 2
    return sigma**2 * (L / (math.pi * V)) * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2


def lower_gamma(n: int, x: float) -> float:
    """``g_n(x) = int_0^x t^(n-1) exp(-t) dt`` for n = 1, 2, 3, accurate to rounding for every x >= 0.

    Small x by the series ``exp(-x) (n-1)! sum_{k >= n} x^k / k!`` (the direct form
    ``(n-1)! (1 - exp(-x) sum_{k < n} x^k / k!)`` cancels there); ``g_n(inf) = (n-1)!``.
    """
    fact = math.factorial(n - 1)
    if x < 1.0:
        term = x**n / math.factorial(n)
        total, k = 0.0, n
        while term > 1e-17 * total:
            total += term
            k += 1
            term *= x / k
        return fact * math.exp(-x) * total
    if x > 1000.0:  # exp(-x) x^(n-1) underflows: g_n(x) = (n-1)! in double precision (and x^k would overflow)
        return float(fact)
    head = sum(x**k / math.factorial(k) for k in range(n))
    return fact * (1.0 - math.exp(-x) * head)


@dataclass(frozen=True)
class ChainStep:
    """Exact discretization of the two-state chain over one step: ``eta' = Phi eta + G n``.

    ``Phi = [[phi, 0], [c, phi]]``, ``G = [[g11, 0], [g21, g22]]`` (lower Cholesky factor of Q).
    """

    phi: float
    c: float
    g11: float
    g21: float
    g22: float


def chain_step(a: float, h: float) -> ChainStep:
    """Exact discretization of the forming-filter chain of pole ``-a`` [1/s] over a step ``h`` [s] (``inf``: P)."""
    x = 2.0 * a * h
    phi = math.exp(-a * h)
    c = a * h * phi if math.isfinite(h) else 0.0
    q11 = 0.5 * lower_gamma(1, x)
    q12 = 0.25 * lower_gamma(2, x)
    q22 = 0.125 * lower_gamma(3, x)
    g11 = math.sqrt(q11)
    g21 = q12 / g11 if g11 > 0.0 else 0.0
    g22 = math.sqrt(max(q22 - g21 * g21, 0.0))
    return ChainStep(phi, c, g11, g21, g22)


class DrydenTurbulence:
    """Samples ``(u, w)`` [m/s] of Dryden turbulence at the communication points ``t_k``, exactly.

    ``value()`` is the sample at the current ``t_k``; ``step(h)`` moves to ``t_k + h``. Each sample
    takes three numbers of ``noise`` (u, then the two w states), the initial state three more.
    """

    def __init__(self, scales: DrydenScales, V: float, noise: NormalStream) -> None:
        if not V > 0.0:
            raise ValueError(f"airspeed V = {V!r} must be > 0")
        self.scales = scales
        self.a_u = V / scales.L_u
        self.a_w = V / scales.L_w
        self.noise = noise
        self._steps: dict[float, tuple[ChainStep, ChainStep]] = {}
        stationary = chain_step(1.0, math.inf)
        n = noise.take(3)
        self.eta_u = stationary.g11 * n[0]
        self.eta_w1 = stationary.g11 * n[1]
        self.eta_w2 = stationary.g21 * n[1] + stationary.g22 * n[2]

    def value(self) -> tuple[float, float]:
        """``(u, w)`` at the current sample [m/s]."""
        s = self.scales
        return (
            s.sigma_u * math.sqrt(2.0) * self.eta_u,
            s.sigma_w * (SQRT3 * self.eta_w1 + (1.0 - SQRT3) * self.eta_w2),
        )

    def step(self, h: float) -> None:
        """Advance the filters' states by ``h`` [s] (exact discretization, cached per step length)."""
        steps = self._steps.get(h)
        if steps is None:
            steps = self._steps[h] = (chain_step(self.a_u, h), chain_step(self.a_w, h))
        su, sw = steps
        n = self.noise.take(3)
        self.eta_u = su.phi * self.eta_u + su.g11 * n[0]
        w1 = self.eta_w1
        self.eta_w1 = sw.phi * w1 + sw.g11 * n[1]
        self.eta_w2 = sw.c * w1 + sw.phi * self.eta_w2 + sw.g21 * n[1] + sw.g22 * n[2]
