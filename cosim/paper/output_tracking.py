"""Sec V.B (output tracking, Thms II.2, III.2): Table 2, trajectory (67), its presets and the ideal-actuation
diagnostic. docs/output-tracking.md has the measurements behind every number quoted here.

No preset found flies 0-95 s through the paper's thrust realization (62)-(64): the reproduction preset is the
best variant found (the longest flight that keeps e~^T M~ e~ < kappa^2), and it stops cleanly when the bound
is left. The mechanism (linearization at hover): on the smooth branch of (58) the x channel of the LQR
baseline closes through the pitch loop, and that loop is unstable for the printed Q_LQR, R; the dead zone of
(58) keeps hover neutral, so the vehicle hovers until the climb at t = 10 s pushes F_X out of the dead zone.
"""

from __future__ import annotations

from dataclasses import replace

from fmus.controller.extended_design import chain_weights
from fmus.controller.output_specs import OUTPUT_SPECS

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
            "docs/design.md section 5.3: with e~' = A~ e~ + B~ dK~^T pi, only the minus sign cancels "
            "2 e~^T P B~ dK~^T pi in dV/dt (fmus/controller/output_laws.py); with the plus sign the cross term "
            "doubles. Reverted alone, the "
            "bound is left at 0.392 s."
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
            "10.46 s (ideal actuation: at 0.080 s)."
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

_PAPER = {spec.name: spec.default for spec in OUTPUT_SPECS}
_Q_LQR = tuple(f"Q_LQR[{i}]" for i in range(1, 10))
_R_LQR = tuple(f"R_LQR[{i}]" for i in range(1, 4))
_Q_TILDE_TRANSIENT = tuple(f"controller.Q_tilde_transient[{i}]" for i in range(1, 10))
_Q_Y = tuple(f"controller.Q_y[{i}]" for i in range(1, 10))
#: omega of the chain design (s + omega)^n of the extended preset [1/s] (docs/output-tracking-extended.md).
CHAIN_OMEGA = 2.0
_Q_CHAIN, _R_CHAIN = chain_weights(CHAIN_OMEGA, 2.0, 0.08, 9.81)
_SHARED = {d.name: d for d in OUTPUT_TRACKING_DEVIATIONS}

#: This project's extension of Sec V.B, not a reproduction (docs/output-tracking-extended.md has the measurements):
#: the laws of Thm III.2 as printed (with the Lyapunov sign) on a design model that contains the thrust direction.
EXTENDED_DEVIATIONS = (
    replace(
        _SHARED["adaptive-sign-lyapunov"],
        justification=_SHARED["adaptive-sign-lyapunov"].justification.split(" Reverted alone")[0]
        + " Reverted alone in this preset: |q| passes 50 rad/s at 11.36 s, in the climb.",
    ),
    Deviation(
        name="design-thrust-coupled",
        summary="(11)-(13) designed on the hover linearization of (42)-(47) through (58), (62)-(64) (x'' = -g (theta - "
        "pi/2), D_p from (58)), (13) driven by the hover pitch: extension, not in the paper",
        justification=(
            "The paper's (12) treats u_outer,1 as a force along X; through (58) it only turns the thrust, and the "
            "paper's LQR closes that loop unstably at hover (+5.65 +- 9.41i). On the linearization itself, A~_ref is "
            "the loop at hover (measured: the loop's Jacobian has A~_ref's spectrum to 1e-4). Reverted alone (the "
            "paper's (12) with the rest of this preset): |q| passes 50 rad/s at 0.002 s."
        ),
        literal={"controller.design_model": "paper"},
        value={"controller.design_model": "thrust-coupled"},
    ),
    Deviation(
        name="lqr-chain-weights",
        summary=f"Q_LQR, R_LQR that put each chain of the coupled model at (s + {CHAIN_OMEGA:g})^n, not the Appendix's",
        justification=(
            "On the coupled model the Appendix's weights give a reference model that pitches 2.1 rad for the 13 m step "
            "of (67) and a spectrum from -15.7 to -0.35, so that Thm III.2's rate condition needs |K~_e| ~ 1e4. The "
            "symmetric root locus gives weights for (s + 2)^n per chain: spectrum in [-2.43, -1.64], 27 deg of pitch, "
            "27 N. Reverted alone: the bound is left at 30.07 s, at the 13 m step of x_user."
        ),
        literal={f"controller.{k}": _PAPER[k] for k in _Q_LQR + _R_LQR},
        value={f"controller.{k}": float(v) for k, v in zip(_Q_LQR + _R_LQR, (*_Q_CHAIN, *_R_CHAIN), strict=True)},
    ),
    Deviation(
        name="transient-shifted-lqr",
        summary="A~_transient = A~ - B~ K_s, K_s the LQR of A~ + 1.1 |Re lambda_min(A~_ref)| I: (36) exact, not the "
        "Appendix's matrix",
        justification=(
            "The Appendix's A~_transient is not reachable from A~_ref ((36) has no solution, residual 0.73): the "
            "least-squares K~_e is the target of (40) but not the transient model. The shifted LQR gives every "
            "eigenvalue Re < -1.1 |Re lambda_min(A~_ref)|, so (36) holds exactly and Re lambda_max(A~_transient) < "
            "Re lambda_min(A~_ref) by construction. Reverted alone (the Appendix's A~_transient on the coupled design: "
            "(36) residual 0.59, least-squares K~_e up to 2e5 reaching only Re lambda_max = 0): it completes 0-95 s "
            "with the bound held, outside Thm III.2's hypotheses, with 94 N of peak thrust (here 27 N)."
        ),
        literal={"controller.A_tilde_transient_source": "parameter"},
        value={"controller.A_tilde_transient_source": "shifted-lqr"},
    ),
    Deviation(
        name="q-transient-small",
        summary="Q~_transient = 1e-4 I_9 and Q_y = 1e-6 I_9 instead of I_9 (the rates of (39), (40) and (16))",
        justification=(
            "The rates of (39), (40) scale with P~_transient, those of (16) with P_y, and both with Q~_transient, Q_y "
            "(not fitted to this design by the paper: its Gamma~ goes with the Appendix's A~_transient, eigenvalues "
            "-138 to -10^4). With the shifted-LQR A~_transient (eigenvalues near -6) and Q~_transient = I, "
            "P~_transient "
            "B~ is up to 200 times the Appendix design's and the inner adaptation oscillates near 150 rad/s in forward "
            "flight (1e-3: bursts of M_y at 36 and 44 s, 1e-4: none). Q_y = 1e-6 I gives (16) at e~ = 0 1.7 times the "
            "rate of (39) (||P_y B~|| against ||P~_transient B~|| / kappa^2); it has no effect on MRAC-PP. Reverted "
            "alone: the bound is left at 0.04 s."
        ),
        literal={k: 1.0 for k in _Q_TILDE_TRANSIENT + _Q_Y},
        value={**{k: 1.0e-4 for k in _Q_TILDE_TRANSIENT}, **{k: 1.0e-6 for k in _Q_Y}},
    ),
)

EXTENSION_NOTE = (
    "**This project's extension of the paper, not a reproduction**: the laws of Thm III.2 as printed (with the "
    "Lyapunov sign) designed on the hover linearization of (42)-(47) through (58) and (62)-(64) instead of the "
    "decoupled model (12) of Sec IV.E, with an A~_transient that satisfies (36) exactly. "
    "docs/output-tracking-extended.md has the mechanism, the ablation and the step study."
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
    compare_step=0.001,  # docs/step-convergence.md
    laws=("mrac-output", "mrac-pp-output"),
    base={**TABLE_2_PLANT, "reference.trajectory": "output-tracking"},
    deviations=OUTPUT_TRACKING_DEVIATIONS,
    figures="output-tracking",
    diagnostics=(IDEAL_ACTUATION,),
    limits={"plant.q": 50.0, "plant.vx": 100.0, "plant.vz": 100.0},
    extensions=EXTENDED_DEVIATIONS,
    extension_note=EXTENSION_NOTE,
)
