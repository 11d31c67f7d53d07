"""Thrust realization of the quad-biplane, eqs (62)-(64) of Sec IV.F. Pure maths, no FMI.

Given the thrust force ``F = (F_X, F_Z)`` requested by the outer loop ((55), (56)),
the moment of the thrust force ``M_y`` requested by the inner loop (60), the
command pitch angle ``theta_cmd`` (58) and the measured pitch ``theta``, the
allocator returns the thrusts of the upper and lower propeller pairs.

With the attitude error ``e = theta_cmd - theta``:

(62) total thrust, with ``|F| = sqrt(F_X^2 + F_Z^2)`` (:func:`.core.norm`)::

    T_hat = |F| / cos(e)     if |e| <  theta_max and F_Z >= 0      (case 1 of (62))
          = |F_X| / cos(e)   if |e| <  theta_max and F_Z <  0      (case 2)
          = |F|              otherwise, i.e. |e| >= theta_max       (case 3)

Since ``0 <= theta_max < pi/2``, ``cos(e) > 0`` whenever it divides, so ``T_hat >= 0``.

(63)/(64) thrusts::

    case  condition                                   T_upper              T_lower
    1     T_hat <  M_y/l  and M_y > 0                 0                    M_y/l
    2     T_hat < -M_y/l  and M_y < 0                 -M_y/l               0
    3     T_hat >= |M_y|/l and |e| <= theta_max       T_hat/2 - M_y/(2l)   T_hat/2 + M_y/(2l)
    4     T_hat >= |M_y|/l and e >  theta_max         0                    |M_y|/l
    5     T_hat >= |M_y|/l and e < -theta_max         |M_y|/l              0

The cases are exclusive and complete because ``T_hat >= 0``: either
``T_hat < |M_y|/l`` -- then ``|M_y| > T_hat l >= 0``, so ``M_y != 0`` and its
sign picks exactly one of cases 1 (``M_y > 0``: ``|M_y| = M_y``) and 2
(``M_y < 0``: ``|M_y| = -M_y``) -- or ``T_hat >= |M_y|/l``, and then ``e`` lies in
exactly one of ``[-theta_max, theta_max]`` (3), ``(theta_max, inf)`` (4) and
``(-inf, -theta_max)`` (5). Note the asymmetry of the printed conditions:
(62) uses the strict ``|e| < theta_max``, (63)/(64) case 3 the non-strict
``|e| <= theta_max``; at ``|e| = theta_max`` exactly, case 3 of (63)/(64)
applies with ``T_hat = |F|`` from the "otherwise" branch of (62).

Consequences of the literal equations (tested):

- thrusts are never negative; in cases 1-3 the moment is realised exactly,
  ``l (T_lower - T_upper) = M_y``; in case 3 the total thrust is ``T_hat``;
- cases 1 and 2 realise ``|M_y|/l`` of total thrust instead of ``T_hat``;
- cases 4 and 5 realise ``l (T_lower - T_upper) = +|M_y|`` (4) or ``-|M_y|`` (5),
  i.e. the magnitude of ``M_y`` with the sign of the attitude error, and only
  ``|M_y|/l`` of total thrust, although the text after (64) says that the
  required thrust force is still realised (docs/design.md section 5.12).

The option ``large_error_thrust = "full"`` is the reading of that text: in
cases 4 and 5 the total thrust ``T_hat`` is kept and the moment ``|M_y|`` is
added with the sign of the error (``T_hat >= |M_y|/l`` there, so both thrusts
stay non-negative)::

    case 4: T_upper = T_hat/2 - |M_y|/(2l),  T_lower = T_hat/2 + |M_y|/(2l)
    case 5: T_upper = T_hat/2 + |M_y|/(2l),  T_lower = T_hat/2 - |M_y|/(2l)
"""

from __future__ import annotations

from ..common import native

core = native.load(__package__, "core")

#: Allowed values of ``large_error_thrust``.
MOMENT_ONLY = "moment-only"
FULL = "full"
LARGE_ERROR_THRUST = (MOMENT_ONLY, FULL)


def _full(large_error_thrust: str) -> bool:
    """True for ``"full"``; ValueError for a value that is not one of :data:`LARGE_ERROR_THRUST`."""
    if large_error_thrust not in LARGE_ERROR_THRUST:
        raise ValueError(f"large_error_thrust = {large_error_thrust!r} is not one of {LARGE_ERROR_THRUST}")
    return large_error_thrust == FULL


def allocator(l: float, theta_max: float, large_error_thrust: str = MOMENT_ONLY) -> core.AllocatorCore:  # noqa: E741
    """The :class:`.core.AllocatorCore` of these parameters (ValueError for an unknown ``large_error_thrust``)."""
    return core.AllocatorCore(l, theta_max, _full(large_error_thrust))


def thrust_hat(F_X: float, F_Z: float, theta_cmd: float, theta: float, theta_max: float) -> tuple[float, int]:
    """Total thrust ``T_hat`` of (62) and the case of (62) that applied (1, 2 or 3).

    Args:
        F_X, F_Z: Requested thrust force along inertial X and Z [N] ((55), (56); F_Z > 0 pushes up).
        theta_cmd: Command pitch angle (58) [rad].
        theta: Pitch angle [rad].
        theta_max: Largest attitude error for which the thrust is scaled up by 1/cos(e) [rad], in [0, pi/2).
    """
    c = core.AllocatorCore(1.0, theta_max, False)
    case = c.thrust_hat(F_X, F_Z, theta_cmd, theta)
    return c.t_hat, case


def split_thrust(
    T_hat: float, M_y: float, err: float, l: float, theta_max: float, large_error_thrust: str = MOMENT_ONLY
) -> tuple[float, float, int]:
    """``(T_upper, T_lower, case)`` of (63), (64) for a total thrust ``T_hat >= 0``, moment ``M_y`` and error ``err``.

    ``case`` (1..5) is the row of (63)/(64) that applied; see the module docstring.
    """
    c = allocator(l, theta_max, large_error_thrust)
    case = c.split(T_hat, M_y, err)
    return c.t_upper, c.t_lower, case


def allocate(
    F_X: float,
    F_Z: float,
    M_y: float,
    theta_cmd: float,
    theta: float,
    l: float,
    theta_max: float,
    large_error_thrust: str = MOMENT_ONLY,
) -> tuple[float, float, float, int]:
    """Thrust realization (62)-(64): ``(T_upper, T_lower, T_hat, case)``.

    ``case`` (1..5) is the row of (63)/(64) that applied. Non-finite inputs give
    NaN thrusts and case 0 (no row of (63)/(64) is decidable). :meth:`.core.AllocatorCore.allocate`
    computes it.

    Args:
        F_X, F_Z: Requested thrust force along inertial X and Z [N] (F_Z > 0 pushes up, (43)).
        M_y: Requested moment of the thrust force (60) [N.m].
        theta_cmd: Command pitch angle (58) [rad].
        theta: Pitch angle [rad].
        l: Arm of each propeller pair [m], > 0.
        theta_max: Attitude error threshold [rad], in [0, pi/2).
        large_error_thrust: ``"moment-only"`` (literal (63)/(64)) or ``"full"`` (see module docstring).
    """
    c = allocator(l, theta_max, large_error_thrust)
    case = c.allocate(F_X, F_Z, M_y, theta_cmd, theta)
    return c.t_upper, c.t_lower, c.t_hat, case
