"""Design quantities of the output-tracking laws and the hypotheses of Thms II.2 and III.2.

- augmented system (12): A~ = [[0, C_p], [0, A_p]], B~ = [D_p; B_p], C~ = [0, C_p], B~_ref = [-I; 0];
- Riccati equation (11) for P_LQR, the baseline gain K_LQR = R^-1 B~^T P_LQR, A~_ref = A~ - B~ K_LQR;
- Lyapunov equations (17) for P_y and (37) for P~_transient;
- matching condition (36) by least squares (no exact solution exists for the paper's matrices,
  docs/design.md section 2);
- M~ from the LMI (33): shipped for the published designs, else solved (:mod:`.lmi`); or from parameters;
  verified in every case;
- every solved matrix of a published design replaced by its shipped bits when it is that matrix up to
  round-off (:mod:`.published`), so that a published design is the same on every machine.

Every check raises ``ValueError("<variable> = <value> ...: <what is required>")``; the matching residual of
(36) is reported, not refused (Thm III.2's guarantee then rests on simulation, not on the theorem).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_continuous_are

from .design import (
    check_hurwitz,
    check_initial_gain,
    check_lmi,
    check_rate,
    check_spd,
    lmi_max_eig,
    lyapunov,
    lyapunov_residual,
    matching_gain,
    max_real_eig,
    min_real_eig,
    plant_matrices,
)
from .lmi import solve_lmi
from .output_parameters import OutputParams
from .published import canonicalizer, shipped_solution

#: Rows of x_p = [theta, thetadot, x_A, z_A, xdot_A, zdot_A] that make up y = [theta, x_A, z_A] (Sec IV.E).
OUTPUT_ROWS = (0, 2, 3)


def output_matrix() -> np.ndarray:
    """C_p in R^(3x6) of Sec IV.E: y = C_p x_p = [theta, x_A, z_A]."""
    C = np.zeros((3, 6))
    for i, j in enumerate(OUTPUT_ROWS):
        C[i, j] = 1.0
    return C


def augmented_matrices(
    A_p: np.ndarray, B_p: np.ndarray, C_p: np.ndarray, D_p: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A~, B~, C~, B~_ref) of Sec II.B for the augmented state x = [e_y,I; x_p] (12)."""
    n, m = B_p.shape
    A_t = np.block([[np.zeros((m, m)), C_p], [np.zeros((n, m)), A_p]])
    B_t = np.vstack((D_p, B_p))
    C_t = np.hstack((np.zeros((m, m)), C_p))
    B_ref = np.vstack((-np.eye(m), np.zeros((n, m))))
    return A_t, B_t, C_t, B_ref


def riccati(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Symmetric stabilizing P_LQR of (11): 0 = A^T P + P A + Q - P B R^-1 B^T P."""
    P = solve_continuous_are(A, B, Q, R)
    return 0.5 * (P + P.T)


def riccati_residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P: np.ndarray) -> float:
    """||A^T P + P A + Q - P B R^-1 B^T P||_F / ||Q||_F: relative residual of (11)."""
    res = A.T @ P + P @ A + Q - P @ B @ np.linalg.solve(R, B.T @ P)
    return float(np.linalg.norm(res) / np.linalg.norm(Q))


@dataclass(frozen=True)
class DesignModel:
    """The linear model (1), (2) a design is built on: x_p' = A_p x_p + B_p u, y = C_p x_p + D_p u.

    x_p is taken relative to ``x_trim``; ``theta_reference`` is the pitch command that drives (13) in those
    coordinates, or None for the paper's architecture, where (13) is driven by theta_cmd of (58).
    """

    A_p: np.ndarray
    B_p: np.ndarray
    C_p: np.ndarray
    D_p: np.ndarray
    x_trim: np.ndarray = field(default_factory=lambda: np.zeros(6))
    theta_reference: float | None = None


#: A~_transient from (A~, B~, K_LQR, A~_ref), for a design that derives it instead of reading the parameter.
TransientRule = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class OutputTrackingDesign:
    """Every matrix of the output-tracking laws, with the measured residuals and eigenvalues."""

    A_p: np.ndarray
    B_p: np.ndarray
    C_p: np.ndarray
    A_tilde: np.ndarray
    B_tilde: np.ndarray
    B_tilde_ref: np.ndarray
    P_LQR: np.ndarray
    K_LQR: np.ndarray
    A_ref: np.ndarray
    C_ref: np.ndarray
    P_y: np.ndarray
    A_transient: np.ndarray
    P_transient: np.ndarray
    K_e: np.ndarray
    M: np.ndarray
    residual_riccati: float
    residual_lyapunov_y: float
    residual_lyapunov_transient: float
    residual_matching_e: float
    lmi_max: float
    M_condition: float
    re_max_ref: float
    re_min_ref: float
    re_max_transient: float
    re_max_achieved: float
    x_trim: np.ndarray = field(default_factory=lambda: np.zeros(6))
    theta_reference: float | None = None
    #: Where M~ came from: "shipped:<design>", the solver's name, "parameter", or "unused" (no barrier).
    M_origin: str = "unused"

    def report(self) -> dict[str, float]:
        """The measured numbers, for logs and results."""
        keys = (
            "residual_riccati residual_lyapunov_y residual_lyapunov_transient residual_matching_e lmi_max "
            "M_condition re_max_ref re_min_ref re_max_transient re_max_achieved"
        )
        return {k: float(getattr(self, k)) for k in keys.split()}


def _constraint_matrix(
    p: OutputParams, A_ref: np.ndarray, check: bool, shipped: object = None
) -> tuple[np.ndarray, float, str]:
    """M~ from the LMI (33) or the M_tilde parameters: (M~, condition number, where it came from), verified.

    'lmi': the shipped M~ of a published design (same bits everywhere), else a solve; 'parameter': M_tilde.
    """
    if p.M_tilde_source == "lmi":
        sol = shipped_solution(A_ref, () if shipped is None else (shipped,))
        if sol is None:
            try:
                sol = solve_lmi(A_ref)
            except ImportError as exc:  # a refusal with what to install, not an FMI fatal error
                raise ValueError(str(exc)) from exc
        return sol.M, sol.condition, sol.solver
    M = np.asarray(p.M_tilde, float)
    if check:
        check_spd("M_tilde", M)
        check_lmi(A_ref, M, name="M_tilde", lmi="LMI (33)")
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    return M, float(eig[-1] / eig[0]) if eig[0] > 0 else float("inf"), "parameter"


def build_output_design(
    p: OutputParams, check: bool = True, model: DesignModel | None = None, transient: TransientRule | None = None
) -> OutputTrackingDesign:
    """Assemble the design of ``p`` and (``check=True``) refuse it unless the hypotheses of its law hold.

    ``model`` replaces the paper's (1), (2) (Sec IV.E, D_p parameter) and ``transient`` the A_tilde_transient
    parameter (both None for the paper's design; see :mod:`.extended_design`).

    Thm II.2 ("mrac-output"): D_p != 0, R, Q_LQR, Q_y > 0, Gamma~ > 0, (11) with a stabilizing solution.
    Thm III.2 ("mrac-pp-output"), in addition: A~_transient Hurwitz, Q~_transient > 0, Gamma~_g > 0, M~
    symmetric positive definite with (33), Re lambda_max(A~_transient) < Re lambda_min(A~_ref), kappa > 0,
    K~_g(t0) != 0 and != K~_e. (36) is solved by least squares and its residual reported (docs/design.md section 2).
    e~(t0) in the constraint set (32) is checked when the initial state is known.
    """
    c = p.common
    if check:
        p.validate()
    if model is None:
        model = DesignModel(*plant_matrices(c.m, c.I_y), output_matrix(), p.D_p)
    A_p, B_p, C_p, D_p = model.A_p, model.B_p, model.C_p, model.D_p
    if check and not np.any(D_p):
        raise ValueError("D_p = 0: Thms II.2 and III.2 require D_p != 0 (the Riccati equation (11) needs it)")
    A_t, B_t, _, B_ref = augmented_matrices(A_p, B_p, C_p, D_p)
    Q, R = np.diag(p.Q_LQR), np.diag(p.R_LQR)
    try:
        P = riccati(A_t, B_t, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"Q_LQR, R_LQR, D_p: the Riccati equation (11) has no stabilizing solution ({exc})") from exc
    published, canon = canonicalizer(P)
    P = canon("P_LQR", P)
    K_lqr = canon("K_LQR", np.linalg.solve(R, B_t.T @ P))
    A_ref = canon("A_ref", A_t - B_t @ K_lqr)
    C_ref = canon("C_ref", np.hstack((np.zeros((3, 3)), C_p)) - D_p @ K_lqr)
    if check:
        check_hurwitz("A~_ref", A_ref)
    Q_y = np.diag(p.Q_y)
    P_y = canon("P_y", lyapunov(A_ref, Q_y))
    A_tr = np.asarray(p.A_tilde_transient, float) if transient is None else transient(A_t, B_t, K_lqr, A_ref)
    A_tr = canon("A_transient", A_tr)
    Q_tr = np.diag(p.Q_tilde_transient)
    pp = p.pp
    if check and pp:
        check_hurwitz("A_tilde_transient", A_tr)
        check_rate(A_tr, A_ref, ("A_tilde_transient", "A~_ref"), "III.2")
    P_tr = canon("P_transient", lyapunov(A_tr, Q_tr) if max_real_eig(A_tr) < 0 else np.zeros_like(A_tr))
    K_e, res_e = matching_gain(B_t, A_tr - A_ref)
    K_e = canon("K_e", K_e)
    if pp:
        own = published if published is not None and A_ref is published.A_ref else None
        M, cond, origin = _constraint_matrix(p, A_ref, check, own)
        if check:
            check_initial_gain(c.K_g0_scale * K_e, K_e, c.K_g0_scale, "III.2")
    else:
        M, cond, origin = np.eye(9), 1.0, "unused"
    return OutputTrackingDesign(
        A_p=A_p,
        B_p=B_p,
        C_p=C_p,
        A_tilde=A_t,
        B_tilde=B_t,
        B_tilde_ref=B_ref,
        P_LQR=P,
        K_LQR=K_lqr,
        A_ref=A_ref,
        C_ref=C_ref,
        P_y=P_y,
        A_transient=A_tr,
        P_transient=P_tr,
        K_e=K_e,
        M=M,
        residual_riccati=riccati_residual(A_t, B_t, Q, R, P),
        residual_lyapunov_y=lyapunov_residual(A_ref, P_y, Q_y),
        residual_lyapunov_transient=lyapunov_residual(A_tr, P_tr, Q_tr) if pp else 0.0,
        residual_matching_e=res_e,
        lmi_max=lmi_max_eig(A_ref, M),
        M_condition=cond,
        re_max_ref=max_real_eig(A_ref),
        re_min_ref=min_real_eig(A_ref),
        re_max_transient=max_real_eig(A_tr),
        re_max_achieved=max_real_eig(A_ref + B_t @ K_e.T),
        x_trim=np.asarray(model.x_trim, float),
        theta_reference=model.theta_reference,
        M_origin=origin,
    )
