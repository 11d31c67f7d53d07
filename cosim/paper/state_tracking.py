"""Sec V.A (state tracking, Thms II.1, III.1): trajectory (65), Table 1, and its reproduction preset.

The scenario runs the default closed loop (reference, controller, allocator,
plant) with the paper's parameters, which are the FMUs' defaults. Its
``literal`` preset is the paper read literally (every reading of docs/design.md
section 5 at its literal value). Its ``reproduction`` preset applies a list of
named :class:`Deviation`; each one says what it changes, why, and holds the
parameter values of both readings, so that any one of them can be reverted
alone (``--without NAME``) to show what it is needed for. Its ``payload`` preset is this project's extension
for a vehicle whose mass and inertia are not known (issue #25, docs/payload.md), not the paper.
"""

from __future__ import annotations

from .scenario import Deviation, Scenario

_Q = tuple(f"controller.Q[{i}]" for i in range(1, 7))
_Q_TRANSIENT = tuple(f"controller.Q_transient[{i}]" for i in range(1, 7))

#: Sec V.A: the fewest deviations found under which the paper's whole architecture (plant, baseline,
#: (58), the laws, allocation (62)-(64)) flies 0-50 s with MRAC-PP inside its bound. Each was shown
#: necessary by reverting it alone (docs/state-tracking.md has the measurements).
STATE_TRACKING_DEVIATIONS = (
    Deviation(
        name="k-hat0-nominal",
        summary="adaptive gains start at their nominal values (matching gains and the estimated Theta), not 0",
        justification=(
            "Sec V.A gives no K_hat(t0) (docs/design.md section 5.8). With K_hat(t0) = 0 nothing holds the weight "
            "at t0 and (58) falls to atan2(0, 0) = 0: the vehicle sags 2.4 m below its start before it climbs. "
            "The nominal gains use only what the controller knows (m, I_y, Table 1's estimated coefficients)."
        ),
        literal={"controller.K_hat0_scale": 0.0},
        value={"controller.K_hat0_scale": 1.0},
    ),
    Deviation(
        name="k-g0-small",
        summary="K_g(t0) = 0.001 K_e instead of 0.5 K_e",
        justification=(
            "K_g(t0) is unspecified (only nonzero and != K_e are required). K_e,outer = -1994 I, so K_e/2 is a "
            "1000 N/m position loop far faster than the pitch loop that must point the thrust (A_ref,inner: "
            "5 rad/s); the thrust cut of (63)/(64) cases 4/5 then tumbles the vehicle."
        ),
        literal={"controller.K_g0_scale": 0.5},
        value={"controller.K_g0_scale": 0.001},
    ),
    Deviation(
        name="q-transient-small",
        summary="Q = Q_transient = 0.01 I instead of I (equivalently, Gamma / 100 in the PP laws)",
        justification=(
            "Q and Q_transient are not given (docs/design.md section 5.8); the rate of (29)/(30) scales with "
            "P_transient. "
            "pi_outer carries x (up to 110 m) and r = K_P x_user, so with I the outer gains grow with x^2 along "
            "the flight until the barrier is reached. Q has no effect on MRAC-PP; it is set for classical MRAC."
        ),
        literal={k: 1.0 for k in _Q + _Q_TRANSIENT},
        value={k: 0.01 for k in _Q + _Q_TRANSIENT},
    ),
    Deviation(
        name="reference-c1",
        summary="(65) read as a continuously differentiable trajectory (continuous, corners blended)",
        justification=(
            "Sec IV.B requires x_user, z_user continuously differentiable; (65) as printed jumps by 12.25 m at "
            "2.5 s. The reading: x ramps 0 -> 110 m at 4.9 m/s as the repeated branches suggest, every corner "
            "blended by a parabola (x over 2.5 s, z over 1 s). A velocity step is a force step for the outer "
            "loop, which the pitch loop cannot follow."
        ),
        literal={"reference.trajectory": "state-tracking"},
        value={"reference.trajectory": "state-tracking-c1"},
    ),
)

#: This project's extension for a payload (issue #25, docs/payload.md): the reproduction preset plus a faster inner
#: reference model, under which MRAC-PP keeps its bound for true m in [0.8, 1.2] x 2 kg and I_y in [0.8, 1.2] x 0.08.
PAYLOAD_EXTENSIONS = (
    *STATE_TRACKING_DEVIATIONS,
    Deviation(
        name="inner-reference-6",
        summary="A_ref,inner at 6 rad/s instead of 5 (K_P,inner = 36, K_D,inner = 4.8: its damping ratio 0.4 kept)",
        justification=(
            "The outer loop acts by pitching, so its gain reaches the vehicle as m / m_true: a lighter vehicle "
            "moves the outer loop up towards the 5 rad/s pitch loop and the pitch-position mode loses its damping "
            "(hover, nominal gains: 0.141 at the nominal vehicle, 0.028 at 0.8 m, -0.042 at 0.8 m with 1.2 I_y; "
            "fmus/controller/payload.py). 6 rad/s moves the loops apart; LMI (22) with the Appendix's M holds for "
            "K_D,inner >= 4.52 at K_P,inner = 36 (7 rad/s would need a damping ratio above 1). Reverted alone, the "
            "0.8 m vehicle leaves its bound at 26.5 s (1.2 I_y) and 29.9 s (0.8 I_y), 1 ms."
        ),
        literal={"controller.K_P_inner": 25.0, "controller.K_D_inner": 4.0},
        value={"controller.K_P_inner": 36.0, "controller.K_D_inner": 4.8},
    ),
)

PAYLOAD_NOTE = (
    "**This project's extension of the paper, not a reproduction**: the reproduction preset with the inner "
    "reference model A_ref,inner at 6 rad/s (damping ratio 0.4 as the Appendix's), for a vehicle whose true mass "
    "and inertia differ from the controller's m = 2 kg, I_y = 0.08 kg.m2. docs/payload.md has the mechanism, the "
    "corners of m, I_y in [0.8, 1.2] and the variants."
)

STATE_TRACKING = Scenario(
    name="state-tracking",
    section="V.A",
    stop_time=50.0,
    step=0.005,  # the reproduction preset holds its bound up to 0.02 s and fails at 0.04 s: 4x margin
    compare_step=0.001,  # docs/step-convergence.md
    laws=("mrac", "mrac-pp"),
    base={},
    deviations=STATE_TRACKING_DEVIATIONS,
    extensions=PAYLOAD_EXTENSIONS,
    extension_note=PAYLOAD_NOTE,
    extension_name="payload",
)
