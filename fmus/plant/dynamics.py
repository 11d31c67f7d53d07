"""Longitudinal dynamics of the quad-biplane tail-sitter, eqs (42)-(47) with (51)-(53).

Pure maths, no FMI. The state is the 6-vector ``[x, z, vx, vz, theta, q]``:
position along the inertial X (forward) and Z (down) axes [m], their rates
[m/s], pitch angle theta [rad] (``pi/2`` is hover, thrust pointing up, -Z) and
pitch rate ``q = theta_dot`` [rad/s]. Altitude is ``-z``.

The equations are implemented exactly as printed in the paper:

- (44), (45): ``F_X = (T_upper + T_lower) cos(theta)``, ``F_Z = (T_upper + T_lower) sin(theta)``;
- (42): ``xdd = (F_X - L sin(gamma) - D cos(gamma)) / m``;
- (43): ``zdd = (-F_Z + m g - L cos(gamma) + D sin(gamma)) / m``;
- (46), (47): ``thetadd = (M_y - M_a) / I_y`` with ``M_y = l (T_lower - T_upper)``;
- ``L = 0.5 rho |v|^2 S C_l(alpha)``, ``D = 0.5 rho |v|^2 S C_d(alpha)``,
  ``M_a = 0.5 rho |v|^2 S l C_m(alpha)`` (text after (45) and (47)), with the
  coefficients linear in alpha, (51)-(53);
- ``alpha = atan2(zdot, xdot)`` and ``gamma = theta - alpha`` (text after (45)).

Wind (docs/design.md section 10): the paper's ``v`` is the velocity relative to the freestream, so with an
inertial wind ``(w_x, w_z)`` (Z down) the aerodynamics (alpha, gamma, L, D, M_a) use the airspeed
``[xdot - w_x, zdot - w_z]``, formed in one place (:func:`airspeed`), while the kinematics keep the
ground velocity. With no wind (the default ``w_x = w_z = 0``) every number is the still-air one to the
bit (``v - 0.0 == v``).

Two properties of the paper's ``alpha`` are kept on purpose (docs/design.md sections 1 and 13):

- at zero speed ``alpha = atan2(0, 0) = 0`` and every aerodynamic term vanishes
  (``|v|^2 = 0``). Signed zeros are normalised first (``-0.0 -> +0.0``), so
  ``alpha`` is 0 at rest whatever the sign bits, and ``atan2(0, xdot < 0) = +pi``;
- with ``xdot < 0``, ``alpha`` jumps by ``2 pi`` (between ``+pi`` and ``-pi``)
  when ``zdot`` changes sign, so ``C_l``, ``C_d``, ``C_m`` (and the forces) are
  discontinuous there. The right-hand side is then piecewise smooth: the fixed
  RK4 substep of at most ``h_max`` loses its order locally on the substep that
  straddles the jump but stays bounded (no step-size control to be fooled).
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from functools import cached_property, lru_cache
from typing import NamedTuple

import numpy as np

from ..common import native

core = native.load(__package__, "core")

#: Indices into the state vector.
X, Z, VX, VZ, THETA, Q = range(6)
STATE_NAMES = ("x", "z", "vx", "vz", "theta", "q")
#: A wind ``(w_x, w_z)`` [m/s], inertial, Z down; still air by default.
Wind = tuple[float, float]
NO_WIND: Wind = (0.0, 0.0)
_AT_REST = (0.0,) * 6


@dataclass(frozen=True)
class PlantParameters:
    """Physical and aerodynamic parameters of (42)-(53) (SI units).

    Attributes:
        m: Mass [kg], > 0.
        I_y: Principal moment of inertia about y_body [kg.m2], > 0.
        l: Distance of each propeller pair from the centre of mass [m], > 0 (47).
        rho: Air density [kg/m3], >= 0 (0 switches the aerodynamics off).
        S: Wing planform area [m2], >= 0.
        g: Gravitational acceleration [m/s2], >= 0.
        C_l0, C_la: Lift coefficient C_l(alpha) = C_l0 + C_la alpha (52).
        C_d0, C_da: Drag coefficient C_d(alpha) = C_d0 + C_da alpha (51).
        C_m0, C_ma: Moment coefficient C_m(alpha) = C_m0 + C_ma alpha (53).
    """

    m: float = 2.0
    I_y: float = 0.08
    l: float = 0.5
    rho: float = 1.225
    S: float = 0.5
    g: float = 9.81
    C_l0: float = 0.0
    C_la: float = 0.07
    C_d0: float = 0.1
    C_da: float = 0.17
    C_m0: float = 0.0
    C_ma: float = 0.01

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v):
                raise ValueError(f"plant parameter {f.name} = {v!r} is not finite")
        for name in ("m", "I_y", "l"):
            v = getattr(self, name)
            if not v > 0.0:
                raise ValueError(f"plant parameter {name} = {v!r} must be > 0")

    @cached_property
    def constants(self) -> tuple[float, ...]:
        """What :class:`.core.PlantCore` reads (:data:`.core.CONSTANTS`): (rho / 2, S, l, m, I_y, m g, C_l0, C_la,
        C_d0, C_da, C_m0, C_ma)."""
        return (
            0.5 * self.rho,
            self.S,
            self.l,
            self.m,
            self.I_y,
            self.m * self.g,
            self.C_l0,
            self.C_la,
            self.C_d0,
            self.C_da,
            self.C_m0,
            self.C_ma,
        )

    @cached_property
    def constant_bits(self) -> bytes:
        """The bytes of :attr:`constants` (a key that tells -0.0 from 0.0, which equality does not)."""
        return array("d", self.constants).tobytes()

    @classmethod
    def table1(cls) -> PlantParameters:
        """Table 1 (Sec V.A, state tracking)."""
        return cls()

    @classmethod
    def table2(cls) -> PlantParameters:
        """Table 2 (Sec V.B, output tracking): C_l0, C_m0, C_la, C_da differ from Table 1."""
        return cls(C_l0=0.005, C_m0=0.001, C_la=0.1, C_da=0.15)


class Aero(NamedTuple):
    """Aerodynamic quantities at one state (text after (45) and (47))."""

    alpha: float  #: atan2(zdot, xdot) [rad]
    gamma: float  #: theta - alpha [rad]
    L: float  #: lift 0.5 rho |v|^2 S C_l(alpha) [N]
    D: float  #: drag 0.5 rho |v|^2 S C_d(alpha) [N]
    M_a: float  #: aerodynamic moment 0.5 rho |v|^2 S l C_m(alpha) [N.m]


_AERO_ZERO = (0.0,) * len(Aero._fields)


def initial_state(
    x0: float = 0.0, z0: float = 0.0, vx0: float = 0.0, vz0: float = 0.0, theta0: float = math.pi / 2, q0: float = 0.0
) -> np.ndarray:
    """The state vector ``[x, z, vx, vz, theta, q]``; defaults: hover at rest at the origin (Sec V)."""
    return np.array([x0, z0, vx0, vz0, theta0, q0], dtype=float)


def angle_of_attack(vx: float, vz: float) -> float:
    """``alpha = atan2(zdot, xdot)`` as the paper defines it, with atan2(0, 0) = 0 and signed zeros normalised."""
    return core.angle_of_attack(float(vx), float(vz))


def airspeed(vx: float, vz: float, w_x: float, w_z: float) -> tuple[float, float]:
    """The velocity relative to the air, ``[xdot - w_x, zdot - w_z]``: the paper's v in a wind.

    docs/design.md section 10.
    """
    return vx - w_x, vz - w_z


def aero(state: np.ndarray, p: PlantParameters, wind: Wind = NO_WIND) -> Aero:
    """Angle of attack, flight-path angle, lift, drag and aerodynamic moment at ``state`` in ``wind = (w_x, w_z)``.

    ``L``, ``D`` and ``M_a`` as defined after (45) and (47), with (51)-(53), of the airspeed (:func:`airspeed`);
    :meth:`.core.PlantCore.outputs` computes them.
    """
    _, _, vx, vz, theta, _ = state.tolist() if isinstance(state, np.ndarray) else map(float, state)
    out = array("d", _AERO_ZERO)
    _aero_core(p.constant_bits).aero(vx, vz, theta, float(wind[0]), float(wind[1]), out)
    return Aero(*out)


@lru_cache(maxsize=64)
def _aero_core(constant_bits: bytes) -> core.PlantCore:
    """A core of these parameters for :func:`aero` (whose :meth:`.core.PlantCore.aero` reads only them)."""
    return core.PlantCore(array("d", constant_bits), 1e-3, False, _AT_REST, NO_WIND)


def thrust_forces(theta: float, T_upper: float, T_lower: float, l: float) -> tuple[float, float, float]:
    """``(F_X, F_Z, M_y)`` of the propellers: (44), (45), (47)."""
    T = T_upper + T_lower
    return T * math.cos(theta), T * math.sin(theta), l * (T_lower - T_upper)


FloatRhs = Callable[[float, float, float, float, float, float, float], tuple[float, float, float, float, float, float]]


def _core(
    p: PlantParameters, direct: bool, state: Sequence[float] = _AT_REST, wind: Wind = NO_WIND, h_max: float = 1e-3
) -> core.PlantCore:
    """A :class:`.core.PlantCore` of ``p`` at ``state`` in ``wind`` (the one implementation of the maths)."""
    return core.PlantCore(p.constants, h_max, direct, state, wind)


def float_rhs(
    p: PlantParameters, thrust: float | None, f_x: float, f_z: float, m_y: float, wind: Wind = NO_WIND
) -> FloatRhs:
    """(42), (43), (46) on floats, ``f(t, x, z, vx, vz, theta, q) -> (xdot, zdot, xdd, zdd, q, thetadd)``.

    With the thrust sum ``thrust`` held, F_X = thrust cos(theta) and F_Z = thrust sin(theta) follow the pitch
    ((44), (45)); with ``thrust = None`` the forces ``f_x``, ``f_z`` (F_Z > 0 up) are held as given. ``m_y``
    is the pitch moment of the thrust (47). The aerodynamics see the airspeed in the held ``wind``
    (:func:`airspeed`, docs/design.md section 10), the kinematics the ground velocity. The parameters are
    read once, into the :class:`.core.PlantCore` the function calls.
    """
    plant = _core(p, thrust is None)
    if thrust is None:
        plant.hold(f_x, f_z, m_y, wind[0], wind[1])
    else:
        plant.hold(thrust, 0.0, m_y, wind[0], wind[1])
    rhs = plant.rhs

    def f(_t: float, _x: float, _z: float, vx: float, vz: float, theta: float, q: float) -> tuple:
        return rhs(vx, vz, theta, q)

    return f


def _rhs_forces(
    vx: float,
    vz: float,
    theta: float,
    q: float,
    f_x: float,
    f_z: float,
    m_y: float,
    p: PlantParameters,
    wind: Wind = NO_WIND,
) -> tuple[float, float, float, float, float, float]:
    """(42), (43), (46) on floats for given propeller forces F_X, F_Z (F_Z > 0 up) and moment M_y, in ``wind``."""
    return float_rhs(p, None, f_x, f_z, m_y, wind)(0.0, 0.0, 0.0, vx, vz, theta, q)


def derivatives(
    state: np.ndarray, T_upper: float, T_lower: float, p: PlantParameters, wind: Wind = NO_WIND
) -> np.ndarray:
    """Time derivative ``[xdot, zdot, xdd, zdd, q, thetadd]`` of the state in ``wind``: (42), (43), (46)."""
    t_u, t_l = float(T_upper), float(T_lower)
    return np.array(float_rhs(p, t_u + t_l, 0.0, 0.0, p.l * (t_l - t_u), wind)(0.0, *(float(v) for v in state)))


def _advance(plant: core.PlantCore, inputs: list[float], h: float) -> np.ndarray:
    plant.advance(array("d", inputs), h)
    return np.array(plant.get_state()[:6])


def step(
    state: np.ndarray,
    T_upper: float,
    T_lower: float,
    p: PlantParameters,
    h: float,
    h_max: float = 1e-3,
    wind: Wind = NO_WIND,
) -> np.ndarray:
    """Advance ``state`` by ``h`` seconds with the thrusts and the wind held (zero-order hold), by RK4.

    The step is split into ``ceil(h / h_max)`` equal RK4 substeps (as
    :func:`fmus.common.integrate.rk4`): the result depends on the
    communication step only through the RK4 truncation error of substeps no
    longer than ``h_max``, and only through round-off when every ``h`` is a
    multiple of ``h_max``. :meth:`.core.PlantCore.advance` computes it.
    """
    plant = _core(p, False, np.asarray(state, dtype=float).tolist(), wind, h_max)
    return _advance(plant, [float(T_upper), float(T_lower), 0.0, 0.0, 0.0, float(wind[0]), float(wind[1])], h)


def step_forces(
    state: np.ndarray,
    F_X: float,
    F_Z: float,
    M_y: float,
    p: PlantParameters,
    h: float,
    h_max: float = 1e-3,
    wind: Wind = NO_WIND,
) -> np.ndarray:
    """Advance ``state`` by ``h`` with the forces F_X, F_Z, the moment M_y and the wind held (RK4, as :func:`step`).

    The ``direct-forces`` actuation of the ideal-actuation diagnostic: (42), (43), (46) with the
    propellers' (44), (45), (47) replaced by commanded forces, i.e. no thrust realization. Not a vehicle.
    """
    plant = _core(p, True, np.asarray(state, dtype=float).tolist(), wind, h_max)
    return _advance(plant, [0.0, 0.0, float(F_X), float(F_Z), float(M_y), float(wind[0]), float(wind[1])], h)
