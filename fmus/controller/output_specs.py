"""Parameters of the output-tracking laws (Thms II.2, III.2): Table 2 and the Appendix "Output Tracking
Simulation Parameters", with the paper's values as defaults.

Augmented state x = [e_y,I; x_p] in R^9 (12): e_y,I = integral of y - y_cmd for y = [theta, x_A, z_A],
then x_p = [theta, thetadot, x_A, z_A, xdot_A, zdot_A]. The regressor pi_tracking (15) has m + N = 3 + 7 = 10
entries (docs/design.md section 2), hence the 10 diagonal entries of Gamma~.

Gamma~_g is printed as diag(10^-5, 5^-4, 5^-4, 5, 0.5, 5, 8, 0.5, 0.5) 10^5; 5^-4 is read as printed
(5^-4 10^5 = 160), not as 5 10^-4.
"""

from __future__ import annotations

import math

import numpy as np

from .specs import (
    AUGMENTED_UNITS,
    CONTROL_UNITS,
    OUTPUT_UNITS,
    Spec,
    choice_specs,
    derived_unit,
    diagonal_weight_units,
    matrix_specs,
    system_matrix_unit,
    vector_specs,
    weight_unit,
)

_CHOICE_TEXT = {
    "output_sign": "sign of the adaptive laws (16), (39)",
    "output_y": "y in e_y,I of (12)",
    "M_tilde_source": "where M~ of (32), (33) comes from",
    "integral_start": "e_y,I(t0) and the first 3 entries of x~_ref(t0)",
}

#: Each choice of the output-tracking laws, its items (first = default) and one sentence per item.
_ITEMS: dict[str, dict[str, str]] = {
    "output_sign": {
        "printed": "+, as (16), (39) print it.",
        "lyapunov": "-, the sign that makes dV/dt <= 0, as in (8), (29), (40).",
    },
    "output_y": {
        "physical": "y = C_p x_p = [theta, x_A, z_A] (Sec IV.E).",
        "model": "y = C_p x_p + D_p (u + Theta^T Phi) as (2), integrated exactly as C_p x_p + D_p B_p^+ (x_p - "
        "x_p(t0)).",
    },
    "M_tilde_source": {
        "lmi": "M~ solved from (33) at initialization (cvxpy, Clarabel).",
        "parameter": "M~ = M_tilde[i,j].",
    },
    "integral_start": {
        "zero": "0, as (12), (13).",
        "trim": "The equilibrium of (13) for y_cmd = C_p x_p(t0), so that the baseline -K_LQR x(t0) = 0 (a "
        "bumpless start).",
    },
}

#: Choices of the output-tracking laws and their allowed values (first = default).
OUTPUT_CHOICES: dict[str, tuple[str, ...]] = {name: tuple(items) for name, items in _ITEMS.items()}


def transient_matrix_paper() -> np.ndarray:
    """A~_transient of the Appendix (Output Tracking): -10^4 I_3 on e_y,I, then (theta, q) and (x, z, xdot, zdot)
    companion blocks with K_P = 5 10^4, K_D = 5 10^2."""
    A = np.zeros((9, 9))
    A[:3, :3] = -1.0e4 * np.eye(3)
    A[3, 4], A[4, 3], A[4, 4] = 1.0, -5.0e4, -5.0e2
    for k in range(2):
        A[5 + k, 7 + k] = 1.0
        A[7 + k, 5 + k] = -5.0e4
        A[7 + k, 7 + k] = -5.0e2
    return A


#: Why Gamma~ and Gamma~_g are declared with unit 1.
_MIXED = (
    "; unit 1 deliberately: K~ and K~_g are full, so one rate per row updates an N.m column (u_inner) and two N "
    "columns (u_outer), consistent only with a length scale between them that the paper leaves open"
)


def _feedthrough_unit(i: int, j: int) -> str:
    """[y_i]/[u_j]: D_p maps u to y in (2), and B~ = [D_p; B_p] to de_y,I/dt in (12)."""
    return derived_unit((OUTPUT_UNITS[i],), (CONTROL_UNITS[j],))


def _specs() -> tuple[Spec, ...]:
    x = AUGMENTED_UNITS
    s = [Spec("kappa", math.sqrt(35.0), "1", "barrier size kappa of (68) (Table 2: sqrt(35)); dimensionless")]
    s += matrix_specs(
        "D_p", np.eye(3), _feedthrough_unit, "feedthrough D_p of (2), B~ = [D_p; B_p] (Table 2: I_3); unit [y_i]/[u_j]"
    )
    q_lqr = [3e3, 6e3, 6e3, 8.0, 1.0, 5e4, 5e4, 5.0, 5.0]
    weights = diagonal_weight_units(x)
    s += vector_specs(
        "Q_LQR", q_lqr, weights, "diagonal of Q_LQR of the Riccati equation (11) (Appendix); unit 1/[x_k]^2"
    )
    r_units = diagonal_weight_units(CONTROL_UNITS)
    s += vector_specs("R_LQR", [0.5] * 3, r_units, "diagonal of R of (11) (Appendix: 0.5 I_3); unit 1/[u_k]^2")
    s += vector_specs(
        "Q_y", [1.0] * 9, weights, "diagonal of Q_y of the Lyapunov equation (17) (Appendix: I_9); unit 1/[x_k]^2"
    )
    s += matrix_specs(
        "A_tilde_transient",
        transient_matrix_paper(),
        system_matrix_unit(x),
        "A~_transient of (36), (37), (41) (Appendix); unit [x_i]/(s [x_j]), as e~' = A~_transient e~",
    )
    s += vector_specs(
        "Q_tilde_transient", [1.0] * 9, weights, "diagonal of Q~_transient of (37) (Appendix: I_9); unit 1/[x_k]^2"
    )
    gamma = [10.0, 0.05, 0.05, 40.0, 40.0, 60.0, 60.0, 70.0, 70.0, 100.0]
    s += vector_specs(
        "Gamma_tilde", [1e3 * g for g in gamma], "1", "diagonal of Gamma~ of (16), (39) (Appendix)" + _MIXED
    )
    gamma_g = [1e-5, 5.0**-4, 5.0**-4, 5.0, 0.5, 5.0, 8.0, 0.5, 0.5]
    s += vector_specs(
        "Gamma_tilde_g", [1e5 * g for g in gamma_g], "1", "diagonal of Gamma~_g of (40) (Appendix)" + _MIXED
    )
    s += matrix_specs(
        "M_tilde",
        np.zeros((9, 9)),
        weight_unit(x),
        "M~ of (32), (33), used if M_tilde_source = 'parameter'; unit 1/([x_i][x_j])",
    )
    s += choice_specs(_CHOICE_TEXT, _ITEMS)
    return tuple(s)


#: Every parameter of the output-tracking laws, in declaration order.
OUTPUT_SPECS: tuple[Spec, ...] = _specs()
