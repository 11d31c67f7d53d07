"""Sec V.B (output tracking, Thms II.2, III.2): Table 2, trajectory (67), its presets and the ideal-actuation
diagnostic. docs/output-tracking.md has the measurements behind every number quoted here.

No preset found flies 0-95 s through the paper's thrust realization (62)-(64): the reproduction preset is the
best variant found (the longest flight that keeps e~^T M~ e~ < kappa^2), and it stops cleanly when the bound
is left. The mechanism (linearization at hover): on the smooth branch of (58) the x channel of the LQR
baseline closes through the pitch loop, and that loop is unstable for the printed Q_LQR, R; the dead zone of
(58) keeps hover neutral, so the vehicle hovers until the climb at t = 10 s pushes F_X out of the dead zone.
"""

from __future__ import annotations

from .scenario import Deviation, Diagnostic, Scenario

#: Table 2: the plant's true aerodynamic coefficients of the output-tracking simulations.
TABLE_2_PLANT = {
    "plant.C_l0": 0.005,
    "plant.C_la": 0.1,
    "plant.C_d0": 0.1,
    "plant.C_da": 0.15,
    "plant.C_m0": 0.001,
    "plant.C_ma": 0.01,
}

OUTPUT_TRACKING_DEVIATIONS = (
    Deviation(
        name="adaptive-sign-lyapunov",
        summary="(16) and (39) with a minus sign, as (8), (29), (40), instead of the printed plus",
        justification=(
            "DESIGN 5.3: with e~' = A~ e~ + B~ dK~^T pi, only the minus sign cancels 2 e~^T P B~ dK~^T pi in dV/dt "
            "(fmus/controller/output_laws.py); with the plus sign the cross term doubles. Reverted alone, the "
            "bound is left at 0.30 s."
        ),
        literal={"controller.output_sign": "printed"},
        value={"controller.output_sign": "lyapunov"},
    ),
    Deviation(
        name="output-y-model",
        summary="y in e_y,I is (2), C_p x_p + D_p (u + Theta^T Phi), integrated exactly, not y = [theta, x_A, z_A]",
        justification=(
            "Thm II.2/III.2 need D_p != 0 and the design model (12) has the feedthrough D_p in the e_y,I row; the "
            "physical output has none, and then the LQR baseline alone is unstable (Re lambda = +2.24 at hover). "
            "D_p (u + Theta^T Phi) = D_p B_p^+ x_p' integrates to D_p B_p^+ (x_p - x_p(t0)): no derivative. "
            "Reverted alone, the bound is left at 10.07 s (ideal actuation: also 10.07 s)."
        ),
        literal={"controller.output_y": "physical"},
        value={"controller.output_y": "model"},
    ),
    Deviation(
        name="k-g0-small",
        summary="K~_g(t0) = 0.001 K~_e instead of 0.5 K~_e",
        justification=(
            "K~_g(t0) is unspecified (nonzero, != K~_e). K~_e has entries up to 4e3 (A~_transient at -10^4); "
            "K~_e/2 is a loop far beyond what a 1 ms sampled loop can hold. Reverted alone, the bound is left at "
            "10.41 s (ideal actuation: at 0.072 s)."
        ),
        literal={"controller.K_g0_scale": 0.5},
        value={"controller.K_g0_scale": 0.001},
    ),
    Deviation(
        name="k-hat0-nominal",
        summary="K~(t0) = nominal (weight and estimated lift on Phi), not the zero gains of the text on Fig. 14",
        justification=(
            "With K~(t0) = 0 nothing holds the weight at t0: F_Z = 0 and (58) falls to atan2(0, 0) = 0, a 90 deg "
            "pitch command. The nominal gains use only what the controller knows (m, Table 2's estimates). "
            "Reverted alone, the bound is left at 1.03 s (ideal actuation: completes)."
        ),
        literal={"controller.K_hat0_scale": 0.0},
        value={"controller.K_hat0_scale": 1.0},
    ),
    Deviation(
        name="integral-trim",
        summary="e_y,I(t0) and x~_ref,I(t0) at the hover trim (baseline -K_LQR x(t0) = 0), not 0 as in (12), (13)",
        justification=(
            "The LQR of (11) acts on the absolute state: with theta(t0) = pi/2 and e_y,I(t0) = 0 it commands "
            "M_y = -11.65 N m at t0, pitching the vehicle away from hover; starting the integrator at its "
            "equilibrium (bumpless start) removes that. Reverted alone, the bound is left at 0.22 s (ideal "
            "actuation: completes)."
        ),
        literal={"controller.integral_start": "zero"},
        value={"controller.integral_start": "trim"},
    ),
)

IDEAL_ACTUATION = Diagnostic(
    name="ideal-actuation",
    summary="the commanded F_X, F_Z, M_y applied to the plant as forces, bypassing (62)-(64): not a vehicle",
    justification=(
        "Shows whether the adaptive law holds its bound over 95 s when the thrust realization and the pitch "
        "loop it needs are taken out of the loop."
    ),
    system="closed-loop-ideal",
    value={"plant.actuation": "direct-forces"},
)

OUTPUT_TRACKING = Scenario(
    name="output-tracking",
    section="V.B",
    stop_time=95.0,
    step=0.001,
    laws=("mrac-output", "mrac-pp-output"),
    base={**TABLE_2_PLANT, "reference.trajectory": "output-tracking"},
    deviations=OUTPUT_TRACKING_DEVIATIONS,
    figures="output-tracking",
    diagnostics=(IDEAL_ACTUATION,),
    limits={"plant.q": 50.0, "plant.vx": 100.0, "plant.vz": 100.0},
)
