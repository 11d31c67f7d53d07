"""Command pitch angle (58): the direction of the thrust, with dead zones eps_X, eps_Z around hover.

With dZ = F_Z - m g the five branches of (58), as printed, are

1. |F_X| > eps_X and dZ > eps_Z:        atan2(F_Z, F_X)
2. |F_X| > eps_X and dZ <= -eps_Z:      atan2(|F_Z|, F_X)
3. F_X <= -eps_X and |dZ| <= eps_Z:     atan2(|F_Z|, F_X)
4. |F_X| <= eps_X and |dZ| > eps_Z:     atan2(|F_Z|, F_X)
5. |F_X| <= eps_X and |dZ| <= eps_Z:    pi/2

(58) covers no branch for F_X > eps_X and -eps_Z < dZ <= eps_Z. Every covered non-hover branch gives
atan2(|F_Z|, F_X) (in branch 1 F_Z > m g > 0, so |F_Z| = F_Z), so the uncovered case (branch 0 here) uses
atan2(|F_Z|, F_X) too (docs/design.md section 5.6). Branches 2 and 3 overlap at dZ = -eps_Z with the same value.

A signed zero F_X = -0.0 would turn atan2(0, -0.0) into pi; F_X + 0.0 normalizes it to +0.0, so the
vehicle at rest with no thrust (F_X = F_Z = 0, branch 4) gets atan2(0, 0) = 0 whatever the sign of the zero.

The branch and its angle are the state-tracking core's (:func:`.core.command_pitch_branch`,
:func:`.core.pitch_of_branch`: one definition, compiled with the step when it can be); the output-tracking core
restates them (a hot module imports nothing), and tests/test_native_controller.py checks that both agree.
"""

from __future__ import annotations

from .hot import core

#: Branch number of (58) used when no printed branch applies (F_X > eps_X and |F_Z - m g| <= eps_Z).
UNCOVERED = 0

command_pitch_branch = core.command_pitch_branch
pitch_of_branch = core.pitch_of_branch


def command_pitch(F_X: float, F_Z: float, weight: float, eps_X: float, eps_Z: float) -> float:
    """Command pitch angle theta_cmd (58) [rad] from the thrust components F_X, F_Z [N] and weight = m g [N]."""
    return pitch_of_branch(command_pitch_branch(F_X, F_Z, weight, eps_X, eps_Z), F_X, F_Z)
